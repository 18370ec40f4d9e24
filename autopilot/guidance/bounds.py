"""Bounds of planning: the range limit of targets and the budget of one plan.

Every input the planner is given is checked before anything is allocated for it, so that
no accepted plan exceeds the budget below and every refusal is a
:class:`GuidanceError` that says why in words:

- **Targets** (mission items, the GUIDED go-to target, DO_REPOSITION, a LOITER centre):
  within :data:`MAX_RANGE_M` (10 km, the mission model's range limit; see
  :mod:`autopilot.mission.model` for why) of the origin of the local frame.
  :func:`check_target` is the plain function the vehicle's command handlers call before
  accepting a go-to.
- **The vehicle's start**: within :data:`MAX_START_RANGE_M` (20 km) of the origin. It may
  be outside the area (an overshoot, a current); farther than that its state is not
  credible, and the budget is sized for go-tos starting there.
- **Loiter radii**: 2..500 m (:data:`LOITER_RADIUS_MIN_M`, :data:`LOITER_RADIUS_MAX_M`).
- **Size**: at most :data:`MAX_PLAN_NAV_ITEMS` navigation items (twice the vehicle's default
  mission size), of them at most :data:`MAX_PLAN_LOITERS` loiters (entering a circle tries
  48 Dubins paths: 200 loiters are about 0.3 s of geometry).
- **Duration and knots**: a lower bound of the planned duration (straight lines at the
  highest planned speed, the loiters' times) is checked before the geometry is built; the
  exact duration and the number of knots of every re-timing pass before its knots are made
  (:class:`PlanWork`): at most :data:`MAX_PLAN_DURATION_S` (12 h, about half the REMUS
  100's 22 h endurance) and :data:`MAX_PLAN_KNOTS` (25 000: 12 h at the 2 s knot spacing,
  plus turns).
- **Work**: at most :data:`MAX_PLAN_KNOT_WORK` knots summed over the re-timing passes
  (three passes at the knot limit; normal missions need one to three), and
  :data:`MAX_PLAN_GEOMETRY_WORK` units of path building (:class:`PlanWork`).
- **Times**: the start time ``t0`` within :data:`MAX_T0_S` (1e9 s, 32 years: spline times
  keep a resolution of 1e-7 s).

The budget this gives, on the development machine (2 shared cores; CPU time, which the
load of other processes does not inflate; ``benchmarks/bench_guidance.py`` measures the
worst cases):

- memory: at most 25 000 knots, about 1.5 kB each while planning: <= 40 MB peak
  (measured at the limits: 29 - 36 MB);
- time, by construction: 75 000 knots of passes at about 5.5 us each (0.4 s) and 24 000
  units of path building (the first build about 75 us a unit, rebuilds 16 us: 0.6 s),
  so about 1 s of CPU at most; measured at the limits 0.05 - 0.13 s for one-pass go-tos
  and loiters at the knot limit, 0.33 s for a 3-pass survey near it, 0.47 s for 200
  loiters and 800 waypoints. The 100-waypoint benchmark missions (2 500 - 3 800 knots)
  take 0.06 - 0.11 s.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np

from autopilot.mission.model import (
    LOITER_RADIUS_MAX_M,
    LOITER_RADIUS_MIN_M,
    MAX_RANGE_M,
    Loiter,
    Mission,
    MissionError,
    SpeedChange,
)
from autopilot.validation import ParameterError

MAX_START_RANGE_M = 2.0 * MAX_RANGE_M
MAX_PLAN_NAV_ITEMS = 1000        # twice the vehicle's default mission size (500 items)
MAX_PLAN_LOITERS = 200
MAX_PLAN_DURATION_S = 43_200.0   # 12 h
MAX_PLAN_KNOTS = 25_000
MAX_PLAN_KNOT_WORK = 75_000      # knots summed over the re-timing passes of one plan
GEOMETRY_UNITS_PER_LOITER = 16
MAX_PLAN_GEOMETRY_WORK = 24_000  # six builds of the largest mission (800 waypoints, 200 loiters)
MAX_T0_S = 1e9


class GuidanceError(ParameterError):
    """A mission cannot be made into a feasible reference; the message says why."""


# Numerical failures the boundary turns into GuidanceError (LinAlgError is a ValueError).
NUMERIC_FAILURES = (ArithmeticError, ValueError, MemoryError, IndexError, AssertionError)
_T = TypeVar("_T")


def guarded(call: Callable[..., _T], *args: Any) -> _T:
    """``call(*args)`` with a MissionError or a numerical failure (overflow, a singular
    system, numpy's ValueError, MemoryError) reported as a :class:`GuidanceError`."""
    try:
        return call(*args)
    except GuidanceError:
        raise
    except MissionError as exc:
        raise GuidanceError(str(exc)) from None
    except NUMERIC_FAILURES as exc:
        raise GuidanceError(f"planning failed numerically ({type(exc).__name__}: {exc})"
                            ) from None


def _finite(value: Any, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating,
                                                         np.integer)):
        raise GuidanceError(f"{what}: expected a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise GuidanceError(f"{what}: expected a finite number, got {value!r}")
    return value


def _km(metres: float) -> str:
    return f"{metres / 1000:.4g} km"


def check_target(north_m: Any, east_m: Any, what: str = "target") -> tuple[float, float]:
    """Check a target position (m, local NED) against the range limit.

    Returns (north, east) as floats. Raises :class:`GuidanceError` for a non-finite
    coordinate or a target farther than :data:`MAX_RANGE_M` from the origin, e.g.
    "target 1000 km away: the range limit is 10 km (from the origin of the local frame)".
    """
    n = _finite(north_m, f"{what} north_m")
    e = _finite(east_m, f"{what} east_m")
    distance = math.hypot(n, e)
    if distance > MAX_RANGE_M:
        raise GuidanceError(f"{what} {_km(distance)} away: the range limit is "
                            f"{_km(MAX_RANGE_M)} (from the origin of the local frame)")
    return n, e


def check_start(north_m: float, east_m: float) -> None:
    """Refuse a vehicle start farther than :data:`MAX_START_RANGE_M` from the origin."""
    distance = math.hypot(north_m, east_m)
    if distance > MAX_START_RANGE_M:
        raise GuidanceError(f"vehicle position {_km(distance)} from the origin: plans start "
                            f"within {_km(MAX_START_RANGE_M)} (twice the range limit)")


def check_radius(radius_m: Any, what: str = "loiter") -> float:
    """Check a loiter radius (m) against 2..500 m; returns it as a float."""
    r = _finite(radius_m, f"{what} radius")
    if not LOITER_RADIUS_MIN_M <= r <= LOITER_RADIUS_MAX_M:
        raise GuidanceError(f"{what} radius {r:g} m: expected {LOITER_RADIUS_MIN_M:g}.."
                            f"{LOITER_RADIUS_MAX_M:g} m")
    return r


def check_t0(t0: Any) -> float:
    """Check the start time (s): finite, |t0| <= :data:`MAX_T0_S`."""
    t = _finite(t0, "t0")
    if abs(t) > MAX_T0_S:
        raise GuidanceError(f"t0 {t:g} s: expected |t0| <= {MAX_T0_S:g} s")
    return t


def _hours(seconds: float) -> str:
    return f"{seconds / 3600:.3g} h"


def check_mission(mission: Mission, north_m: float, east_m: float, limits,
                  first_item: int) -> None:
    """Cheap checks of a mission from ``first_item`` before any geometry is built.

    Every navigation item's position within the range limit, its loiter radius within
    2..500 m, at most :data:`MAX_PLAN_NAV_ITEMS` navigation items and
    :data:`MAX_PLAN_LOITERS` loiters, and a lower bound of the
    planned duration within :data:`MAX_PLAN_DURATION_S`: the straight distances from the
    start through the items at the highest planned speed, plus the loiters' times (turns
    at the highest speed their circle allows, sqrt(a_n R)).
    """
    hi = limits.plan_speed_range[1]
    a_n = limits.normal_accel_m_s2
    n_nav = n_loiter = 0
    t_min = 0.0
    pn, pe = north_m, east_m
    for seq in range(first_item, len(mission.items)):
        item = mission.items[seq]
        if isinstance(item, SpeedChange):
            continue
        n_nav += 1
        what = f"item {seq} ({item.kind})"
        check_target(item.north_m, item.east_m, what)
        t_min += math.hypot(item.north_m - pn, item.east_m - pe) / hi
        pn, pe = item.north_m, item.east_m
        if isinstance(item, Loiter):
            n_loiter += 1
            R = check_radius(item.radius_m, what)
            if item.time_s is not None:
                t_min += item.time_s
            elif item.turns is not None:
                t_min += 2.0 * math.pi * R * item.turns / min(hi, math.sqrt(a_n * R))
    if n_nav > MAX_PLAN_NAV_ITEMS:
        raise GuidanceError(f"{n_nav} navigation items from item {first_item} on: a plan "
                            f"takes at most {MAX_PLAN_NAV_ITEMS}")
    if n_loiter > MAX_PLAN_LOITERS:
        raise GuidanceError(f"{n_loiter} loiters from item {first_item} on: a plan takes at "
                            f"most {MAX_PLAN_LOITERS}")
    if not t_min <= MAX_PLAN_DURATION_S:
        raise GuidanceError(f"the mission takes at least {_hours(t_min)} from here (straight "
                            f"at {hi:g} m/s, loiters included): a plan lasts at most "
                            f"{_hours(MAX_PLAN_DURATION_S)}")


class PlanWork:
    """The work of one plan so far, checked against the budget before each step.

    Geometry: every build of the path (once per re-timing pass, more while the run-in or
    the transition to the end loiter is lengthened) costs one unit per waypoint and 16 per
    loiter circle entered (the end loiter included: the entry tries 48 Dubins paths),
    at most :data:`MAX_PLAN_GEOMETRY_WORK` units in all. Knots: every pass is checked
    before its knots are made (:meth:`knots`).
    """

    def __init__(self, navs) -> None:
        loiters = sum(1 for nav in navs if nav.kind == "loiter")
        self.geometry_units = len(navs) - loiters + GEOMETRY_UNITS_PER_LOITER * (loiters + 1)
        self.geometry_done = 0
        self.knots_done = 0.0

    def geometry(self) -> None:
        """Charge one build of the path (before it is built)."""
        self.geometry_done += self.geometry_units
        if self.geometry_done > MAX_PLAN_GEOMETRY_WORK:
            raise GuidanceError(
                f"the path was rebuilt too often ({self.geometry_done // self.geometry_units} "
                f"times, {self.geometry_units} units each; at most {MAX_PLAN_GEOMETRY_WORK} "
                f"units): the run-in, the end loiter or re-timing did not settle; fewer items "
                f"or relaxed limits")

    def knots(self, n_knots: float, duration_s: float) -> None:
        """Charge one re-timing pass before its knots are made: ``n_knots`` knots (an upper
        bound: :func:`autopilot.guidance.profile.knot_count`) over ``duration_s``."""
        if not duration_s <= MAX_PLAN_DURATION_S:
            raise GuidanceError(f"the plan lasts {_hours(duration_s)}: at most "
                                f"{_hours(MAX_PLAN_DURATION_S)} (shorten the mission or raise "
                                f"the speed)")
        if not n_knots <= MAX_PLAN_KNOTS:
            raise GuidanceError(f"the plan needs {n_knots:.0f} knots: at most {MAX_PLAN_KNOTS} "
                                f"(shorten the mission, fewer tight turns or loiter laps)")
        self.knots_done += n_knots
        if self.knots_done > MAX_PLAN_KNOT_WORK:
            raise GuidanceError(f"re-timing needs more than {MAX_PLAN_KNOT_WORK} knots of work "
                                f"in all (this pass {n_knots:.0f}): the limits are exceeded in "
                                f"too many places; shorten the mission or relax the limits")


__all__ = ["GEOMETRY_UNITS_PER_LOITER", "LOITER_RADIUS_MAX_M", "LOITER_RADIUS_MIN_M",
           "MAX_PLAN_DURATION_S", "MAX_PLAN_GEOMETRY_WORK", "MAX_PLAN_KNOTS",
           "MAX_PLAN_KNOT_WORK", "MAX_PLAN_LOITERS", "MAX_PLAN_NAV_ITEMS", "MAX_RANGE_M",
           "MAX_START_RANGE_M", "MAX_T0_S", "NUMERIC_FAILURES", "GuidanceError", "PlanWork",
           "check_mission", "check_radius", "check_start", "check_t0", "check_target",
           "guarded"]
