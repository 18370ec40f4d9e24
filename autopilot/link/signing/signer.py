"""Signing outgoing MAVLink 2 frames (mavlink.io "Message Signing"), and the inverse.

:class:`Signer` sets a frame's signed flag, recomputes its CRC for the changed header and
appends link id, timestamp and signature::

    signature = first 6 bytes of SHA-256(secret_key + header + payload + CRC + link_id
                                         + timestamp)

The CRC-16 covers the header, so setting the flag changes it; it is recomputed by the
CRC's linearity, from a table of deltas by payload length, so any message of any dialect
is signed without knowing its CRC_EXTRA. :func:`strip_signature` undoes it.
"""

from __future__ import annotations

import hashlib
import struct

from autopilot.link.frame import (
    CHECKSUM_LEN,
    IFLAG_SIGNED,
    SIGNATURE_LEN,
    SIGNED_V2_OVERHEAD,
    STX_V2,
    V2_INCOMPAT,
    V2_LEN,
    frame_length,
)
from autopilot.link.signing.clock import TIMESTAMP_MAX, SigningClock
from autopilot.link.signing.keys import check_key

SIG_ONLY = 6
"""Bytes of the signature proper, the last of a signed frame's 13."""
_CRC_LINK_TS = struct.Struct("<HBIH")      # CRC, link id, timestamp low 32 and high 16 bits
_FLAG_BYTE = bytes((IFLAG_SIGNED,))         # the incompat byte of a signed frame


# --- CRC-16/MCRF4XX deltas --------------------------------------------------------------

def _crc_step_zero_init(crc: int, byte: int) -> int:
    """One byte of CRC-16/MCRF4XX (reflected polynomial 0x8408) from state ``crc``."""
    crc ^= byte
    for _ in range(8):
        crc = (crc >> 1) ^ 0x8408 if crc & 1 else crc >> 1
    return crc


def _signed_flag_crc_deltas() -> tuple[int, ...]:
    """XOR to apply to a frame's CRC when its incompat byte gains 0x01, by payload length.

    The MAVLink CRC runs over ``header[1:] + payload + CRC_EXTRA`` and is affine over GF(2):
    crc(a ^ d) = crc(a) ^ crc0(d), with crc0 the same CRC from a zero initial value. The
    difference d is 0x01 in the second byte (the incompat flags) and zero elsewhere; a
    leading zero byte leaves crc0 at zero, so crc0(d) is the state after the byte 0x01
    followed by the 7 remaining header bytes, ``plen`` payload bytes and CRC_EXTRA.
    """
    deltas = []
    crc = _crc_step_zero_init(0, IFLAG_SIGNED)
    for _ in range(7 + 1):                  # rest of the header, and CRC_EXTRA
        crc = _crc_step_zero_init(crc, 0)
    for _plen in range(256):
        deltas.append(crc)
        crc = _crc_step_zero_init(crc, 0)
    return tuple(deltas)


_CRC_DELTA = _signed_flag_crc_deltas()


def strip_signature(frame: bytes) -> bytes:
    """The unsigned MAVLink 2 frame a signed one was made from: flag cleared, CRC restored,
    the 13 signature bytes removed (for parsers of unsigned frames, and logs, which the
    spec says should not keep signatures). Raises ValueError if ``frame`` is not a whole
    signed MAVLink 2 frame. Does not verify the signature."""
    if len(frame) < SIGNED_V2_OVERHEAD or frame[0] != STX_V2 \
            or not frame[V2_INCOMPAT] & IFLAG_SIGNED or frame_length(frame) != len(frame):
        raise ValueError("not a whole signed MAVLink 2 frame")
    out = bytearray(frame[:-SIGNATURE_LEN])
    out[V2_INCOMPAT] &= ~IFLAG_SIGNED & 0xFF
    delta = _CRC_DELTA[frame[V2_LEN]]
    out[-2] ^= delta & 0xFF
    out[-1] ^= delta >> 8
    return bytes(out)


