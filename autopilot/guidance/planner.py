"""Missions become feasible minimum-jerk references for a forward-moving vehicle.

Pipeline (``plan_mission``)
---------------------------
1. **Turn geometry.** The vehicle starts at its pose; every waypoint gets a pass-through yaw
   (the bisector of the directions from the previous point and to the next one; the
   arrival direction at the last). Consecutive poses are joined by the shortest Dubins
   path (:mod:`autopilot.guidance.paths`) with a turn radius per waypoint of
   ``min(v^2 / a_n, max(R_floor, L/2))``: the radius the commanded speed needs at the
   planning share ``a_n`` of the acceleration limit, shrunk to half the shorter adjacent
   leg, but never below ``R_floor = max(v_lo^2 / a_n, R_min)`` (v_lo: the lowest planned
   speed; R_min: the vehicle's smallest turn, ``GuidanceLimits.turn_radius_min_m``). So a
   waypoint behind the vehicle becomes a U-turn, a 90-degree corner two gentle turns through
   the waypoint, a hairpin a turn at reduced speed; the reference never reverses. Loiters
   are entered tangentially (shortest Dubins path to the circle in its direction), flown for
   their turns or time and left tangentially.
2. **Speed.** Each piece gets a cap (the commanded speed, and ``sqrt(a_n R)`` on arcs, so
   v^2/R <= a_n: "slow into sharp turns"), the two-pass profile of
   :mod:`autopilot.guidance.profile` with speed changes at ``a_t``, all inside
   ``[v_lo, v_hi] = [speed_min + margin, speed_max - margin]``. A vehicle already faster
   than the first turn allows first brakes on a straight run-in along its heading; one at
   rest starts at ``v_lo`` (the reference speed is bounded away from zero from t0 on).
3. **Minimum-jerk spline.** Knots are points of that timed path (every waypoint exactly,
   piece and phase boundaries, and in between every <= ``knot_interval_s`` and
   <= ``knot_angle_rad`` of turn). Through them at their times the minimum-jerk trajectory
   (the C4 quintic spline of :mod:`autopilot.guidance.minjerk`) is solved with the start
   velocity/acceleration of the vehicle's pose and the loiter circle's position, velocity,
   acceleration and jerk at the end.
4. **Re-timing.** Speed, |acceleration| (and |jerk| if limited) are checked on a dense grid
   of every segment; where a limit is exceeded, the caps and speed-change rates of the
   pieces there are lowered and steps 2-4 repeat (``max_iterations``). A request that
   still fails raises :class:`GuidanceError` saying which limit, where and when.
5. **End loiter.** From the junction the reference is the analytic circle (constant speed)
   about the last waypoint (or the last loiter item's circle).

Bounds
------
Every input is checked before anything is allocated for it (:mod:`autopilot.guidance.bounds`:
targets within the 10 km range limit, loiter radii 2..500 m, a lower bound of the duration
before the geometry, the knots and duration of every pass before its knots are made), and
any numerical failure left (overflow, a singular system, numpy's ValueError) becomes a
:class:`GuidanceError` at the public functions: the planner raises nothing else for any
finite or non-finite input.

Continuity
----------
C4 at the knots except the last one before the end junction, which is C3; the junction
with the circle is C3 (position, velocity, acceleration and jerk match, snap jumps): the
laws use the reference up to its jerk (the yaw law's Gamma term, ERRATA eq. 17), so the
commanded yaw moment stays continuous through the junction. The C3 there costs one snap
condition, taken from the last interior knot.

Why the path is pinned by inserted knots: the minimum-jerk spline through the waypoints
alone (at any times) can slow to zero, loop or reverse between them, and nothing bounds its
speed or acceleration; pinning it to a feasible timed path keeps it forward and within the
limits, and the spline is still the minimum-jerk trajectory through all of its knots.

Modules
-------
This module holds the entry points (``plan_mission`` AUTO, ``plan_loiter`` LOITER,
``plan_goto`` GUIDED) and the pass loop; the steps live in
:mod:`autopilot.guidance.planner_geometry` (step 1: the route and its turn geometry),
:mod:`autopilot.guidance.retiming` (steps 2 and 4: the feasible profile, the limit check,
lowering caps and rates), :mod:`autopilot.guidance.profile` (the speed profile and the
knots), :mod:`autopilot.guidance.minjerk` (step 3) and
:mod:`autopilot.guidance.mission_reference` (what a plan starts from and gives:
``StartState``, ``MissionReference``, ``LoiterCircle``, ``ItemPlan``, ``Leg``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from autopilot.guidance import bounds
from autopilot.guidance.bounds import GuidanceError
from autopilot.guidance.limits import GuidanceLimits
from autopilot.guidance.minjerk import PiecewiseQuintic, min_jerk_spline
from autopilot.guidance.mission_reference import (
    ItemPlan,
    Leg,
    LoiterCircle,
    MissionReference,
    Schedule,
    StartState,
)
from autopilot.guidance.paths import Pose, circle_centre
from autopilot.guidance.planner_geometry import (
    Extension,
    PathBuilder,
    Route,
    describe,
    make_route,
)
from autopilot.guidance.profile import Knots, Phases, knot_count, make_knots, phases
from autopilot.guidance.retiming import (
    Factors,
    TimedPath,
    build_feasible,
    lower_factors,
    violations,
)
from autopilot.mission.model import Loiter, Mission, MissionItem, Waypoint

FIRST_TRANSITION_RAD = math.pi / 4   # transition arc on the final circle, before lengthening


class PlanRequest(NamedTuple):
    """The checked inputs of one plan: the mission's items (a Mission's, or LOITER mode's
    one circle), the vehicle's start, the limits, the start time ``t0`` (s) and the seq of
    the first item to fly."""

    items: Sequence[MissionItem]
    start: StartState
    limits: GuidanceLimits
    t0: float
    first_item: int


class SplinePass(NamedTuple):
    """One pass of steps 3 and 5: the profile's ``phases``, the ``knots`` (times from 0,
    s), the minimum-jerk ``spline`` through them (times from ``t0``), the final ``circle``
    it joins at its end and that end's time from t0 ``t_end_s``."""

    phases: Phases
    knots: Knots
    spline: PiecewiseQuintic
    circle: LoiterCircle
    t_end_s: float


