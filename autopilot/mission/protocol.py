"""What both ends of the MAVLink mission microservice share (vehicle server, ground client).

Spec: https://mavlink.io/en/services/mission.html (the "Mission Protocol" page); section
names below are that page's headings: *Upload a Mission to the Vehicle* [upload],
*Download a Mission from the Vehicle* [download], *Set Current Mission Item* [current],
*Clear Missions* [clear], *Canceling Operations* [cancel], *Timeouts and Retries* [timeout],
*Errors/Completion* [errors], *Frames & Positional Information* [frames], *Deprecated
Types: MISSION_ITEM* [legacy]; message and enum texts are those of pymavlink 2.4.50's
``common.xml``.

Here: `MissionItem` (the MISSION_ITEM_INT form of an item:
:class:`autopilot.mission.item.MissionItemInt`, the class the mission model converts, under
the protocol's name), the frame sets and position scaling [frames] (from
:mod:`autopilot.mission.constants`), the MISSION_ITEM <-> MISSION_ITEM_INT conversion
[legacy], the MAV_MISSION_RESULT words, `MissionRefused`, and the STATUSTEXT wording a
refusal is explained with (``mission item <seq>: <reason>``). The vehicle side is
:mod:`autopilot.mission.server`, the ground side :mod:`gcs_tools.mission.client`.
"""


from __future__ import annotations

import logging
import math
import numbers
import re
from types import MappingProxyType

from pymavlink.dialects.v20 import common as mavlink2

from autopilot.mission.constants import position_scale
from autopilot.mission.item import INT32_MAX, INT32_MIN, UINT16_MAX
from autopilot.mission.item import MissionItemInt as MissionItem

_log = logging.getLogger(__name__)

MISSION_TYPE_MISSION = mavlink2.MAV_MISSION_TYPE_MISSION
MISSION_TYPE_ALL = mavlink2.MAV_MISSION_TYPE_ALL

RESULT_WORDS = MappingProxyType({
    mavlink2.MAV_MISSION_ACCEPTED: "mission accepted",
    mavlink2.MAV_MISSION_ERROR:
        "generic error, or the vehicle is not accepting mission commands right now (busy)",
    mavlink2.MAV_MISSION_UNSUPPORTED_FRAME: "coordinate frame is not supported",
    mavlink2.MAV_MISSION_UNSUPPORTED: "command or mission type is not supported",
    mavlink2.MAV_MISSION_NO_SPACE: "mission has more items than the vehicle can store",
    mavlink2.MAV_MISSION_INVALID: "one of the parameters has an invalid value",
    mavlink2.MAV_MISSION_INVALID_PARAM1: "param1 is invalid",
    mavlink2.MAV_MISSION_INVALID_PARAM2: "param2 is invalid",
    mavlink2.MAV_MISSION_INVALID_PARAM3: "param3 is invalid",
    mavlink2.MAV_MISSION_INVALID_PARAM4: "param4 is invalid",
    mavlink2.MAV_MISSION_INVALID_PARAM5_X: "x/latitude (param5) is invalid",
    mavlink2.MAV_MISSION_INVALID_PARAM6_Y: "y/longitude (param6) is invalid",
    mavlink2.MAV_MISSION_INVALID_PARAM7: "z/altitude (param7) is invalid",
    mavlink2.MAV_MISSION_INVALID_SEQUENCE: "mission item received out of sequence",
    mavlink2.MAV_MISSION_DENIED: "not accepting mission commands from this partner",
    mavlink2.MAV_MISSION_OPERATION_CANCELLED: "the mission operation was cancelled",
})
"""Plain words for each MAV_MISSION_RESULT (after common.xml's descriptions)."""

_PARAM_RESULTS = (
    mavlink2.MAV_MISSION_INVALID_PARAM1, mavlink2.MAV_MISSION_INVALID_PARAM2,
    mavlink2.MAV_MISSION_INVALID_PARAM3, mavlink2.MAV_MISSION_INVALID_PARAM4,
)
_REFUSAL_RE = re.compile(r"^mission item (\d+): (.+)$", re.S)
SET_CURRENT_REFUSED = "mission set current refused"
"""Start of the STATUSTEXT a refused MISSION_SET_CURRENT is answered with [current]."""


def result_name(code: int) -> str:
    """The MAV_MISSION_RESULT enum name of ``code`` (``MAV_MISSION_RESULT(99)`` if unknown)."""
    entry = mavlink2.enums["MAV_MISSION_RESULT"].get(code)
    if entry is None or code == mavlink2.MAV_MISSION_RESULT_ENUM_END:
        return f"MAV_MISSION_RESULT({code})"
    return entry.name


def is_error_result(code: int) -> bool:
    """True for a MAV_MISSION_RESULT that reports a failure (every known code but ACCEPTED)."""
    return code in RESULT_WORDS and code != mavlink2.MAV_MISSION_ACCEPTED


def describe_result(code: int, seq: int | None = None, reason: str | None = None) -> str:
    """One line for a MAV_MISSION_RESULT, e.g.

    ``'MAV_MISSION_INVALID_PARAM5_X: item 3: x/latitude is invalid (NaN or inf)'``.

    Parameters
    ----------
    code : int
        MAV_MISSION_RESULT value (MISSION_ACK.type).
    seq : int or None
        The offending item, when known.
    reason : str or None
        The vehicle's own explanation; the enum's plain words are used when it is missing.
    """
    words = reason or RESULT_WORDS.get(code, "unknown mission result")
    where = f"item {seq}: " if seq is not None else ""
    return f"{result_name(code)}: {where}{words}"


def refusal_text(seq: int | None, reason: str) -> str:
    """The STATUSTEXT wording of a refusal: ``'mission item 3: <reason>'`` (or
    ``'mission refused: <reason>'`` when no single item is at fault)."""
    if seq is None:
        return f"mission refused: {reason}"
    return f"mission item {seq}: {reason}"


