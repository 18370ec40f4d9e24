"""Missions to and from MAVLink mission items (:class:`~autopilot.mission.item.MissionItemInt`),
without pymavlink.

Supported commands and how their parameters map (common.xml, mavlink.io mission protocol):

=========================  =============================================================
MAV_CMD_NAV_WAYPOINT       param2 acceptance radius (m; 0 or NaN: the default 2 m);
                           param1 hold time and param4 yaw are ignored (a forward-moving
                           vehicle passes through); param3 must be 0 or NaN (pass through:
                           orbit-by waypoints are not supported)
MAV_CMD_DO_CHANGE_SPEED    param2 speed (m/s), -2 = back to the default cruise speed;
                           param1 (speed type) and param3 (throttle) are ignored
MAV_CMD_NAV_LOITER_TURNS   param1 turns (> 0), param3 signed radius (> 0 clockwise;
                           0 or NaN: the default 20 m clockwise)
MAV_CMD_NAV_LOITER_TIME    param1 seconds (> 0), param3 as above
MAV_CMD_NAV_LOITER_UNLIM   param3 as above
=========================  =============================================================

Frames of the position items: ``MAV_FRAME_LOCAL_NED`` carries x = north and y = east in
metres * 1e4 and z = depth (m, down); the global frames (``MAV_FRAME_GLOBAL_INT``,
``MAV_FRAME_GLOBAL_RELATIVE_ALT_INT`` and their deprecated non-INT twins, whose
MISSION_ITEM_INT x, y are also degE7) carry latitude and longitude in degrees * 1e7 and
z = altitude (m, up, i.e. -depth); they are converted about the mission origin with the
flat-earth approximation of :mod:`autopilot.geo`.

Every refusal is a :class:`~autopilot.mission.model.MissionError` with the item's ``seq``,
the MAVLink field ('param2', 'x', 'frame', 'command' ...), what was expected and the
MAV_MISSION_RESULT to acknowledge with. Positions farther than the range limit
(:data:`~autopilot.mission.model.MAX_RANGE_M`, 10 km) from the origin are refused in every
frame (field 'x, y', MAV_MISSION_INVALID_PARAM5_X), loiter radii outside 2..500 m too
('param3').
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

from autopilot import geo
from autopilot.mission import constants as mc
from autopilot.mission.item import INT32_MAX, MissionItemInt
from autopilot.mission.model import (
    DEFAULT_ACCEPTANCE_RADIUS_M,
    DEFAULT_LOITER_RADIUS_M,
    LOITER_RADIUS_MAX_M,
    LOITER_RADIUS_MIN_M,
    MAX_RANGE_M,
    GeoOrigin,
    Loiter,
    Mission,
    MissionError,
    MissionItem,
    SpeedChange,
    Waypoint,
    check_speeds,
    validated,
)
from autopilot.model.vehicle import VehicleParams

LOCAL_SCALE = 1e4      # MAV_FRAME_LOCAL_NED in MISSION_ITEM_INT: metres * 1e4
DEG_E7 = 1e7


# --------------------------------------------------------------------------- items -> mission

def _nan_or(value: float, default: float) -> float:
    return default if math.isnan(value) else value


def _position(item: MissionItemInt, origin: GeoOrigin | None, name: str
              ) -> tuple[float, float, float]:
    """(north, east, depth) of a positional item in its frame."""
    if item.frame == mc.MAV_FRAME_LOCAL_NED:
        north, east = item.x / LOCAL_SCALE, item.y / LOCAL_SCALE
        depth = item.z
    elif item.frame in mc.FLOWN_GLOBAL_FRAMES:
        if origin is None:
            raise MissionError("frame", "MAV_FRAME_LOCAL_NED, or a mission origin to convert "
                               f"{mc.frame_name(item.frame)} about", mc.frame_name(item.frame),
                               index=item.seq, kind=name,
                               result=mc.MAV_MISSION_UNSUPPORTED_FRAME)
        lat, lon = item.x / DEG_E7, item.y / DEG_E7
        if not -90.0 <= lat <= 90.0:
            raise MissionError("x", "a latitude in degE7 within +-90 deg", item.x,
                               index=item.seq, kind=name, result=mc.MAV_MISSION_INVALID_PARAM5_X)
        if not -180.0 <= lon <= 180.0:
            raise MissionError("y", "a longitude in degE7 within +-180 deg", item.y,
                               index=item.seq, kind=name, result=mc.MAV_MISSION_INVALID_PARAM6_Y)
        north, east = geo.latlon_to_ned(lat, lon, origin.lat_deg, origin.lon_deg)
        depth = -item.z
        distance = math.hypot(north, east)
        if distance > MAX_RANGE_M:
            # the mission model's range limit, said here in the item's own units (degE7)
            raise MissionError(
                "x, y", f"a position within the range limit of {MAX_RANGE_M / 1000:g} km of "
                f"the mission origin ({distance / 1000:.4g} km away)", (item.x, item.y),
                index=item.seq, kind=name, result=mc.MAV_MISSION_INVALID_PARAM5_X)
    else:
        raise MissionError(
            "frame", "MAV_FRAME_LOCAL_NED, MAV_FRAME_GLOBAL(_INT) or "
            "MAV_FRAME_GLOBAL_RELATIVE_ALT(_INT)", mc.frame_name(item.frame),
            index=item.seq, kind=name, result=mc.MAV_MISSION_UNSUPPORTED_FRAME)
    if not math.isfinite(depth):
        raise MissionError("z", "a finite depth/altitude", item.z, index=item.seq, kind=name,
                           result=mc.MAV_MISSION_INVALID_PARAM7)
    return north, east, depth


def _loiter_radius(item: MissionItemInt, name: str) -> tuple[float, bool]:
    """(radius, clockwise) from a loiter's signed param3 (0/NaN: default, clockwise)."""
    r = item.param3
    if math.isnan(r) or r == 0.0:
        return DEFAULT_LOITER_RADIUS_M, True
    if not (math.isfinite(r) and LOITER_RADIUS_MIN_M <= abs(r) <= LOITER_RADIUS_MAX_M):
        raise MissionError("param3", f"a signed radius of {LOITER_RADIUS_MIN_M:g}.."
                           f"{LOITER_RADIUS_MAX_M:g} m (> 0 clockwise; 0: the default "
                           f"{DEFAULT_LOITER_RADIUS_M:g} m)", r,
                           index=item.seq, kind=name, result=mc.MAV_MISSION_INVALID_PARAM3)
    return abs(r), r > 0