class Signer:
    """Signs outgoing unsigned MAVLink 2 frames with one key, one link id and a clock.

    Each signed frame takes a fresh timestamp from ``clock.next()``, so frames from every
    (system, component) this signer signs are strictly increasing on its link id.
    """

    __slots__ = ("_keyed", "_keyed_copy", "_link", "_link_byte", "_clock_next")

    def __init__(self, key: bytes, clock: SigningClock, link_id: int = 0) -> None:
        if not 0 <= link_id <= 255:
            raise ValueError("link_id is one byte (0..255)")
        self._keyed = hashlib.sha256(check_key(key))     # copied per frame: key hashed once
        self._keyed_copy = self._keyed.copy
        self._link = link_id
        self._link_byte = bytes((link_id,))
        self._clock_next = clock.next

    @property
    def link_id(self) -> int:
        """The link id this signer puts in every frame."""
        return self._link

    def sign(self, frame: bytes) -> bytes:
        """The signed form of one whole unsigned MAVLink 2 frame (header, payload, CRC).

        Sets the incompat flag, recomputes the CRC for the changed header, appends link
        id, timestamp and signature. Raises ValueError for anything else (a MAVLink 1
        frame, one with incompat flags already set, a length that does not match the
        header), and OverflowError once the timestamp would exceed 48 bits. The same code
        as :meth:`sign_datagram` (:meth:`_sign_frames`)."""
        n = len(frame)
        if not n or frame_length(frame) != n:
            raise ValueError("not a whole unsigned MAVLink 2 frame")
        return self._sign_frames(frame)

    def sign_datagram(self, data: bytes) -> bytes:
        """A datagram of whole unsigned MAVLink 2 frames with every frame signed as
        :meth:`sign` signs it (ValueError if the datagram is anything else)."""
        return self._sign_frames(data)

    def _sign_frames(self, data: bytes) -> bytes:
        """Every frame of ``data`` signed, each with the next timestamp; the frames' bounds
        from :func:`frame_length`. ValueError at the first one that is not a whole unsigned
        MAVLink 2 frame (those before it have taken their timestamps).

        One loop without a call per frame beyond the clock and the hash: the vehicle signs
        its batched telemetry datagrams with it."""
        keyed_copy = self._keyed_copy
        clock_next = self._clock_next
        pack = _CRC_LINK_TS.pack
        link = self._link
        parts = []
        i, n = 0, len(data)
        while i < n:
            end = i + frame_length(data, i)
            if end == i or end > n or data[i] != STX_V2 or data[i + V2_INCOMPAT]:
                raise ValueError("not whole unsigned MAVLink 2 frames")
            ts = clock_next()
            if ts > TIMESTAMP_MAX:
                raise OverflowError("signing timestamp exceeds 48 bits")
            body = b"".join((data[i:i + V2_INCOMPAT], _FLAG_BYTE,
                             data[i + V2_INCOMPAT + 1:end - CHECKSUM_LEN],
                             pack((data[end - 2] | data[end - 1] << 8)
                                  ^ _CRC_DELTA[data[i + V2_LEN]],
                                  link, ts & 0xFFFFFFFF, ts >> 32)))
            h = keyed_copy()
            h.update(body)
            parts.append(body)
            parts.append(h.digest()[:SIG_ONLY])
            i = end
        return b"".join(parts)

    def seal(self, frame: bytes) -> bytes:
        """Append link id, timestamp and signature to a MAVLink 2 frame that was built
        with the signed flag already set and its CRC computed over that header (an
        encoder that signs as it frames; :func:`autopilot.link.fastcodec.frame`). The
        frame is not checked: :meth:`sign` is for frames from elsewhere. OverflowError
        once the timestamp would exceed 48 bits (``int.to_bytes`` of 6 bytes raises it).

        One concatenation and one hash update: every lockstep step seals three frames on
        the critical path (two by the sim, one by the autopilot)."""
        body = frame + self._link_byte + self._clock_next().to_bytes(6, "little")
        h = self._keyed_copy()
        h.update(body)
        return body + h.digest()[:SIG_ONLY]

    def seal_pair(self, first: bytes, second: bytes) -> bytes:
        """``seal(first) + seal(second)`` (the same bytes, the same clock readings), in one
        call: the sim's state datagram, LOCAL_POSITION_NED and ATTITUDE, every step."""
        keyed_copy = self._keyed_copy
        clock_next = self._clock_next
        link = self._link_byte
        a = first + link + clock_next().to_bytes(6, "little")
        b = second + link + clock_next().to_bytes(6, "little")
        h = keyed_copy()
        h.update(a)
        g = keyed_copy()
        g.update(b)
        return b"".join((a, h.digest()[:SIG_ONLY], b, g.digest()[:SIG_ONLY]))
