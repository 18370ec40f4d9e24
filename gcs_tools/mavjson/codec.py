"""Fast MAVLink frame decoding straight to the JSON form of :mod:`gcs_tools.mavjson.schema`.

The logger must keep up with 20,000+ messages/s in one Python process. pymavlink's
``parse_buffer`` plus ``to_dict`` and ``json.dumps`` cost 13-17 us per message here
(measured with ``benchmarks/bench_logger.py --micro``), because it builds a message object
per frame. This module does the same checks (MAVLink 1 and 2 framing, CRC with the
dialect's CRC_EXTRA, zero-padding of truncated MAVLink 2 payloads, signature skipped) and
then formats the JSON text through a per-message ``%``-template whose arguments are picked
from the unpacked payload tuple by one ``operator.itemgetter`` call: a few microseconds.
The output is byte-identical to ``json.dumps(d, separators=(",", ":"))`` of pymavlink's
``to_dict()`` (minus ``mavpackettype``) with non-finite floats as ``null`` (tested); strings
are cut at the first NUL like pymavlink's, but decoded as UTF-8 (pymavlink: ASCII), so
non-ASCII text survives.

The pymavlink message classes remain the one source of truth for layouts and CRC_EXTRA.
"""

from __future__ import annotations

import json
import math
import operator
import types
from collections.abc import Callable
from json.encoder import encode_basestring_ascii
from typing import Any, NamedTuple

from pymavlink.dialects.v20 import common as mavlink2

from autopilot.link.frame import (
    HEADER_LEN_V1,
    HEADER_LEN_V2,
    STX_V1,
    STX_V2,
    V1_OVERHEAD,
    V2_OVERHEAD,
    frame_length,
    header,
    next_start,
)
from gcs_tools.mavjson.schema import (
    UNKNOWN_SCHEMA_NAME,
    FieldLayout,
    message_fields,
    message_schema,
    schema_name,
    unknown_message_schema,
)

try:  # pymavlink depends on fastcrc and uses it when present; so do we
    from fastcrc.crc16 import mcrf4xx as _mcrf4xx
except ImportError:  # pragma: no cover - fallback is pymavlink's own implementation
    _mcrf4xx = None

TIME_FIELDS = (("time_boot_ms", 1_000_000), ("time_usec", 1_000))
"""Fields that carry a message's (sim) time, in order of preference, and ns per unit."""


def _crc16(data: bytes | memoryview, extra: int) -> int:
    """MAVLink's CRC-16/MCRF4XX of ``data`` followed by the CRC_EXTRA byte."""
    if _mcrf4xx is not None:
        return _mcrf4xx(bytes((extra,)), _mcrf4xx(data, 0xFFFF))
    crc = mavlink2.x25crc(bytes(data))  # pragma: no cover
    crc.accumulate(bytes((extra,)))  # pragma: no cover
    return crc.crc  # pragma: no cover


def _finite_or_none(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, list):
        return [_finite_or_none(v) for v in value]
    return value


class MessageCodec:
    """Payload tuple -> JSON bytes / dict / sim time for one message type of a dialect.

    Parameters
    ----------
    msg_cls : type
        pymavlink message class.

    Attributes
    ----------
    msgid, name, crc_extra, size : int, str, int, int
        Message id, name, CRC_EXTRA and full payload size (extensions included) in bytes.
    schema_name : str
        MCAP schema name, ``"mavlink.common.ATTITUDE"``.
    fields : tuple of FieldLayout
        Declaration-order layout.
    time_index, time_scale_ns : int or None, int
        Item index of ``time_boot_ms`` (else ``time_usec``) in the payload tuple and the
        nanoseconds per unit; None if the message has neither.
    """

    def __init__(self, msg_cls: type) -> None:
        self.msg_cls = msg_cls
        self.msgid = int(msg_cls.id)
        self.name = str(msg_cls.msgname)
        self.crc_extra = int(msg_cls.crc_extra)
        self.unpacker = msg_cls.unpacker
        self.size = int(msg_cls.unpacker.size)
        self.schema_name = schema_name(msg_cls)
        self.fields: tuple[FieldLayout, ...] = message_fields(msg_cls)
        self.time_index: int | None = None
        self.time_scale_ns = 0
        by_name = {f.name: f for f in self.fields}
        for fname, scale in TIME_FIELDS:
            f = by_name.get(fname)
            if f is not None and not f.array_length:
                self.time_index, self.time_scale_ns = f.item_offset, scale
                break
        indices: list[int] = []
        parts: list[str] = []
        self._string_slots: list[int] = []
        for f in self.fields:
            key = encode_basestring_ascii(f.name) + ":"
            if f.is_string:
                self._string_slots.append(len(indices))
                indices.append(f.item_offset)
                parts.append(key + "%s")
            elif f.array_length:
                indices.extend(range(f.item_offset, f.item_offset + f.item_count))
                parts.append(key + "[" + ",".join(["%r"] * f.item_count) + "]")
            else:
                indices.append(f.item_offset)
                parts.append(key + "%r")
        self._template = "{" + ",".join(parts) + "}"
        self._nan_base = self._template.count("nan")
        self._inf_base = self._template.count("inf")
        self._pick: Callable[[tuple], tuple] = (
            operator.itemgetter(*indices) if len(indices) > 1
            else (lambda t, _i=indices[0]: (t[_i],)))
        self._has_float = any(f.is_float for f in self.fields)

    def schema(self) -> dict[str, Any]:
        """The JSON Schema of this message's JSON form."""
        return message_schema(self.msg_cls)

    def unpack(self, payload: bytes | memoryview) -> tuple:
        """Unpack a payload, zero-padding a truncated one (MAVLink 2) and ignoring extra bytes."""
        n = len(payload)
        if n < self.size:
            return self.unpacker.unpack(bytes(payload) + bytes(self.size - n))
        return self.unpacker.unpack_from(payload)

    def time_ns(self, values: tuple) -> int | None:
        """The message's own time field in ns, or None if it has none."""
        if self.time_index is None:
            return None
        return values[self.time_index] * self.time_scale_ns

    def as_dict(self, values: tuple) -> dict[str, Any]:
        """Field name -> value, like pymavlink's ``to_dict()`` (NaN kept as float NaN)."""
        out: dict[str, Any] = {}
        for f in self.fields:
            if f.is_string:
                out[f.name] = _decode_chars(values[f.item_offset])
            elif f.array_length:
                out[f.name] = list(values[f.item_offset:f.item_offset + f.item_count])
            else:
                out[f.name] = values[f.item_offset]
        return out

    def json_bytes(self, values: tuple) -> bytes:
        """The JSON form (UTF-8/ASCII bytes) of an unpacked payload."""
        args = self._pick(values)
        if self._string_slots:
            args = list(args)
            for i in self._string_slots:
                args[i] = encode_basestring_ascii(_decode_chars(args[i]))
            args = tuple(args)
        text = self._template % args
        if self._has_float and (text.count("nan") != self._nan_base
                                or text.count("inf") != self._inf_base):
            # a non-finite float (or a string containing "nan"/"inf"): the exact slow path
            d = {k: _finite_or_none(v) for k, v in self.as_dict(values).items()}
            text = json.dumps(d, separators=(",", ":"))
        return text.encode()


