"""One MAVLink mission item in MISSION_ITEM_INT form: the type both the mission model and the
mission microservice (:mod:`autopilot.mission.protocol`) speak.

Spec: common.xml MISSION_ITEM_INT; https://mavlink.io/en/services/mission.html
(*Frames & Positional Information*, *Deprecated Types: MISSION_ITEM*).

The module is pure: pymavlink is imported only inside the two methods that build pymavlink
messages (:meth:`MissionItemInt.to_int_msg`, :meth:`MissionItemInt.to_legacy_msg`), so the
mission model can use the type without it.

Within :mod:`autopilot.mission` the type is ``MissionItemInt`` (``MissionItem`` there is the
model's ``Waypoint | SpeedChange | Loiter``); :mod:`autopilot.mission.protocol` exports the
same class as ``MissionItem``.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import struct
from dataclasses import dataclass
from typing import Any

from autopilot.mission import constants as mc
from autopilot.mission.model import MissionError

INT32_MIN = -(2**31)
INT32_MAX = 2**31 - 1
UINT8_MAX = 255
UINT16_MAX = 65535

# Integer fields with the range of their MAVLink type, in wire order.
_INT_RANGES = (
    ("seq", 0, UINT16_MAX, "uint16"), ("frame", 0, UINT8_MAX, "uint8"),
    ("command", 0, UINT16_MAX, "uint16"), ("current", 0, UINT8_MAX, "uint8"),
    ("autocontinue", 0, UINT8_MAX, "uint8"), ("x", INT32_MIN, INT32_MAX, "int32"),
    ("y", INT32_MIN, INT32_MAX, "int32"), ("mission_type", 0, UINT8_MAX, "uint8"),
)
_INT_FIELDS = tuple(name for name, *_ in _INT_RANGES)
_FLOAT_FIELDS = ("param1", "param2", "param3", "param4", "z")
_MESSAGE_FIELDS = ("seq", "frame", "command", "current", "autocontinue", *_FLOAT_FIELDS[:4],
                   "x", "y", "z")


class MissionItemTypeError(MissionError, TypeError):
    """A MISSION_ITEM_INT field of the wrong type (a :class:`MissionError` that is also a
    ``TypeError``); an integer out of its MAVLink range is a plain :class:`MissionError`."""


def _is_integer(value: object) -> bool:
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


def _f32_bits(value: float) -> bytes:
    return struct.pack("<f", value)


@dataclass(frozen=True)
class MissionItemInt:
    """The fields of MAVLink MISSION_ITEM_INT (without target system/component), in the
    message's order.

    Attributes
    ----------
    seq : int
        Position in the mission (uint16). A client sends item i with seq i whatever this
        field says; the server stores seq == index.
    frame : int
        MAV_FRAME of x, y, z (uint8).
    command : int
        MAV_CMD (uint16).
    current : int
        1 if this is the current item (meaningful on download).
    autocontinue : int
        1: continue to the next item when this one completes; 0: pause.
    param1, param2, param3, param4 : float
        Command parameters (float32 on the wire; NaN means "use the default").
    x, y : int
        int32. Global frames: latitude/longitude in degrees * 1e7. Local frames (e.g.
        MAV_FRAME_LOCAL_NED): metres * 1e4. MAV_FRAME_MISSION: the raw integer
        param5/param6. INT32_MAX means "unset".
    z : float
        float32: altitude in metres (global frames, up), z in metres (local frames; depth
        in MAV_FRAME_LOCAL_NED), or raw param7.
    mission_type : int
        MAV_MISSION_TYPE (0: flight plan).

    Floats are coerced with ``float`` and ints with ``int`` (numpy scalars are fine); ints
    are range-checked so that every item packs. A bad field raises :class:`MissionError`
    naming the item (``seq``), the field and what was expected (a wrong type:
    :class:`MissionItemTypeError`, also a ``TypeError``).
    ``as_dict()`` gives keyword arguments for pymavlink's ``mission_item_int_send``.
    """

    seq: int = 0
    frame: int = mc.MAV_FRAME_GLOBAL_INT
    command: int = mc.MAV_CMD_NAV_WAYPOINT
    current: int = 0
    autocontinue: int = 1
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    x: int = 0
    y: int = 0
    z: float = 0.0
    mission_type: int = mc.MAV_MISSION_TYPE_MISSION

    def __post_init__(self) -> None:
        seq = self.seq
        index = int(seq) if _is_integer(seq) and 0 <= seq <= UINT16_MAX else None
        for name, lo, hi, ctype in _INT_RANGES:
            value = getattr(self, name)
            if not _is_integer(value):
                raise MissionItemTypeError(name, "an integer", value, index=index)
            if not lo <= value <= hi:
                raise MissionError(name, f"an integer in {lo}..{hi} ({ctype})", value,
                                   index=index)
            object.__setattr__(self, name, int(value))
        for name in _FLOAT_FIELDS:
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, numbers.Real):
                raise MissionItemTypeError(name, "a number", value, index=index)
            object.__setattr__(self, name, float(value))

    @classmethod
    def from_message(cls, msg: Any) -> MissionItemInt:
        """The item carried by a decoded MISSION_ITEM_INT message (any object with its
        attributes; ``mission_type`` is 0 when absent, as in MAVLink 1)."""
        return cls(**{name: getattr(msg, name) for name in _MESSAGE_FIELDS},
                   mission_type=getattr(msg, "mission_type", mc.MAV_MISSION_TYPE_MISSION))

    from_int_msg = from_message

    def as_dict(self) -> dict[str, Any]:
        """The fields as a dict (keyword arguments of ``mission_item_int_send``)."""
        return dataclasses.asdict(self)

    def replace(self, **changes: Any) -> MissionItemInt:
        """A copy with some fields changed (``dataclasses.replace``, validated again)."""
        return dataclasses.replace(self, **changes)

    def wire_equal(self, other: MissionItemInt) -> bool:
        """True if both items encode to the same MISSION_ITEM_INT payload (float32 bits
        compared, so NaN equals NaN and 0.1 equals float32(0.1))."""
        return (all(getattr(self, n) == getattr(other, n) for n in _INT_FIELDS)
                and all(_f32_bits(getattr(self, n)) == _f32_bits(getattr(other, n))
                        for n in _FLOAT_FIELDS))

    def to_int_msg(self, target_system: int, target_component: int, *,
                   seq: int | None = None, current: int | None = None,
                   mission_type: int | None = None):
        """A pymavlink MISSION_ITEM_INT message for this item (``seq``/``current``/
        ``mission_type`` override the item's own fields)."""
        from pymavlink.dialects.v20 import common as mavlink2  # only here: the module is pure

        return mavlink2.MAVLink_mission_item_int_message(
            target_system, target_component, self.seq if seq is None else seq, self.frame,
            self.command, self.current if current is None else current, self.autocontinue,
            self.param1, self.param2, self.param3, self.param4, self.x, self.y, self.z,
            self.mission_type if mission_type is None else mission_type)

    def to_legacy_msg(self, target_system: int, target_component: int, *,
                      seq: int | None = None, current: int | None = None):
        """A (deprecated) pymavlink MISSION_ITEM message: x/y unscaled back to degrees or
        metres (INT32_MAX, "unset", becomes NaN, the float form's "unset"), with the scale
        of :func:`autopilot.mission.constants.position_scale`.

        Degrees in a float32 keep about 7 significant digits (~0.5 m at 45 deg), which is
        why MISSION_ITEM is deprecated.
        """
        from pymavlink.dialects.v20 import common as mavlink2  # only here: the module is pure

        scale = mc.position_scale(self.frame) or 1.0
        x = math.nan if self.x == INT32_MAX else self.x / scale
        y = math.nan if self.y == INT32_MAX else self.y / scale
        return mavlink2.MAVLink_mission_item_message(
            target_system, target_component, self.seq if seq is None else seq, self.frame,
            self.command, self.current if current is None else current, self.autocontinue,
            self.param1, self.param2, self.param3, self.param4, x, y, self.z,
            self.mission_type)


__all__ = ["INT32_MAX", "INT32_MIN", "UINT16_MAX", "UINT8_MAX", "MissionItemInt",
           "MissionItemTypeError"]
