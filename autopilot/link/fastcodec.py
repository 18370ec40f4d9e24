"""Fast MAVLink 2 framing for the three messages of the lockstep loop.

pymavlink needs about 6 us to decode and 3 us to encode one message; the lockstep loop
moves three messages per step (LOCAL_POSITION_NED and ATTITUDE one way,
HIL_ACTUATOR_CONTROLS the other), so that alone would cap the two processes at a few
thousand steps per second. This module frames and checks those three with ``struct`` and
the CRC-16/MCRF4XX (``fastcrc``, which pymavlink itself uses), using pymavlink's own
message metadata (wire format, CRC_EXTRA). Frames are standard MAVLink 2 (payload
zero-truncated as the spec prescribes); the encoders write unsigned frames, which the link
signs when it has a key (:mod:`autopilot.link.signing.signer`); the decoders also take
signed frames, skipping their 13-byte signature without checking it: whoever has a key
verifies a datagram before it gets here. It also encodes the sim's actuator report
(ACTUATOR_OUTPUT_STATUS, every few steps on a truth model) and, with sensor errors on, the
sim's sensor messages (:func:`encode_sensor`, :func:`decode_sensors`: ODOMETRY, ATTITUDE,
GLOBAL_VISION_POSITION_ESTIMATE, every step; pymavlink takes 25 us to encode and 15 us to
decode an ODOMETRY). Anything else is left to pymavlink. Frame lengths and header fields
come from :mod:`autopilot.link.frame`.
"""

from __future__ import annotations

import struct
from collections.abc import Iterator, Sequence
from typing import TYPE_CHECKING

from pymavlink.dialects.v20 import common as mav

from autopilot.link.frame import (
    HEADER_LEN_V2,
    IFLAG_SIGNED,
    STX_V2,
    V2_COMPID,
    V2_INCOMPAT,
    V2_LEN,
    V2_OVERHEAD,
    V2_SYSID,
    frame_length,
)
from autopilot.link.frame import msgid as frame_msgid
from autopilot.link.signing.signer import Signer

try:
    from fastcrc.crc16 import mcrf4xx as _mcrf4xx
except ImportError:  # pragma: no cover - pymavlink's pure-Python CRC
    from pymavlink.generator.mavcrc import x25crc_slow

    if TYPE_CHECKING:
        from typing_extensions import Buffer

    def _mcrf4xx(data: Buffer, initial: int | None = None) -> int:
        c = x25crc_slow()
        if initial is not None:
            c.crc = initial
        c.accumulate(data)
        return c.crc

_HEADER = struct.Struct("<BBBBBBBHB")
_CRC = struct.Struct("<H")

LPN = mav.MAVLink_local_position_ned_message
ATT = mav.MAVLink_attitude_message
HIL = mav.MAVLink_hil_actuator_controls_message
_HIL_STRUCT = struct.Struct("<QQ16fB")     # wire order: time_usec, flags, controls, mode
_F7 = struct.Struct("<Iffffff")            # LOCAL_POSITION_NED and ATTITUDE
assert LPN.unpacker.format == "<Iffffff" and ATT.unpacker.format == "<Iffffff"
assert HIL.unpacker.format == _HIL_STRUCT.format

AOS = mav.MAVLink_actuator_output_status_message
_AOS_STRUCT = struct.Struct("<QI32f")      # time_usec, active, actuator[32]
assert AOS.unpacker.format == _AOS_STRUCT.format

_CRC_EXTRA = {LPN.id: LPN.crc_extra, ATT.id: ATT.crc_extra, HIL.id: HIL.crc_extra}
_ENCODE_CRC_EXTRA = {**_CRC_EXTRA, AOS.id: AOS.crc_extra}   # (AOS is encoded, not decoded)
_EXTRA_BYTE = {m: bytes((e,)) for m, e in _ENCODE_CRC_EXTRA.items()}
_FULL_LEN = {LPN.id: 28, ATT.id: 28, HIL.id: 81}


def _unsigned_or_flagged(msgid: int, payload: bytes, seq: int, sysid: int, compid: int,
                         flags: int) -> bytes:
    """Header, truncated payload and CRC of a MAVLink 2 frame with incompat ``flags``."""
    payload = payload.rstrip(b"\0") or b"\0"
    header = _HEADER.pack(STX_V2, len(payload), flags, 0, seq & 0xFF, sysid, compid,
                          msgid & 0xFFFF, msgid >> 16)
    crc = _mcrf4xx(header[1:] + payload)
    crc = _mcrf4xx(_EXTRA_BYTE[msgid], crc)
    return header + payload + _CRC.pack(crc)


