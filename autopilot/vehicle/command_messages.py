"""The messages that command the vehicle: COMMAND_LONG, COMMAND_INT, SET_MODE and
SET_POSITION_TARGET_LOCAL_NED.

COMMAND_LONG and COMMAND_INT are answered with a COMMAND_ACK carrying the MAV_RESULT of the
command table (:mod:`autopilot.vehicle.commands`, which checks every parameter), addressed
to the sender; a message requested by MAV_CMD_REQUEST_MESSAGE follows its ACK, as the
command protocol expects. SET_MODE takes the vehicle's custom modes
(:class:`autopilot.vehicle.modes.Mode`) when MAV_MODE_FLAG_CUSTOM_MODE_ENABLED is set;
SET_POSITION_TARGET_LOCAL_NED in MAV_FRAME_LOCAL_NED with a finite position goes to that
point in GUIDED. Anything else in them is ignored, never raised.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from pymavlink.dialects.v20 import common as mav

from autopilot.link import ids
from autopilot.vehicle import commands
from autopilot.vehicle.modes import Mode


class CommandMessages:
    """Handlers ``(msg, wall)`` for the commanding messages of ``vehicle``
    (:class:`autopilot.vehicle.commands.CommandedVehicle`); ``send`` sends a message built
    with the vehicle's encoder ``mav_encoder``; ``flush`` sends the messages requested by
    the last command."""

    def __init__(self, vehicle: commands.CommandedVehicle, mav_encoder,
                 send: Callable[[object], None], flush: Callable[[], None]) -> None:
        self.vehicle = vehicle
        self.mav = mav_encoder
        self.send = send
        self.flush = flush

    def handlers(self) -> dict[str, Callable[[object, float], None]]:
        """Message type -> handler."""
        return {"COMMAND_LONG": self.on_command_long, "COMMAND_INT": self.on_command_int,
                "SET_MODE": self.on_set_mode,
                "SET_POSITION_TARGET_LOCAL_NED": self.on_set_position_target_local_ned}

    def _ack(self, msg, command: int, result: int) -> None:
        self.send(self.mav.command_ack_encode(command, result, 0, 0, msg.get_srcSystem(),
                                              msg.get_srcComponent()))

    def on_command_long(self, msg, wall: float) -> None:
        p = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7)
        self._ack(msg, msg.command, commands.execute(self.vehicle, msg.command, p, frame=None))
        self.flush()

    def on_command_int(self, msg, wall: float) -> None:
        p = (msg.param1, msg.param2, msg.param3, msg.param4, float(msg.x), float(msg.y), msg.z)
        self._ack(msg, msg.command,
                  commands.execute(self.vehicle, msg.command, p, frame=msg.frame))
        self.flush()

    def on_set_position_target_local_ned(self, msg, wall: float) -> None:
        if msg.coordinate_frame != mav.MAV_FRAME_LOCAL_NED:
            return
        if msg.type_mask & 0b11 or not (math.isfinite(msg.x) and math.isfinite(msg.y)):
            return  # position not given
        self.vehicle.goto(msg.x, msg.y, "SET_POSITION_TARGET_LOCAL_NED x, y")

    def on_set_mode(self, msg, wall: float) -> None:
        if msg.target_system not in (0, ids.VEHICLE_SYSID):
            return
        mode = Mode.from_custom(msg.custom_mode)
        if mode is not None and msg.base_mode & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            self.vehicle.set_mode(mode)


__all__ = ["CommandMessages"]