def item_to_mission_item(item: MissionItemInt, origin: GeoOrigin | None) -> MissionItem:
    """One MAVLink item as a mission item (no check of its ``seq`` or the vehicle).

    Raises
    ------
    MissionError
        Unsupported command (named), frame, or an invalid parameter.
    """
    name = mc.command_name(item.command)
    if item.command not in mc.SUPPORTED_COMMANDS:
        raise MissionError("command", "one of " + ", ".join(mc.SUPPORTED_COMMANDS.values()),
                           f"{name} ({item.command})" if not name.startswith("MAV_CMD ")
                           else name, index=item.seq, kind=name,
                           result=mc.MAV_MISSION_UNSUPPORTED)
    if item.mission_type != mc.MAV_MISSION_TYPE_MISSION:
        raise MissionError("mission_type", "MAV_MISSION_TYPE_MISSION (0)", item.mission_type,
                           index=item.seq, kind=name, result=mc.MAV_MISSION_UNSUPPORTED)
    if item.autocontinue != 1:
        # Pausing after an item is not supported: a forward-moving vehicle cannot stop.
        raise MissionError("autocontinue", "1 (continue to the next item)", item.autocontinue,
                           index=item.seq, kind=name, result=mc.MAV_MISSION_INVALID)
    if item.command == mc.MAV_CMD_DO_CHANGE_SPEED:
        speed = item.param2
        if speed == mc.SPEED_DEFAULT:
            return SpeedChange(None)
        if not math.isfinite(speed) or speed <= 0:
            raise MissionError("param2", "a speed > 0 in m/s, or -2 (default speed); -1 "
                               "(no change) is not supported", speed, index=item.seq,
                               kind=name, result=mc.MAV_MISSION_INVALID_PARAM2)
        return validated(item.seq, name, lambda: SpeedChange(speed))
    north, east, depth = _position(item, origin, name)
    if item.command == mc.MAV_CMD_NAV_WAYPOINT:
        radius = _nan_or(item.param2, 0.0)
        if radius == 0.0:
            radius = DEFAULT_ACCEPTANCE_RADIUS_M
        if not (math.isfinite(radius) and radius > 0):
            raise MissionError("param2", "an acceptance radius > 0 in m (0: default "
                               f"{DEFAULT_ACCEPTANCE_RADIUS_M:g} m)", item.param2,
                               index=item.seq, kind=name, result=mc.MAV_MISSION_INVALID_PARAM2)
        if _nan_or(item.param3, 0.0) != 0.0:
            raise MissionError("param3", "0 (pass through the waypoint; orbit-by waypoints "
                               "are not supported)", item.param3, index=item.seq, kind=name,
                               result=mc.MAV_MISSION_INVALID_PARAM3)
        return validated(item.seq, name, lambda: Waypoint(north, east, radius, depth))
    radius, clockwise = _loiter_radius(item, name)
    turns = time_s = None
    if item.command == mc.MAV_CMD_NAV_LOITER_TURNS:
        turns = item.param1
        if not (math.isfinite(turns) and turns > 0):
            raise MissionError("param1", "a number of turns > 0", turns, index=item.seq,
                               kind=name, result=mc.MAV_MISSION_INVALID_PARAM1)
    elif item.command == mc.MAV_CMD_NAV_LOITER_TIME:
        time_s = item.param1
        if not (math.isfinite(time_s) and time_s > 0):
            raise MissionError("param1", "a loiter time > 0 in s", time_s, index=item.seq,
                               kind=name, result=mc.MAV_MISSION_INVALID_PARAM1)
    return validated(item.seq, name, lambda: Loiter(north, east, radius, clockwise, turns,
                                                    time_s, depth))