def frame(msgid: int, payload: bytes, seq: int, sysid: int, compid: int,
          signer: Signer | None = None) -> bytes:
    """A MAVLink 2 frame of ``payload`` (already packed in wire order); signed by
    ``signer`` if given (the signed flag set before the CRC is computed, then
    :meth:`Signer.seal`: the same bytes as ``signer.sign`` of the unsigned frame)."""
    if signer is None:
        return _unsigned_or_flagged(msgid, payload, seq, sysid, compid, 0)
    return signer.seal(_unsigned_or_flagged(msgid, payload, seq, sysid, compid, IFLAG_SIGNED))


def encode_state(seq: int, sysid: int, compid: int, time_boot_ms: int, x: float, y: float,
                 z: float, vx: float, vy: float, yaw: float, yawspeed: float,
                 signer: Signer | None = None) -> bytes:
    """LOCAL_POSITION_NED followed by ATTITUDE (seq and seq + 1), one datagram (each frame
    signed by ``signer`` if given, :meth:`Signer.seal_pair`)."""
    flags = 0 if signer is None else IFLAG_SIGNED
    lpn = _unsigned_or_flagged(LPN.id, _F7.pack(time_boot_ms, x, y, z, vx, vy, 0.0), seq,
                               sysid, compid, flags)
    att = _unsigned_or_flagged(ATT.id, _F7.pack(time_boot_ms, 0.0, 0.0, yaw, 0.0, 0.0,
                                                yawspeed), seq + 1, sysid, compid, flags)
    return lpn + att if signer is None else signer.seal_pair(lpn, att)


def encode_hil(seq: int, sysid: int, compid: int, time_usec: int, controls: Sequence[float],
               mode: int, flags: int, signer: Signer | None = None) -> bytes:
    """HIL_ACTUATOR_CONTROLS frame (signed by ``signer`` if given)."""
    return frame(HIL.id, _HIL_STRUCT.pack(time_usec, flags, *controls, mode), seq, sysid, compid,
                 signer)


def encode_actuator_status(seq: int, sysid: int, compid: int, time_usec: int, active: int,
                           actuator: Sequence[float], signer: Signer | None = None) -> bytes:
    """ACTUATOR_OUTPUT_STATUS frame (the sim's actuator report, 32 entries; signed by
    ``signer`` if given): what pymavlink's encoder makes, in a tenth of its time."""
    return frame(AOS.id, _AOS_STRUCT.pack(time_usec, active, *actuator), seq, sysid, compid,
                 signer)


def single_frame_msgid(data: bytes) -> tuple[int, int] | None:
    """``(msgid, sysid)`` if ``data`` is exactly one MAVLink 2 frame (signed or not) by its
    length fields, else None. Nothing is checked beyond the lengths: for skipping a
    datagram unread, never for trusting one."""
    n = len(data)
    if n < V2_OVERHEAD or data[0] != STX_V2 or frame_length(data) != n:
        return None
    return frame_msgid(data), data[V2_SYSID]


def iter_frames(data: bytes) -> Iterator[tuple[int, int, int, bytes]]:
    """Yield ``(msgid, sysid, compid, padded_payload)`` for every MAVLink 2 frame in
    ``data`` whose message is one of the three above and whose CRC is good (unsigned, or
    signed: the signature is skipped, not checked).

    Raises ValueError (having yielded the frames before it) at the first frame that is not
    one of them or is damaged: the caller then hands the whole datagram to pymavlink.
    """
    return _iter_frames(data, _CRC_EXTRA, _FULL_LEN)


def _iter_frames(data: bytes, crc_extra: dict[int, int], full_len: dict[int, int]
                 ) -> Iterator[tuple[int, int, int, bytes]]:
    """:func:`iter_frames` for the messages of ``crc_extra`` (their full payload lengths in
    ``full_len``)."""
    i, n = 0, len(data)
    while i < n:
        end = i + frame_length(data, i)
        if end == i or end > n or data[i] != STX_V2:
            raise ValueError("not a fast frame")
        flags = data[i + V2_INCOMPAT]
        if flags and flags != IFLAG_SIGNED:       # unknown incompat flags
            raise ValueError("not a fast frame")
        msgid = frame_msgid(data, i)
        extra = crc_extra.get(msgid)
        if extra is None:
            raise ValueError("not a fast frame")
        plen = data[i + V2_LEN]
        crc_at = i + HEADER_LEN_V2 + plen
        crc = _mcrf4xx(data[i + 1:crc_at])
        crc = _mcrf4xx(bytes((extra,)), crc)
        if crc != data[crc_at] | (data[crc_at + 1] << 8):
            raise ValueError("bad crc")
        payload = data[i + HEADER_LEN_V2:crc_at]
        full = full_len[msgid]
        if plen < full:
            payload = payload + b"\0" * (full - plen)
        elif plen > full:
            raise ValueError("payload too long")
        yield msgid, data[i + V2_SYSID], data[i + V2_COMPID], payload
        i = end


