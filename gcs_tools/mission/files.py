"""Mission files a ground station uploads: this project's YAML, QGroundControl `.plan`
(JSON) and QGC WPL 110 `.waypoints` (MAVProxy, Mission Planner) files.

Every loader returns MISSION_ITEM_INT items (:class:`autopilot.mission.server.MissionItem`)
ready for the mission protocol, or raises :class:`MissionFileError` naming the file, the
line or item and what was expected, before anything is sent. File loaders check the
format (fields, numbers, frames); whether the vehicle can fly the mission is its own
decision (the autopilot refuses with a MISSION_ACK and a reason).

Coordinates: `.plan` and `.waypoints` global items carry latitude/longitude in degrees,
sent as degE7 integers; MAV_FRAME_LOCAL_NED items carry metres, sent as metres * 1e4.
YAML missions are sent in MAV_FRAME_LOCAL_NED (north/east metres of the vehicle's frame),
so they do not depend on the origin the file names.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from pymavlink.dialects.v20 import common as mav

from autopilot.mission import constants as mc
from autopilot.mission.protocol import MissionItem

LOCAL_SCALE = mc.position_scale(mc.MAV_FRAME_LOCAL_NED)
KNOWN_FRAMES = mc.GLOBAL_FRAMES | {mc.MAV_FRAME_LOCAL_NED, mc.MAV_FRAME_MISSION}
"""Frames a mission file may use: global, local NED (metres) and MAV_FRAME_MISSION."""
FORMATS = (".yaml", ".yml", ".plan", ".waypoints", ".txt")


class MissionFileError(ValueError):
    """A mission file could not be read; the message names file, line/item and field."""


def _xy(where: str, frame: int, p5: float, p6: float) -> tuple[int, int]:
    """MISSION_ITEM_INT x, y for a frame: degE7 (global), metres * 1e4 (local), raw."""
    for name, value in (("latitude/x (param5)", p5), ("longitude/y (param6)", p6)):
        if not math.isfinite(value):
            raise MissionFileError(f"{where}: {name}: expected a finite number, got {value!r}")
    if frame in mc.GLOBAL_FRAMES:
        if not -90.0 <= p5 <= 90.0:
            raise MissionFileError(f"{where}: latitude (param5): expected -90..90, got {p5!r}")
        if not -180.0 <= p6 <= 180.0:
            raise MissionFileError(f"{where}: longitude (param6): expected -180..180, got {p6!r}")
        return int(round(p5 * 1e7)), int(round(p6 * 1e7))
    if frame == mc.MAV_FRAME_LOCAL_NED:
        limit = 2**31 / LOCAL_SCALE
        if abs(p5) >= limit or abs(p6) >= limit:
            raise MissionFileError(f"{where}: x/y: expected |metres| < {limit:.0f}")
        return int(round(p5 * LOCAL_SCALE)), int(round(p6 * LOCAL_SCALE))
    if p5 != int(p5) or p6 != int(p6):
        raise MissionFileError(f"{where}: param5/param6 in MAV_FRAME_MISSION: expected "
                               f"integers, got {p5!r}, {p6!r}")
    return int(p5), int(p6)


def _check_frame(where: str, frame: int) -> None:
    if frame not in KNOWN_FRAMES:
        name = mav.enums["MAV_FRAME"].get(frame)
        raise MissionFileError(f"{where}: frame: expected a global, MAV_FRAME_LOCAL_NED or "
                               f"MAV_FRAME_MISSION frame, got {name.name if name else frame}")


def _check_command(where: str, command: int) -> None:
    if command not in mav.enums["MAV_CMD"]:
        raise MissionFileError(f"{where}: command: expected a MAV_CMD number, got {command}")


def load_waypoints(path: Path) -> list[MissionItem]:
    """Items of a QGC WPL 110 file (tab or space separated, one item per line)."""
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise MissionFileError(f"{path}: cannot read: {exc}") from None
    if not lines or not lines[0].strip().startswith("QGC WPL"):
        raise MissionFileError(f"{path}: line 1: expected the header 'QGC WPL 110', "
                               f"got {lines[0][:40]!r}" if lines else f"{path}: empty file")
    version = lines[0].split()
    if len(version) < 3 or version[2] != "110":
        raise MissionFileError(f"{path}: line 1: expected version 110, got {lines[0]!r}")
    items: list[MissionItem] = []
    for lineno, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        where = f"{path}: line {lineno} (item {len(items)})"
        fields = line.split()
        if len(fields) != 12:
            raise MissionFileError(f"{where}: expected 12 fields (index current frame command "
                                   f"p1 p2 p3 p4 x y z autocontinue), got {len(fields)}")
        try:
            index, current, frame, command = (int(f) for f in fields[:4])
            params = [float(f) for f in fields[4:11]]
            autocontinue = int(fields[11])
        except ValueError as exc:
            raise MissionFileError(f"{where}: {exc}") from None
        if index != len(items):
            raise MissionFileError(f"{where}: index: expected {len(items)}, got {index}")
        _check_frame(where, frame)
        _check_command(where, command)
        if autocontinue not in (0, 1) or current not in (0, 1):
            raise MissionFileError(f"{where}: current/autocontinue: expected 0 or 1")
        x, y = _xy(where, frame, params[4], params[5])
        items.append(MissionItem(command=command, frame=frame, param1=params[0],
                                 param2=params[1], param3=params[2], param4=params[3],
                                 x=x, y=y, z=params[6], autocontinue=autocontinue,
                                 current=current, seq=index))
    if not items:
        raise MissionFileError(f"{path}: no mission items after the header")
    return items


def load_plan(path: Path) -> list[MissionItem]:
    """Items of a QGroundControl `.plan` file (its `mission.items`, SimpleItems only)."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise MissionFileError(f"{path}: line {exc.lineno} column {exc.colno}: invalid JSON: "
                               f"{exc.msg}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise MissionFileError(f"{path}: cannot read: {exc}") from None
    if not isinstance(data, dict) or data.get("fileType") != "Plan":
        raise MissionFileError(f"{path}: expected a QGroundControl plan "
                               "(JSON object with \"fileType\": \"Plan\")")
    mission = data.get("mission")
    if not isinstance(mission, dict) or not isinstance(mission.get("items"), list):
        raise MissionFileError(f"{path}: field 'mission.items': expected a list")
    items: list[MissionItem] = []
    for k, entry in enumerate(mission["items"]):
        where = f"{path}: mission item {k}"
        if not isinstance(entry, dict):
            raise MissionFileError(f"{where}: expected an object")
        kind = entry.get("type")
        if kind != "SimpleItem":
            raise MissionFileError(f"{where}: type {kind!r} is not supported (only SimpleItem; "
                                   "convert complex survey items to waypoints in "
                                   "QGroundControl first)")
        try:
            command = int(entry["command"])
            frame = int(entry["frame"])
            params = entry["params"]
        except KeyError as exc:
            raise MissionFileError(f"{where}: field {exc.args[0]!r}: missing") from None
        except (TypeError, ValueError):
            raise MissionFileError(f"{where}: command/frame: expected integers") from None
        if not isinstance(params, list) or len(params) != 7:
            raise MissionFileError(f"{where}: field 'params': expected a list of 7 numbers")
        values = []
        for i, v in enumerate(params):
            if v is None:
                values.append(math.nan)      # QGC writes NaN ("use default") as null
            elif isinstance(v, (int, float)) and not isinstance(v, bool):
                values.append(float(v))
            else:
                raise MissionFileError(f"{where}: params[{i}]: expected a number or null, "
                                       f"got {v!r}")
        _check_frame(where, frame)
        _check_command(where, command)
        auto = entry.get("autoContinue", True)
        if not isinstance(auto, bool):
            raise MissionFileError(f"{where}: field 'autoContinue': expected true or false")
        p5, p6 = (0.0 if math.isnan(v) else v for v in values[4:6])
        x, y = _xy(where, frame, p5, p6) if command in _POSITIONAL else (0, 0)
        items.append(MissionItem(command=command, frame=frame, param1=values[0],
                                 param2=values[1], param3=values[2], param4=values[3],
                                 x=x, y=y, z=0.0 if math.isnan(values[6]) else values[6],
                                 autocontinue=int(auto), seq=k))
    if not items:
        raise MissionFileError(f"{path}: field 'mission.items': the mission is empty")
    return items