def _decode_chars(raw: bytes) -> str:
    """A ``char[N]`` field as text: up to the first NUL, UTF-8, bad bytes as U+FFFD."""
    return raw.split(b"\x00", 1)[0].decode("utf-8", errors="replace")


class UnknownCodec:
    """Stand-in codec for a message id the dialect does not define."""

    schema_name = UNKNOWN_SCHEMA_NAME
    time_index = None

    def __init__(self, msgid: int) -> None:
        self.msgid = msgid
        self.name = f"UNKNOWN_{msgid}"

    def schema(self) -> dict[str, Any]:
        return unknown_message_schema()

    def time_ns(self, values: tuple) -> None:
        return None

    def as_dict(self, values: tuple) -> dict[str, Any]:
        return {"msgid": self.msgid, "payload_hex": bytes(values[0]).hex()}

    def json_bytes(self, values: tuple) -> bytes:
        return json.dumps(self.as_dict(values), separators=(",", ":")).encode()


class Frame(NamedTuple):
    """One decoded MAVLink frame: header fields, the codec of its type and its payload items."""

    sysid: int
    compid: int
    seq: int
    codec: MessageCodec | UnknownCodec
    values: tuple


class FrameDecoder:
    """Split datagrams into MAVLink 1/2 frames, check CRCs and unpack payloads.

    Frames failing the length or CRC check are counted in ``bad_frames`` and skipped (the
    decoder resynchronises on the next start byte). Frames of ids the dialect lacks are
    returned with an :class:`UnknownCodec` when their length is consistent with the datagram.

    Parameters
    ----------
    dialect : module
        A pymavlink v2.0 dialect module (default ``common``, the project's dialect).
    """

    def __init__(self, dialect: types.ModuleType = mavlink2) -> None:
        self.dialect = dialect
        self._codecs: dict[int, MessageCodec | UnknownCodec] = {}
        self.bad_frames = 0
        self.frames = 0

    def codec(self, msgid: int) -> MessageCodec | UnknownCodec:
        """The (cached) codec of message id ``msgid``."""
        codec = self._codecs.get(msgid)
        if codec is None:
            cls = self.dialect.mavlink_map.get(msgid)
            codec = MessageCodec(cls) if cls is not None else UnknownCodec(msgid)
            self._codecs[msgid] = codec
        return codec

    def decode(self, data: bytes) -> list[Frame]:
        """All good frames of one datagram, in order (lengths and header fields:
        :mod:`autopilot.link.frame`)."""
        out: list[Frame] = []
        n = len(data)
        i = 0
        view = memoryview(data)
        while i < n:
            stx = data[i]
            if stx == STX_V2:
                overhead, body = V2_OVERHEAD, i + HEADER_LEN_V2
            elif stx == STX_V1:
                overhead, body = V1_OVERHEAD, i + HEADER_LEN_V1
            else:
                self.bad_frames += 1  # junk before a start byte
                i = next_start(data, i + 1)
                continue
            h = header(data, i) if n - i >= overhead else None
            if h is None:                   # too short for a frame
                self.bad_frames += 1
                break
            end = i + frame_length(data, i)
            if end > n:
                self.bad_frames += 1
                i = next_start(data, i + 1)
                continue
            crc_at = body + h.length
            codec = self._codecs.get(h.msgid) or self.codec(h.msgid)
            if isinstance(codec, MessageCodec):
                crc = data[crc_at] | (data[crc_at + 1] << 8)
                if _crc16(view[i + 1:crc_at], codec.crc_extra) != crc:
                    self.bad_frames += 1
                    i = next_start(data, i + 1)
                    continue
                values = codec.unpack(view[body:crc_at])
            else:
                if end != n and data[end] not in (STX_V1, STX_V2):
                    self.bad_frames += 1
                    i = next_start(data, i + 1)
                    continue
                values = (bytes(view[body:crc_at]),)
            out.append(Frame(h.sysid, h.compid, h.seq, codec, values))
            i = end
        self.frames += len(out)
        return out