def _check_call(start: StartState, limits: GuidanceLimits, t0: float) -> float:
    """Check the arguments every mode shares; returns ``t0`` (s) as a float. Raises
    :class:`GuidanceError` for a wrong type, an end-loiter radius outside 2..500 m, a
    start beyond 20 km or ``|t0| > 1e9`` s."""
    if not isinstance(start, StartState):
        raise GuidanceError(f"start: expected a StartState, got {type(start).__name__}")
    if not isinstance(limits, GuidanceLimits):
        raise GuidanceError(f"limits: expected GuidanceLimits, got {type(limits).__name__}")
    bounds.check_radius(limits.end_loiter_radius_m, "end loiter")
    bounds.check_start(start.north_m, start.east_m)
    return bounds.check_t0(t0)


# --------------------------------------------------------------------------- the pipeline

def _spline_pass(timed: TimedPath, route: Route, t0: float,
                 work: bounds.PlanWork) -> SplinePass:
    """Steps 3 and 5 on a timed path: its phases; its knots (charged to ``work`` before
    they are made; every event boundary and the final circle's entry kept); the
    minimum-jerk spline through them from the start's velocity along its yaw and the
    profile's acceleration (with the centripetal part of a first arc) to the final
    circle's p, v, a and j at the path's end."""
    geom, arrays, limits = timed.geometry, timed.arrays, route.limits
    ph = phases(arrays.length, timed.caps, timed.rates, timed.boundary_speeds)
    work.knots(knot_count(arrays, ph, limits.knot_interval_s, limits.knot_angle_rad),
               float(ph.t_boundary[-1]))
    required = np.zeros(len(geom.pieces) + 1, dtype=bool)
    required[list(geom.events)] = True
    required[geom.final_entry_boundary] = True
    knots = make_knots(arrays, ph, limits.knot_interval_s, limits.knot_angle_rad,
                       required, dt_min=0.25 * limits.knot_interval_s)
    # Start: the vehicle's position, velocity along its yaw, the profile's acceleration.
    v0 = route.start_speed_m_s
    tn, te = arrays.tangent(0, 0.0)
    acc0 = ph.acc[0, int(np.argmax(ph.duration[0] > 0))]
    kap0 = arrays.curvature[0]
    v_start = np.array([v0 * tn, v0 * te])
    a_start = np.array([acc0 * tn - v0 * v0 * kap0 * te, acc0 * te + v0 * v0 * kap0 * tn])
    final = geom.final
    t_end = float(knots.t[-1])
    end_pose = geom.pieces[-1].seg.end
    phi_end = math.atan2(end_pose.east_m - final.ce, end_pose.north_m - final.cn)
    circle = LoiterCircle(final.cn, final.ce, final.radius_m, final.direction,
                          final.speed_m_s, t0 + t_end, phi_end)
    ends = circle.state_at(t0 + t_end)
    spline = min_jerk_spline(knots.t + t0, knots.p, v_start, a_start, ends[1], ends[2],
                             ends[3])
    return SplinePass(ph, knots, spline, circle, t_end)


