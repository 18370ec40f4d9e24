"""Mission model: waypoints, speed changes and loiters as validated frozen dataclasses.

A :class:`Mission` is a tuple of items numbered from 0, exactly as the MAVLink mission
protocol numbers them (``seq``): item ``k`` here is MISSION_ITEM_INT ``seq = k``, and
MISSION_ITEM_REACHED / MISSION_CURRENT refer to the same number. Positions are metres in
the local NED frame (x north, y east) of the vehicle; latitude/longitude inputs are
converted about the mission origin when the mission is loaded (:mod:`autopilot.geo`).

Every position is within the range limit :data:`MAX_RANGE_M` (10 km) of the origin, every
loiter radius within 2..500 m (see the constants for why).

Every error is a :class:`MissionError` naming the item number, the field, what was expected
and what came, and carrying the MAV_MISSION_RESULT code the mission protocol should put in
its MISSION_ACK (``INVALID_PARAM2`` for a bad acceptance radius, ``UNSUPPORTED`` for an
unsupported command, ...).

The model is pure: no I/O, no clocks, no pymavlink.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, ClassVar

from autopilot.mission import constants as mc
from autopilot.validation import ParameterError

# Default acceptance radius of a waypoint (m). About the vehicle's length (REMUS 100: 1.6 m)
# plus the position error a sliding-mode law leaves while it settles; four times the 0.5 m
# largest tracking error the closed-loop acceptance allows.
DEFAULT_ACCEPTANCE_RADIUS_M = 2.0
# Default loiter radius (m) where a file or a MAVLink item (radius 0) leaves it open:
# the end-loiter default of the guidance (see autopilot.guidance.limits).
DEFAULT_LOITER_RADIUS_M = 20.0
# Two consecutive waypoints closer than this (m) are "identical".
IDENTICAL_WAYPOINT_TOL_M = 1e-3
# Range limit of every target (m from the origin of the local frame): mission items in any
# frame, the GUIDED go-to target and DO_REPOSITION (the guidance checks the last two with
# autopilot.guidance.bounds.check_target). Why 10 km: a REMUS 100 covers about 120 km on a
# charge (22 h at about 1.5 m/s), so an area of 10 km radius leaves the transit out and back
# (20 km) a sixth of it; the flat-earth conversion of latitude/longitude (autopilot.geo)
# misplaces a point at 10 km by at most 16 m at 45 deg latitude (1.6 km at 100 km); and the
# planner's budget is sized from it: the longest go-to inside the area, 20 km from edge to
# edge, at the lowest cruise speed (0.5 m/s) takes 40 000 s, within the 12 h and 25 000
# knots of one plan (autopilot.guidance.bounds).
MAX_RANGE_M = 10_000.0
# Loiter radius range (m), for loiter items and the end loiter of the guidance. 2 m is the
# default loiter acceptance band (|distance to the centre - radius| <= 2 m counts as on
# the circle, autopilot.mission.progress): a smaller circle would be reached at its
# centre; it is also about the REMUS 100's length (1.6 m). 500 m covers every circle the
# guidance itself needs (the fastest planned speed 2.45 m/s at the smallest acceleration
# limit, 0.7 x 0.02 m/s^2, turns on 429 m); a lap of it is 3.1 km (35 min at 1.5 m/s):
# larger patterns are surveys, flown as waypoints.
LOITER_RADIUS_MIN_M = 2.0
LOITER_RADIUS_MAX_M = 500.0

_MISSING = object()


class MissionError(ParameterError):
    """A mission item is invalid or unsupported.

    Attributes
    ----------
    index : int or None
        0-based item number (MAVLink ``seq``); None for errors of the mission as a whole.
    kind : str
        The item type ('waypoint', 'loiter', 'speed') or MAVLink command name.
    field : str
        The offending field ('acceptance_radius_m', 'param2', 'command', ...).
    expected : str
        What would have been accepted.
    got : object
        What came (absent for errors without a single offending value).
    result : int
        MAV_MISSION_RESULT code for MISSION_ACK (``autopilot.mission.constants``).
    source : str
        File or origin of the mission ('' when unknown).
    """

    def __init__(self, field: str, expected: str, got: Any = _MISSING, *,
                 index: int | None = None, kind: str = "",
                 result: int = mc.MAV_MISSION_INVALID, source: str = "") -> None:
        self.index = index
        self.kind = kind
        self.field = field
        self.expected = expected
        self.got = None if got is _MISSING else got
        self._has_got = got is not _MISSING
        self.result = result
        self.source = source
        super().__init__(self._message())

    def _message(self) -> str:
        where = ""
        if self.index is not None:
            where = f"item {self.index}" + (f" ({self.kind})" if self.kind else "") + ": "
        what = f"field '{self.field}': expected {self.expected}"
        if self._has_got:
            what += f", got {self.got!r}"
        prefix = f"{self.source}: " if self.source else ""
        return prefix + where + what

    def located(self, index: int | None = None, kind: str | None = None,
                source: str | None = None) -> MissionError:
        """A copy with the item number, kind or source filled in (existing ones kept)."""
        got = self.got if self._has_got else _MISSING
        return MissionError(
            self.field, self.expected, got,
            index=self.index if self.index is not None else index,
            kind=self.kind or (kind or ""),
            result=self.result,
            source=self.source or (source or ""))


def _finite(obj: Any, name: str, results: Mapping[str, int]) -> float:
    value = getattr(obj, name)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise MissionError(name, "a number", value,
                           result=results.get(name, mc.MAV_MISSION_INVALID))
    if not math.isfinite(value):
        raise MissionError(name, "a finite number", value,
                           result=results.get(name, mc.MAV_MISSION_INVALID))
    return float(value)


def _positive(obj: Any, name: str, results: Mapping[str, int]) -> float:
    value = _finite(obj, name, results)
    if value <= 0:
        raise MissionError(name, "a value > 0", value,
                           result=results.get(name, mc.MAV_MISSION_INVALID))
    return value


@dataclass(frozen=True)
class Waypoint:
    """Pass through a point (MAV_CMD_NAV_WAYPOINT).

    Parameters
    ----------
    north_m, east_m : float
        Position in the local NED frame (m); MAVLink x (param5) and y (param6).
    acceptance_radius_m : float
        The waypoint counts as reached when the vehicle comes within this distance (m);
        > 0. MAVLink param2.
    depth_m : float
        Depth (m, down); carried through MAVLink z (param7), not used by the
        horizontal-plane guidance.
    """

    north_m: float
    east_m: float
    acceptance_radius_m: float = DEFAULT_ACCEPTANCE_RADIUS_M
    depth_m: float = 0.0
    kind: ClassVar[str] = "waypoint"
    # MAV_MISSION_RESULT of an error in each field.
    RESULTS: ClassVar[Mapping[str, int]] = MappingProxyType({
        "north_m": mc.MAV_MISSION_INVALID_PARAM5_X,
        "east_m": mc.MAV_MISSION_INVALID_PARAM6_Y,
        "depth_m": mc.MAV_MISSION_INVALID_PARAM7,
        "acceptance_radius_m": mc.MAV_MISSION_INVALID_PARAM2,
    })

    def __post_init__(self) -> None:
        for name in ("north_m", "east_m", "depth_m"):
            object.__setattr__(self, name, _finite(self, name, self.RESULTS))
        object.__setattr__(self, "acceptance_radius_m",
                           _positive(self, "acceptance_radius_m", self.RESULTS))

    @property
    def position(self) -> tuple[float, float]:
        return (self.north_m, self.east_m)


@dataclass(frozen=True)
class SpeedChange:
    """Change the cruise speed from here on (MAV_CMD_DO_CHANGE_SPEED).

    Parameters
    ----------
    speed_m_s : float or None
        New cruise speed (m/s, > 0; the vehicle's range is checked by
        :func:`check_speeds`). None returns to the default cruise speed of the guidance
        (MAVLink param2 = -2).
    """

    speed_m_s: float | None
    kind: ClassVar[str] = "speed"
    RESULTS: ClassVar[Mapping[str, int]] = MappingProxyType(
        {"speed_m_s": mc.MAV_MISSION_INVALID_PARAM2})

    def __post_init__(self) -> None:
        if self.speed_m_s is not None:
            object.__setattr__(self, "speed_m_s", _positive(self, "speed_m_s", self.RESULTS))


@dataclass(frozen=True)
class Loiter:
    """Circle about a centre (MAV_CMD_NAV_LOITER_TURNS / _TIME / _UNLIM).

    Parameters
    ----------
    north_m, east_m : float
        Centre in the local NED frame (m).
    radius_m : float
        Circle radius (m), within :data:`LOITER_RADIUS_MIN_M` ..
        :data:`LOITER_RADIUS_MAX_M` (2..500 m). MAVLink param3 is the signed radius
        (> 0 clockwise).
    clockwise : bool
        Direction seen from above with north up: clockwise is north -> east -> south
        (yaw increasing).
    turns : float or None
        Complete after this many turns (> 0); MAV_CMD_NAV_LOITER_TURNS param1.
    time_s : float or None
        Complete after this many seconds on the circle (> 0); MAV_CMD_NAV_LOITER_TIME.
        Neither ``turns`` nor ``time_s``: unlimited (MAV_CMD_NAV_LOITER_UNLIM), the last
        item of a mission.
    depth_m : float
        Depth (m), carried through MAVLink z.
    """

    north_m: float
    east_m: float
    radius_m: float = DEFAULT_LOITER_RADIUS_M
    clockwise: bool = True
    turns: float | None = None
    time_s: float | None = None
    depth_m: float = 0.0
    kind: ClassVar[str] = "loiter"
    RESULTS: ClassVar[Mapping[str, int]] = MappingProxyType({
        "north_m": mc.MAV_MISSION_INVALID_PARAM5_X,
        "east_m": mc.MAV_MISSION_INVALID_PARAM6_Y,
        "depth_m": mc.MAV_MISSION_INVALID_PARAM7,
        "radius_m": mc.MAV_MISSION_INVALID_PARAM3,
        "turns": mc.MAV_MISSION_INVALID_PARAM1,
        "time_s": mc.MAV_MISSION_INVALID_PARAM1,
    })

    def __post_init__(self) -> None:
        for name in ("north_m", "east_m", "depth_m"):
            object.__setattr__(self, name, _finite(self, name, self.RESULTS))
        radius = _positive(self, "radius_m", self.RESULTS)
        if not LOITER_RADIUS_MIN_M <= radius <= LOITER_RADIUS_MAX_M:
            raise MissionError("radius_m", f"a radius of {LOITER_RADIUS_MIN_M:g}.."
                               f"{LOITER_RADIUS_MAX_M:g} m", radius,
                               result=mc.MAV_MISSION_INVALID_PARAM3)
        object.__setattr__(self, "radius_m", radius)
        if not isinstance(self.clockwise, bool):
            raise MissionError("clockwise", "true or false", self.clockwise,
                               result=mc.MAV_MISSION_INVALID_PARAM3)
        if self.turns is not None and self.time_s is not None:
            raise MissionError("turns", "either turns or time_s, not both", self.turns,
                               result=mc.MAV_MISSION_INVALID_PARAM1)
        for name in ("turns", "time_s"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, _positive(self, name, self.RESULTS))

    @property
    def position(self) -> tuple[float, float]:
        return (self.north_m, self.east_m)

    @property
    def unlimited(self) -> bool:
        """True for an unlimited loiter (no turns, no time)."""
        return self.turns is None and self.time_s is None

    @property
    def direction(self) -> int:
        """+1 clockwise (yaw increasing), -1 counter-clockwise."""
        return 1 if self.clockwise else -1


MissionItem = Waypoint | SpeedChange | Loiter
ITEM_TYPES = (Waypoint, SpeedChange, Loiter)
NAV_TYPES = (Waypoint, Loiter)


def _check_range(item: Waypoint | Loiter, index: int) -> None:
    """Refuse a position farther than :data:`MAX_RANGE_M` from the origin."""
    distance = math.hypot(item.north_m, item.east_m)
    if distance > MAX_RANGE_M:
        raise MissionError(
            "north_m, east_m", f"a position within the range limit of {MAX_RANGE_M / 1000:g} "
            f"km of the origin ({distance / 1000:.4g} km away)", (item.north_m, item.east_m),
            index=index, kind=item.kind, result=mc.MAV_MISSION_INVALID_PARAM5_X)


@dataclass(frozen=True)
class GeoOrigin:
    """Geodetic origin of the local NED frame (degrees; WGS-84 latitude, longitude)."""

    lat_deg: float
    lon_deg: float

    def __post_init__(self) -> None:
        for name, limit in (("lat_deg", 89.0), ("lon_deg", 180.0)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value) or abs(value) > limit:
                # |lat| <= 89 deg: the flat-earth conversion divides by cos(lat).
                raise MissionError(name, f"a finite angle within +-{limit:g} deg", value)
            object.__setattr__(self, name, float(value))


@dataclass(frozen=True)
class StartPose:
    """Where the vehicle starts in an offline run: position (m), yaw (rad), surge (m/s)."""

    north_m: float = 0.0
    east_m: float = 0.0
    yaw_rad: float = 0.0
    speed_m_s: float = 0.0

    def __post_init__(self) -> None:
        for name in ("north_m", "east_m", "yaw_rad", "speed_m_s"):
            object.__setattr__(self, name, _finite(self, name, {}))
        if self.speed_m_s < 0:
            raise MissionError("speed_m_s", "a forward speed >= 0", self.speed_m_s)


@dataclass(frozen=True)
class Mission:
    """An ordered tuple of mission items, numbered from 0 like MAVLink ``seq``.

    Parameters
    ----------
    items : tuple of Waypoint, SpeedChange, Loiter
    name, description : str
    origin : GeoOrigin or None
        Origin of the local frame, needed to convert latitude/longitude (files, MAVLink
        global frames) and to send the mission in a global frame.
    start : StartPose or None
        Initial state for offline runs (``auv-experiment --mission``); None: at rest at
        the origin heading north. Not part of a MAVLink mission.

    Raises
    ------
    MissionError
        An item of unknown type; a waypoint or loiter farther than :data:`MAX_RANGE_M`
        from the origin; two consecutive waypoints at the same position (closer than
        1 mm); an item after an unlimited loiter (it would never be flown).
    """

    items: tuple[MissionItem, ...]
    name: str = ""
    description: str = ""
    origin: GeoOrigin | None = None
    start: StartPose | None = None
    nav_indices: tuple[int, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.items, tuple):
            object.__setattr__(self, "items", tuple(self.items))
        prev: tuple[int, MissionItem] | None = None
        unlimited_at: int | None = None
        for i, item in enumerate(self.items):
            if not isinstance(item, ITEM_TYPES):
                raise MissionError("type", "one of waypoint, speed, loiter",
                                   type(item).__name__, index=i)
            if unlimited_at is not None:
                raise MissionError(
                    "command", "no item after an unlimited loiter (it never completes)",
                    item.kind, index=i, kind=item.kind)
            if isinstance(item, Loiter) and item.unlimited:
                unlimited_at = i
            if isinstance(item, NAV_TYPES):
                _check_range(item, i)
            if isinstance(item, Waypoint) and prev is not None \
                    and isinstance(prev[1], Waypoint):
                d = math.hypot(item.north_m - prev[1].north_m, item.east_m - prev[1].east_m)
                if d < IDENTICAL_WAYPOINT_TOL_M:
                    raise MissionError(
                        "north_m, east_m",
                        "a position different from the previous waypoint's "
                        f"(distance >= {IDENTICAL_WAYPOINT_TOL_M:g} m)",
                        (item.north_m, item.east_m), index=i, kind=item.kind,
                        result=mc.MAV_MISSION_INVALID_PARAM5_X)
            if isinstance(item, NAV_TYPES):
                prev = (i, item)
        object.__setattr__(self, "nav_indices", tuple(
            i for i, item in enumerate(self.items) if isinstance(item, NAV_TYPES)))

    def __len__(self) -> int:
        return len(self.items)

    @property
    def waypoints(self) -> tuple[tuple[int, Waypoint], ...]:
        """(seq, waypoint) of every waypoint."""
        return tuple((i, it) for i, it in enumerate(self.items) if isinstance(it, Waypoint))


def check_speeds(mission: Mission, speed_min_m_s: float, speed_max_m_s: float) -> None:
    """Check every speed change against the vehicle's range [speed_min, speed_max] (m/s).

    Raises
    ------
    MissionError
        Naming the item, field ``speed_m_s`` and the range (result INVALID_PARAM2).
    """
    for i, item in enumerate(mission.items):
        if isinstance(item, SpeedChange) and item.speed_m_s is not None:
            if not speed_min_m_s <= item.speed_m_s <= speed_max_m_s:
                raise MissionError(
                    "speed_m_s",
                    f"a speed within the vehicle's range [{speed_min_m_s:g}, "
                    f"{speed_max_m_s:g}] m/s", item.speed_m_s, index=i, kind=item.kind,
                    result=mc.MAV_MISSION_INVALID_PARAM2)


def validated(index: int, kind: str, build):
    """Call ``build()`` and attach ``index`` and ``kind`` to a MissionError it raises."""
    try:
        return build()
    except MissionError as exc:
        raise exc.located(index=index, kind=kind) from None


__all__ = [
    "DEFAULT_ACCEPTANCE_RADIUS_M",
    "DEFAULT_LOITER_RADIUS_M",
    "LOITER_RADIUS_MAX_M",
    "LOITER_RADIUS_MIN_M",
    "MAX_RANGE_M",
    "GeoOrigin",
    "Loiter",
    "Mission",
    "MissionError",
    "MissionItem",
    "SpeedChange",
    "StartPose",
    "Waypoint",
    "check_speeds",
]
