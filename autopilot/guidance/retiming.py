"""Steps 2 and 4 of planning: the speed profile of a path, and re-timing where the spline
exceeds a limit.

:func:`build_feasible` builds the geometry (:mod:`autopilot.guidance.planner_geometry`)
and the two-pass speed profile of :mod:`autopilot.guidance.profile` on it, lengthening
the run-in until the start speed can brake in time and the transition arc until the
loiter speed is reached before the settle arc. :func:`violations` checks the spline of a
pass against the limits on a dense grid; :func:`lower_factors` lowers the speed caps and
speed-change rates of the pieces around every violation, for the next pass.

Units: m/s (caps), m/s^2 (speed-change rates), m/s^3 (jerk), seconds, metres.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from autopilot.guidance import bounds
from autopilot.guidance.bounds import GuidanceError
from autopilot.guidance.limits import GuidanceLimits
from autopilot.guidance.minjerk import PiecewiseQuintic
from autopilot.guidance.planner_geometry import (
    RUN_IN_KEY,
    Extension,
    Geometry,
    PathBuilder,
    PieceKey,
    Route,
    build_geometry,
)
from autopilot.guidance.profile import (
    PathArrays,
    boundary_speeds,
    forward_reach,
    max_start_speed,
)

CHECK_FRACTIONS = np.linspace(0.0, 1.0, 11)[1:]   # dense limit check within each segment
JERK_FRACTIONS = np.linspace(0, 1, 11)            # the jerk check includes segment starts
MIN_RATE_FACTOR = 0.02      # speed-change rates are never lowered below 2 % of a_t
MAX_EXTENSIONS = 20         # geometry builds while lengthening the run-in or transition


class RateFactors(NamedTuple):
    """Factors (<= 1) re-timing applies to a piece: to its speed cap and to its
    speed-change rate (the latter never below :data:`MIN_RATE_FACTOR`)."""

    cap: float = 1.0
    rate: float = 1.0


Factors = dict[PieceKey, RateFactors]
"""The factors of the pieces re-timing has lowered so far (piece key -> factors)."""


class TimedPath(NamedTuple):
    """A geometry with a feasible speed profile: ``extension`` (the run-in and transition
    it needed), ``arrays`` (its pieces as arrays), per piece the speed cap ``caps`` (m/s)
    and speed-change rate ``rates`` (m/s^2), and ``boundary_speeds`` (m/s, E + 1) of the
    profile (the first fixed at the start speed, the last at the loiter speed). True (to
    1e-9 m/s): from the start speed every cap can still be met by braking, and the loiter
    speed is reachable at the start of the settle arc."""

    geometry: Geometry
    extension: Extension
    arrays: PathArrays
    caps: np.ndarray
    rates: np.ndarray
    boundary_speeds: np.ndarray


class Violation(NamedTuple):
    """Spline segment ``segment`` exceeds a limit: ``what`` ("speed", "|acceleration|",
    "|jerk|" or "speed below"), the worst ``value`` on the grid and the ``limit`` it is
    checked against (m/s, m/s^2, m/s^3), ``severity`` >= 1 (their ratio, limit/value for
    "speed below")."""

    segment: int
    what: str
    value: float
    limit: float
    severity: float


def _caps_and_rates(geom: Geometry, factors: Factors, limits: GuidanceLimits
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Per piece the speed cap (m/s; lowered by its factor unless fixed, not below the
    lowest planned speed) and the speed-change rate (m/s^2: ``a_t`` times its factor)."""
    caps = np.array([p.cap for p in geom.pieces])
    accs = np.full(len(caps), limits.tangential_accel_m_s2)
    for i, p in enumerate(geom.pieces):
        f = factors.get(p.key)
        if f is not None:
            if p.adjustable_cap:
                caps[i] = max(limits.plan_speed_range[0], caps[i] * f.cap)
            accs[i] *= f.rate
    return caps, accs


def build_feasible(route: Route, extension: Extension, factors: Factors,
                   paths: PathBuilder, work: bounds.PlanWork) -> TimedPath:
    """Geometry and speed profile of ``route`` with a run-in long enough to brake from the
    start speed and a transition arc long enough to reach the loiter speed before the
    settle arc, starting from the lengths of ``extension`` (they only grow).

    Each build is charged to ``work`` first. Raises :class:`GuidanceError` when
    :data:`MAX_EXTENSIONS` builds do not settle, or when the budget is spent.
    """
    limits = route.limits
    v0 = route.start_speed_m_s
    run_in, transition = extension
    for _ in range(MAX_EXTENSIONS):
        work.geometry()
        geom = build_geometry(route, Extension(run_in, transition), paths)
        arrays = PathArrays.from_segments([p.seg for p in geom.pieces])
        caps, accs = _caps_and_rates(geom, factors, limits)
        vmax0 = max_start_speed(arrays.length, caps, accs)
        if vmax0 < v0 - 1e-9:
            # brake on a straight run-in first (its length: v0^2 - vmax0^2 = 2 a L)
            a_run = accs[0] if run_in > 0 else limits.tangential_accel_m_s2 * \
                factors.get(RUN_IN_KEY, RateFactors()).rate
            run_in += (v0 * v0 - vmax0 * vmax0) / (2.0 * a_run) + 0.1
            continue
        v_l = geom.final.speed_m_s
        reach = forward_reach(arrays.length, caps, accs, v0)[geom.settle_index]
        if reach < v_l - 1e-9:
            deficit = (v_l * v_l - reach * reach) / (2.0 * accs[geom.settle_index - 1])
            transition += deficit / geom.final.radius_m + 0.05
            continue
        b = boundary_speeds(arrays.length, caps, accs, v0, v_l)
        return TimedPath(geom, Extension(run_in, transition), arrays, caps, accs, b)
    raise GuidanceError(
        f"cannot brake from the start speed {v0:.3g} m/s in time or reach the loiter speed "
        f"{geom.final.speed_m_s:.3g} m/s before the end loiter with speed-change rates down "
        f"to {float(np.min(accs)):.3g} m/s^2 (run-in/transition search did not converge)")


