"""Planar paths of straight lines and circular arcs, and shortest turn-straight-turn
connections between poses (Dubins 1957), in the NED horizontal plane.

Conventions: a pose is (north, east, yaw) with yaw from north towards east (rad). A turn
direction ``d = +1`` is clockwise seen from above (yaw increasing, a right turn), ``-1``
counter-clockwise. The centre of the turning circle of radius r at pose (p, psi) is
``p + r u(psi + d pi/2)`` with ``u(a) = (cos a, sin a)``; on a circle about c, the point at
bearing phi (from c) moving in direction d has yaw ``phi + d pi/2``.

:func:`dubins` joins two poses by the shortest of the six Dubins words (RSR, LSL, RSL, LSR,
RLR, LRL), generalised to a different radius at each end (r1 at the start, r2 at the end,
the smaller for the middle arc of a three-arc word). A Dubins path always exists, so a
goal behind the vehicle or a hairpin gives a loop or U-turn of the chosen radius, never a
reversal: the path is traversed forwards, which is what an underactuated vehicle can do.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

TWO_PI = 2.0 * math.pi
_SWEEP_EPS = 1e-9


def _u(a: float) -> tuple[float, float]:
    return math.cos(a), math.sin(a)


def _sweep(delta: float) -> float:
    """Angle in [0, 2 pi), with values within 1e-9 of 2 pi taken as 0 (rounding)."""
    s = delta % TWO_PI
    return 0.0 if s > TWO_PI - _SWEEP_EPS else s


@dataclass(frozen=True)
class Pose:
    """Position (m) and yaw (rad)."""

    north_m: float
    east_m: float
    yaw_rad: float


@dataclass(frozen=True)
class Line:
    """Straight segment from (n0, e0) along ``yaw_rad`` for ``length_m``."""

    n0: float
    e0: float
    yaw_rad: float
    length_m: float

    curvature: float = 0.0

    def point(self, s: float) -> tuple[float, float]:
        c, si = _u(self.yaw_rad)
        return self.n0 + s * c, self.e0 + s * si

    def pose(self, s: float) -> Pose:
        n, e = self.point(s)
        return Pose(n, e, self.yaw_rad)

    @property
    def end(self) -> Pose:
        return self.pose(self.length_m)


@dataclass(frozen=True)
class Arc:
    """Arc of the circle of ``radius_m`` about (cn, ce), from bearing ``phi0`` (rad, of the
    start point seen from the centre) over ``sweep_rad`` >= 0 in ``direction`` (+-1)."""

    cn: float
    ce: float
    radius_m: float
    direction: int
    phi0: float
    sweep_rad: float

    @property
    def length_m(self) -> float:
        return self.radius_m * self.sweep_rad

    @property
    def curvature(self) -> float:
        """Signed curvature d(yaw)/ds (1/m): + clockwise."""
        return self.direction / self.radius_m

    def point(self, s: float) -> tuple[float, float]:
        phi = self.phi0 + self.direction * s / self.radius_m
        c, si = _u(phi)
        return self.cn + self.radius_m * c, self.ce + self.radius_m * si

    def pose(self, s: float) -> Pose:
        phi = self.phi0 + self.direction * s / self.radius_m
        c, si = _u(phi)
        return Pose(self.cn + self.radius_m * c, self.ce + self.radius_m * si,
                    phi + self.direction * math.pi / 2)

    @property
    def end(self) -> Pose:
        return self.pose(self.length_m)


Segment = Line | Arc


def circle_centre(pose: Pose, radius: float, direction: int) -> tuple[float, float]:
    """Centre of the turning circle of ``radius`` in ``direction`` at ``pose``."""
    c, s = _u(pose.yaw_rad + direction * math.pi / 2)
    return pose.north_m + radius * c, pose.east_m + radius * s


def arc_from(pose: Pose, radius: float, direction: int, sweep: float) -> Arc:
    """The arc starting at ``pose`` turning ``direction`` over ``sweep`` (rad)."""
    cn, ce = circle_centre(pose, radius, direction)
    phi0 = pose.yaw_rad - direction * math.pi / 2
    return Arc(cn, ce, radius, direction, phi0, sweep)


def _csc(p1: Pose, p2: Pose, r1: float, r2: float, d1: int, d2: int):
    """Length and parameters of the arc-line-arc word (d1, d2), or None."""
    c1 = circle_centre(p1, r1, d1)
    c2 = circle_centre(p2, r2, d2)
    dn, de = c2[0] - c1[0], c2[1] - c1[1]
    D2 = dn * dn + de * de
    q = r2 * d2 - r1 * d1
    if D2 < q * q:
        return None
    L = math.sqrt(D2 - q * q)
    theta = math.atan2(de, dn) - math.atan2(q, L)
    s1 = _sweep(d1 * (theta - p1.yaw_rad))
    s2 = _sweep(d2 * (p2.yaw_rad - theta))
    return r1 * s1 + L + r2 * s2, ("csc", d1, d2, s1, theta, L, s2)


def _ccc(p1: Pose, p2: Pose, r1: float, r2: float, d: int):
    """Lengths and parameters of the two arc-arc-arc words turning d, -d, d."""
    rm = min(r1, r2)
    c1 = circle_centre(p1, r1, d)
    c3 = circle_centre(p2, r2, d)
    dn, de = c3[0] - c1[0], c3[1] - c1[1]
    D = math.hypot(dn, de)
    a, b = r1 + rm, r2 + rm
    if D < 1e-12 or D > a + b or D < abs(a - b):
        return []
    cos_al = (D * D + a * a - b * b) / (2.0 * D * a)
    al = math.acos(max(-1.0, min(1.0, cos_al)))
    beta = math.atan2(de, dn)
    out = []
    for sgn in (1.0, -1.0):
        ang = beta + sgn * al                         # bearing of the contact from c1
        c2 = (c1[0] + a * math.cos(ang), c1[1] + a * math.sin(ang))
        yaw12 = ang + d * math.pi / 2
        phi23 = math.atan2(c2[1] - c3[1], c2[0] - c3[0])
        yaw23 = phi23 + d * math.pi / 2
        s1 = _sweep(d * (yaw12 - p1.yaw_rad))
        s2 = _sweep(-d * (yaw23 - yaw12))
        s3 = _sweep(d * (p2.yaw_rad - yaw23))
        out.append((r1 * s1 + rm * s2 + r2 * s3, ("ccc", d, rm, s1, s2, s3)))
    return out


def _build(p1: Pose, r1: float, r2: float, word: tuple) -> tuple[Segment, ...]:
    if word[0] == "csc":
        _, d1, d2, s1, theta, L, s2 = word
        a1 = arc_from(p1, r1, d1, s1)
        t1 = a1.end
        line = Line(t1.north_m, t1.east_m, theta, L)
        return a1, line, arc_from(line.end, r2, d2, s2)
    _, d, rm, s1, s2, s3 = word
    a1 = arc_from(p1, r1, d, s1)
    a2 = arc_from(a1.end, rm, -d, s2)
    return a1, a2, arc_from(a2.end, r2, d, s3)


def dubins(p1: Pose, p2: Pose, r1: float, r2: float | None = None,
           tol_m: float = 1e-6) -> list[Segment]:
    """Shortest forward path of arcs and a line from pose ``p1`` to pose ``p2``.

    Parameters
    ----------
    p1, p2 : Pose
    r1, r2 : float
        Turn radius at the start and at the end (m); ``r2`` defaults to ``r1``.

    Returns
    -------
    list of Line and Arc
        Zero-length pieces dropped; the end matches ``p2`` within ``tol_m``.
    """
    r2 = r1 if r2 is None else r2
    cands = []
    for d1 in (1, -1):
        for d2 in (1, -1):
            c = _csc(p1, p2, r1, r2, d1, d2)
            if c is not None:
                cands.append(c)
    for d in (1, -1):
        cands.extend(_ccc(p1, p2, r1, r2, d))
    cands.sort(key=lambda c: c[0])
    for length, word in cands:
        segs = _build(p1, r1, r2, word)
        end = segs[-1].end
        # A word whose end misses p2 (rounding at a degenerate tangent) is skipped.
        if math.hypot(end.north_m - p2.north_m, end.east_m - p2.east_m) <= \
                tol_m * max(1.0, length):
            return [s for s in segs if s.length_m > 1e-9]
    # cannot happen for r1, r2 > 0: some word always exists
    raise ArithmeticError(f"no Dubins path from {p1} to {p2} with radii {r1}, {r2}")


def path_length(segments: list[Segment]) -> float:
    return sum(s.length_m for s in segments)


__all__ = ["Arc", "Line", "Pose", "Segment", "arc_from", "circle_centre", "dubins",
           "path_length"]
