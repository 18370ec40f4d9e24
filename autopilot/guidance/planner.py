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
"""

from __future__ import annotations

import math
from bisect import bisect_right
from dataclasses import dataclass
from typing import cast

import numpy as np

from autopilot.control.reference import RefSample
from autopilot.guidance import bounds
from autopilot.guidance.bounds import GuidanceError
from autopilot.guidance.limits import GuidanceLimits
from autopilot.guidance.minjerk import PiecewiseQuintic, min_jerk_spline
from autopilot.guidance.paths import Arc, Line, Pose, Segment, arc_from, circle_centre, dubins
from autopilot.guidance.profile import (
    PathArrays,
    boundary_speeds,
    forward_reach,
    knot_count,
    make_knots,
    max_start_speed,
    phases,
)
from autopilot.mission.model import Loiter, Mission, SpeedChange, Waypoint

TWO_PI = 2.0 * math.pi
N_LOITER_CANDIDATES = 16      # entry points tried on a loiter circle
SETTLE_SWEEP_RAD = math.pi / 2  # circle flown at the loiter speed before the junction
CHECK_FRACTIONS = np.linspace(0.0, 1.0, 11)[1:]   # dense limit check within each segment
YAW_WRAP_RAD = 100.0            # start yaws beyond this are wrapped into [-pi, pi]


@dataclass(frozen=True)
class StartState:
    """The vehicle's state the plan starts from: position (m, NED), yaw (rad), surge
    speed (m/s, >= 0; 0 = at rest)."""

    north_m: float
    east_m: float
    yaw_rad: float
    speed_m_s: float = 0.0

    def __post_init__(self) -> None:
        for name in ("north_m", "east_m", "yaw_rad", "speed_m_s"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise GuidanceError(f"start.{name}: expected a finite number, got {v!r}")
        if self.speed_m_s < 0:
            raise GuidanceError(f"start.speed_m_s: expected >= 0, got {self.speed_m_s!r}")
        if abs(self.yaw_rad) > YAW_WRAP_RAD:
            # an unwrapped yaw of many turns: the geometry needs it within a turn
            object.__setattr__(self, "yaw_rad", math.remainder(self.yaw_rad, TWO_PI))


@dataclass(frozen=True)
class LoiterCircle:
    """Constant-speed circle: centre (m), radius (m), direction (+1 clockwise), speed
    (m/s), and from time ``t_start_s`` at bearing ``phi_start_rad`` (from the centre)."""

    cn: float
    ce: float
    radius_m: float
    direction: int
    speed_m_s: float
    t_start_s: float
    phi_start_rad: float

    @property
    def omega_rad_s(self) -> float:
        """Signed rate of the bearing (rad/s)."""
        return self.direction * self.speed_m_s / self.radius_m

    @property
    def lap_s(self) -> float:
        return TWO_PI * self.radius_m / self.speed_m_s

    def sample(self, t: float) -> RefSample:
        R, w = self.radius_m, self.omega_rad_s
        phi = self.phi_start_rad + w * (t - self.t_start_s)
        c, s = math.cos(phi), math.sin(phi)
        Rw, Rw2, Rw3 = R * w, R * w * w, R * w * w * w
        return RefSample(self.cn + R * c, self.ce + R * s, -Rw * s, Rw * c,
                         -Rw2 * c, -Rw2 * s, Rw3 * s, -Rw3 * c)

    def state_at(self, t: float) -> np.ndarray:
        """(p, v, a, j) at ``t`` as a (4, 2) array."""
        r = self.sample(t)
        return np.array([[r.xd, r.yd], [r.xd1, r.yd1], [r.xd2, r.yd2], [r.xd3, r.yd3]])


@dataclass(frozen=True)
class ItemPlan:
    """Planned times of mission item ``seq`` (s): when the reference reaches it (a
    waypoint; a loiter's circle; a speed change takes effect) and when it is complete.
    None for items before the plan's first item."""

    seq: int
    kind: str
    arrival_s: float | None
    complete_s: float | None


@dataclass(frozen=True)
class Leg:
    """Straight leg to waypoint ``seq`` from the previous point (start, waypoint or loiter
    exit), flown by the reference from ``t_start_s`` to ``t_end_s``."""

    seq: int
    from_n: float
    from_e: float
    to_n: float
    to_e: float
    t_start_s: float
    t_end_s: float

    def cross_track(self, north_m, east_m):
        """Distance (m) from the point(s) to the segment (array-friendly)."""
        dn, de = self.to_n - self.from_n, self.to_e - self.from_e
        L2 = dn * dn + de * de
        pn = np.asarray(north_m) - self.from_n
        pe = np.asarray(east_m) - self.from_e
        u = np.clip((pn * dn + pe * de) / L2, 0.0, 1.0) if L2 > 0 else 0.0
        return np.hypot(pn - u * dn, pe - u * de)


class MissionReference:
    """The planned reference: minimum-jerk spline, then the final loiter circle.

    Implements the ``Reference`` protocol: ``sample(t) -> RefSample`` (bisect and Horner on
    plain floats; about 1 us). Also: ``items`` (planned times per mission item),
    ``arrival_time(seq)``, ``active_item(t)``, ``legs`` (straight legs for cross-track
    error), ``final_loiter`` and ``final_loiter_start_s`` (the reference is on the final
    circle from then), ``junction_s`` (analytic circle from then), ``spline``.
    """

    def __init__(self, spline: PiecewiseQuintic, final_loiter: LoiterCircle,
                 final_loiter_start_s: float, items: tuple[ItemPlan, ...],
                 legs: tuple[Leg, ...], t0: float, iterations: int) -> None:
        self.spline = spline
        self.final_loiter = final_loiter
        self.final_loiter_start_s = final_loiter_start_s
        self.items = items
        self.legs = legs
        self.t0 = t0
        self.iterations = iterations
        self.junction_s = float(spline.times[-1])
        self._t = spline.times[:-1].tolist()
        # Per segment, plain floats for sample(): position coefficients and the derivative
        # coefficients premultiplied (v: 2c2..5c5, a: 6c3, 12c4, 20c5, j: 24c4, 60c5).
        c = spline.coeffs
        mult = np.array([1, 1, 1, 1, 1, 1, 2, 3, 4, 5, 6, 12, 20, 24, 60], dtype=float)
        cols = [0, 1, 2, 3, 4, 5, 2, 3, 4, 5, 3, 4, 5, 4, 5]
        rows = np.concatenate([c[:, cols, 0] * mult, c[:, cols, 1] * mult], axis=1)
        # Made into floats segment by segment as sample() reaches them: one tolist() of a
        # long plan holds the interpreter for tens of ms (a vehicle loop runs beside it).
        self._coef_rows = rows
        self._rows: list[list[float] | None] = [None] * len(rows)
        nav = [p for p in items if p.kind != "speed" and p.arrival_s is not None]
        self._nav_complete = [math.inf if p.complete_s is None else p.complete_s for p in nav]
        self._nav_seq = [p.seq for p in nav]

    def sample(self, t: float) -> RefSample:
        """Desired position (m) and its first three derivatives at time ``t`` (s)."""
        if t >= self.junction_s:
            return self.final_loiter.sample(t)
        i = bisect_right(self._t, t) - 1
        if i < 0:
            i = 0
        row = self._rows[i]
        if row is None:
            row = self._rows[i] = self._coef_rows[i].tolist()
        (x0, x1, x2, x3, x4, x5, v2, v3, v4, v5, a3, a4, a5, j4, j5,
         y0, y1, y2, y3, y4, y5, w2, w3, w4, w5, b3, b4, b5, k4, k5) = row
        s = t - self._t[i]
        return RefSample(
            x0 + s * (x1 + s * (x2 + s * (x3 + s * (x4 + s * x5)))),
            y0 + s * (y1 + s * (y2 + s * (y3 + s * (y4 + s * y5)))),
            x1 + s * (v2 + s * (v3 + s * (v4 + s * v5))),
            y1 + s * (w2 + s * (w3 + s * (w4 + s * w5))),
            v2 + s * (a3 + s * (a4 + s * a5)),
            w2 + s * (b3 + s * (b4 + s * b5)),
            a3 + s * (j4 + s * j5),
            b3 + s * (k4 + s * k5))

    def sample_array(self, t, derivative: int = 0) -> np.ndarray:
        """Vectorised evaluation: the ``derivative`` (0..3) at times ``t``, shape (..., 2)."""
        t = np.asarray(t, dtype=float)
        out = self.spline.evaluate(t, derivative)
        late = t >= self.junction_s
        if np.any(late):
            L = self.final_loiter
            R, w = L.radius_m, L.omega_rad_s
            phi = L.phi_start_rad + w * (t[late] - L.t_start_s)
            rot = phi + derivative * math.pi / 2
            mag = R * w ** derivative
            circ = np.stack([mag * np.cos(rot), mag * np.sin(rot)], axis=-1)
            if derivative == 0:
                circ = circ + np.array([L.cn, L.ce])
            out[late] = circ
        return out

    def arrival_time(self, seq: int) -> float | None:
        """Planned time (s) the reference reaches item ``seq``."""
        return self.items[seq].arrival_s

    def active_item(self, t: float) -> int | None:
        """Seq of the navigation item the reference is flying to (or loitering at) at
        ``t``; during the final loiter the last navigation item; None without any."""
        if not self._nav_seq:
            return None
        k = bisect_right(self._nav_complete, t)
        return self._nav_seq[min(k, len(self._nav_seq) - 1)]

    @property
    def mission_time_s(self) -> float:
        """Planned time from the start to the final loiter (s)."""
        return self.final_loiter_start_s - self.t0

    @property
    def suggested_duration_s(self) -> float:
        """Mission time plus one lap of the final loiter (s)."""
        return self.mission_time_s + self.final_loiter.lap_s


# --------------------------------------------------------------------------- mission walk

@dataclass(frozen=True)
class _Nav:
    seq: int
    kind: str                   # "waypoint" or "loiter"
    n: float
    e: float
    speed: float                # commanded cruise for the approach (clipped to plan range)
    item: Waypoint | Loiter


def _clip(v: float, lo: float, hi: float) -> float:
    return lo if v < lo else (hi if v > hi else v)


def _nav_items(mission: Mission | _Hold, limits: GuidanceLimits, first_item: int):
    """Navigation items from ``first_item`` with the cruise speed in effect for each,
    and the planned-time bookkeeping for speed items (seq -> index of the next nav)."""
    lo, hi = limits.plan_speed_range
    cruise = limits.cruise_speed_m_s
    for item in mission.items[:first_item]:
        if isinstance(item, SpeedChange):
            cruise = limits.cruise_speed_m_s if item.speed_m_s is None else item.speed_m_s
    navs: list[_Nav] = []
    speed_items: list[tuple[int, int]] = []
    for seq in range(first_item, len(mission.items)):
        item = mission.items[seq]
        if isinstance(item, SpeedChange):
            cruise = limits.cruise_speed_m_s if item.speed_m_s is None else item.speed_m_s
            speed_items.append((seq, len(navs)))
            continue
        navs.append(_Nav(seq, item.kind, item.north_m, item.east_m, _clip(cruise, lo, hi),
                         item))
    return navs, speed_items, _clip(cruise, lo, hi)


# --------------------------------------------------------------------------- geometry

@dataclass
class _Piece:
    seg: Segment
    cap: float
    key: tuple
    adjustable_cap: bool = True


@dataclass
class _Geometry:
    pieces: list[_Piece]
    # boundary index -> list of (seq, 'arrive' | 'complete')
    events: dict[int, list[tuple[int, str]]]
    legs: list[tuple[int, float, float, float, float, int, int]]  # seq, from, to, b0, b1
    final: tuple[float, float, float, int, float]   # cn, ce, R, dir, speed
    final_entry_boundary: int
    settle_index: int            # index of the settle arc (the last piece)
    start_pose: Pose


def _turn_radius(v: float, l_in: float, l_out: float, limits: GuidanceLimits) -> float:
    a_n = limits.normal_accel_m_s2
    r_floor = limits.turn_radius_floor_m
    return max(r_floor, min(v * v / a_n, max(r_floor, 0.5 * min(l_in, l_out))))


def _arc_cap(radius: float, v: float, limits: GuidanceLimits) -> float:
    lo, hi = limits.plan_speed_range
    return _clip(min(v, math.sqrt(limits.normal_accel_m_s2 * radius)), lo, hi)


def _loiter_speed(radius: float, v: float, limits: GuidanceLimits, what: str) -> float:
    lo, hi = limits.plan_speed_range
    v_max_turn = math.sqrt(limits.normal_accel_m_s2 * radius)
    if radius < limits.turn_radius_min_m:
        raise GuidanceError(
            f"{what}: radius {radius:g} m is tighter than the vehicle's smallest turn "
            f"{limits.turn_radius_min_m:g} m; use a radius >= {limits.turn_radius_min_m:g} m")
    if v_max_turn < lo:
        raise GuidanceError(
            f"{what}: radius {radius:g} m is too tight: at the lowest planned speed "
            f"{lo:g} m/s it needs a centripetal acceleration of {lo * lo / radius:.3g} m/s^2 > "
            f"{limits.normal_accel_m_s2:.3g} m/s^2 ({limits.normal_share:g} x accel_max); "
            f"use a radius >= {lo * lo / limits.normal_accel_m_s2:.3g} m")
    return _clip(min(v, v_max_turn), lo, hi)


def _pieces(segs: list[Segment], v: float, limits: GuidanceLimits, key0: tuple) -> list[_Piece]:
    lo, hi = limits.plan_speed_range
    out = []
    for k, s in enumerate(segs):
        cap = _arc_cap(s.radius_m, v, limits) if isinstance(s, Arc) else _clip(v, lo, hi)
        out.append(_Piece(s, cap, key0 + (k,)))
    return out


def _unit(dn: float, de: float) -> tuple[float, float, float]:
    L = math.hypot(dn, de)
    return (dn / L, de / L, L) if L > 0 else (0.0, 0.0, 0.0)


RADIUS_SCALES = (1.0, 0.5, 0.25)   # turn radii tried per connection (see _connect)


def _est_time(segs: list[Segment], v: float, limits: GuidanceLimits) -> float:
    """Rough time (s) to fly ``segs`` at cruise ``v``: arcs at their cap, plus the time
    lost braking for and accelerating out of each slower arc, (v - cap)^2 / (a_t v)."""
    a_t = limits.tangential_accel_m_s2
    t = 0.0
    for sg in segs:
        if isinstance(sg, Arc):
            cap = _arc_cap(sg.radius_m, v, limits)
            t += sg.length_m / cap + (v - cap) ** 2 / (a_t * v)
        else:
            t += sg.length_m / v
    return t


def _dubins_cached(cache: dict, p1: Pose, p2: Pose, r1: float, r2: float) -> list[Segment]:
    key = (p1, p2, r1, r2)
    hit = cache.get(key)
    if hit is None:
        hit = cache[key] = dubins(p1, p2, r1, r2)
    return hit


def _connect(cache: dict, p1: Pose, p2: Pose, r1: float, r2: float, v: float,
             limits: GuidanceLimits) -> tuple[list[Segment], float]:
    """Dubins path p1 -> p2 with the nominal radii, or with both scaled down (1/2, 1/4,
    not below R_floor) when that is estimated more than 10 % faster: a tight geometry
    (a waypoint just beside a loiter exit, a short leg after a hairpin) otherwise forces a
    large loop at cruise radius. Returns the path and the end radius used."""
    r_floor = limits.turn_radius_floor_m
    best = None
    tried = set()
    for sc in RADIUS_SCALES:
        a, b = max(r_floor, r1 * sc), max(r_floor, r2 * sc)
        if (a, b) in tried:
            continue
        tried.add((a, b))
        segs = _dubins_cached(cache, p1, p2, a, b)
        score = _est_time(segs, v, limits) * (1.0 if sc == 1.0 else 1.0 / 0.9)
        if best is None or score < best[0]:
            best = (score, segs, b)
    assert best is not None
    return best[1], best[2]


def _enter_circle(cache: dict, pose: Pose, cn: float, ce: float, R: float, d: int,
                  r1: float, v: float, limits: GuidanceLimits
                  ) -> tuple[list[Segment], float]:
    """Fastest path from ``pose`` onto the circle, tangent in its direction (Dubins paths to
    candidate entry poses, start radius scaled as in :func:`_connect`); returns the path
    (an arc already on the circle removed) and the bearing of the entry point."""
    r_floor = limits.turn_radius_floor_m
    best = None
    radii = [(max(r_floor, r1 * sc), sc) for sc in RADIUS_SCALES]
    if math.hypot(pose.north_m - cn, pose.east_m - ce) < R:
        # From inside, only start radii >= (R - distance)/2 reach the circle tangentially
        # in its direction; R/2 (a half turn from the centre) always does.
        radii.append((max(r_floor, 0.5 * R), 1.0))
    for a, sc in radii:
        for j in range(N_LOITER_CANDIDATES):
            phi = TWO_PI * j / N_LOITER_CANDIDATES
            cand = Pose(cn + R * math.cos(phi), ce + R * math.sin(phi), phi + d * math.pi / 2)
            segs = _dubins_cached(cache, pose, cand, a, R)
            if segs and isinstance(segs[-1], Arc) and segs[-1].direction == d and \
                    abs(segs[-1].radius_m - R) < 1e-9 and \
                    math.hypot(segs[-1].cn - cn, segs[-1].ce - ce) < 1e-6:
                segs = segs[:-1]        # that arc is already the loiter
            score = _est_time(segs, v, limits) * (1.0 if sc == 1.0 else 1.0 / 0.9)
            if best is None or score < best[0] - 1e-9:
                best = (score, segs)
    assert best is not None
    segs = best[1]
    end = segs[-1].end if segs else pose
    return segs, math.atan2(end.east_m - ce, end.north_m - cn)


def _geometry(navs: list[_Nav], start: Pose, v_start_cruise: float, run_in: float,
              limits: GuidanceLimits, final_wp: tuple[float, float] | None,
              final_speed: float, transition_sweep: float, cache: dict,
              v0: float) -> _Geometry:
    lo, hi = limits.plan_speed_range
    pieces: list[_Piece] = []
    events: dict[int, list[tuple[int, str]]] = {}
    legs = []
    pose = start
    if run_in > 0:
        line = Line(start.north_m, start.east_m, start.yaw_rad, run_in)
        # capped at the start speed: the run-in only brakes (no speed-up first)
        pieces.append(_Piece(line, max(lo, min(hi, v0)), ("runin",), adjustable_cap=False))
        pose = line.end
    first_pt = (navs[0].n, navs[0].e) if navs else final_wp
    l_first = math.hypot(first_pt[0] - pose.north_m, first_pt[1] - pose.east_m) \
        if first_pt is not None else math.inf
    r_prev = _turn_radius(navs[0].speed if navs else v_start_cruise, math.inf,
                          max(l_first, 1e-3), limits)
    prev_point = (start.north_m, start.east_m)
    prev_boundary = 0
    for idx, nav in enumerate(navs):
        if nav.kind == "waypoint":
            dn, de = nav.n - pose.north_m, nav.e - pose.east_m
            ui_n, ui_e, l_in = _unit(dn, de)
            if l_in == 0.0:
                ui_n, ui_e = math.cos(pose.yaw_rad), math.sin(pose.yaw_rad)
            nxt = navs[idx + 1] if idx + 1 < len(navs) else None
            v_out = nxt.speed if nxt is not None else final_speed
            if nxt is not None:
                uo_n, uo_e, l_out = _unit(nxt.n - nav.n, nxt.e - nav.e)
                if nxt.kind == "loiter" and l_out < cast(Loiter, nxt.item).radius_m:
                    l_out = max(l_out, cast(Loiter, nxt.item).radius_m)
                bn, be = ui_n + uo_n, ui_e + uo_e
                if math.hypot(bn, be) < 1e-9 or l_out == 0.0:
                    # exact reversal: pass sideways, turning clockwise
                    bn, be = (-ui_e, ui_n) if l_out > 0 else (ui_n, ui_e)
                yaw = math.atan2(be, bn)
            else:
                l_out = limits.end_loiter_radius_m
                yaw = math.atan2(ui_e, ui_n)
            r_here = _turn_radius(min(nav.speed, v_out), max(l_in, 1e-3), max(l_out, 1e-3),
                                  limits)
            target = Pose(nav.n, nav.e, yaw)
            segs, r_here = _connect(cache, pose, target, r_prev, r_here, nav.speed, limits)
            pieces.extend(_pieces(segs, nav.speed, limits, (idx, "approach")))
            b = len(pieces)
            events.setdefault(b, []).extend([(nav.seq, "arrive"), (nav.seq, "complete")])
            legs.append((nav.seq, prev_point[0], prev_point[1], nav.n, nav.e,
                         prev_boundary, b))
            prev_point, prev_boundary = (nav.n, nav.e), b
            pose, r_prev = target, r_here
        else:
            loiter = cast(Loiter, nav.item)     # kind "loiter"
            R, d = loiter.radius_m, loiter.direction
            v_l = _loiter_speed(R, nav.speed, limits, f"item {nav.seq} (loiter)")
            segs, phi = _enter_circle(cache, pose, nav.n, nav.e, R, d, r_prev, nav.speed,
                                      limits)
            pieces.extend(_pieces(segs, nav.speed, limits, (idx, "approach")))
            b = len(pieces)
            events.setdefault(b, []).append((nav.seq, "arrive"))
            entry = Pose(nav.n + R * math.cos(phi), nav.e + R * math.sin(phi),
                         phi + d * math.pi / 2)
            if loiter.unlimited:
                pose = entry
                final = (nav.n, nav.e, R, d, v_l)
                final_entry = b
                break
            sweep = TWO_PI * loiter.turns if loiter.turns is not None else \
                v_l * cast(float, loiter.time_s) / R     # limited: turns or time_s
            arc = arc_from(entry, R, d, sweep)
            pieces.append(_Piece(arc, v_l, (idx, "loiter"), adjustable_cap=False))
            b = len(pieces)
            events.setdefault(b, []).append((nav.seq, "complete"))
            pose = arc.end
            prev_point, prev_boundary = (pose.north_m, pose.east_m), b
            r_prev = R
            if idx == len(navs) - 1:
                final = (nav.n, nav.e, R, d, v_l)
                final_entry = b
    else:
        if not navs or navs[-1].kind == "waypoint":
            assert final_wp is not None     # given whenever the last nav is a waypoint
            cn, ce = final_wp
            R = limits.end_loiter_radius_m
            d = 1 if limits.end_loiter_clockwise else -1
            v_req = limits.end_loiter_speed_m_s if limits.end_loiter_speed_m_s is not None \
                else final_speed
            v_l = _loiter_speed(R, v_req, limits, "end loiter")
            segs, phi = _enter_circle(cache, pose, cn, ce, R, d, r_prev, final_speed, limits)
            pieces.extend(_pieces(segs, final_speed, limits, ("final", "approach")))
            final_entry = len(pieces)
            pose = Pose(cn + R * math.cos(phi), ce + R * math.sin(phi), phi + d * math.pi / 2)
            final = (cn, ce, R, d, v_l)
    cn, ce, R, d, v_l = final
    if transition_sweep > 0:
        arc = arc_from(pose, R, d, transition_sweep)
        pieces.append(_Piece(arc, v_l, ("final", "transition"), adjustable_cap=False))
        pose = arc.end
    settle = arc_from(pose, R, d, SETTLE_SWEEP_RAD)
    pieces.append(_Piece(settle, v_l, ("final", "settle"), adjustable_cap=False))
    return _Geometry(pieces, events, legs, final, final_entry, len(pieces) - 1, start)


# --------------------------------------------------------------------------- planning

def _describe(geom: _Geometry, piece: int, t: float) -> str:
    key = geom.pieces[piece].key
    where = "the run-in" if key[0] == "runin" else (
        "the end loiter" if key[0] == "final" else f"the path to navigation item {key[0]}")
    return f"{where} at t = {t:.2f} s"


_guarded = bounds.guarded


def _check_call(start: StartState, limits: GuidanceLimits, t0: float) -> float:
    if not isinstance(start, StartState):
        raise GuidanceError(f"start: expected a StartState, got {type(start).__name__}")
    if not isinstance(limits, GuidanceLimits):
        raise GuidanceError(f"limits: expected GuidanceLimits, got {type(limits).__name__}")
    bounds.check_radius(limits.end_loiter_radius_m, "end loiter")
    bounds.check_start(start.north_m, start.east_m)
    return bounds.check_t0(t0)


def plan_mission(mission: Mission, start: StartState, limits: GuidanceLimits,
                 t0: float = 0.0, first_item: int = 0) -> MissionReference:
    """Plan the reference for ``mission`` from the vehicle's ``start`` state.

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
    return _guarded(_plan_mission, mission, start, limits, t0, first_item)


def _plan_mission(mission: Mission | _Hold, start: StartState, limits: GuidanceLimits,
                  t0: float, first_item: int) -> MissionReference:
    """:func:`plan_mission` after its inputs are checked."""
    navs, speed_items, _ = _nav_items(mission, limits, first_item)
    if not navs:
        raise GuidanceError(f"mission has no waypoint or loiter from item {first_item} on")
    lo, hi = limits.plan_speed_range
    v0 = _clip(start.speed_m_s, lo, hi)
    # Waypoints within their acceptance radius of the start are reached at t0.
    skipped: list[int] = []
    while navs and navs[0].kind == "waypoint" and math.hypot(
            navs[0].n - start.north_m, navs[0].e - start.east_m) <= \
            navs[0].item.acceptance_radius_m:
        skipped.append(navs[0].seq)
        last_skipped = navs.pop(0)
    final_wp = None
    if not navs or navs[-1].kind == "waypoint":
        last = navs[-1] if navs else last_skipped
        final_wp = (last.n, last.e)
    final_speed = navs[-1].speed if navs else last_skipped.speed
    pose0 = Pose(start.north_m, start.east_m, start.yaw_rad)
    factors: dict[tuple, list[float]] = {}
    cache: dict = {}            # Dubins paths of this call, reused across passes
    run_in = 0.0
    transition = math.pi / 4
    last_error = ""
    work = bounds.PlanWork(navs)
    for iteration in range(1, limits.max_iterations + 1):
        geom = _build_feasible(navs, pose0, v0, limits, final_wp, final_speed, run_in,
                               transition, factors, cache, work)
        geom, run_in, transition, arrays, caps, accs, b = geom
        ph = phases(arrays.length, caps, accs, b)
        work.knots(knot_count(arrays, ph, limits.knot_interval_s, limits.knot_angle_rad),
                   float(ph.t_boundary[-1]))
        required = np.zeros(len(geom.pieces) + 1, dtype=bool)
        required[list(geom.events)] = True
        required[geom.final_entry_boundary] = True
        knots = make_knots(arrays, ph, limits.knot_interval_s, limits.knot_angle_rad,
                           required, dt_min=0.25 * limits.knot_interval_s)
        # Start: the vehicle's position, velocity along its yaw, the profile's acceleration.
        tn, te = arrays.tangent(0, 0.0)
        acc0 = ph.acc[0, int(np.argmax(ph.duration[0] > 0))]
        kap0 = arrays.curvature[0]
        v_start = np.array([v0 * tn, v0 * te])
        a_start = np.array([acc0 * tn - v0 * v0 * kap0 * te, acc0 * te + v0 * v0 * kap0 * tn])
        cn, ce, R, d, v_l = geom.final
        t_end = float(knots.t[-1])
        end_pose = geom.pieces[-1].seg.end
        phi_end = math.atan2(end_pose.east_m - ce, end_pose.north_m - cn)
        circle = LoiterCircle(cn, ce, R, d, v_l, t0 + t_end, phi_end)
        ends = circle.state_at(t0 + t_end)
        spline = min_jerk_spline(knots.t + t0, knots.p, v_start, a_start, ends[1], ends[2],
                                 ends[3])
        bad = _violations(spline, limits)
        if not bad:
            if not (np.all(np.isfinite(spline.coeffs)) and math.isfinite(t_end)):
                # only inputs that bypassed validation get here
                raise GuidanceError("planning failed numerically (a non-finite reference)")
            return _reference(mission, geom, ph, spline, circle, t0, first_item, skipped,
                              speed_items, iteration)
        seg, what, value, limit, _ = bad[0]
        piece = int(knots.elem[seg])
        last_error = (f"{what} {value:.4g} (limit {limit:.4g}) on "
                      f"{_describe(geom, piece, float(spline.times[seg]))}")
        _lower(bad, knots, geom, factors)
    raise GuidanceError(f"no feasible reference after {limits.max_iterations} re-timing passes "
                        f"(speeds and speed-change rates lowered where a limit was exceeded); "
                        f"worst remaining: {last_error}")


def _build_feasible(navs, pose0, v0, limits, final_wp, final_speed, run_in, transition,
                    factors, cache, work: bounds.PlanWork):
    """Geometry and profile with a run-in long enough to brake from ``v0`` and a
    transition arc long enough to reach the loiter speed before the settle arc."""
    for _ in range(20):
        work.geometry()
        geom = _geometry(navs, pose0, final_speed, run_in, limits, final_wp, final_speed,
                         transition, cache, v0)
        arrays = PathArrays.from_segments([p.seg for p in geom.pieces])
        caps = np.array([p.cap for p in geom.pieces])
        accs = np.full(len(caps), limits.tangential_accel_m_s2)
        for i, p in enumerate(geom.pieces):
            f = factors.get(p.key)
            if f is not None:
                if p.adjustable_cap:
                    caps[i] = max(limits.plan_speed_range[0], caps[i] * f[0])
                accs[i] *= f[1]
        vmax0 = max_start_speed(arrays.length, caps, accs)
        if vmax0 < v0 - 1e-9:
            # brake on a straight run-in first (its length: v0^2 - vmax0^2 = 2 a L)
            a_run = accs[0] if run_in > 0 else limits.tangential_accel_m_s2 * \
                factors.get(("runin",), [1.0, 1.0])[1]
            run_in += (v0 * v0 - vmax0 * vmax0) / (2.0 * a_run) + 0.1
            continue
        v_l = geom.final[4]
        reach = forward_reach(arrays.length, caps, accs, v0)[geom.settle_index]
        if reach < v_l - 1e-9:
            deficit = (v_l * v_l - reach * reach) / (2.0 * accs[geom.settle_index - 1])
            transition += deficit / geom.final[2] + 0.05
            continue
        b = boundary_speeds(arrays.length, caps, accs, v0, v_l)
        return geom, run_in, transition, arrays, caps, accs, b
    raise GuidanceError(
        f"cannot brake from the start speed {v0:.3g} m/s in time or reach the loiter speed "
        f"{geom.final[4]:.3g} m/s before the end loiter with speed-change rates down to "
        f"{float(np.min(accs)):.3g} m/s^2 (run-in/transition search did not converge)")


def _violations(spline: PiecewiseQuintic, limits: GuidanceLimits) -> list[tuple]:
    """Every segment exceeding a limit on a dense grid, worst first:
    (segment, what, value, limit, severity >= 1)."""
    v = np.linalg.norm(spline.evaluate_segments(CHECK_FRACTIONS, 1), axis=2)
    a = np.linalg.norm(spline.evaluate_segments(CHECK_FRACTIONS, 2), axis=2)
    v_lo_seg = np.minimum(v.min(axis=1), np.linalg.norm(spline.start_values(1), axis=1))
    a_hi_seg = np.maximum(a.max(axis=1), np.linalg.norm(spline.start_values(2), axis=1))
    # Margins below the hard limits cover the gaps between the grid points.
    checks = [("speed", v.max(axis=1), limits.speed_max_m_s * (1 - 1e-3)),
              ("|acceleration|", a_hi_seg, limits.accel_max_m_s2 * 0.995)]
    if limits.jerk_max_m_s3 is not None:
        j = np.linalg.norm(spline.evaluate_segments(np.linspace(0, 1, 11), 3), axis=2)
        checks.append(("|jerk|", j.max(axis=1), limits.jerk_max_m_s3 * 0.995))
    out = []
    for what, vals, lim in checks:
        for k in np.flatnonzero(vals > lim).tolist():
            out.append((k, what, float(vals[k]), lim, float(vals[k]) / lim))
    lim_lo = limits.speed_min_m_s * (1 + 1e-3)
    for k in np.flatnonzero(v_lo_seg < lim_lo).tolist():
        out.append((k, "speed below", float(v_lo_seg[k]), lim_lo,
                    lim_lo / max(float(v_lo_seg[k]), 1e-12)))
    out.sort(key=lambda b: -b[4])
    return out


MIN_RATE_FACTOR = 0.02      # speed-change rates are never lowered below 2 % of a_t


def _lower(bad: list[tuple], knots, geom: _Geometry, factors: dict) -> None:
    """Lower caps and speed-change rates of the pieces around every violating segment
    (each piece by the strongest factor any nearby violation asks for)."""
    n = len(knots.elem)
    want: dict[tuple, list[float]] = {}
    for seg, what, value, limit, _ in bad:
        if what in ("|acceleration|", "|jerk|"):
            f = limit / value           # centripetal ~ v^2, tangential ~ rate
            cap_f, acc_f = math.sqrt(f) * 0.97, f * 0.9
        elif what == "speed":
            cap_f, acc_f = (limit / value) * 0.99, 1.0
        else:                           # speed below the minimum: gentler speed changes
            cap_f, acc_f = 1.0, 0.6
        for e in set(knots.elem[max(0, seg - 2):min(n, seg + 4)].tolist()):
            key = geom.pieces[e].key
            w = want.setdefault(key, [1.0, 1.0])
            w[0], w[1] = min(w[0], cap_f), min(w[1], acc_f)
    for key, (cap_f, acc_f) in want.items():
        f0 = factors.setdefault(key, [1.0, 1.0])
        f0[0] *= cap_f
        f0[1] = max(f0[1] * acc_f, MIN_RATE_FACTOR)


def _reference(mission, geom: _Geometry, ph, spline, circle, t0, first_item, skipped,
               speed_items, iterations) -> MissionReference:
    tb = ph.t_boundary + t0
    times: dict[int, dict[str, float]] = {}
    for b, evs in geom.events.items():
        for seq, ev in evs:
            times.setdefault(seq, {})[ev] = float(tb[b])
    for seq in skipped:
        times[seq] = {"arrive": t0, "complete": t0}
    # a speed change takes effect when the navigation item before it completes
    for seq, _ in speed_items:
        t = max((tt["complete"] for s, tt in times.items() if s < seq and "complete" in tt),
                default=t0)
        times[seq] = {"arrive": t, "complete": t}
    plans = []
    for seq, item in enumerate(mission.items):
        tt = times.get(seq)
        if seq < first_item or tt is None:
            plans.append(ItemPlan(seq, item.kind, None, None))
        else:
            plans.append(ItemPlan(seq, item.kind, tt.get("arrive"), tt.get("complete")))
    legs = tuple(Leg(seq, fn, fe, tn, te, float(tb[b0]), float(tb[b1]))
                 for seq, fn, fe, tn, te, b0, b1 in geom.legs)
    return MissionReference(spline, circle, float(tb[geom.final_entry_boundary]),
                            tuple(plans), legs, t0, iterations)


# --------------------------------------------------------------------------- modes

def plan_loiter(start: StartState, limits: GuidanceLimits, centre: tuple[float, float] | None
                = None, radius_m: float | None = None, clockwise: bool | None = None,
                t0: float = 0.0) -> MissionReference:
    """LOITER mode: circle about ``centre`` (m) from the current state.

    Without a centre the circle passes through the vehicle's position, tangent to its yaw
    (centre ``radius`` to the side of the turn direction), so the vehicle is on it at once;
    it is not a target, so it may lie beyond the range limit (a vehicle holding at the
    edge of the area). A given centre is a target. Radius and direction default to the
    end-loiter settings of ``limits``. Raises :class:`GuidanceError` and nothing else.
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
    hold = _Hold((_guarded(Loiter, centre[0], centre[1], R, cw),))
    return _guarded(_plan_mission, hold, start, limits, t0, 0)


@dataclass(frozen=True)
class _Hold:
    """The one-item mission of LOITER mode. Not a :class:`Mission`: a circle through the
    vehicle's position is not a target, so the range limit of missions does not apply."""

    items: tuple[Loiter, ...]


def plan_goto(target: tuple[float, float], start: StartState, limits: GuidanceLimits,
              t0: float = 0.0, acceptance_radius_m: float = 2.0) -> MissionReference:
    """GUIDED mode: go to ``target`` (north, east in m) and loiter about it (end-loiter
    settings of ``limits``). The target is checked with :func:`bounds.check_target`
    (the range limit); raises :class:`GuidanceError` and nothing else."""
    if not isinstance(target, (tuple, list)) or len(target) != 2:
        raise GuidanceError(f"target: expected (north_m, east_m), got {target!r}")
    north, east = bounds.check_target(target[0], target[1])
    mission = _guarded(Mission, (_guarded(Waypoint, north, east, acceptance_radius_m),),
                       "goto")
    return plan_mission(mission, start, limits, t0)


__all__ = ["GuidanceError", "ItemPlan", "Leg", "LoiterCircle", "MissionReference",
           "StartState", "plan_goto", "plan_loiter", "plan_mission"]
