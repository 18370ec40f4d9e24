"""The vehicle's command table: MAV_CMD number -> handler (COMMAND_LONG and COMMAND_INT).

Each handler checks every parameter it uses before it uses any (every field of a network
message is untrusted): finite, in its range, an exact integer where an integer is meant
(custom mode 7.9 is refused, not taken as 7). NaN is taken only where it means "not given"
(an optional parameter, as MAVSDK sends them); parameters a handler does not use are not
read. A refused parameter raises :class:`CommandRefused`, which :func:`execute` answers
with MAV_RESULT_DENIED and a STATUSTEXT naming the parameter (``MAV_CMD_DO_SET_MODE
refused: param2 (custom mode) 7.9: expected an integer in 0..4294967295``). Then the handler
asks the vehicle, through :class:`CommandedVehicle`, to act, and returns the MAV_RESULT of
the COMMAND_ACK. A command missing from :data:`HANDLERS` is MAV_RESULT_UNSUPPORTED.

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

    def goto(self, north: float, east: float, what: str = "target") -> int:
        """Enter GUIDED towards (north, east) in m; a target beyond the range limit is
        MAV_RESULT_DENIED with a STATUSTEXT naming ``what``."""
        ...

    def set_mission_current(self, seq: float, reset: float) -> int: ...


Handler = Callable[[CommandedVehicle, Params, "int | None"], int]

UINT24_MAX = (1 << 24) - 1      # MAVLink 2 message ids are 24-bit
UINT32_MAX = (1 << 32) - 1
FORCE_MAGIC = 21196.0            # COMPONENT_ARM_DISARM param2: force (common.xml)
MAX_INTERVAL_US = 86_400e6       # a day: the longest SET_MESSAGE_INTERVAL taken


class CommandRefused(ValueError):
    """A command parameter is refused; the text names it, e.g. ``param2 (custom mode) 7.9:
    expected an integer``. :func:`execute` turns it into MAV_RESULT_DENIED + STATUSTEXT."""


def _name(i: int, what: str) -> str:
    return f"param{i + 1} ({what})"


def _integer(p: Params, i: int, what: str, lo: int, hi: int,
             absent: int | None = None) -> int:
    """param ``i + 1`` as an exact integer in ``lo..hi``; NaN gives ``absent`` if that is
    not None (a parameter whose omission has a meaning). Raises CommandRefused."""
    x = p[i]
    if math.isnan(x) and absent is not None:
        return absent
    if not math.isfinite(x) or x != math.floor(x) or not lo <= x <= hi:
        raise CommandRefused(f"{_name(i, what)} {x:g}: expected an integer in {lo}..{hi}")
    return int(x)


def _choice(p: Params, i: int, what: str, allowed: tuple[float, ...],
            nan_ok: bool = False) -> float:
    """param ``i + 1``, one of ``allowed`` (NaN too if ``nan_ok``). Raises CommandRefused."""
    x = p[i]
    if x in allowed or (nan_ok and math.isnan(x)):
        return x
    words = ", ".join(f"{a:g}" for a in allowed) + (" or NaN" if nan_ok else "")
    raise CommandRefused(f"{_name(i, what)} {x:g}: expected {words}")


def arm_disarm(v: CommandedVehicle, p: Params, frame: int | None) -> int:
    """MAV_CMD_COMPONENT_ARM_DISARM (400): param1 1 to arm, 0 to disarm; param2 0 or 21196
    (force; NaN: not given) changes nothing here. Arming needs a vehicle state."""
    arm = _choice(p, 0, "arm", (0.0, 1.0))
    _choice(p, 1, "force", (0.0, FORCE_MAGIC), nan_ok=True)
    return v.arm(arm == 1.0)


def do_set_mode(v: CommandedVehicle, p: Params, frame: int | None) -> int:
    """MAV_CMD_DO_SET_MODE (176): param1 base mode (an integer 0..255 with
    MAV_MODE_FLAG_CUSTOM_MODE_ENABLED), param2 custom mode (exactly one of :class:`Mode`:
    7.9 is refused, not taken as 7), param3 custom sub mode (an integer; NaN: 0): non-zero
    means PX4's (main, sub) encoding, taken only for the pairs of :data:`PX4_MODES`."""
    base = _integer(p, 0, "base mode", 0, 255)
    if not base & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
        raise CommandRefused(f"{_name(0, 'base mode')} {base}: needs "
                             "MAV_MODE_FLAG_CUSTOM_MODE_ENABLED (1)")
    custom = _integer(p, 1, "custom mode", 0, UINT32_MAX)
    sub = _integer(p, 2, "custom sub mode", 0, UINT32_MAX, absent=0)
    if sub != 0:
        # e.g. MAVSDK's start mission (4, 4) for a generic autopilot; read as ours, 4 would
        # be GUIDED.
        mode = PX4_MODES.get((custom, sub))
        if mode is None:
            raise CommandRefused(f"PX4 mode ({custom}, {sub}) is not one of this vehicle's "
                                 "(without a sub mode: 3 AUTO, 4 GUIDED, 7 LOITER, 19 STANDBY)")
        return v.set_mode(mode)
    mode = Mode.from_custom(custom)
    if mode is None:
        raise CommandRefused(f"{_name(1, 'custom mode')} {custom}: expected 3 AUTO, 4 GUIDED, "
                             "7 LOITER or 19 STANDBY")
    return v.set_mode(mode)