def violations(spline: PiecewiseQuintic, limits: GuidanceLimits) -> list[Violation]:
    """Every segment of ``spline`` exceeding a limit of ``limits``, worst first (by
    severity; stable). Speed and |acceleration| are checked at 10 points a segment (the
    lowest speed and the highest |acceleration| also at its start), |jerk| (if limited) at
    11 from its start; against the limits less margins (speed 1e-3 of the range ends,
    acceleration and jerk 0.5 %) that cover the gaps between the grid points."""
    v = np.linalg.norm(spline.evaluate_segments(CHECK_FRACTIONS, 1), axis=2)
    a = np.linalg.norm(spline.evaluate_segments(CHECK_FRACTIONS, 2), axis=2)
    v_lo_seg = np.minimum(v.min(axis=1), np.linalg.norm(spline.start_values(1), axis=1))
    a_hi_seg = np.maximum(a.max(axis=1), np.linalg.norm(spline.start_values(2), axis=1))
    checks = [("speed", v.max(axis=1), limits.speed_max_m_s * (1 - 1e-3)),
              ("|acceleration|", a_hi_seg, limits.accel_max_m_s2 * 0.995)]
    if limits.jerk_max_m_s3 is not None:
        j = np.linalg.norm(spline.evaluate_segments(JERK_FRACTIONS, 3), axis=2)
        checks.append(("|jerk|", j.max(axis=1), limits.jerk_max_m_s3 * 0.995))
    out = []
    for what, vals, lim in checks:
        for k in np.flatnonzero(vals > lim).tolist():
            out.append(Violation(k, what, float(vals[k]), lim, float(vals[k]) / lim))
    lim_lo = limits.speed_min_m_s * (1 + 1e-3)
    for k in np.flatnonzero(v_lo_seg < lim_lo).tolist():
        out.append(Violation(k, "speed below", float(v_lo_seg[k]), lim_lo,
                             lim_lo / max(float(v_lo_seg[k]), 1e-12)))
    out.sort(key=lambda bad: -bad.severity)
    return out


def _wanted(bad: Violation) -> RateFactors:
    """The factors one violation asks of the pieces around it: |acceleration| and |jerk|
    (ratio f = limit / value) lower the cap by sqrt(f) (centripetal ~ v^2) and the rate by
    f (tangential ~ rate), with margins; speed lowers the cap; speed below the minimum
    asks for gentler speed changes."""
    if bad.what in ("|acceleration|", "|jerk|"):
        f = bad.limit / bad.value
        return RateFactors(math.sqrt(f) * 0.97, f * 0.9)
    if bad.what == "speed":
        return RateFactors((bad.limit / bad.value) * 0.99, 1.0)
    return RateFactors(1.0, 0.6)


def lower_factors(bad: list[Violation], knot_piece: np.ndarray, geom: Geometry,
                  factors: Factors) -> None:
    """Lower, in ``factors``, the caps and speed-change rates of the pieces around every
    violating segment (the pieces of knots ``segment - 2 .. segment + 3``;
    ``knot_piece[k]`` is the piece knot k lies in), each piece by the strongest factor
    any nearby violation asks for. True afterwards: no factor grew, and every rate factor
    is >= :data:`MIN_RATE_FACTOR`."""
    n = len(knot_piece)
    want: Factors = {}
    for violation in bad:
        cap_f, acc_f = _wanted(violation)
        seg = violation.segment
        for e in set(knot_piece[max(0, seg - 2):min(n, seg + 4)].tolist()):
            key = geom.pieces[e].key
            w = want.setdefault(key, RateFactors())
            want[key] = RateFactors(min(w.cap, cap_f), min(w.rate, acc_f))
    for key, (cap_f, acc_f) in want.items():
        f0 = factors.setdefault(key, RateFactors())
        factors[key] = RateFactors(f0.cap * cap_f, max(f0.rate * acc_f, MIN_RATE_FACTOR))


__all__ = ["CHECK_FRACTIONS", "MIN_RATE_FACTOR", "Factors", "RateFactors", "TimedPath",
           "Violation", "build_feasible", "lower_factors", "violations"]
