"""Missions: the item model, YAML files, MAVLink mission items and waypoint progress.

model      Waypoint, SpeedChange, Loiter, Mission (frozen, validated), MissionError
files      load_mission(path, vehicle), mission_from_mapping, mission_to_mapping
item       MissionItemInt: one MISSION_ITEM_INT, validated (``autopilot.mission.server``
           exports it as ``MissionItem``; here ``MissionItem`` is the model's item union)
mavlink    mission_from_items(items, origin, vehicle), mission_to_items
progress   which item is current and when each is reached, from the vehicle's position
constants  MAV_CMD / MAV_FRAME / MAV_MISSION_RESULT numbers (checked against pymavlink)

Pure: no sockets, clocks or pymavlink (``MissionItemInt.to_int_msg`` / ``to_legacy_msg``
import pymavlink when called).
"""

from autopilot.mission.files import load_mission, mission_from_mapping, mission_to_mapping
from autopilot.mission.item import MissionItemInt
from autopilot.mission.mavlink import mission_from_items, mission_to_items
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
    StartPose,
    Waypoint,
    check_speeds,
)
from autopilot.mission.progress import (
    ItemReached,
    MissionProgress,
    ProgressState,
    advance,
    start_progress,
)

__all__ = [
    "DEFAULT_ACCEPTANCE_RADIUS_M",
    "DEFAULT_LOITER_RADIUS_M",
    "LOITER_RADIUS_MAX_M",
    "LOITER_RADIUS_MIN_M",
    "MAX_RANGE_M",
    "GeoOrigin",
    "ItemReached",
    "Loiter",
    "Mission",
    "MissionError",
    "MissionItem",
    "MissionItemInt",
    "MissionProgress",
    "ProgressState",
    "SpeedChange",
    "StartPose",
    "Waypoint",
    "advance",
    "check_speeds",
    "load_mission",
    "mission_from_items",
    "mission_from_mapping",
    "mission_to_items",
    "mission_to_mapping",
    "start_progress",
]
