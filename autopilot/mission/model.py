"""Mission model: waypoints, speed changes and loiters as validated frozen dataclasses.

A :class:`Mission` is a tuple of items numbered from 0, exactly as the MAVLink mission
protocol numbers them (``seq``): item ``k`` here is MISSION_ITEM_INT ``seq = k``, and
MISSION_ITEM_REACHED / MISSION_CURRENT refer to the same number. Positions are metres in
the local NED frame (x north, y east) of the vehicle; latitude/longitude inputs are
converted about the mission origin when the mission is loaded (:mod:`autopilot.geo`).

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
        Circle radius (m), > 0. MAVLink param3 is the signed radius (> 0 clockwise).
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
        object.__setattr__(self, "radius_m", _positive(self, "radius_m", self.RESULTS))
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
        An item of unknown type; two consecutive waypoints at the same position (closer
        than 1 mm); an item after an unlimited loiter (it would never be flown).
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