def decode_state(data: bytes, sysid: int, compid: int | None = None
                 ) -> tuple[int, float, float, float, float, float, float] | None:
    """(time_boot_ms, x, y, vx, vy, yaw, yawspeed) from a datagram holding exactly
    LOCAL_POSITION_NED + ATTITUDE of the same time from ``sysid`` (and ``compid``, if
    given); else None."""
    try:
        frames = list(iter_frames(data))
    except ValueError:
        return None
    if len(frames) != 2 or frames[0][0] != LPN.id or frames[1][0] != ATT.id:
        return None
    if frames[0][1] != sysid or frames[1][1] != sysid:
        return None
    if compid is not None and (frames[0][2] != compid or frames[1][2] != compid):
        return None
    t1, x, y, _z, vx, vy, _vz = _F7.unpack(frames[0][3])
    t2, _r, _p, yaw, _rs, _ps, yawspeed = _F7.unpack(frames[1][3])
    if t1 != t2:
        return None
    return t1, x, y, vx, vy, yaw, yawspeed


def decode_hil(data: bytes) -> tuple[int, int, tuple[float, ...], int, int] | None:
    """(sysid, time_usec, controls tuple, mode, flags) of a datagram holding exactly one
    HIL_ACTUATOR_CONTROLS frame; else None."""
    try:
        frames = list(iter_frames(data))
    except ValueError:
        return None
    if len(frames) != 1 or frames[0][0] != HIL.id:
        return None
    vals = _HIL_STRUCT.unpack(frames[0][3])
    return frames[0][1], vals[0], vals[2:18], vals[18], vals[1]


# -- the sim's sensor messages (autopilot.link.sensors): ODOMETRY, ATTITUDE,
# GLOBAL_VISION_POSITION_ESTIMATE, encoded and decoded from pymavlink's wire layout
ODO = mav.MAVLink_odometry_message
GVPE = mav.MAVLink_global_vision_position_estimate_message
SENSOR_MESSAGES = (ODO, ATT, GVPE)


class _Layout:
    """Wire layout of one message class: its struct and, per field in wire order, the
    (name, first index, array length or 0) in the flat tuple of values."""

    def __init__(self, cls) -> None:
        self.cls = cls
        self.struct = struct.Struct(cls.unpacker.format)
        self.fields: list[tuple[str, int, int]] = []
        i = 0
        for name, n in zip(cls.ordered_fieldnames, cls.array_lengths, strict=True):
            self.fields.append((name, i, n))
            i += n or 1

    def pack(self, values: dict) -> bytes:
        flat: list = []
        for name, _, n in self.fields:
            v = values[name]
            if n:
                flat.extend(v)
            else:
                flat.append(v)
        return self.struct.pack(*flat)

    def unpack(self, payload: bytes) -> dict:
        flat = self.struct.unpack(payload)
        return {name: (list(flat[i:i + n]) if n else flat[i]) for name, i, n in self.fields}


_LAYOUT = {cls.id: _Layout(cls) for cls in SENSOR_MESSAGES}
_SENSOR_EXTRA = {cls.id: cls.crc_extra for cls in SENSOR_MESSAGES}
_SENSOR_FULL = {cls.id: cls.unpacker.size for cls in SENSOR_MESSAGES}
_EXTRA_BYTE.update({cls.id: bytes((cls.crc_extra,)) for cls in SENSOR_MESSAGES})


def encode_sensor(cls, seq: int, sysid: int, compid: int, values: dict,
                  signer: Signer | None = None) -> bytes:
    """A frame of ``cls`` (one of :data:`SENSOR_MESSAGES`) with the fields ``values``
    (every field by name, arrays as sequences of their length; the keyword arguments of
    pymavlink's encoder): the bytes pymavlink's ``pack`` makes."""
    return frame(cls.id, _LAYOUT[cls.id].pack(values), seq, sysid, compid, signer)


def decode_sensors(data: bytes, sysid: int) -> list[tuple[int, str, dict]] | None:
    """``(compid, message name, fields)`` of every frame of a datagram made only of good
    :data:`SENSOR_MESSAGES` frames from ``sysid`` (the field values as pymavlink decodes
    them: arrays as lists); None otherwise (then pymavlink takes the datagram)."""
    try:
        frames = list(_iter_frames(data, _SENSOR_EXTRA, _SENSOR_FULL))
    except ValueError:
        return None
    out = []
    for msgid, sid, compid, payload in frames:
        if sid != sysid:
            return None
        layout = _LAYOUT[msgid]
        out.append((compid, layout.cls.msgname, layout.unpack(payload)))
    return out or None