def parse_refusal_text(text: str) -> tuple[int, str] | None:
    """Inverse of `refusal_text` for the per-item form: ``(seq, reason)`` or None."""
    m = _REFUSAL_RE.match(text)
    if m is None:
        return None
    return int(m.group(1)), m.group(2)


def check_int(name: str, value: object, lo: int, hi: int) -> int:
    """``value`` as an int in lo..hi (numpy integers welcome), else TypeError/ValueError."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name}: expected an int, got {value!r}")
    value = int(value)
    if not lo <= value <= hi:
        raise ValueError(f"{name}: {value} outside {lo}..{hi}")
    return value


class MissionRefused(Exception):
    """A refusal of a mission or an item, with the MAV_MISSION_RESULT the ACK carries.

    The validator raises (or returns) one to refuse a mission; the server builds them for
    the checks it makes itself.

    Parameters
    ----------
    result : int
        MAV_MISSION_RESULT error code (not MAV_MISSION_ACCEPTED).
    seq : int or None
        The offending item (index in the mission), if one is at fault.
    reason : str
        Short words for a person ("x/latitude is invalid (NaN or inf)"); sent in a
        STATUSTEXT as ``mission item <seq>: <reason>``.
    """

    def __init__(self, result: int, seq: int | None = None, reason: str = "") -> None:
        if not is_error_result(result):
            raise ValueError(f"MissionRefused: result {result} is not a MAV_MISSION_RESULT "
                             "error code")
        if seq is not None:
            check_int("MissionRefused.seq", seq, 0, UINT16_MAX)
        self.result = result
        self.seq = seq
        self.reason = reason or RESULT_WORDS[result]
        super().__init__(describe_result(result, seq, self.reason))


def check_item(item: MissionItem) -> MissionRefused | None:
    """The protocol-level checks every arriving item gets, before any validator.

    - param1..param4: NaN is accepted (common.xml, MISSION_ITEM_INT: "NaN ... may be used
      in float ... params to indicate optional/default values"); +-inf is refused with
      MAV_MISSION_INVALID_PARAM1..4 (no command gives inf a meaning).
    - z (param7): NaN or inf is refused with MAV_MISSION_INVALID_PARAM7 (a deviation from
      the "NaN = default" rule: a vehicle must never guess an altitude/depth). In
      MAV_FRAME_MISSION z is no position (e.g. MAV_CMD_DO_CHANGE_SPEED, which MAVSDK
      sends with z = NaN), so there only inf is refused.
    - x, y are integers here and always finite (INT32_MAX, "unset", goes to the validator).
    """
    for k, code in enumerate(_PARAM_RESULTS, start=1):
        if math.isinf(getattr(item, f"param{k}")):
            return MissionRefused(code, item.seq, f"param{k} is invalid (inf)")
    if item.frame == mavlink2.MAV_FRAME_MISSION and math.isnan(item.z):
        return None
    if not math.isfinite(item.z):
        return MissionRefused(mavlink2.MAV_MISSION_INVALID_PARAM7, item.seq,
                              "z/altitude is invalid (NaN or inf)")
    return None


def _scaled(value: float, scale: float, code: int, seq: int, what: str,
            nan_as_unset: bool) -> int:
    if nan_as_unset and math.isnan(value):
        return INT32_MAX
    if not math.isfinite(value):
        raise MissionRefused(code, seq, f"{what} is invalid (NaN or inf)")
    scaled = round(value * scale)
    if not INT32_MIN <= scaled <= INT32_MAX:
        raise MissionRefused(code, seq, f"{what} is out of range ({value:g})")
    return scaled


def item_from_legacy(msg, *, nan_as_unset: bool = False) -> MissionItem:
    """Convert a decoded (deprecated) MISSION_ITEM to the MISSION_ITEM_INT form [legacy].

    x/y become round(x * 1e7) for global frames (degrees -> degE7) and round(x * 1e4) for
    local frames (metres -> 1e-4 m), and round(x) for MAV_FRAME_MISSION [frames]; the
    frame number is kept. With ``nan_as_unset`` a NaN x/y becomes INT32_MAX (the INT
    form's "unset"; what a GCS does with a downloaded item) instead of being refused.

    Raises
    ------
    MissionRefused
        MAV_MISSION_INVALID_PARAM5_X / _PARAM6_Y for a NaN, inf or out-of-int32 x / y (the
        float form's "NaN = unset" is refused, like a NaN z), MAV_MISSION_UNSUPPORTED_FRAME
        for a frame without a known scale.
    """
    seq = msg.seq
    scale = position_scale(msg.frame)
    if scale is None:
        raise MissionRefused(mavlink2.MAV_MISSION_UNSUPPORTED_FRAME, seq,
                             f"frame {msg.frame} is not supported")
    for k, code in enumerate(_PARAM_RESULTS, start=1):
        if math.isinf(getattr(msg, f"param{k}")):
            raise MissionRefused(code, seq, f"param{k} is invalid (inf)")
    x = _scaled(msg.x, scale, mavlink2.MAV_MISSION_INVALID_PARAM5_X, seq, "x/latitude",
                nan_as_unset)
    y = _scaled(msg.y, scale, mavlink2.MAV_MISSION_INVALID_PARAM6_Y, seq, "y/longitude",
                nan_as_unset)
    return MissionItem(command=msg.command, frame=msg.frame, param1=msg.param1,
                       param2=msg.param2, param3=msg.param3, param4=msg.param4, x=x, y=y,
                       z=msg.z, autocontinue=msg.autocontinue, current=msg.current, seq=seq,
                       mission_type=getattr(msg, "mission_type", MISSION_TYPE_MISSION))