def mission_start(v: CommandedVehicle, p: Params, frame: int | None) -> int:
    """MAV_CMD_MISSION_START (300): param1 first item (an integer 0..65535; 0 or NaN: from
    the current item), param2 last item (an integer 0..65535 or NaN; not used: the mission
    runs to its end). Needs a mission (or the analytic reference) and an armed vehicle;
    enters AUTO."""
    first = _integer(p, 0, "first item", 0, 65535, absent=0)
    _integer(p, 1, "last item", 0, 65535, absent=0)
    return v.start_mission(first if first >= 1 else None)


def set_message_interval(v: CommandedVehicle, p: Params, frame: int | None) -> int:
    """MAV_CMD_SET_MESSAGE_INTERVAL (511): param1 message id (an integer 0..2^24-1), param2
    interval in us (-1: off, 0: the default, else 0 < interval <= one day); see
    :class:`TelemetrySchedule`. param7 (response target) is not used."""
    msgid = _integer(p, 0, "message id", 0, UINT24_MAX)
    interval = p[1]
    if not (interval in (-1.0, 0.0) or 0.0 < interval <= MAX_INTERVAL_US):
        raise CommandRefused(f"{_name(1, 'interval')} {interval:g} us: expected -1, 0 or "
                             f"0 < interval <= {MAX_INTERVAL_US:g}")
    return v.telemetry.set_message_interval(msgid, interval)


def request_message(v: CommandedVehicle, p: Params, frame: int | None) -> int:
    """MAV_CMD_REQUEST_MESSAGE (512): param1 message id (an integer 0..2^24-1; param2..7,
    the message's own parameters and the response target, are not used); the message
    follows the COMMAND_ACK."""
    return v.telemetry.request(_integer(p, 0, "message id", 0, UINT24_MAX))


def request_autopilot_capabilities(v: CommandedVehicle, p: Params, frame: int | None) -> int:
    """MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES (520): param1 1 to request; answered with
    AUTOPILOT_VERSION after the COMMAND_ACK (deprecated; older ground stations send it)."""
    _choice(p, 0, "request", (1.0,))
    return v.telemetry.request(mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION)


def do_reposition(v: CommandedVehicle, p: Params, frame: int | None) -> int:
    """MAV_CMD_DO_REPOSITION (192): param2 flags (an integer bitmask, NaN: 0;
    MAV_DO_REPOSITION_FLAGS_CHANGE_MODE: enter GUIDED; without it the vehicle must be in
    GUIDED), param5 latitude, param6 longitude (degrees; COMMAND_INT: degE7 in a global
    frame), within the range limit of the origin. param1 speed, param4 yaw and param7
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
    if not (math.isfinite(lat) and abs(lat) <= 90):
        raise CommandRefused(f"{_name(4, 'latitude')} {lat:g}: expected -90..90 degrees")
    if not (math.isfinite(lon) and abs(lon) <= 180):
        raise CommandRefused(f"{_name(5, 'longitude')} {lon:g}: expected -180..180 degrees")
    flags = _integer(p, 1, "flags", 0, UINT24_MAX, absent=0)
    s = v.settings
    north, east = latlon_to_ned(lat, lon, s.origin_lat_deg, s.origin_lon_deg)
    if v.mode is not Mode.GUIDED and not flags & mav.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE:
        raise CommandRefused(f"{_name(1, 'flags')} {flags}: not in GUIDED, and "
                             "MAV_DO_REPOSITION_FLAGS_CHANGE_MODE (1) not set")
    return v.goto(north, east, "param5/param6 (latitude, longitude)")


def do_set_mission_current(v: CommandedVehicle, p: Params, frame: int | None) -> int:
    """MAV_CMD_DO_SET_MISSION_CURRENT (224): param1 item to make current (an integer >= 0;
    -1: keep it), param2 1 to reset the mission, 0 (or NaN) not to; see
    :meth:`MissionServer.do_set_mission_current`."""
    seq = _integer(p, 0, "item", -1, 65535)
    reset = _choice(p, 1, "reset", (0.0, 1.0), nan_ok=True)
    return v.set_mission_current(float(seq), 1.0 if reset == 1.0 else 0.0)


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


def command_name(command: int) -> str:
    """``MAV_CMD_DO_SET_MODE`` for 176, ``MAV_CMD 12345`` for a number common.xml lacks."""
    entry = mav.enums["MAV_CMD"].get(command)
    return entry.name if entry is not None else f"MAV_CMD {command}"


def execute(v: CommandedVehicle, command: int, p: Params, frame: int | None = None) -> int:
    """Run ``command`` with parameters ``p`` on ``v``; returns the MAV_RESULT. A refused
    parameter (:class:`CommandRefused`) is MAV_RESULT_DENIED with a STATUSTEXT naming it."""
    handler = HANDLERS.get(command)
    if handler is None:
        return mav.MAV_RESULT_UNSUPPORTED
    try:
        return handler(v, p, frame)
    except CommandRefused as exc:
        v.statustext(f"{command_name(command)} refused: {exc}", mav.MAV_SEVERITY_WARNING)
        return mav.MAV_RESULT_DENIED


__all__ = ["HANDLERS", "CommandRefused", "CommandedVehicle", "Handler", "Params",
           "command_name", "execute"]