def _plan_mission(request: PlanRequest) -> MissionReference:
    """:func:`plan_mission` after its inputs are checked: steps 1-5 of the module's
    pipeline, at most ``limits.max_iterations`` passes."""
    limits = request.limits
    route = make_route(request.items, request.start, limits, request.first_item)
    paths = PathBuilder(limits)     # Dubins paths of this call, reused across passes
    factors: Factors = {}
    extension = Extension(0.0, FIRST_TRANSITION_RAD)
    last_error = ""
    work = bounds.PlanWork(route.navs)
    for iteration in range(1, limits.max_iterations + 1):
        timed = build_feasible(route, extension, factors, paths, work)
        extension = timed.extension
        result = _spline_pass(timed, route, request.t0, work)
        bad = violations(result.spline, limits)
        if not bad:
            if not (np.all(np.isfinite(result.spline.coeffs)) and math.isfinite(result.t_end_s)):
                # only inputs that bypassed validation get here
                raise GuidanceError("planning failed numerically (a non-finite reference)")
            return _reference(request, route, timed, result, iteration)
        worst = bad[0]
        piece = int(result.knots.elem[worst.segment])
        where = describe(timed.geometry, piece, float(result.spline.times[worst.segment]))
        last_error = f"{worst.what} {worst.value:.4g} (limit {worst.limit:.4g}) on {where}"
        lower_factors(bad, result.knots.elem, timed.geometry, factors)
    raise GuidanceError(f"no feasible reference after {limits.max_iterations} re-timing passes "
                        f"(speeds and speed-change rates lowered where a limit was exceeded); "
                        f"worst remaining: {last_error}")


def _reference(request: PlanRequest, route: Route, timed: TimedPath, result: SplinePass,
               iterations: int) -> MissionReference:
    """The :class:`MissionReference` of a feasible pass: the times of the piece boundaries
    (from ``t0``) give every item's arrival and completion (skipped waypoints at t0; a
    speed change when the navigation item before it completes, t0 without one) and the
    legs' windows."""
    t0, geom = request.t0, timed.geometry
    tb = result.phases.t_boundary + t0
    arrive: dict[int, float] = {}
    complete: dict[int, float] = {}
    for b, evs in geom.events.items():
        for ev in evs:
            (arrive if ev.what == "arrive" else complete)[ev.seq] = float(tb[b])
    for seq in route.skipped:
        arrive[seq] = complete[seq] = t0
    for speed in route.speed_items:
        t = max((tc for s, tc in complete.items() if s < speed.seq), default=t0)
        arrive[speed.seq] = complete[speed.seq] = t
    plans = tuple(ItemPlan(seq, item.kind, None, None) if seq < request.first_item else
                  ItemPlan(seq, item.kind, arrive.get(seq), complete.get(seq))
                  for seq, item in enumerate(request.items))
    legs = tuple(Leg(leg.seq, leg.start.north_m, leg.start.east_m, leg.end.north_m,
                     leg.end.east_m, float(tb[leg.b_start]), float(tb[leg.b_end]))
                 for leg in geom.legs)
    schedule = Schedule(t0, plans, legs, float(tb[geom.final_entry_boundary]))
    return MissionReference(result.spline, result.circle, schedule, iterations)


# --------------------------------------------------------------------------- the modes