def mission_from_items(items: Iterable[MissionItemInt], origin: GeoOrigin | None,
                       vehicle: VehicleParams | None, name: str = "") -> Mission:
    """A :class:`Mission` from MAVLink items numbered 0, 1, 2 ... (mavlink.io / PX4 style:
    every item is a mission item; there is no 'home' item 0).

    Parameters
    ----------
    items : iterable of MissionItemInt
        In ``seq`` order.
    origin : GeoOrigin or None
        Origin for global frames; None accepts only MAV_FRAME_LOCAL_NED positions.
    vehicle : VehicleParams or None
        Speed changes are checked against its ``speed_min_m_s`` .. ``speed_max_m_s``.

    Raises
    ------
    MissionError
        With ``index`` = the item's seq and the MAV_MISSION_RESULT to acknowledge with
        (INVALID_SEQUENCE when ``seq`` is not the item's position).
    """
    out: list[MissionItem] = []
    for i, item in enumerate(items):
        if item.seq != i:
            raise MissionError("seq", f"{i} (items numbered 0, 1, 2 ... without gaps)",
                               item.seq, index=i, kind=mc.command_name(item.command),
                               result=mc.MAV_MISSION_INVALID_SEQUENCE)
        out.append(item_to_mission_item(item, origin))
    mission = _with_kinds(lambda: Mission(tuple(out), name=name, origin=origin), out)
    if vehicle is not None:
        try:
            check_speeds(mission, vehicle.speed_min_m_s, vehicle.speed_max_m_s)
        except MissionError as exc:
            raise MissionError("param2", exc.expected, exc.got, index=exc.index,
                               kind=mc.command_name(mc.MAV_CMD_DO_CHANGE_SPEED),
                               result=exc.result) from None
    return mission


def _with_kinds(build, items: Sequence[MissionItem]) -> Mission:
    """Build the mission; name MAVLink fields and commands in its errors."""
    try:
        return build()
    except MissionError as exc:
        item = items[exc.index] if exc.index is not None else None
        field = {"north_m, east_m": "x, y", "command": "command"}.get(exc.field, exc.field)
        kind = _command_of(item) if item is not None else exc.kind
        got = exc.got
        raise MissionError(field, exc.expected, got, index=exc.index, kind=kind,
                           result=exc.result) from None


def _command_of(item: MissionItem) -> str:
    if isinstance(item, Waypoint):
        return mc.command_name(mc.MAV_CMD_NAV_WAYPOINT)
    if isinstance(item, SpeedChange):
        return mc.command_name(mc.MAV_CMD_DO_CHANGE_SPEED)
    return mc.command_name(_loiter_command(item))


