"""Mission YAML files (the format is documented in ``missions/README.md``).

A file is a mapping::

    name: square                       # optional
    description: ...                   # optional
    origin: {lat_deg: 41.52, lon_deg: -70.67}   # optional; needed for lat/lon positions
    start: {north_m: 0, east_m: 0, heading_deg: 0, speed_m_s: 0}   # optional
    acceptance_radius_m: 2.0           # optional default of the waypoints
    items:
      - waypoint: {north_m: 60, east_m: 0}
      - waypoint: {lat_deg: 41.5206, lon_deg: -70.6712, acceptance_radius_m: 3,
                   speed_m_s: 1.0}
      - speed: {speed_m_s: 1.2}          # or speed_m_s: default
      - loiter: {north_m: 0, east_m: 0, radius_m: 20, direction: clockwise, turns: 2}

A waypoint's ``speed_m_s`` is shorthand for a speed item just before it, so the loaded
mission has one item more than the file there: mission items are numbered like MAVLink
``seq`` (what MISSION_ITEM_REACHED reports), errors name the file's entry number.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from autopilot import geo
from autopilot.mission import constants as mc
from autopilot.mission.model import (
    DEFAULT_ACCEPTANCE_RADIUS_M,
    DEFAULT_LOITER_RADIUS_M,
    MAX_RANGE_M,
    GeoOrigin,
    Loiter,
    Mission,
    MissionError,
    MissionItem,
    SpeedChange,
    StartPose,
    Waypoint,
    check_speeds,
)
from autopilot.model.vehicle import VehicleParams
from autopilot.validation import ParameterError, load_yaml_mapping

TOP_KEYS = ("name", "description", "origin", "start", "acceptance_radius_m", "items")
ITEM_KEYS = {
    "waypoint": ("north_m", "east_m", "lat_deg", "lon_deg", "acceptance_radius_m",
                 "speed_m_s", "depth_m"),
    "speed": ("speed_m_s",),
    "loiter": ("north_m", "east_m", "lat_deg", "lon_deg", "radius_m", "direction", "turns",
               "time_s", "depth_m"),
}
DIRECTIONS = ("clockwise", "counterclockwise")


def _number(value: Any, field: str, index: int | None = None, kind: str = "") -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise MissionError(field, "a number", value, index=index, kind=kind)
    if not math.isfinite(value):
        raise MissionError(field, "a finite number", value, index=index, kind=kind)
    return float(value)


def _mapping(value: Any, field: str, keys: tuple[str, ...], index: int | None = None,
             kind: str = "") -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise MissionError(field, f"a mapping with fields {list(keys)}",
                           type(value).__name__, index=index, kind=kind)
    unknown = sorted(str(k) for k in value if k not in keys)
    if unknown:
        raise MissionError(unknown[0], f"one of {list(keys)} (unknown field)", index=index,
                           kind=kind)
    return value


def _position(d: Mapping[str, Any], origin: GeoOrigin | None, index: int, kind: str
              ) -> tuple[float, float]:
    local = ("north_m" in d) or ("east_m" in d)
    glob = ("lat_deg" in d) or ("lon_deg" in d)
    if local and glob:
        raise MissionError("lat_deg", "either north_m/east_m or lat_deg/lon_deg, not both",
                           index=index, kind=kind)
    if glob:
        for name in ("lat_deg", "lon_deg"):
            if name not in d:
                raise MissionError(name, "a value (missing; lat_deg and lon_deg together)",
                                   index=index, kind=kind)
        if origin is None:
            raise MissionError("lat_deg", "a top-level 'origin: {lat_deg, lon_deg}' to convert "
                               "latitude/longitude about", index=index, kind=kind)
        lat = _number(d["lat_deg"], "lat_deg", index, kind)
        lon = _number(d["lon_deg"], "lon_deg", index, kind)
        if abs(lat) > 90.0 or abs(lon) > 180.0:
            raise MissionError("lat_deg", "latitude within +-90 and longitude within +-180 deg",
                               (lat, lon), index=index, kind=kind)
        north, east = geo.latlon_to_ned(lat, lon, origin.lat_deg, origin.lon_deg)
        distance = math.hypot(north, east)
        if distance > MAX_RANGE_M:
            # the mission model's range limit, said here in the entry's own units (degrees)
            raise MissionError("lat_deg, lon_deg", "a position within the range limit of "
                               f"{MAX_RANGE_M / 1000:g} km of the origin "
                               f"({distance / 1000:.4g} km away)", (lat, lon),
                               index=index, kind=kind, result=mc.MAV_MISSION_INVALID_PARAM5_X)
        return north, east
    for name in ("north_m", "east_m"):
        if name not in d:
            raise MissionError(
                name, "a value (missing; north_m and east_m, or lat_deg and lon_deg)",
                index=index, kind=kind)
    return (_number(d["north_m"], "north_m", index, kind),
            _number(d["east_m"], "east_m", index, kind))


def _speed(value: Any, index: int, kind: str) -> float | None:
    if value == "default":
        return None
    return _number(value, "speed_m_s", index, kind)


def _items(entries: Any, origin: GeoOrigin | None, default_radius: float
           ) -> tuple[list[MissionItem], list[int]]:
    """Mission items and, for each, the file entry it came from."""
    if not isinstance(entries, list) or not entries:
        raise MissionError("items", "a non-empty list of items (waypoint, speed, loiter)",
                           entries if not isinstance(entries, list) else "[]")
    items: list[MissionItem] = []
    source: list[int] = []
    for i, entry in enumerate(entries):
        if not isinstance(entry, Mapping) or len(entry) != 1:
            raise MissionError("type", f"a mapping with one key, one of {list(ITEM_KEYS)}",
                               entry, index=i)
        ((kind, body),) = entry.items()
        if kind not in ITEM_KEYS:
            raise MissionError("type", f"one of {list(ITEM_KEYS)} (unknown item)", kind,
                               index=i)
        d = _mapping(body, kind, ITEM_KEYS[kind], i, kind)
        try:
            if kind == "speed":
                if "speed_m_s" not in d:
                    raise MissionError("speed_m_s", "a value (missing; m/s, or 'default')")
                new: list[MissionItem] = [SpeedChange(_speed(d["speed_m_s"], i, kind))]
            elif kind == "waypoint":
                north, east = _position(d, origin, i, kind)
                radius = d.get("acceptance_radius_m", default_radius)
                depth = d.get("depth_m", 0.0)
                new = [Waypoint(north, east, radius, depth)]
                if "speed_m_s" in d:
                    new.insert(0, SpeedChange(_speed(d["speed_m_s"], i, kind)))
            else:
                north, east = _position(d, origin, i, kind)
                direction = d.get("direction", "clockwise")
                if direction not in DIRECTIONS:
                    raise MissionError("direction", f"one of {list(DIRECTIONS)}", direction)
                new = [Loiter(north, east, d.get("radius_m", DEFAULT_LOITER_RADIUS_M),
                              direction == "clockwise", d.get("turns"), d.get("time_s"),
                              d.get("depth_m", 0.0))]
        except MissionError as exc:
            raise exc.located(index=i, kind=kind) from None
        items.extend(new)
        source.extend([i] * len(new))
    return items, source


def _origin(value: Any) -> GeoOrigin | None:
    if value is None:
        return None
    d = _mapping(value, "origin", ("lat_deg", "lon_deg"))
    for name in ("lat_deg", "lon_deg"):
        if name not in d:
            raise MissionError(f"origin.{name}", "a value (missing; degrees)")
    try:
        return GeoOrigin(d["lat_deg"], d["lon_deg"])
    except MissionError as exc:
        raise MissionError("origin." + exc.field, exc.expected, exc.got) from None


def _start(value: Any) -> StartPose | None:
    if value is None:
        return None
    keys = ("north_m", "east_m", "heading_deg", "speed_m_s")
    d = _mapping(value, "start", keys)
    vals = {k: _number(d[k], f"start.{k}") for k in keys if k in d}
    try:
        return StartPose(vals.get("north_m", 0.0), vals.get("east_m", 0.0),
                         math.radians(vals.get("heading_deg", 0.0)), vals.get("speed_m_s", 0.0))
    except MissionError as exc:
        raise MissionError("start." + exc.field, exc.expected, exc.got) from None


def mission_from_mapping(data: Mapping[str, Any], vehicle: VehicleParams | None,
                         name: str = "") -> Mission:
    """A :class:`Mission` from the parsed YAML mapping ``data`` (see module docstring).

    Raises
    ------
    MissionError
        Unknown item or field, missing field, NaN/inf, radius <= 0, a speed outside the
        vehicle's range, identical consecutive waypoints; ``index`` is the file's entry.
    """
    unknown = sorted(str(k) for k in data if k not in TOP_KEYS)
    if unknown:
        raise MissionError(unknown[0], f"one of {list(TOP_KEYS)} (unknown field)")
    origin = _origin(data.get("origin"))
    start = _start(data.get("start"))
    default_radius = DEFAULT_ACCEPTANCE_RADIUS_M
    if "acceptance_radius_m" in data:
        default_radius = _number(data["acceptance_radius_m"], "acceptance_radius_m")
        if default_radius <= 0:
            raise MissionError("acceptance_radius_m", "a value > 0", default_radius)
    if "items" not in data:
        raise MissionError("items", "a value (missing; a list of waypoint, speed, loiter items)")
    items, source = _items(data["items"], origin, default_radius)
    for key in ("name", "description"):
        if key in data and not isinstance(data[key], str):
            raise MissionError(key, "a string", data[key])
    try:
        mission = Mission(tuple(items), name=data.get("name", name),
                          description=data.get("description", ""), origin=origin, start=start)
        if vehicle is not None:
            check_speeds(mission, vehicle.speed_min_m_s, vehicle.speed_max_m_s)
    except MissionError as exc:
        # Mission-level checks number mission items; name the file's entry instead.
        idx = source[exc.index] if exc.index is not None else None
        kind = next(iter(data["items"][idx])) if idx is not None else exc.kind
        raise MissionError(exc.field, exc.expected, exc.got, index=idx,
                           kind=kind, result=exc.result) from None
    return mission


def load_mission(path: str | Path, vehicle: VehicleParams | None) -> Mission:
    """Load a mission YAML file, checking speeds against ``vehicle``'s range.

    Raises
    ------
    ParameterError
        The file cannot be read or parsed; :class:`MissionError` (a ParameterError) for
        an invalid mission. Messages start with the file name.
    """
    path = Path(path)
    data = load_yaml_mapping(path)
    try:
        return mission_from_mapping(data, vehicle, name=path.stem)
    except MissionError as exc:
        raise exc.located(source=str(path)) from None
    except ParameterError as exc:
        raise ParameterError(f"{path}: {exc}") from None


def mission_to_mapping(mission: Mission) -> dict[str, Any]:
    """The mission as a YAML-ready mapping (local north/east positions, one entry per item);
    ``mission_from_mapping`` of it gives the mission back."""
    out: dict[str, Any] = {}
    if mission.name:
        out["name"] = mission.name
    if mission.description:
        out["description"] = mission.description
    if mission.origin is not None:
        out["origin"] = {"lat_deg": mission.origin.lat_deg, "lon_deg": mission.origin.lon_deg}
    if mission.start is not None:
        s = mission.start
        out["start"] = {"north_m": s.north_m, "east_m": s.east_m,
                        "heading_deg": math.degrees(s.yaw_rad), "speed_m_s": s.speed_m_s}
    entries: list[dict[str, Any]] = []
    for item in mission.items:
        if isinstance(item, SpeedChange):
            entries.append({"speed": {"speed_m_s": "default" if item.speed_m_s is None
                                      else item.speed_m_s}})
        elif isinstance(item, Waypoint):
            entries.append({"waypoint": {"north_m": item.north_m, "east_m": item.east_m,
                                         "acceptance_radius_m": item.acceptance_radius_m,
                                         "depth_m": item.depth_m}})
        else:
            body: dict[str, Any] = {"north_m": item.north_m, "east_m": item.east_m,
                                    "radius_m": item.radius_m,
                                    "direction": DIRECTIONS[0 if item.clockwise else 1],
                                    "depth_m": item.depth_m}
            if item.turns is not None:
                body["turns"] = item.turns
            if item.time_s is not None:
                body["time_s"] = item.time_s
            entries.append({"loiter": body})
    out["items"] = entries
    return out


__all__ = ["load_mission", "mission_from_mapping", "mission_to_mapping"]
