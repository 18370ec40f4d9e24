"""The current mission item and the executor's mission state, as MISSION_CURRENT says them
[current].

Spec and section tags as in :mod:`autopilot.mission.protocol`. `CurrentItem` holds the
current item's seq, MISSION_STATE and mission_mode and builds MISSION_CURRENT from them;
`set_current_params` checks the parameters of MAV_CMD_DO_SET_MISSION_CURRENT;
`mission_item_reached_msg` builds MISSION_ITEM_REACHED. Used by
:class:`autopilot.mission.server.MissionServer`; nothing here sends, reads a clock or a
socket.
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mavlink2

from autopilot.mission.item import UINT16_MAX
from autopilot.mission.protocol import check_int


class CurrentItem:
    """Current item (seq), MISSION_STATE and mission_mode of the mission in force."""

    def __init__(self) -> None:
        self.seq = 0
        self.mission_state = mavlink2.MISSION_STATE_NO_MISSION
        self.mission_mode = 0

    def reset(self, count: int) -> None:
        """A new mission of ``count`` items is in force: item 0 is current, the state is
        MISSION_STATE_NOT_STARTED, or MISSION_STATE_NO_MISSION for an empty mission
        (common.xml, MISSION_STATE)."""
        self.seq = 0
        self.mission_state = (mavlink2.MISSION_STATE_NOT_STARTED if count
                              else mavlink2.MISSION_STATE_NO_MISSION)

    def set_state(self, mission_state: int, mission_mode: int | None = None) -> None:
        """Record the executor's MISSION_STATE and mission_mode (0 unknown, 1 in mission
        mode, 2 suspended; None keeps the last); ValueError for a value outside those."""
        if mission_state not in mavlink2.enums["MISSION_STATE"] \
                or mission_state == mavlink2.MISSION_STATE_ENUM_END:
            raise ValueError(f"mission_state {mission_state}: not a MISSION_STATE")
        if mission_mode is not None and mission_mode not in (0, 1, 2):
            raise ValueError(f"mission_mode {mission_mode}: expected 0, 1 or 2")
        self.mission_state = mission_state
        if mission_mode is not None:
            self.mission_mode = mission_mode

    def message(self, count: int):
        """MISSION_CURRENT (seq, total, mission_state, mission_mode) for a mission of
        ``count`` items; ``total`` is UINT16_MAX when there is no mission (common.xml)."""
        total = count if count else UINT16_MAX
        return mavlink2.MAVLink_mission_current_message(
            self.seq, total, self.mission_state, self.mission_mode)


def set_current_params(param1: float, param2: float, current: int) -> tuple[int, bool] | None:
    """The (seq, reset) that MAV_CMD_DO_SET_MISSION_CURRENT asks for, or None to deny it.

    param1: item to make current, -1 for "keep the current item" ``current`` (to reset
    only); param2: 1 to reset the mission (jump counters), 0 not to. None (MAV_RESULT_DENIED
    per common.xml) for a param1 that is not an integer >= -1 or a param2 other than 0/1.
    Whether the seq is in range is the caller's check.
    """
    if not (math.isfinite(param1) and param1 == int(param1) and param1 >= -1) \
            or param2 not in (0.0, 1.0):
        return None
    return (current if int(param1) == -1 else int(param1)), param2 == 1.0


def mission_item_reached_msg(seq: int):
    """MISSION_ITEM_REACHED for item ``seq`` (0..65535), to broadcast when the vehicle
    reaches it (spec: Monitor Mission Progress)."""
    return mavlink2.MAVLink_mission_item_reached_message(
        check_int("mission_item_reached_msg.seq", seq, 0, UINT16_MAX))
