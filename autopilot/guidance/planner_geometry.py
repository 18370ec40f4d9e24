"""Step 1 of planning: the turn geometry of a mission, a chain of lines and arcs.

The mission's navigation items are walked with the cruise speed in effect for each
(:func:`make_route`); the vehicle's pose is joined to every waypoint (at its pass-through
yaw) and onto every loiter circle by the shortest Dubins path of
:mod:`autopilot.guidance.paths`, and the chain ends on the final loiter circle
(:func:`build_geometry`). Each piece carries the speed cap of step 2 (the commanded speed;
on an arc also ``sqrt(a_n R)``, so v^2 / R <= a_n). The turn radius at a waypoint is
``min(v^2 / a_n, max(R_floor, L/2))``, never below ``R_floor``
(``GuidanceLimits.turn_radius_floor_m``); see :mod:`autopilot.guidance.planner` for the
whole pipeline and why.

Units: metres (local NED), radians (yaw from north towards east; bearings seen from a
circle's centre), m/s, m/s^2. Direction ``+1`` is clockwise seen from above.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple, cast

from autopilot.guidance.bounds import GuidanceError
from autopilot.guidance.limits import GuidanceLimits
from autopilot.guidance.mission_reference import StartState
from autopilot.guidance.paths import Arc, Line, Pose, Segment, arc_from, dubins
from autopilot.mission.model import Loiter, MissionItem, SpeedChange, Waypoint

TWO_PI = 2.0 * math.pi
N_LOITER_CANDIDATES = 16        # entry points tried on a loiter circle
SETTLE_SWEEP_RAD = math.pi / 2  # circle flown at the loiter speed before the junction
RADIUS_SCALES = (1.0, 0.5, 0.25)  # turn radii tried per connection (PathBuilder.connect)
SCALED_PENALTY = 1.0 / 0.9      # a scaled-down radius must be estimated > 10 % faster


# --------------------------------------------------------------------------- records

class NorthEast(NamedTuple):
    """A point in the horizontal plane (m, local NED)."""

    north_m: float
    east_m: float


class NavTarget(NamedTuple):
    """A navigation item (waypoint or loiter) as the geometry flies it: mission seq, kind
    ("waypoint" or "loiter"), position (m), the cruise speed of its approach (m/s, already
    clipped into ``GuidanceLimits.plan_speed_range``) and the item itself."""

    seq: int
    kind: str
    north_m: float
    east_m: float
    speed_m_s: float
    item: Waypoint | Loiter


class SpeedItem(NamedTuple):
    """A speed-change item: its seq and the index (into the route's ``navs``, before
    leading waypoints are skipped) of the navigation item after it."""

    seq: int
    next_nav: int


class Route(NamedTuple):
    """A mission from its first item, as the geometry is built from it.

    ``navs``: the navigation items to fly (waypoints within their acceptance radius of the
    start at its head removed; they are ``skipped``, reached at t0). ``speed_items``: the
    speed changes from the first item on. ``start``: the vehicle's pose;
    ``start_speed_m_s``: its speed clipped into the planned range. ``final_point``: the
    centre of the end loiter when the route ends at a waypoint (the last one, skipped or
    not), else None (it ends on a loiter item's circle). ``final_speed_m_s``: the cruise
    in effect at the last navigation item. True: ``navs`` or ``skipped`` is not empty.
    """

    navs: tuple[NavTarget, ...]
    skipped: tuple[int, ...]
    speed_items: tuple[SpeedItem, ...]
    start: Pose
    start_speed_m_s: float
    final_point: NorthEast | None
    final_speed_m_s: float
    limits: GuidanceLimits


class PieceKey(NamedTuple):
    """Identity of a piece across re-timing passes (the key of its rate factors): the
    ``part`` ("runin", "approach", "loiter", "transition" or "settle"), the index of the
    navigation item it belongs to (None: the run-in, or the end loiter and the path onto
    it) and, on an approach, the index of the piece within its Dubins path."""

    part: str
    nav: int | None = None
    k: int | None = None


RUN_IN_KEY = PieceKey("runin")


class Piece(NamedTuple):
    """A line or arc of the path with its speed cap (m/s). ``adjustable_cap`` False: the
    cap is kept when re-timing lowers speeds (run-in, loiter circles: their speed is
    given)."""

    seg: Segment
    cap: float
    key: PieceKey
    adjustable_cap: bool = True


class CircleSpec(NamedTuple):
    """A loiter circle: centre (m), radius (m), direction (+1 clockwise) and the speed it
    is flown at (m/s)."""

    cn: float
    ce: float
    radius_m: float
    direction: int
    speed_m_s: float


class ItemEvent(NamedTuple):
    """Mission item ``seq`` is reached ("arrive") or completed ("complete") at a piece
    boundary."""

    seq: int
    what: str


class LegSpan(NamedTuple):
    """The straight leg to waypoint ``seq`` from the previous point (m), flown from piece
    boundary ``b_start`` to ``b_end``."""

    seq: int
    start: NorthEast
    end: NorthEast
    b_start: int
    b_end: int


class Extension(NamedTuple):
    """The two lengths the planner extends a path by: a straight run-in along the start
    heading (m, to brake from the start speed) and the transition arc on the final circle
    before the settle arc (rad, to reach the loiter speed)."""

    run_in_m: float
    transition_rad: float


@dataclass(frozen=True)
class Geometry:
    """The path of one build: ``pieces`` in flying order; ``events``: piece boundary ->
    the items reached or completed there (boundary k is the start of piece k, E the end);
    ``legs``: the straight legs to the waypoints; ``final``: the final circle;
    ``final_entry_boundary``: the boundary where the path is on it; ``settle_index``: the
    last piece (the settle arc, at the loiter speed); ``start_pose``: the vehicle's pose.
    True: the path is continuous in position and heading, and ends on ``final``.
    """

    pieces: list[Piece]
    events: dict[int, list[ItemEvent]]
    legs: list[LegSpan]
    final: CircleSpec
    final_entry_boundary: int
    settle_index: int
    start_pose: Pose


class Connection(NamedTuple):
    """A Dubins path and the turn radius (m) it arrives with."""

    segments: list[Segment]
    end_radius_m: float


class CircleEntry(NamedTuple):
    """The path onto a circle (ending tangent to it in its direction; an arc already on
    the circle removed) and the bearing (rad, from the centre) of the entry point."""

    segments: list[Segment]
    bearing_rad: float


class _Direction(NamedTuple):
    """Unit vector (north, east) and length (m) of a displacement; all 0 for none."""

    north: float
    east: float
    length_m: float


# --------------------------------------------------------------------------- the route

def _clip(v: float, lo: float, hi: float) -> float:
    """``v`` clipped into ``[lo, hi]``."""
    return lo if v < lo else (hi if v > hi else v)


def _cruise_after(item: SpeedChange, limits: GuidanceLimits) -> float:
    """The cruise speed (m/s) a speed item sets: its speed, or the default (None)."""
    return limits.cruise_speed_m_s if item.speed_m_s is None else item.speed_m_s


def make_route(items: Sequence[MissionItem], start: StartState, limits: GuidanceLimits,
               first_item: int) -> Route:
    """The :class:`Route` of ``items`` from ``first_item`` for a vehicle at ``start``.

    Speed items before ``first_item`` still set the cruise speed; every navigation item
    gets the cruise in effect, clipped into ``limits.plan_speed_range``. Leading waypoints
    within their acceptance radius of the start are skipped (reached at t0). Raises
    :class:`GuidanceError` when there is no navigation item from ``first_item`` on.
    """
    lo, hi = limits.plan_speed_range
    cruise = limits.cruise_speed_m_s
    for item in items[:first_item]:
        if isinstance(item, SpeedChange):
            cruise = _cruise_after(item, limits)
    navs: list[NavTarget] = []
    speed_items: list[SpeedItem] = []
    for seq in range(first_item, len(items)):
        item = items[seq]
        if isinstance(item, SpeedChange):
            cruise = _cruise_after(item, limits)
            speed_items.append(SpeedItem(seq, len(navs)))
            continue
        navs.append(NavTarget(seq, item.kind, item.north_m, item.east_m,
                              _clip(cruise, lo, hi), item))
    if not navs:
        raise GuidanceError(f"mission has no waypoint or loiter from item {first_item} on")
    skipped: list[int] = []
    last_skipped = navs[0]
    while navs and navs[0].kind == "waypoint" and math.hypot(
            navs[0].north_m - start.north_m, navs[0].east_m - start.east_m) <= \
            cast(Waypoint, navs[0].item).acceptance_radius_m:
        skipped.append(navs[0].seq)
        last_skipped = navs.pop(0)
    final_point = None
    if not navs or navs[-1].kind == "waypoint":
        last = navs[-1] if navs else last_skipped
        final_point = NorthEast(last.north_m, last.east_m)
    final_speed = navs[-1].speed_m_s if navs else last_skipped.speed_m_s
    return Route(tuple(navs), tuple(skipped), tuple(speed_items),
                 Pose(start.north_m, start.east_m, start.yaw_rad),
                 _clip(start.speed_m_s, lo, hi), final_point, final_speed, limits)


# --------------------------------------------------------------------------- turns and caps

def turn_radius(v: float, l_in: float, l_out: float, limits: GuidanceLimits) -> float:
    """Turn radius (m) at a waypoint flown at ``v`` (m/s) between legs of ``l_in`` and
    ``l_out`` (m): ``max(R_floor, min(v^2 / a_n, max(R_floor, min(l_in, l_out) / 2)))``."""
    a_n = limits.normal_accel_m_s2
    r_floor = limits.turn_radius_floor_m
    return max(r_floor, min(v * v / a_n, max(r_floor, 0.5 * min(l_in, l_out))))


def arc_cap(radius: float, v: float, limits: GuidanceLimits) -> float:
    """Speed cap (m/s) on an arc of ``radius`` (m) at cruise ``v``:
    ``min(v, sqrt(a_n R))`` clipped into the planned speed range."""
    lo, hi = limits.plan_speed_range
    return _clip(min(v, math.sqrt(limits.normal_accel_m_s2 * radius)), lo, hi)


def loiter_speed(radius: float, v: float, limits: GuidanceLimits, what: str) -> float:
    """Speed (m/s) of a loiter circle of ``radius`` (m) at the commanded ``v``: as
    :func:`arc_cap`. Raises :class:`GuidanceError` (naming ``what``) for a circle tighter
    than the vehicle's smallest turn, or too tight for the lowest planned speed at
    ``a_n``."""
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


def _pieces(segs: list[Segment], v: float, limits: GuidanceLimits,
            nav: int | None) -> list[Piece]:
    """The approach pieces of navigation item ``nav`` (None: the end loiter) at cruise
    ``v`` (m/s): arcs capped by :func:`arc_cap`, lines at ``v`` clipped into the range."""
    lo, hi = limits.plan_speed_range
    out = []
    for k, s in enumerate(segs):
        cap = arc_cap(s.radius_m, v, limits) if isinstance(s, Arc) else _clip(v, lo, hi)
        out.append(Piece(s, cap, PieceKey("approach", nav, k)))
    return out


def _unit(dn: float, de: float) -> _Direction:
    """Direction and length of the displacement (dn, de) (m)."""
    L = math.hypot(dn, de)
    return _Direction(dn / L, de / L, L) if L > 0 else _Direction(0.0, 0.0, 0.0)


def estimated_time(segs: list[Segment], v: float, limits: GuidanceLimits) -> float:
    """Rough time (s) to fly ``segs`` at cruise ``v`` (m/s): arcs at their cap, plus the
    time lost braking for and accelerating out of each slower arc, (v - cap)^2 / (a_t v)."""
    a_t = limits.tangential_accel_m_s2
    t = 0.0
    for sg in segs:
        if isinstance(sg, Arc):
            cap = arc_cap(sg.radius_m, v, limits)
            t += sg.length_m / cap + (v - cap) ** 2 / (a_t * v)
        else:
            t += sg.length_m / v
    return t


# --------------------------------------------------------------------------- connections

class PathBuilder:
    """The Dubins connections of one plan: its limits, and a cache of the paths computed,
    reused by the re-timing passes (they rebuild the same connections)."""

    def __init__(self, limits: GuidanceLimits) -> None:
        self.limits = limits
        self._cache: dict[tuple[Pose, Pose, float, float], list[Segment]] = {}

    def dubins(self, p1: Pose, p2: Pose, r1: float, r2: float) -> list[Segment]:
        """:func:`autopilot.guidance.paths.dubins` from ``p1`` to ``p2`` with the turn
        radii ``r1``, ``r2`` (m), from the cache when it was computed before."""
        key = (p1, p2, r1, r2)
        hit = self._cache.get(key)
        if hit is None:
            hit = self._cache[key] = dubins(p1, p2, r1, r2)
        return hit

    def connect(self, p1: Pose, p2: Pose, r1: float, r2: float, v: float) -> Connection:
        """Dubins path ``p1 -> p2`` with the nominal radii (m), or with both scaled down
        (1/2, 1/4, not below R_floor) when that is estimated (:func:`estimated_time` at
        ``v``, m/s) more than 10 % faster: a tight geometry (a waypoint just beside a loiter
        exit, a short leg after a hairpin) otherwise forces a large loop at cruise radius."""
        r_floor = self.limits.turn_radius_floor_m
        best: Connection | None = None
        best_score = math.inf
        tried = set()
        for sc in RADIUS_SCALES:
            a, b = max(r_floor, r1 * sc), max(r_floor, r2 * sc)
            if (a, b) in tried:
                continue
            tried.add((a, b))
            segs = self.dubins(p1, p2, a, b)
            score = estimated_time(segs, v, self.limits) * (1.0 if sc == 1.0 else
                                                            SCALED_PENALTY)
            if best is None or score < best_score:
                best, best_score = Connection(segs, b), score
        assert best is not None
        return best

    def enter_circle(self, pose: Pose, circle: CircleSpec, r1: float, v: float
                     ) -> CircleEntry:
        """Fastest path from ``pose`` onto ``circle``, tangent in its direction: Dubins
        paths to :data:`N_LOITER_CANDIDATES` entry poses, with the start radius ``r1`` (m)
        scaled as in :meth:`connect` (and ``R / 2`` from inside the circle), scored by
        :func:`estimated_time` at ``v`` (m/s)."""
        cn, ce, R, d = circle.cn, circle.ce, circle.radius_m, circle.direction
        r_floor = self.limits.turn_radius_floor_m
        best: list[Segment] | None = None
        best_score = math.inf
        radii = [(max(r_floor, r1 * sc), sc) for sc in RADIUS_SCALES]
        if math.hypot(pose.north_m - cn, pose.east_m - ce) < R:
            # From inside, only start radii >= (R - distance)/2 reach the circle tangentially
            # in its direction; R/2 (a half turn from the centre) always does.
            radii.append((max(r_floor, 0.5 * R), 1.0))
        for a, sc in radii:
            for j in range(N_LOITER_CANDIDATES):
                phi = TWO_PI * j / N_LOITER_CANDIDATES
                cand = Pose(cn + R * math.cos(phi), ce + R * math.sin(phi),
                            phi + d * math.pi / 2)
                segs = self.dubins(pose, cand, a, R)
                if segs and isinstance(segs[-1], Arc) and segs[-1].direction == d and \
                        abs(segs[-1].radius_m - R) < 1e-9 and \
                        math.hypot(segs[-1].cn - cn, segs[-1].ce - ce) < 1e-6:
                    segs = segs[:-1]        # that arc is already the loiter
                score = estimated_time(segs, v, self.limits) * (1.0 if sc == 1.0 else
                                                                SCALED_PENALTY)
                if best is None or score < best_score - 1e-9:
                    best, best_score = segs, score
        assert best is not None
        end = best[-1].end if best else pose
        return CircleEntry(best, math.atan2(end.east_m - ce, end.north_m - cn))


# --------------------------------------------------------------------------- the path

def _on_circle(circle: CircleSpec, bearing: float) -> Pose:
    """The pose on ``circle`` at ``bearing`` (rad), moving in its direction."""
    R = circle.radius_m
    return Pose(circle.cn + R * math.cos(bearing), circle.ce + R * math.sin(bearing),
                bearing + circle.direction * math.pi / 2)


class _Draft:
    """A path being built, navigation item by navigation item: the pieces, events and
    legs so far, the pose reached, the turn radius it arrives with (m) and where the
    current straight leg starts (point, piece boundary)."""

    def __init__(self, route: Route, paths: PathBuilder) -> None:
        self.route = route
        self.limits = route.limits
        self.paths = paths
        self.pieces: list[Piece] = []
        self.events: dict[int, list[ItemEvent]] = {}
        self.legs: list[LegSpan] = []
        self.pose = route.start
        self.r_prev = 0.0
        self.leg_start = NorthEast(route.start.north_m, route.start.east_m)
        self.leg_boundary = 0

    def run_in(self, length_m: float) -> None:
        """A straight run-in of ``length_m`` along the start heading, capped at the start
        speed: the run-in only brakes (no speed-up first)."""
        lo, hi = self.limits.plan_speed_range
        start = self.route.start
        line = Line(start.north_m, start.east_m, start.yaw_rad, length_m)
        self.pieces.append(Piece(line, max(lo, min(hi, self.route.start_speed_m_s)),
                                 RUN_IN_KEY, adjustable_cap=False))
        self.pose = line.end

    def first_turn(self) -> None:
        """The turn radius the path leaves the start (or the run-in) with: that of the
        first item's speed (the final speed without one) on a leg to the first point."""
        navs, first_pt = self.route.navs, self.route.final_point
        if navs:
            first_pt = NorthEast(navs[0].north_m, navs[0].east_m)
        l_first = math.hypot(first_pt.north_m - self.pose.north_m,
                             first_pt.east_m - self.pose.east_m) \
            if first_pt is not None else math.inf
        self.r_prev = turn_radius(navs[0].speed_m_s if navs else self.route.final_speed_m_s,
                                  math.inf, max(l_first, 1e-3), self.limits)

    def _event(self, boundary: int, *events: ItemEvent) -> None:
        """Items reached or completed at piece boundary ``boundary``."""
        self.events.setdefault(boundary, []).extend(events)

    def waypoint(self, idx: int) -> None:
        """Through waypoint ``navs[idx]`` at its pass-through yaw: the bisector of the
        directions from the previous pose and to the next item (the arrival direction at
        the last; an exact reversal passes sideways, turning clockwise)."""
        limits, navs = self.limits, self.route.navs
        nav, pose = navs[idx], self.pose
        ui_n, ui_e, l_in = _unit(nav.north_m - pose.north_m, nav.east_m - pose.east_m)
        if l_in == 0.0:
            ui_n, ui_e = math.cos(pose.yaw_rad), math.sin(pose.yaw_rad)
        nxt = navs[idx + 1] if idx + 1 < len(navs) else None
        v_out = nxt.speed_m_s if nxt is not None else self.route.final_speed_m_s
        if nxt is not None:
            uo_n, uo_e, l_out = _unit(nxt.north_m - nav.north_m, nxt.east_m - nav.east_m)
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
        r_here = turn_radius(min(nav.speed_m_s, v_out), max(l_in, 1e-3), max(l_out, 1e-3),
                             limits)
        target = Pose(nav.north_m, nav.east_m, yaw)
        conn = self.paths.connect(pose, target, self.r_prev, r_here, nav.speed_m_s)
        self.pieces.extend(_pieces(conn.segments, nav.speed_m_s, limits, idx))
        b = len(self.pieces)
        self._event(b, ItemEvent(nav.seq, "arrive"), ItemEvent(nav.seq, "complete"))
        here = NorthEast(nav.north_m, nav.east_m)
        self.legs.append(LegSpan(nav.seq, self.leg_start, here, self.leg_boundary, b))
        self.leg_start, self.leg_boundary = here, b
        self.pose, self.r_prev = target, conn.end_radius_m

    def loiter(self, idx: int) -> CircleSpec | None:
        """Onto loiter ``navs[idx]`` and, unless it is unlimited, around it for its turns
        or time and off it tangentially. Returns its circle when the path ends on it (an
        unlimited loiter: the path is then on the circle; the last item: after its arc)."""
        limits, nav = self.limits, self.route.navs[idx]
        loiter = cast(Loiter, nav.item)     # kind "loiter"
        R, d = loiter.radius_m, loiter.direction
        v_l = loiter_speed(R, nav.speed_m_s, limits, f"item {nav.seq} (loiter)")
        circle = CircleSpec(nav.north_m, nav.east_m, R, d, v_l)
        entry = self.paths.enter_circle(self.pose, circle, self.r_prev, nav.speed_m_s)
        self.pieces.extend(_pieces(entry.segments, nav.speed_m_s, limits, idx))
        b = len(self.pieces)
        self._event(b, ItemEvent(nav.seq, "arrive"))
        on = _on_circle(circle, entry.bearing_rad)
        if loiter.unlimited:
            self.pose = on
            return circle
        sweep = TWO_PI * loiter.turns if loiter.turns is not None else \
            v_l * cast(float, loiter.time_s) / R     # limited: turns or time_s
        arc = arc_from(on, R, d, sweep)
        self.pieces.append(Piece(arc, v_l, PieceKey("loiter", idx), adjustable_cap=False))
        b = len(self.pieces)
        self._event(b, ItemEvent(nav.seq, "complete"))
        self.pose = arc.end
        self.leg_start, self.leg_boundary = NorthEast(self.pose.north_m, self.pose.east_m), b
        self.r_prev = R
        return circle if idx == len(self.route.navs) - 1 else None

    def end_loiter(self) -> CircleSpec:
        """Onto the end loiter about the route's final point (the end-loiter settings of
        the limits; its speed the final cruise unless they set one)."""
        limits, route = self.limits, self.route
        assert route.final_point is not None     # given whenever the last nav is a waypoint
        cn, ce = route.final_point
        R = limits.end_loiter_radius_m
        d = 1 if limits.end_loiter_clockwise else -1
        v_req = limits.end_loiter_speed_m_s if limits.end_loiter_speed_m_s is not None \
            else route.final_speed_m_s
        v_l = loiter_speed(R, v_req, limits, "end loiter")
        circle = CircleSpec(cn, ce, R, d, v_l)
        entry = self.paths.enter_circle(self.pose, circle, self.r_prev, route.final_speed_m_s)
        self.pieces.extend(_pieces(entry.segments, route.final_speed_m_s, limits, None))
        self.pose = _on_circle(circle, entry.bearing_rad)
        return circle


def build_geometry(route: Route, extension: Extension, paths: PathBuilder) -> Geometry:
    """The path of ``route``: an optional run-in (``extension.run_in_m`` > 0), every
    navigation item in order, then the final circle (an unlimited loiter item's, the last
    limited loiter's after its arc, or the end loiter about the final point), on it a
    transition arc of ``extension.transition_rad`` (if > 0) and the settle arc of
    :data:`SETTLE_SWEEP_RAD` at the loiter speed.

    Raises :class:`GuidanceError` for a loiter circle that cannot be flown
    (:func:`loiter_speed`).
    """
    draft = _Draft(route, paths)
    if extension.run_in_m > 0:
        draft.run_in(extension.run_in_m)
    draft.first_turn()
    final: CircleSpec | None = None
    final_entry = 0
    for idx, nav in enumerate(route.navs):
        if nav.kind == "waypoint":
            draft.waypoint(idx)
            continue
        final = draft.loiter(idx)
        if final is not None:
            final_entry = len(draft.pieces)
            if cast(Loiter, nav.item).unlimited:
                break
    else:
        if not route.navs or route.navs[-1].kind == "waypoint":
            final = draft.end_loiter()
            final_entry = len(draft.pieces)
    assert final is not None
    pose = draft.pose
    if extension.transition_rad > 0:
        arc = arc_from(pose, final.radius_m, final.direction, extension.transition_rad)
        draft.pieces.append(Piece(arc, final.speed_m_s, PieceKey("transition"),
                                  adjustable_cap=False))
        pose = arc.end
    settle = arc_from(pose, final.radius_m, final.direction, SETTLE_SWEEP_RAD)
    draft.pieces.append(Piece(settle, final.speed_m_s, PieceKey("settle"),
                              adjustable_cap=False))
    return Geometry(draft.pieces, draft.events, draft.legs, final, final_entry,
                    len(draft.pieces) - 1, route.start)


def describe(geom: Geometry, piece: int, t: float) -> str:
    """Where piece ``piece`` of ``geom`` is, in words, at time ``t`` (s): "the run-in",
    "the end loiter" (and the path onto it) or "the path to navigation item k"."""
    key = geom.pieces[piece].key
    where = "the run-in" if key.part == "runin" else (
        "the end loiter" if key.nav is None else f"the path to navigation item {key.nav}")
    return f"{where} at t = {t:.2f} s"


__all__ = ["RUN_IN_KEY", "CircleEntry", "CircleSpec", "Connection", "Extension", "Geometry",
           "ItemEvent", "LegSpan", "NavTarget", "NorthEast", "PathBuilder", "Piece",
           "PieceKey", "Route", "SpeedItem", "arc_cap", "build_geometry", "describe",
           "estimated_time", "loiter_speed", "make_route", "turn_radius"]
