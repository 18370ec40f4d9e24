"""What the mission planner takes and gives: the start state, and the planned reference.

StartState        the vehicle's state a plan starts from (position, yaw, surge speed)
LoiterCircle      a constant-speed circle, sampled analytically (the end of every plan)
ItemPlan          the planned arrival and completion times of one mission item
Leg               a straight leg to a waypoint and the time window the reference flies it
Schedule          the times of a plan: t0, every item's ItemPlan, the legs, the final loiter
MissionReference  the minimum-jerk spline, then the final circle; ``sample(t)`` for the laws

Units: positions in metres (local NED: north, east), times in seconds of the caller's clock
(the ``t0`` of the plan), angles in radians, speeds in m/s. The planner that makes them is
:mod:`autopilot.guidance.planner`.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from dataclasses import dataclass

import numpy as np

from autopilot.control.reference import RefSample
from autopilot.guidance.bounds import GuidanceError
from autopilot.guidance.minjerk import PiecewiseQuintic

TWO_PI = 2.0 * math.pi
YAW_WRAP_RAD = 100.0            # start yaws beyond this are wrapped into [-pi, pi]

# Per spline segment, the rows ``MissionReference.sample`` evaluates: the position
# coefficients c0..c5 and the derivative coefficients premultiplied
# (v: c1, 2c2..5c5; a: 2c2, 6c3, 12c4, 20c5; j: 6c3, 24c4, 60c5).
_ROW_COLUMNS = [0, 1, 2, 3, 4, 5, 2, 3, 4, 5, 3, 4, 5, 4, 5]
_ROW_FACTORS = np.array([1, 1, 1, 1, 1, 1, 2, 3, 4, 5, 6, 12, 20, 24, 60], dtype=float)


@dataclass(frozen=True)
class StartState:
    """The vehicle's state the plan starts from: position (m, NED), yaw (rad), surge
    speed (m/s, >= 0; 0 = at rest).

    True after construction: every field is a finite number, ``speed_m_s >= 0`` and
    ``|yaw_rad| <= 100`` (a yaw of more turns is wrapped into [-pi, pi], the same
    heading); anything else raises :class:`GuidanceError` naming the field.
    """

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
    """Constant-speed circle: centre (cn, ce; m), radius (m), direction (+1 clockwise seen
    from above, -1 counter-clockwise), speed (m/s), and from time ``t_start_s`` (s) at
    bearing ``phi_start_rad`` (rad, of the position seen from the centre, from north)."""

    cn: float
    ce: float
    radius_m: float
    direction: int
    speed_m_s: float
    t_start_s: float
    phi_start_rad: float

    @property
    def omega_rad_s(self) -> float:
        """Signed rate of the bearing (rad/s): ``direction * speed / radius``."""
        return self.direction * self.speed_m_s / self.radius_m

    @property
    def lap_s(self) -> float:
        """Time of one lap (s): ``2 pi radius / speed``."""
        return TWO_PI * self.radius_m / self.speed_m_s

    def sample(self, t: float) -> RefSample:
        """Position (m) and its first three derivatives at time ``t`` (s), analytically:
        ``p = c + R (cos phi, sin phi)`` with ``phi = phi_start + omega (t - t_start)``;
        |v| = speed, |a| = speed^2 / R, |j| = speed^3 / R^2 at every ``t``."""
        R, w = self.radius_m, self.omega_rad_s
        phi = self.phi_start_rad + w * (t - self.t_start_s)
        c, s = math.cos(phi), math.sin(phi)
        Rw, Rw2, Rw3 = R * w, R * w * w, R * w * w * w
        return RefSample(self.cn + R * c, self.ce + R * s, -Rw * s, Rw * c,
                         -Rw2 * c, -Rw2 * s, Rw3 * s, -Rw3 * c)

    def state_at(self, t: float) -> np.ndarray:
        """(p, v, a, j) at ``t`` (s) as a (4, 2) array (m, m/s, m/s^2, m/s^3; north,
        east): the end conditions the spline joins the circle with."""
        r = self.sample(t)
        return np.array([[r.xd, r.yd], [r.xd1, r.yd1], [r.xd2, r.yd2], [r.xd3, r.yd3]])


@dataclass(frozen=True)
class ItemPlan:
    """Planned times of mission item ``seq`` (s): when the reference reaches it (a
    waypoint; a loiter's circle; a speed change takes effect) and when it is complete.
    Both None for items before the plan's first item; a waypoint's two times are equal."""

    seq: int
    kind: str
    arrival_s: float | None
    complete_s: float | None


@dataclass(frozen=True)
class Leg:
    """Straight leg to waypoint ``seq`` from the previous point (m; the start, a waypoint
    or a loiter exit), flown by the reference from ``t_start_s`` to ``t_end_s`` (s)."""

    seq: int
    from_n: float
    from_e: float
    to_n: float
    to_e: float
    t_start_s: float
    t_end_s: float

    def cross_track(self, north_m, east_m):
        """Distance (m) from the point(s) to the segment ``from -> to`` (not the infinite
        line: beyond an end, the distance to that end); array-friendly."""
        dn, de = self.to_n - self.from_n, self.to_e - self.from_e
        L2 = dn * dn + de * de
        pn = np.asarray(north_m) - self.from_n
        pe = np.asarray(east_m) - self.from_e
        u = np.clip((pn * dn + pe * de) / L2, 0.0, 1.0) if L2 > 0 else 0.0
        return np.hypot(pn - u * dn, pe - u * de)


@dataclass(frozen=True)
class Schedule:
    """The times of one plan (s, the caller's clock).

    ``t0``: the reference is at the start pose then. ``items``: one :class:`ItemPlan` per
    mission item, in seq order (``items[seq].seq == seq``). ``legs``: the straight legs to
    the waypoints, in flying order. ``final_loiter_start_s``: from then the reference is
    on the final circle (>= every item's planned time).
    """

    t0: float
    items: tuple[ItemPlan, ...]
    legs: tuple[Leg, ...]
    final_loiter_start_s: float


class MissionReference:
    """The planned reference: minimum-jerk spline, then the final loiter circle.

    Implements the ``Reference`` protocol: ``sample(t) -> RefSample`` (bisect and Horner on
    plain floats; about 1 us). Also: ``items`` (planned times per mission item),
    ``arrival_time(seq)``, ``active_item(t)``, ``legs`` (straight legs for cross-track
    error), ``final_loiter`` and ``final_loiter_start_s`` (the reference is on the final
    circle from then), ``junction_s`` (analytic circle from then), ``spline``,
    ``iterations`` (re-timing passes the plan took).

    Parameters
    ----------
    spline : PiecewiseQuintic
        The minimum-jerk trajectory from ``schedule.t0`` to the junction (its last time).
    final_loiter : LoiterCircle
        The circle from the junction on; it matches the spline's p, v, a, j there.
    schedule : Schedule
    iterations : int
    """

    def __init__(self, spline: PiecewiseQuintic, final_loiter: LoiterCircle,
                 schedule: Schedule, iterations: int) -> None:
        self.spline = spline
        self.final_loiter = final_loiter
        self.final_loiter_start_s = schedule.final_loiter_start_s
        self.items = schedule.items
        self.legs = schedule.legs
        self.t0 = schedule.t0
        self.iterations = iterations
        self.junction_s = float(spline.times[-1])
        self._t = spline.times[:-1].tolist()
        c = spline.coeffs
        rows = np.concatenate([c[:, _ROW_COLUMNS, 0] * _ROW_FACTORS,
                               c[:, _ROW_COLUMNS, 1] * _ROW_FACTORS], axis=1)
        # Made into floats segment by segment as sample() reaches them: one tolist() of a
        # long plan holds the interpreter for tens of ms (a vehicle loop runs beside it).
        self._coef_rows = rows
        self._rows: list[list[float] | None] = [None] * len(rows)
        nav = [p for p in self.items if p.kind != "speed" and p.arrival_s is not None]
        self._nav_complete = [math.inf if p.complete_s is None else p.complete_s for p in nav]
        self._nav_seq = [p.seq for p in nav]

    def sample(self, t: float) -> RefSample:
        """Desired position (m) and its first three derivatives at time ``t`` (s): the
        spline before ``junction_s`` (its first segment extrapolated before t0), the
        circle from then."""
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
        """Vectorised evaluation: the ``derivative`` (0..3; m, m/s, m/s^2, m/s^3) at times
        ``t`` (s), shape ``t.shape + (2,)`` (north, east); equal to :meth:`sample` to
        rounding."""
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
        """Planned time (s) the reference reaches item ``seq`` (None before the plan's
        first item)."""
        return self.items[seq].arrival_s

    def active_item(self, t: float) -> int | None:
        """Seq of the navigation item the reference is flying to (or loitering at) at
        ``t`` (s); during the final loiter the last navigation item; None without any."""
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


__all__ = ["ItemPlan", "Leg", "LoiterCircle", "MissionReference", "Schedule", "StartState"]
