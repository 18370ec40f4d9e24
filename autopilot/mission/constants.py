"""MAVLink numbers the mission model speaks (common.xml), without importing pymavlink.

The core stays free of pymavlink; ``tests/test_mission_mavlink.py`` checks every number here
against ``pymavlink.dialects.v20.common``.
"""

from __future__ import annotations

from types import MappingProxyType

# MAV_CMD: the commands a mission may hold.
MAV_CMD_NAV_WAYPOINT = 16
MAV_CMD_NAV_LOITER_UNLIM = 17
MAV_CMD_NAV_LOITER_TURNS = 18
MAV_CMD_NAV_LOITER_TIME = 19
MAV_CMD_DO_CHANGE_SPEED = 178

SUPPORTED_COMMANDS = MappingProxyType({
    MAV_CMD_NAV_WAYPOINT: "MAV_CMD_NAV_WAYPOINT",
    MAV_CMD_NAV_LOITER_UNLIM: "MAV_CMD_NAV_LOITER_UNLIM",
    MAV_CMD_NAV_LOITER_TURNS: "MAV_CMD_NAV_LOITER_TURNS",
    MAV_CMD_NAV_LOITER_TIME: "MAV_CMD_NAV_LOITER_TIME",
    MAV_CMD_DO_CHANGE_SPEED: "MAV_CMD_DO_CHANGE_SPEED",
})

# Names of common commands we refuse, so that the refusal names them (MISSION_ACK carries
# only a result code; the message is for STATUSTEXT and logs). Unknown numbers are shown
# as "MAV_CMD 1234".
OTHER_COMMAND_NAMES = MappingProxyType({
    20: "MAV_CMD_NAV_RETURN_TO_LAUNCH",
    21: "MAV_CMD_NAV_LAND",
    22: "MAV_CMD_NAV_TAKEOFF",
    25: "MAV_CMD_NAV_FOLLOW",
    30: "MAV_CMD_NAV_CONTINUE_AND_CHANGE_ALT",
    31: "MAV_CMD_NAV_LOITER_TO_ALT",
    82: "MAV_CMD_NAV_SPLINE_WAYPOINT",
    84: "MAV_CMD_NAV_VTOL_TAKEOFF",
    85: "MAV_CMD_NAV_VTOL_LAND",
    92: "MAV_CMD_NAV_GUIDED_ENABLE",
    93: "MAV_CMD_NAV_DELAY",
    112: "MAV_CMD_CONDITION_DELAY",
    114: "MAV_CMD_CONDITION_DISTANCE",
    115: "MAV_CMD_CONDITION_YAW",
    176: "MAV_CMD_DO_SET_MODE",
    177: "MAV_CMD_DO_JUMP",
    179: "MAV_CMD_DO_SET_HOME",
    181: "MAV_CMD_DO_SET_RELAY",
    183: "MAV_CMD_DO_SET_SERVO",
    189: "MAV_CMD_DO_LAND_START",
    201: "MAV_CMD_DO_SET_ROI",
    206: "MAV_CMD_DO_SET_CAM_TRIGG_DIST",
    2000: "MAV_CMD_IMAGE_START_CAPTURE",
})

# MAV_FRAME: the one set of frame numbers and frame sets of the project.
MAV_FRAME_GLOBAL = 0
MAV_FRAME_LOCAL_NED = 1
MAV_FRAME_MISSION = 2
MAV_FRAME_GLOBAL_RELATIVE_ALT = 3
MAV_FRAME_LOCAL_ENU = 4
MAV_FRAME_GLOBAL_INT = 5
MAV_FRAME_GLOBAL_RELATIVE_ALT_INT = 6
MAV_FRAME_LOCAL_OFFSET_NED = 7
MAV_FRAME_BODY_NED = 8
MAV_FRAME_BODY_OFFSET_NED = 9
MAV_FRAME_GLOBAL_TERRAIN_ALT = 10
MAV_FRAME_GLOBAL_TERRAIN_ALT_INT = 11
MAV_FRAME_BODY_FRD = 12
MAV_FRAME_LOCAL_FRD = 20
MAV_FRAME_LOCAL_FLU = 21

FRAME_NAMES = MappingProxyType({
    MAV_FRAME_GLOBAL: "MAV_FRAME_GLOBAL",
    MAV_FRAME_LOCAL_NED: "MAV_FRAME_LOCAL_NED",
    MAV_FRAME_MISSION: "MAV_FRAME_MISSION",
    MAV_FRAME_GLOBAL_RELATIVE_ALT: "MAV_FRAME_GLOBAL_RELATIVE_ALT",
    MAV_FRAME_LOCAL_ENU: "MAV_FRAME_LOCAL_ENU",
    MAV_FRAME_GLOBAL_INT: "MAV_FRAME_GLOBAL_INT",
    MAV_FRAME_GLOBAL_RELATIVE_ALT_INT: "MAV_FRAME_GLOBAL_RELATIVE_ALT_INT",
    MAV_FRAME_LOCAL_OFFSET_NED: "MAV_FRAME_LOCAL_OFFSET_NED",
    MAV_FRAME_BODY_NED: "MAV_FRAME_BODY_NED",
    MAV_FRAME_BODY_OFFSET_NED: "MAV_FRAME_BODY_OFFSET_NED",
    MAV_FRAME_GLOBAL_TERRAIN_ALT: "MAV_FRAME_GLOBAL_TERRAIN_ALT",
    MAV_FRAME_GLOBAL_TERRAIN_ALT_INT: "MAV_FRAME_GLOBAL_TERRAIN_ALT_INT",
    MAV_FRAME_BODY_FRD: "MAV_FRAME_BODY_FRD",
    MAV_FRAME_LOCAL_FRD: "MAV_FRAME_LOCAL_FRD",
    MAV_FRAME_LOCAL_FLU: "MAV_FRAME_LOCAL_FLU",
})

