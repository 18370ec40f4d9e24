"""The MAVLink frame header: its layout, a frame's length, a datagram split into frames.

The one place that knows where a frame starts and ends (mavlink.io "Serialization",
"Packet Format"); every reader of raw frames (the signer and verifier of
:mod:`autopilot.link.signing`, :mod:`autopilot.link.fastcodec`,
:func:`autopilot.link.udp.is_lockstep_traffic`, the sim's command intake, the logger's
decoder ``gcs_tools.mavjson``) takes the lengths and fields from here. Raw bytes only: no
CRC check (that needs each message's CRC_EXTRA), no payload decoding.

MAVLink 2 frame (``STX_V2``)::

    0 STX  1 len  2 incompat  3 compat  4 seq  5 sysid  6 compid  7-9 msgid (24 bit LE)
    10 payload (len bytes)  checksum (2)  [signature (13) if incompat & IFLAG_SIGNED]

MAVLink 1 frame (``STX_V1``)::

    0 STX  1 len  2 seq  3 sysid  4 compid  5 msgid  6 payload (len bytes)  checksum (2)

The ``V2_*`` and ``V1_*`` offsets are for the loops that read a field of a frame whose
bounds :func:`frame_length` or :func:`split_frames` already gave (a verifier picks the key
by ``frame[V2_SYSID]``); anything else reads :func:`header`.
"""

from __future__ import annotations

from typing import NamedTuple

STX_V2 = 0xFD
"""Start byte of a MAVLink 2 frame."""
STX_V1 = 0xFE
"""Start byte of a MAVLink 1 frame."""
HEADER_LEN_V2 = 10
"""MAVLink 2 header bytes, start byte included."""
HEADER_LEN_V1 = 6
"""MAVLink 1 header bytes, start byte included."""
CHECKSUM_LEN = 2
"""CRC-16/MCRF4XX after the payload (little endian)."""
IFLAG_SIGNED = 0x01
"""Incompat flag of a signed MAVLink 2 frame (MAVLINK_IFLAG_SIGNED)."""
SIGNATURE_LEN = 13
"""Bytes a signature adds to a MAVLink 2 frame: link id 1, timestamp 6, signature 6."""
V2_OVERHEAD = HEADER_LEN_V2 + CHECKSUM_LEN
"""Bytes of an unsigned MAVLink 2 frame besides its payload (12)."""
V1_OVERHEAD = HEADER_LEN_V1 + CHECKSUM_LEN
"""Bytes of a MAVLink 1 frame besides its payload (8)."""
SIGNED_V2_OVERHEAD = V2_OVERHEAD + SIGNATURE_LEN
"""Bytes of a signed MAVLink 2 frame besides its payload (25)."""
MAX_PAYLOAD_LEN = 255
"""The length byte's range: the longest payload."""

V2_LEN, V2_INCOMPAT, V2_COMPAT, V2_SEQ, V2_SYSID, V2_COMPID, V2_MSGID = 1, 2, 3, 4, 5, 6, 7
"""Offsets of the MAVLink 2 header fields from the start byte (msgid: 3 bytes, LE)."""
V1_LEN, V1_SEQ, V1_SYSID, V1_COMPID, V1_MSGID = 1, 2, 3, 4, 5
"""Offsets of the MAVLink 1 header fields from the start byte."""


class Header(NamedTuple):
    """The fields of one frame header (MAVLink 1: ``incompat`` and ``compat`` are 0)."""

    version: int         # 1 or 2
    length: int          # payload bytes as sent (MAVLink 2: trailing zeros truncated)
    incompat: int
    compat: int
    seq: int
    sysid: int
    compid: int
    msgid: int


def frame_length(data: bytes, start: int = 0) -> int:
    """Length in bytes of the frame starting at ``data[start]`` as its header says
    (signature included if flagged), or 0 if no frame header starts there (no start byte,
    or too few bytes to read the length: 3 for MAVLink 2, 2 for MAVLink 1). The frame may
    run past the end of ``data``: the caller compares."""
    left = len(data) - start
    if left < 2:
        return 0
    stx = data[start]
    if stx == STX_V2:
        if left < 3:
            return 0
        n = data[start + 1] + V2_OVERHEAD
        return n + SIGNATURE_LEN if data[start + 2] & IFLAG_SIGNED else n
    if stx == STX_V1:
        return data[start + 1] + V1_OVERHEAD
    return 0


def split_frames(data: bytes) -> tuple[list[bytes], int]:
    """The whole frames of a datagram, in order, and the number of bytes left over (a
    truncated frame or bytes that do not start a frame; the split stops there: a UDP
    datagram carries whole frames, so nothing after a bad one is trusted to be a frame)."""
    frames: list[bytes] = []
    i, n = 0, len(data)
    while i < n:
        flen = frame_length(data, i)
        if flen == 0 or i + flen > n:
            return frames, n - i
        frames.append(data[i:i + flen])
        i += flen
    return frames, 0


def header(data: bytes, start: int = 0) -> Header | None:
    """The header fields of the frame starting at ``data[start]``, or None if no whole
    header starts there (the payload and checksum need not follow)."""
    left = len(data) - start
    if left >= HEADER_LEN_V2 and data[start] == STX_V2:
        return Header(2, data[start + 1], data[start + 2], data[start + 3], data[start + 4],
                      data[start + 5], data[start + 6],
                      data[start + 7] | data[start + 8] << 8 | data[start + 9] << 16)
    if left >= HEADER_LEN_V1 and data[start] == STX_V1:
        return Header(1, data[start + 1], 0, 0, data[start + 2], data[start + 3],
                      data[start + 4], data[start + 5])
    return None


def msgid(data: bytes, start: int = 0) -> int:
    """Message id of the frame starting at ``data[start]`` (-1 if no whole header starts
    there): a look at a datagram before deciding what to do with it, never a check."""
    left = len(data) - start
    if left >= HEADER_LEN_V2 and data[start] == STX_V2:
        return data[start + 7] | data[start + 8] << 8 | data[start + 9] << 16
    if left >= HEADER_LEN_V1 and data[start] == STX_V1:
        return data[start + 5]
    return -1


def source(data: bytes, start: int = 0) -> tuple[int, int] | None:
    """``(sysid, compid)`` of the frame starting at ``data[start]``, or None if the bytes
    do not reach that far (a truncated frame still names its sender if they do)."""
    left = len(data) - start
    if left > V2_COMPID and data[start] == STX_V2:
        return data[start + V2_SYSID], data[start + V2_COMPID]
    if left > V1_COMPID and data[start] == STX_V1:
        return data[start + V1_SYSID], data[start + V1_COMPID]
    return None


def next_start(data: bytes, start: int) -> int:
    """Index of the next start byte (either version) at or after ``start``, ``len(data)``
    if none: where a stream parser resynchronises after a bad frame."""
    a = data.find(STX_V2, start)
    b = data.find(STX_V1, start)
    if a < 0:
        return b if b >= 0 else len(data)
    return a if b < 0 else min(a, b)