def plan_mission(mission: Mission, start: StartState, limits: GuidanceLimits,
                 t0: float = 0.0, first_item: int = 0) -> MissionReference:
    """AUTO mode: plan the reference for ``mission`` from the vehicle's ``start`` state.

    Parameters
    ----------
    mission : Mission
    start : StartState
        The vehicle's position (m), yaw (rad) and surge speed (m/s, may be 0).
    limits : GuidanceLimits
    t0 : float
        Time of the start (s): the reference is at the start pose at ``t0``.
    first_item : int
        Seq of the item to start with (resuming, MISSION_SET_CURRENT); speed changes
        before it still set the cruise speed.

    Returns
    -------
    MissionReference
        Through every waypoint from ``first_item`` on (to 1e-6 m) at its planned time,
        within the limits' speed range, ``accel_max`` and ``jerk_max`` everywhere, ending
        on the final loiter circle.

    Raises
    ------
    GuidanceError
        Nothing else, for any input: no navigation item from ``first_item`` on; a target
        beyond the range limit or outside the planning budget
        (:mod:`autopilot.guidance.bounds`); a loiter radius too small for the lowest
        planned speed at the lateral acceleration limit; the limits still exceeded after
        ``limits.max_iterations`` re-timing passes.
    """
    if not isinstance(mission, Mission):
        raise GuidanceError(f"mission: expected a Mission, got {type(mission).__name__}")
    t0 = _check_call(start, limits, t0)
    if isinstance(first_item, bool) or not isinstance(first_item, (int, np.integer)) or \
            not 0 <= first_item < max(1, len(mission.items)):
        raise GuidanceError(f"first_item: expected 0..{len(mission.items) - 1}, "
                            f"got {first_item!r}")
    first_item = int(first_item)
    bounds.check_mission(mission, start.north_m, start.east_m, limits, first_item)
    return bounds.guarded(_plan_mission,
                          PlanRequest(mission.items, start, limits, t0, first_item))


def plan_loiter(start: StartState, limits: GuidanceLimits, centre: tuple[float, float] | None
                = None, radius_m: float | None = None, clockwise: bool | None = None,
                t0: float = 0.0) -> MissionReference:
    """LOITER mode: circle about ``centre`` (north, east in m) from the current state.

    Without a centre the circle passes through the vehicle's position, tangent to its yaw
    (centre ``radius`` to the side of the turn direction), so the vehicle is on it at once;
    it is not a target, so it may lie beyond the range limit (a vehicle holding at the
    edge of the area): the plan is of a one-loiter item list, not of a :class:`Mission`
    (whose items are targets). A given centre is a target. Radius (m) and direction
    default to the end-loiter settings of ``limits``. Raises :class:`GuidanceError` and
    nothing else.
    """
    t0 = _check_call(start, limits, t0)
    R = bounds.check_radius(limits.end_loiter_radius_m if radius_m is None else radius_m)
    cw = limits.end_loiter_clockwise if clockwise is None else clockwise
    if not isinstance(cw, bool):
        raise GuidanceError(f"clockwise: expected true or false, got {cw!r}")
    d = 1 if cw else -1
    if centre is None:
        centre = circle_centre(Pose(start.north_m, start.east_m, start.yaw_rad), R, d)
    else:
        if not isinstance(centre, (tuple, list)) or len(centre) != 2:
            raise GuidanceError(f"centre: expected (north_m, east_m), got {centre!r}")
        centre = bounds.check_target(centre[0], centre[1], "loiter centre")
    hold = bounds.guarded(Loiter, centre[0], centre[1], R, cw)
    return bounds.guarded(_plan_mission, PlanRequest((hold,), start, limits, t0, 0))


def plan_goto(target: tuple[float, float], start: StartState, limits: GuidanceLimits,
              t0: float = 0.0, acceptance_radius_m: float = 2.0) -> MissionReference:
    """GUIDED mode: go to ``target`` (north, east in m) and loiter about it (end-loiter
    settings of ``limits``); a waypoint with ``acceptance_radius_m`` (m) planned as
    :func:`plan_mission`. The target is checked with :func:`bounds.check_target` (the
    range limit); raises :class:`GuidanceError` and nothing else."""
    if not isinstance(target, (tuple, list)) or len(target) != 2:
        raise GuidanceError(f"target: expected (north_m, east_m), got {target!r}")
    north, east = bounds.check_target(target[0], target[1])
    mission = bounds.guarded(Mission, (bounds.guarded(Waypoint, north, east,
                                                      acceptance_radius_m),), "goto")
    return plan_mission(mission, start, limits, t0)


__all__ = ["PlanRequest", "plan_goto", "plan_loiter", "plan_mission"]
