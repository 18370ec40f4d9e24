"""The vehicle's command table: MAV_CMD number -> handler (COMMAND_LONG and COMMAND_INT).

Each handler reads the command's parameters, checks them (every field of a network message
is untrusted: a non-finite number where an integer is expected is refused, never passed
on) and asks the vehicle, through :class:`CommandedVehicle`, to act; it returns the
MAV_RESULT of the COMMAND_ACK. A command missing from :data:`HANDLERS` is
MAV_RESULT_UNSUPPORTED.

Parameters are ``p[0] .. p[6]`` for param1 .. param7. In COMMAND_INT, param5/param6 are the
integers x, y (degE7 in the global frames) and param7 is z; ``frame`` is the message's frame,
None for COMMAND_LONG (whose param5/param6 are degrees).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Protocol

from pymavlink.dialects.v20 import common as mav

from autopilot.geo import latlon_to_ned
from autopilot.mission import constants as mc
from autopilot.vehicle.modes import PX4_MODES, Mode
from autopilot.vehicle.settings import AutopilotSettings
from autopilot.vehicle.telemetry import TelemetrySchedule

Params = tuple[float, float, float, float, float, float, float]


class CommandedVehicle(Protocol):
    """What the command handlers use of the vehicle (:class:`AutopilotCore`)."""

    @property
    def mode(self) -> Mode: ...

    @property
    def settings(self) -> AutopilotSettings: ...

    @property
    def telemetry(self) -> TelemetrySchedule: ...

    @property
    def can_navigate(self) -> bool:
        """Whether LOITER, GUIDED and go-to can be planned (a mission service is there)."""
        ...

    def arm(self, on: bool) -> int: ...

    def set_mode(self, mode: Mode) -> int: ...

    def statustext(self, text: str, severity: int = mav.MAV_SEVERITY_INFO) -> None: ...

    def start_mission(self, first_item: int | None) -> int: ...

    def goto(self, north: float, east: float) -> int: ...

    def set_mission_current(self, seq: float, reset: float) -> int: ...


Handler = Callable[[CommandedVehicle, Params, "int | None"], int]


def _integer(x: float) -> int | None:
    """``x`` truncated to an integer, None if it is not a finite number."""
    return int(x) if math.isfinite(x) else None


def arm_disarm(v: CommandedVehicle, p: Params, frame: int | None) -> int:
    """MAV_CMD_COMPONENT_ARM_DISARM (400): param1 1 to arm, 0 to disarm (param2, force,
    is not used). Arming needs a vehicle state."""
    if p[0] not in (0.0, 1.0):
        return mav.MAV_RESULT_DENIED
    return v.arm(p[0] == 1.0)


def do_set_mode(v: CommandedVehicle, p: Params, frame: int | None) -> int:
    """MAV_CMD_DO_SET_MODE (176): param1 base mode (needs MAV_MODE_FLAG_CUSTOM_MODE_ENABLED),
    param2 custom mode (:class:`Mode`), param3 custom sub mode: non-zero means PX4's
    (main, sub) encoding, taken only for the pairs of :data:`PX4_MODES`."""
    base = _integer(p[0])
    if base is None or not base & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
        return mav.MAV_RESULT_DENIED
    if math.isfinite(p[2]) and p[2] != 0:
        # e.g. MAVSDK's start mission (4, 4) for a generic autopilot; read as ours, 4 would
        # be GUIDED.
        mode = PX4_MODES.get((p[1], p[2]))
        if mode is None:
            v.statustext(f"DO_SET_MODE refused: PX4 mode ({p[1]:g}, {p[2]:g}) is"
                         " not one of this vehicle's (without a sub mode: 3 AUTO,"
                         " 4 GUIDED, 7 LOITER, 19 STANDBY)", mav.MAV_SEVERITY_WARNING)
            return mav.MAV_RESULT_DENIED
        return v.set_mode(mode)
    mode = Mode.from_custom(p[1])
    return mav.MAV_RESULT_DENIED if mode is None else v.set_mode(mode)


def mission_start(v: CommandedVehicle, p: Params, frame: int | None) -> int:
    """MAV_CMD_MISSION_START (300): param1 first item (an item >= 1; anything else: from the
    current item), param2 last item (not used). Needs a mission (or the analytic reference)
    and an armed vehicle; enters AUTO."""
    first = int(p[0]) if math.isfinite(p[0]) and p[0] >= 1 else None
    return v.start_mission(first)


def set_message_interval(v: CommandedVehicle, p: Params, frame: int | None) -> int:
    """MAV_CMD_SET_MESSAGE_INTERVAL (511): param1 message id, param2 interval in us
    (0: the default, -1: off); see :class:`TelemetrySchedule`."""
    msgid = _integer(p[0])
    if msgid is None:
        return mav.MAV_RESULT_DENIED
    return v.telemetry.set_message_interval(msgid, p[1])


def request_message(v: CommandedVehicle, p: Params, frame: int | None) -> int:
    """MAV_CMD_REQUEST_MESSAGE (512): param1 message id (param2..7, the message's own
    parameters, are not used); the message follows the COMMAND_ACK."""
    msgid = _integer(p[0])
    if msgid is None:
        return mav.MAV_RESULT_DENIED
    return v.telemetry.request(msgid)


def request_autopilot_capabilities(v: CommandedVehicle, p: Params, frame: int | None) -> int:
    """MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES (520): param1 1 to request; answered with
    AUTOPILOT_VERSION after the COMMAND_ACK (deprecated; older ground stations send it)."""
    return v.telemetry.request(mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION)


def do_reposition(v: CommandedVehicle, p: Params, frame: int | None) -> int:
    """MAV_CMD_DO_REPOSITION (192): param2 flags (MAV_DO_REPOSITION_FLAGS_CHANGE_MODE: enter
    GUIDED; without it the vehicle must be in GUIDED), param5 latitude, param6 longitude
    (degrees; COMMAND_INT: degE7 in a global frame). param1 speed, param4 yaw and param7
    altitude are not used. Goes to the point, then loiters there."""
    if not v.can_navigate:
        return mav.MAV_RESULT_UNSUPPORTED
    lat, lon = p[4], p[5]
    if frame is not None:
        # COMMAND_INT: x, y are degE7 in every global frame; the *_INT frames are
        # deprecated synonyms (common.xml). MAVSDK's goto_location sends MAV_FRAME_GLOBAL.
        if frame not in mc.FLOWN_GLOBAL_FRAMES:
            return mav.MAV_RESULT_UNSUPPORTED
        lat, lon = lat / 1e7, lon / 1e7
    if not (math.isfinite(lat) and math.isfinite(lon)) or abs(lat) > 90 or abs(lon) > 180:
        return mav.MAV_RESULT_DENIED
    s = v.settings
    north, east = latlon_to_ned(lat, lon, s.origin_lat_deg, s.origin_lon_deg)
    flags = _integer(p[1]) or 0
    if v.mode is not Mode.GUIDED and not flags & mav.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE:
        return mav.MAV_RESULT_DENIED
    return v.goto(north, east)


def do_set_mission_current(v: CommandedVehicle, p: Params, frame: int | None) -> int:
    """MAV_CMD_DO_SET_MISSION_CURRENT (224): param1 item to make current (-1: keep it),
    param2 1 to reset the mission; see :meth:`MissionServer.do_set_mission_current`."""
    return v.set_mission_current(p[0], p[1])


HANDLERS: Mapping[int, Handler] = {
    mav.MAV_CMD_COMPONENT_ARM_DISARM: arm_disarm,
    mav.MAV_CMD_DO_SET_MODE: do_set_mode,
    mav.MAV_CMD_MISSION_START: mission_start,
    mav.MAV_CMD_SET_MESSAGE_INTERVAL: set_message_interval,
    mav.MAV_CMD_REQUEST_MESSAGE: request_message,
    mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: request_autopilot_capabilities,
    mav.MAV_CMD_DO_REPOSITION: do_reposition,
    mav.MAV_CMD_DO_SET_MISSION_CURRENT: do_set_mission_current,
}
"""The commands this vehicle executes; every other one is MAV_RESULT_UNSUPPORTED."""


def execute(v: CommandedVehicle, command: int, p: Params, frame: int | None = None) -> int:
    """Run ``command`` with parameters ``p`` on ``v``; returns the MAV_RESULT."""
    handler = HANDLERS.get(command)
    if handler is None:
        return mav.MAV_RESULT_UNSUPPORTED
    return handler(v, p, frame)


__all__ = ["HANDLERS", "CommandedVehicle", "Handler", "Params", "execute"]
