"""Speed along a path of lines and arcs, and the knots that sample it in time.

The path is a chain of pieces (lines and arcs), each with a speed cap ``V`` (the commanded
speed, and on an arc ``sqrt(a_n R)`` so that the centripetal acceleration v^2/R stays within
the planning share ``a_n``) and a rate ``a`` for speed changes. The speed profile is the
classic two-pass one (forward: accelerate as fast as allowed; backward: brake in time for
the next cap) with piecewise-constant acceleration, so that on every piece ``v^2`` is
piecewise linear in arclength: an acceleration phase from the entry speed, a cruise phase at
the peak speed, a deceleration phase to the exit speed. Times follow in closed form.

The knots are points of that timed path: every piece boundary and phase boundary, and
between them uniformly in time with at most ``dt_max`` seconds and ``dphi_max`` radians of
turn between knots. The minimum-jerk spline through them at their times is then a
C4-smoothed version of the timed path (see ``autopilot.guidance.planner``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from autopilot.guidance.paths import Arc, Segment

_EPS_T = 1e-9


@dataclass(frozen=True)
class PathArrays:
    """The pieces of a path as arrays (one entry per piece).

    kind: 0 line, 1 arc. Lines: start (n0, e0), yaw. Arcs: centre (cn, ce), radius,
    direction (+-1), bearing of the start ``phi0``. ``length`` (m), ``curvature`` (1/m).
    """

    kind: np.ndarray
    n0: np.ndarray
    e0: np.ndarray
    yaw: np.ndarray
    cn: np.ndarray
    ce: np.ndarray
    radius: np.ndarray
    direction: np.ndarray
    phi0: np.ndarray
    length: np.ndarray
    curvature: np.ndarray

    @classmethod
    def from_segments(cls, segs: list[Segment]) -> PathArrays:
        E = len(segs)
        z = np.zeros(E)
        kind = np.zeros(E, dtype=int)
        arrs = {k: z.copy() for k in ("n0", "e0", "yaw", "cn", "ce", "radius", "direction",
                                       "phi0", "length", "curvature")}
        for i, s in enumerate(segs):
            arrs["length"][i] = s.length_m
            if isinstance(s, Arc):
                kind[i] = 1
                arrs["cn"][i], arrs["ce"][i] = s.cn, s.ce
                arrs["radius"][i], arrs["direction"][i] = s.radius_m, s.direction
                arrs["phi0"][i] = s.phi0
                arrs["curvature"][i] = s.direction / s.radius_m
            else:
                arrs["n0"][i], arrs["e0"][i], arrs["yaw"][i] = s.n0, s.e0, s.yaw_rad
                arrs["radius"][i] = 1.0     # unused; avoids division by zero
        return cls(kind=kind, **arrs)

    def points(self, elem: np.ndarray, s: np.ndarray) -> np.ndarray:
        """Positions (m), shape (k, 2), at arclength ``s`` into pieces ``elem``."""
        is_arc = self.kind[elem] == 1
        yaw = self.yaw[elem]
        ln = self.n0[elem] + s * np.cos(yaw)
        le = self.e0[elem] + s * np.sin(yaw)
        r = self.radius[elem]
        phi = self.phi0[elem] + self.direction[elem] * s / r
        an = self.cn[elem] + r * np.cos(phi)
        ae = self.ce[elem] + r * np.sin(phi)
        return np.stack([np.where(is_arc, an, ln), np.where(is_arc, ae, le)], axis=1)

    def tangent(self, elem: int, s: float) -> tuple[float, float]:
        """Unit tangent at arclength ``s`` of piece ``elem``."""
        if self.kind[elem] == 1:
            phi = self.phi0[elem] + self.direction[elem] * s / self.radius[elem]
            yaw = phi + self.direction[elem] * math.pi / 2
        else:
            yaw = self.yaw[elem]
        return math.cos(yaw), math.sin(yaw)


def _forward_speeds(length, cap, accel, v_start: float | None, v_end: float | None
                    ) -> tuple[list[float], list[float]]:
    """Boundary speeds after the forward pass, and 2 a L per piece (for a backward pass).

    Each boundary starts at the lower cap of its two pieces (``v_start``/``v_end`` fix the
    ends; None: the end piece's cap), then is lowered to what accelerating from the
    previous boundary can reach, v^2 = v0^2 + 2 a L."""
    E = len(length)
    b = np.empty(E + 1)
    b[0] = cap[0] if v_start is None else v_start
    b[E] = cap[E - 1] if v_end is None else v_end
    b[1:E] = np.minimum(cap[:-1], cap[1:])
    bl = b.tolist()
    two_a_l = (2.0 * np.asarray(accel) * np.asarray(length)).tolist()
    for j in range(E):
        reach = math.sqrt(bl[j] * bl[j] + two_a_l[j])
        if reach < bl[j + 1]:
            bl[j + 1] = reach
    return bl, two_a_l


def boundary_speeds(length, cap, accel, v_start: float | None, v_end: float | None
                    ) -> np.ndarray:
    """Speeds at the piece boundaries (E + 1) from the forward and backward passes.

    ``v_start``/``v_end`` fix the first/last boundary (None: free, limited by the caps).
    The result may violate a fixed end when it is unreachable; callers compare.
    """
    bl, two_a_l = _forward_speeds(length, cap, accel, v_start, v_end)
    for j in range(len(length) - 1, -1, -1):
        reach = math.sqrt(bl[j + 1] * bl[j + 1] + two_a_l[j])
        if reach < bl[j]:
            bl[j] = reach
    return np.asarray(bl)


def max_start_speed(length, cap, accel) -> float:
    """The highest speed at the first boundary from which every cap can still be met."""
    return float(boundary_speeds(length, cap, accel, None, None)[0])


def forward_reach(length, cap, accel, v_start: float) -> np.ndarray:
    """Highest speeds reachable at each boundary from ``v_start`` (forward pass only)."""
    return np.asarray(_forward_speeds(length, cap, accel, v_start, None)[0])


@dataclass(frozen=True)
class Phases:
    """Acceleration / cruise / deceleration phases of every piece (arrays of shape (E, 3)).

    duration (s), s0 (arclength of the phase start within the piece, m), v0 (speed at the
    phase start, m/s), acc (+a, 0, -a; m/s^2). ``t_boundary`` (E + 1) are the times of the
    piece boundaries from 0; ``v_peak`` (E).
    """

    duration: np.ndarray
    s0: np.ndarray
    v0: np.ndarray
    acc: np.ndarray
    t_boundary: np.ndarray
    v_peak: np.ndarray


def phases(length, cap, accel, b) -> Phases:
    """Closed-form phases of the profile v^2 = min(V^2, b0^2 + 2 a s, b1^2 + 2 a (L - s))."""
    L = np.asarray(length, dtype=float)
    a = np.asarray(accel, dtype=float)
    b0, b1 = b[:-1], b[1:]
    vp2 = np.minimum(np.asarray(cap) ** 2, 0.5 * (b0 * b0 + b1 * b1 + 2.0 * a * L))
    vp = np.maximum(np.sqrt(np.maximum(vp2, 0.0)), np.maximum(b0, b1))
    s_acc = np.clip((vp * vp - b0 * b0) / (2.0 * a), 0.0, L)
    s_dec = np.clip((vp * vp - b1 * b1) / (2.0 * a), 0.0, L - s_acc)
    s_cr = np.maximum(L - s_acc - s_dec, 0.0)
    t_acc = (vp - b0) / a
    t_dec = (vp - b1) / a
    t_cr = s_cr / vp
    dur = np.stack([t_acc, t_cr, t_dec], axis=1)
    dur[dur < _EPS_T] = 0.0
    s0 = np.stack([np.zeros_like(L), s_acc, s_acc + s_cr], axis=1)
    v0 = np.stack([b0, vp, vp], axis=1)
    acc = np.stack([a, np.zeros_like(a), -a], axis=1)
    tb = np.concatenate([[0.0], np.cumsum(dur.sum(axis=1))])
    return Phases(dur, s0, v0, acc, tb, vp)


@dataclass(frozen=True)
class Knots:
    """Knots of the timed path: times from 0 (s), positions (m, (k, 2)), the piece each
    lies in, whether it must be kept (piece boundaries listed as required)."""

    t: np.ndarray
    p: np.ndarray
    elem: np.ndarray


def make_knots(path: PathArrays, ph: Phases, dt_max: float, dphi_max: float,
               required_boundaries: np.ndarray, dt_min: float) -> Knots:
    """Knots every <= ``dt_max`` s and <= ``dphi_max`` rad of turn, at every phase start,
    and at the path end. Knots closer than ``dt_min`` to the previous kept one are
    dropped unless they start a piece listed in ``required_boundaries`` (a bool array of
    length E + 1, e.g. waypoints) or end the path."""
    E = len(path.length)
    dur = ph.duration.ravel()
    count = _phase_counts(path, ph, dt_max, dphi_max).astype(int)
    phase_id = np.repeat(np.arange(3 * E), count)
    first = np.repeat(np.cumsum(count) - count, count)
    i = np.arange(phase_id.size) - first
    tau = i * (dur / np.maximum(count, 1))[phase_id]
    elem = phase_id // 3
    t_phase0 = (ph.t_boundary[:-1][:, None] + np.concatenate(
        [np.zeros((E, 1)), np.cumsum(ph.duration, axis=1)[:, :2]], axis=1)).ravel()
    s = ph.s0.ravel()[phase_id] + ph.v0.ravel()[phase_id] * tau + \
        0.5 * ph.acc.ravel()[phase_id] * tau * tau
    t = t_phase0[phase_id] + tau
    req = (i == 0) & (phase_id % 3 == np.argmax(ph.duration > 0, axis=1)[elem]) & \
        required_boundaries[:-1][elem]
    # the path end
    t = np.append(t, ph.t_boundary[-1])
    s = np.append(s, path.length[-1])
    elem = np.append(elem, E - 1)
    req = np.append(req, True)
    keep = _thin(t, req, dt_min)
    t, s, elem = t[keep], s[keep], elem[keep]
    p = path.points(elem, np.minimum(s, path.length[elem]))
    return Knots(t, p, elem)


def _phase_counts(path: PathArrays, ph: Phases, dt_max: float, dphi_max: float
                  ) -> np.ndarray:
    """Knots per phase (3 E floats, phase-major) before thinning."""
    dur = ph.duration.ravel()
    turn_rate = (np.abs(path.curvature)[:, None] *
                 np.stack([0.5 * (ph.v0[:, 0] + ph.v_peak), ph.v_peak,
                           ph.v_peak], axis=1)).ravel()
    return np.where(dur > 0, np.maximum(1, np.ceil(np.maximum(
        dur / dt_max, dur * turn_rate / dphi_max) - 1e-9)), 0)


def knot_count(path: PathArrays, ph: Phases, dt_max: float, dphi_max: float) -> float:
    """How many knots :func:`make_knots` makes at most (before thinning), computed
    without making them: a float, inf or NaN for a degenerate profile, so that a budget
    can be checked before anything of that size is allocated."""
    with np.errstate(all="ignore"):
        return float(np.sum(_phase_counts(path, ph, dt_max, dphi_max))) + 1.0


def _thin(t: np.ndarray, required: np.ndarray, dt_min: float) -> np.ndarray:
    """Indices to keep so that kept knots are >= dt_min apart, required ones always kept
    (a non-required knot too close to the next required one is dropped)."""
    keep = np.ones(len(t), dtype=bool)
    gaps = np.diff(t)
    if np.all(gaps >= dt_min):
        return keep
    last = t[0]
    tl = t.tolist()
    rl = required.tolist()
    next_req = [0.0] * len(tl)
    nxt = math.inf
    for k in range(len(tl) - 1, -1, -1):
        next_req[k] = nxt
        if rl[k]:
            nxt = tl[k]
    for k in range(1, len(tl)):
        if rl[k]:
            last = tl[k]
            continue
        if tl[k] - last < dt_min or next_req[k] - tl[k] < dt_min:
            keep[k] = False
        else:
            last = tl[k]
    return keep


__all__ = ["Knots", "PathArrays", "Phases", "boundary_speeds", "forward_reach", "knot_count",
           "make_knots", "max_start_speed", "phases"]