def _loiter_command(item: Loiter) -> int:
    if item.turns is not None:
        return mc.MAV_CMD_NAV_LOITER_TURNS
    if item.time_s is not None:
        return mc.MAV_CMD_NAV_LOITER_TIME
    return mc.MAV_CMD_NAV_LOITER_UNLIM


# --------------------------------------------------------------------------- mission -> items

def _encode_xy(seq: int, kind: str, north: float, east: float, origin: GeoOrigin | None,
               frame: int) -> tuple[int, int]:
    if frame == mc.MAV_FRAME_LOCAL_NED:
        x, y = round(north * LOCAL_SCALE), round(east * LOCAL_SCALE)
        limit = INT32_MAX / LOCAL_SCALE
        if abs(x) > INT32_MAX or abs(y) > INT32_MAX:
            raise MissionError("north_m, east_m", f"|north|, |east| <= {limit:.0f} m "
                               "(int32 metres * 1e4 in MAV_FRAME_LOCAL_NED)", (north, east),
                               index=seq, kind=kind, result=mc.MAV_MISSION_INVALID_PARAM5_X)
        return x, y
    assert origin is not None
    lat, lon = geo.ned_to_latlon(north, east, origin.lat_deg, origin.lon_deg)
    return round(lat * DEG_E7), round(lon * DEG_E7)


def mission_to_items(mission: Mission, origin: GeoOrigin | None = None,
                     frame: int | None = None) -> list[MissionItemInt]:
    """MAVLink items for ``mission`` (for upload and for answering a mission download).

    Parameters
    ----------
    origin : GeoOrigin or None
        None: positions in MAV_FRAME_LOCAL_NED (x, y = metres * 1e4, z = depth).
        Given: positions as latitude/longitude degE7 about it, z = -depth.
    frame : int, optional
        The global frame to use with an origin (default
        MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, what QGroundControl writes).

    Speed changes use MAV_FRAME_MISSION with param1 = 1 (ground speed); ``current`` is 1
    for item 0.
    """
    if origin is None:
        pos_frame = mc.MAV_FRAME_LOCAL_NED
        if frame not in (None, mc.MAV_FRAME_LOCAL_NED):
            raise MissionError("frame", "MAV_FRAME_LOCAL_NED without an origin",
                               mc.frame_name(frame), result=mc.MAV_MISSION_UNSUPPORTED_FRAME)
    else:
        pos_frame = mc.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT if frame is None else frame
        if pos_frame not in mc.FLOWN_GLOBAL_FRAMES:
            raise MissionError("frame", "a global frame with an origin", mc.frame_name(pos_frame),
                               result=mc.MAV_MISSION_UNSUPPORTED_FRAME)
    z_sign = 1.0 if pos_frame == mc.MAV_FRAME_LOCAL_NED else -1.0
    out: list[MissionItemInt] = []
    for seq, item in enumerate(mission.items):
        current = 1 if seq == 0 else 0
        if isinstance(item, SpeedChange):
            speed = mc.SPEED_DEFAULT if item.speed_m_s is None else item.speed_m_s
            out.append(MissionItemInt(seq, mc.MAV_FRAME_MISSION, mc.MAV_CMD_DO_CHANGE_SPEED,
                                      current, 1, float(mc.SPEED_TYPE_GROUNDSPEED), speed,
                                      -1.0, 0.0, 0, 0, 0.0))
            continue
        x, y = _encode_xy(seq, item.kind, item.north_m, item.east_m, origin, pos_frame)
        z = z_sign * item.depth_m
        if isinstance(item, Waypoint):
            out.append(MissionItemInt(seq, pos_frame, mc.MAV_CMD_NAV_WAYPOINT, current, 1,
                                      0.0, item.acceptance_radius_m, 0.0, math.nan, x, y, z))
        else:
            command = _loiter_command(item)
            p1 = item.turns if item.turns is not None else (
                item.time_s if item.time_s is not None else 0.0)
            radius = item.radius_m if item.clockwise else -item.radius_m
            out.append(MissionItemInt(seq, pos_frame, command, current, 1, p1, 0.0, radius,
                                      math.nan if command == mc.MAV_CMD_NAV_LOITER_UNLIM
                                      else 0.0, x, y, z))
    return out


__all__ = ["MissionItemInt", "item_to_mission_item", "mission_from_items", "mission_to_items"]
