"""References for the laws: the paper's analytic trajectories and mission references.

analytic  the paper's line and circle (section 5)
minjerk   the minimum-jerk (C4 quintic) spline through points at fixed times
paths     lines, arcs and Dubins connections between poses
profile   the speed profile along a path and the knots that time it
limits    GuidanceLimits: speed, acceleration, jerk and end-loiter settings, LIMIT_RANGES
bounds    the range limit of targets (check_target) and the planning budget
mission_reference  StartState, MissionReference, LoiterCircle, ItemPlan, Leg, Schedule
planner_geometry   the route and the turn geometry of a plan (step 1 of the planner)
retiming  the feasible speed profile, the limit check, re-timing (steps 2 and 4)
planner   plan_mission (AUTO) / plan_loiter (LOITER) / plan_goto (GUIDED) -> MissionReference
"""

from autopilot.guidance.analytic import (
    REFERENCES,
    CircleReference,
    LineReference,
    Reference,
    paper_reference,
)
from autopilot.guidance.bounds import MAX_RANGE_M, GuidanceError, check_target
from autopilot.guidance.limits import (
    LIMIT_RANGES,
    GuidanceLimits,
    limits_from_mapping,
    load_limits,
)
from autopilot.guidance.minjerk import PiecewiseQuintic, flash_hogan, min_jerk_spline
from autopilot.guidance.mission_reference import (
    ItemPlan,
    Leg,
    LoiterCircle,
    MissionReference,
    StartState,
)
from autopilot.guidance.planner import plan_goto, plan_loiter, plan_mission

__all__ = [
    "LIMIT_RANGES",
    "MAX_RANGE_M",
    "REFERENCES",
    "CircleReference",
    "GuidanceError",
    "GuidanceLimits",
    "ItemPlan",
    "Leg",
    "LineReference",
    "LoiterCircle",
    "MissionReference",
    "PiecewiseQuintic",
    "Reference",
    "StartState",
    "check_target",
    "flash_hogan",
    "limits_from_mapping",
    "load_limits",
    "min_jerk_spline",
    "paper_reference",
    "plan_goto",
    "plan_loiter",
    "plan_mission",
]
