"""References for the laws: the paper's analytic trajectories and mission references.

analytic  the paper's line and circle (section 5)
minjerk   the minimum-jerk (C4 quintic) spline through points at fixed times
paths     lines, arcs and Dubins connections between poses
profile   the speed profile along a path and the knots that time it
limits    GuidanceLimits: speed, acceleration, jerk and end-loiter settings, LIMIT_RANGES
bounds    the range limit of targets (check_target) and the planning budget
planner   plan_mission / plan_loiter / plan_goto -> MissionReference
"""

from autopilot.guidance.analytic import (
    REFERENCES,
    CircleReference,
    LineReference,
    Reference,
    paper_reference,
)
from autopilot.guidance.bounds import MAX_RANGE_M, check_target
from autopilot.guidance.limits import (
    LIMIT_RANGES,
    GuidanceLimits,
    limits_from_mapping,
    load_limits,
)
from autopilot.guidance.minjerk import PiecewiseQuintic, flash_hogan, min_jerk_spline
from autopilot.guidance.planner import (
    GuidanceError,
    ItemPlan,
    Leg,
    LoiterCircle,
    MissionReference,
    StartState,
    plan_goto,
    plan_loiter,
    plan_mission,
)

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