GLOBAL_ABSOLUTE_FRAMES = frozenset({MAV_FRAME_GLOBAL, MAV_FRAME_GLOBAL_INT})
"""Global frames whose z is altitude above mean sea level."""
GLOBAL_RELATIVE_FRAMES = frozenset({
    MAV_FRAME_GLOBAL_RELATIVE_ALT, MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    MAV_FRAME_GLOBAL_TERRAIN_ALT, MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
})
"""Global frames whose z is relative to home or to the terrain."""
GLOBAL_FRAMES = GLOBAL_ABSOLUTE_FRAMES | GLOBAL_RELATIVE_FRAMES
"""Frames whose x/y are latitude/longitude: degrees * 1e7 in MISSION_ITEM_INT, and in
COMMAND_INT (the ``*_INT`` frames are deprecated synonyms of the others)."""
FLOWN_GLOBAL_FRAMES = frozenset({
    MAV_FRAME_GLOBAL, MAV_FRAME_GLOBAL_INT,
    MAV_FRAME_GLOBAL_RELATIVE_ALT, MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
})
"""The global frames a mission item may use (terrain-relative ones need a terrain model)."""
LOCAL_FRAMES = frozenset({
    MAV_FRAME_LOCAL_NED, MAV_FRAME_LOCAL_ENU, MAV_FRAME_LOCAL_OFFSET_NED, MAV_FRAME_BODY_NED,
    MAV_FRAME_BODY_OFFSET_NED, MAV_FRAME_BODY_FRD, MAV_FRAME_LOCAL_FRD, MAV_FRAME_LOCAL_FLU,
})
"""Frames whose x/y are metres: metres * 1e4 in MISSION_ITEM_INT."""


def position_scale(frame: int) -> float | None:
    """Factor from MISSION_ITEM float x/y to MISSION_ITEM_INT int x/y (mission protocol,
    "Frames & Positional Information").

    1e7 for global frames (degrees), 1e4 for local frames (metres), 1 for
    MAV_FRAME_MISSION (param5/6 are not positions, sent as-is), None for a reserved or
    unknown frame.
    """
    if frame in GLOBAL_FRAMES:
        return 1e7
    if frame in LOCAL_FRAMES:
        return 1e4
    if frame == MAV_FRAME_MISSION:
        return 1.0
    return None


# MAV_MISSION_TYPE
MAV_MISSION_TYPE_MISSION = 0

# MAV_MISSION_RESULT: the codes MISSION_ACK carries.
MAV_MISSION_ACCEPTED = 0
MAV_MISSION_ERROR = 1
MAV_MISSION_UNSUPPORTED_FRAME = 2
MAV_MISSION_UNSUPPORTED = 3
MAV_MISSION_NO_SPACE = 4
MAV_MISSION_INVALID = 5
MAV_MISSION_INVALID_PARAM1 = 6
MAV_MISSION_INVALID_PARAM2 = 7
MAV_MISSION_INVALID_PARAM3 = 8
MAV_MISSION_INVALID_PARAM4 = 9
MAV_MISSION_INVALID_PARAM5_X = 10
MAV_MISSION_INVALID_PARAM6_Y = 11
MAV_MISSION_INVALID_PARAM7 = 12
MAV_MISSION_INVALID_SEQUENCE = 13
MAV_MISSION_DENIED = 14

# MAV_CMD_DO_CHANGE_SPEED param1 (SPEED_TYPE) and param2 specials.
SPEED_TYPE_GROUNDSPEED = 1
SPEED_NO_CHANGE = -1.0
SPEED_DEFAULT = -2.0


def command_name(command: int) -> str:
    """Name of MAV_CMD ``command`` ('MAV_CMD_NAV_LAND'), or 'MAV_CMD 1234' if unknown here."""
    if command in SUPPORTED_COMMANDS:
        return SUPPORTED_COMMANDS[command]
    return OTHER_COMMAND_NAMES.get(command, f"MAV_CMD {command}")


def frame_name(frame: int) -> str:
    """Name of MAV_FRAME ``frame``, or 'MAV_FRAME 12' if unknown here."""
    return FRAME_NAMES.get(frame, f"MAV_FRAME {frame}")