_POSITIONAL = {mav.MAV_CMD_NAV_WAYPOINT, mav.MAV_CMD_NAV_LOITER_TURNS,
               mav.MAV_CMD_NAV_LOITER_TIME, mav.MAV_CMD_NAV_LOITER_UNLIM,
               mav.MAV_CMD_NAV_LAND, mav.MAV_CMD_NAV_TAKEOFF, mav.MAV_CMD_NAV_RETURN_TO_LAUNCH}


def load_yaml(path: Path, vehicle_name: str = "remus100-paper") -> list[MissionItem]:
    """Items of a YAML mission (validated by the mission model against ``vehicle_name``)."""
    from autopilot.mission import load_mission, mission_to_items
    from autopilot.model.vehicle import load_vehicle
    from autopilot.validation import ParameterError
    try:
        mission = load_mission(path, load_vehicle(vehicle_name))
    except ParameterError as exc:
        msg = str(exc)
        raise MissionFileError(msg if str(path) in msg else f"{path}: {msg}") from None
    return mission_to_items(mission)


def load_items(path: Path, vehicle_name: str = "remus100-paper") -> list[MissionItem]:
    """Items of a mission file, by its extension (.yaml/.yml, .plan, .waypoints/.txt)."""
    path = Path(path)
    if not path.is_file():
        raise MissionFileError(f"{path}: no such file")
    suffix = path.suffix.lower()
    if suffix in (".yaml", ".yml"):
        return load_yaml(path, vehicle_name)
    if suffix == ".plan":
        return load_plan(path)
    if suffix in (".waypoints", ".txt"):
        return load_waypoints(path)
    raise MissionFileError(f"{path}: unknown mission format {suffix!r}; expected one of "
                           f"{list(FORMATS)}")


def items_to_waypoints(items) -> str:
    """QGC WPL 110 text of ``items`` (MISSION_ITEM_INT form): the format MAVProxy loads."""
    lines = ["QGC WPL 110"]
    for k, it in enumerate(items):
        if it.frame in mc.GLOBAL_FRAMES:
            p5, p6 = it.x / 1e7, it.y / 1e7
        elif it.frame == mc.MAV_FRAME_LOCAL_NED:
            p5, p6 = it.x / LOCAL_SCALE, it.y / LOCAL_SCALE
        else:
            p5, p6 = float(it.x), float(it.y)
        cells = [k, 1 if k == 0 else 0, it.frame, it.command, it.param1, it.param2, it.param3,
                 it.param4, p5, p6, it.z, it.autocontinue]
        lines.append("\t".join(f"{c:.8f}" if isinstance(c, float) else str(c) for c in cells))
    return "\n".join(lines) + "\n"
