"""MAVLink 2 message signing: key files, signing and verifying raw frames, replay protection.

Implements mavlink.io "Message Signing" (guide/message_signing.md) on raw bytes, with no
sockets and no clock of its own (the caller passes wall time in):

- A signed MAVLink 2 frame has the 0x01 bit of its incompat flags set and 13 bytes appended
  after the CRC: link id (1 byte), timestamp (6 bytes, little endian, 10 us units since
  2015-01-01 00:00 GMT) and signature (6 bytes), where::

      signature = first 6 bytes of SHA-256(secret_key + header + payload + CRC + link_id
                                           + timestamp)

  The CRC-16 covers the header, so setting the flag changes it: :class:`Signer` recomputes
  it (by the CRC's linearity, from a table of deltas by payload length, so any message of
  any dialect is signed without knowing its CRC_EXTRA).
- Replay protection (spec "Timestamp Handling" and "Accepting Signed Packets"): a frame is
  accepted only if its signature verifies, its timestamp is newer than the last accepted
  one of its stream ``(system, component, link id)``, and it is not more than one minute
  (6,000,000 units) behind the receiver's timestamp; the receiver's timestamp is the larger
  of its own clock and the newest timestamp it accepted (:class:`SigningClock`).
- The secret is 32 bytes, kept in a key file as 64 hex characters (:func:`load_key`,
  :func:`write_key`), or derived from a passphrase exactly as MAVProxy's ``signing key
  PASSPHRASE`` does (:func:`key_from_passphrase`).

One deliberate difference from pymavlink 2.4 (``MAVLink.check_signature``): pymavlink
records a stream's timestamp *before* it checks the signature, so one forged frame with a
late timestamp makes it reject the genuine stream afterwards; here only a frame whose
signature verifies moves a stream's timestamp or the receiver's clock.
"""

from __future__ import annotations

import enum
import hashlib
import hmac
import os
import secrets
import stat
import struct
from collections.abc import Callable, Collection, Sequence
from pathlib import Path

IFLAG_SIGNED = 0x01
"""Incompat flag of a signed MAVLink 2 frame (MAVLINK_IFLAG_SIGNED)."""
SIGNATURE_LEN = 13
"""Bytes a signature adds to a frame: link id 1, timestamp 6, signature 6."""
KEY_LEN = 32
"""Length of the secret key in bytes."""
EPOCH_UNIX_S = 1420070400
"""2015-01-01 00:00:00 GMT in Unix seconds: the signing timestamp's epoch."""
TICKS_PER_S = 100_000
"""Signing timestamp units (10 us) per second."""
_EPOCH_TICKS = EPOCH_UNIX_S * TICKS_PER_S      # the epoch in ticks of Unix time
WINDOW_TICKS = 60 * TICKS_PER_S
"""The spec's one minute (6,000,000 units): how far behind the receiver's timestamp a
signed frame may be and still be accepted."""
TIMESTAMP_MAX = (1 << 48) - 1
"""Largest 48-bit timestamp (about the year 2104)."""

STX_V2 = 0xFD
STX_V1 = 0xFE
_V2_OVERHEAD = 12        # header 10 + CRC 2
_V1_OVERHEAD = 8         # header 6 + CRC 2
_SIG_ONLY = 6
_CRC_LINK_TS = struct.Struct("<HBIH")      # CRC, link id, timestamp low 32 and high 16 bits


class KeyFileError(ValueError):
    """A key file cannot be used (missing, unsafe permissions, bad content, exists).

    The message names the file and says what is wrong; it never shows the key."""


class PassphraseError(ValueError):
    """A passphrase MAVProxy could not take or derive a key from."""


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


# --- timestamps -------------------------------------------------------------------------

def timestamp_from_unix(unix_s: float) -> int:
    """Signing timestamp (10 us units since 2015-01-01 GMT) of a Unix time in seconds;
    0 for times before 2015 (as pymavlink and MAVProxy clamp them)."""
    return max(0, int(unix_s * TICKS_PER_S) - _EPOCH_TICKS)


class SigningClock:
    """The signing timestamp of one process: the sender's next timestamp and the
    receiver's notion of now, in 10 us units since 2015-01-01 GMT.

    ``wall_time_s`` returns Unix time in seconds (``time.time`` in a process, a fake in
    tests). :meth:`next` never repeats and never goes back, even if the wall clock does;
    :meth:`observe` applies the spec's rule that a correctly signed incoming timestamp
    later than ours replaces ours.
    """

    __slots__ = ("_wall", "_last")

    def __init__(self, wall_time_s: Callable[[], float]) -> None:
        self._wall = wall_time_s
        self._last = -1           # so that a wall clock before 2015 still yields 0, 1, ...

    def now(self) -> int:
        """The local timestamp: max(wall clock, last issued or observed timestamp)."""
        wall = int(self._wall() * TICKS_PER_S) - _EPOCH_TICKS
        return wall if wall > self._last else self._last

    def next(self) -> int:
        """A timestamp for the next signed frame, larger than every earlier one (from the
        wall clock while it runs ahead, else the last one plus 1)."""
        ts = int(self._wall() * TICKS_PER_S) - _EPOCH_TICKS    # one subtraction, of ints
        last = self._last
        if ts <= last:
            ts = last + 1
        self._last = ts
        return ts

    def observe(self, timestamp: int) -> None:
        """Raise the local timestamp to ``timestamp`` if it is later (an accepted frame's)."""
        if timestamp > self._last:
            self._last = timestamp


# --- keys -------------------------------------------------------------------------------

def new_key() -> bytes:
    """32 random bytes from the operating system's CSPRNG (``secrets``)."""
    return secrets.token_bytes(KEY_LEN)


def check_key(key: bytes) -> bytes:
    """``key`` as bytes if it is a usable secret: 32 bytes, not all zero (SETUP_SIGNING
    with an all-zero key means "disable signing", so it is no secret)."""
    if not isinstance(key, (bytes, bytearray)) or len(key) != KEY_LEN:
        raise ValueError(f"a signing key is {KEY_LEN} bytes")
    if not any(key):
        raise ValueError("an all-zero signing key means 'signing disabled'; refused")
    return bytes(key)


def key_from_passphrase(passphrase: str) -> bytes:
    """The 32-byte key MAVProxy derives from ``passphrase``: SHA-256 of its ASCII bytes.

    Source: MAVProxy/modules/mavproxy_signing.py, ``SigningModule.passphrase_to_key``
    (``hashlib.new('sha256')``, ``update(passphrase.encode('ascii'))``, ``digest()``),
    used by both ``signing setup`` and ``signing key``. MAVProxy raises on non-ASCII text,
    so such a passphrase is refused here too; an empty one is refused as no secret.
    """
    if not passphrase:
        raise PassphraseError("the passphrase is empty")
    try:
        raw = passphrase.encode("ascii")
    except UnicodeEncodeError:
        raise PassphraseError("MAVProxy accepts only ASCII passphrases "
                              "(it encodes them as ASCII before hashing)") from None
    return hashlib.sha256(raw).digest()


def mavproxy_command(passphrase: str) -> str:
    """What to type at the MAVProxy prompt to sign its links with ``passphrase``'s key.

    MAVProxy splits a command line at whitespace with ``"`` as the only quote and strips
    surrounding quotes (mavproxy.py ``shlex_quotes``), so a passphrase with spaces is
    quoted; one with a ``"``, a control character or non-ASCII cannot be typed and is
    refused.
    """
    key_from_passphrase(passphrase)
    if '"' in passphrase or any(not (32 <= ord(c) < 127) for c in passphrase):
        raise PassphraseError('a passphrase for MAVProxy must be printable ASCII without "')
    if passphrase != passphrase.strip() or " " in passphrase:
        return f'signing key "{passphrase}"'
    return f"signing key {passphrase}"


def load_key(path: str | os.PathLike) -> bytes:
    """The 32-byte secret from a key file of 64 hex characters (surrounding whitespace and a
    trailing newline are ignored).

    Refused, with :class:`KeyFileError` naming the file: a missing file; anything but a
    regular file; a file whose mode has any group or other permission bit set (mode &
    0o077 != 0: readable, writable or executable by anyone but its owner, the rule OpenSSH
    applies to private keys); content that is not exactly 64 hex digits; an all-zero key.
    The permission check is made on the opened file (fstat), so it is the file read.
    """
    path = Path(path)
    try:
        fd = os.open(path, os.O_RDONLY)
    except FileNotFoundError:
        raise KeyFileError(f"signing key file {path} does not exist "
                           f"(make one with: auv-gcs keygen {path})") from None
    except OSError as exc:
        raise KeyFileError(f"signing key file {path}: {exc.strerror}") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise KeyFileError(f"signing key file {path} is not a regular file")
        mode = stat.S_IMODE(st.st_mode)
        if mode & 0o077:
            raise KeyFileError(
                f"signing key file {path} has mode {mode:04o}: group or others have access "
                f"to it; a key file must be accessible by its owner only "
                f"(fix with: chmod 600 {path})")
        raw = os.read(fd, 1024)
    finally:
        os.close(fd)
    text = raw.strip()
    if len(text) != 2 * KEY_LEN or any(c not in b"0123456789abcdefABCDEF" for c in text):
        raise KeyFileError(f"signing key file {path} must hold the {KEY_LEN}-byte key as "
                           f"{2 * KEY_LEN} hex characters (and nothing else)")
    key = bytes.fromhex(text.decode("ascii"))
    if not any(key):
        raise KeyFileError(f"signing key file {path} holds the all-zero key, which means "
                           "'signing disabled'")
    return key


def write_key(path: str | os.PathLike, key: bytes, *, overwrite: bool = False) -> Path:
    """Write ``key`` to ``path`` as 64 hex characters and a newline, mode 0600, atomically:
    the file appears whole or not at all (written to a temporary file in the same
    directory, fsynced, then linked in place, or renamed over the old file when
    ``overwrite``). Without ``overwrite`` an existing ``path`` is left alone and
    :class:`KeyFileError` raised. Returns the path.
    """
    key = check_key(key)
    path = Path(path)
    directory = path.parent
    tmp = directory / f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp"
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    try:
        try:
            os.fchmod(fd, 0o600)                   # not widened by the umask, but be exact
            os.write(fd, key.hex().encode("ascii") + b"\n")
            os.fsync(fd)
        finally:
            os.close(fd)
        if overwrite:
            os.replace(tmp, path)
        else:
            try:
                os.link(tmp, path)                 # atomic create-if-absent
            except FileExistsError:
                raise KeyFileError(f"{path} exists; not overwritten") from None
    finally:
        if tmp.exists():
            tmp.unlink()
    try:
        dfd = os.open(directory, os.O_RDONLY)
    except OSError:
        return path
    try:
        os.fsync(dfd)
    except OSError:
        pass                                       # some filesystems refuse fsync on dirs
    finally:
        os.close(dfd)
    return path


# --- frames -----------------------------------------------------------------------------

def frame_length(data: bytes, start: int = 0) -> int:
    """Length of the MAVLink 1 or 2 frame starting at ``data[start]`` as its header says
    (including a signature if flagged), or 0 if no frame header starts there."""
    if len(data) - start < 3:
        return 0
    stx = data[start]
    if stx == STX_V2:
        n = data[start + 1] + _V2_OVERHEAD
        return n + SIGNATURE_LEN if data[start + 2] & IFLAG_SIGNED else n
    if stx == STX_V1:
        return data[start + 1] + _V1_OVERHEAD
    return 0


def split_frames(data: bytes) -> tuple[list[bytes], int]:
    """The whole frames of a datagram, in order, and the number of bytes left over (a
    truncated frame or bytes that do not start a frame; parsing stops there)."""
    frames: list[bytes] = []
    i, n = 0, len(data)
    while i < n:
        flen = frame_length(data, i)
        if flen == 0 or i + flen > n:
            return frames, n - i
        frames.append(data[i:i + flen])
        i += flen
    return frames, 0


def strip_signature(frame: bytes) -> bytes:
    """The unsigned MAVLink 2 frame a signed one was made from: flag cleared, CRC restored,
    the 13 signature bytes removed (for parsers of unsigned frames, and logs, which the
    spec says should not keep signatures). Raises ValueError if ``frame`` is not a whole
    signed MAVLink 2 frame. Does not verify the signature."""
    if len(frame) < _V2_OVERHEAD + SIGNATURE_LEN or frame[0] != STX_V2 \
            or not frame[2] & IFLAG_SIGNED or len(frame) != frame[1] + 25:
        raise ValueError("not a whole signed MAVLink 2 frame")
    out = bytearray(frame[:-SIGNATURE_LEN])
    out[2] &= ~IFLAG_SIGNED & 0xFF
    delta = _CRC_DELTA[frame[1]]
    out[-2] ^= delta & 0xFF
    out[-1] ^= delta >> 8
    return bytes(out)


class SetupSigningRefused(ValueError):
    """Why a SETUP_SIGNING is not applied (a short text for a STATUSTEXT)."""


def setup_signing_key(secret_key: Sequence[int] | bytes, initial_timestamp: int,
                      now: int) -> bytes:
    """The key a SETUP_SIGNING carries (common.xml, message 256: ``secret_key`` uint8[32],
    ``initial_timestamp`` uint64 in signing units), if it may be applied at the receiver's
    timestamp ``now`` (:meth:`SigningClock.now`).

    The caller has already checked that the message verified with the current key.
    Refused with :class:`SetupSigningRefused`: a key that is not 32 bytes; the all-zero
    key (common.xml: with a zero timestamp it means "disable signing", which would open
    the vehicle to every process); an ``initial_timestamp`` that is not an integer, or is
    more than :data:`WINDOW_TICKS` (one minute) ahead of ``now`` (it would push the
    vehicle's timestamps ahead of every other sender's clock, towards the 48-bit end).
    """
    try:
        key = bytes(secret_key)
    except (TypeError, ValueError):
        raise SetupSigningRefused("secret_key is not 32 bytes") from None
    if len(key) != KEY_LEN:
        raise SetupSigningRefused(f"secret_key is {len(key)} bytes, not {KEY_LEN}")
    if not any(key):
        raise SetupSigningRefused("the all-zero key would switch signing off (to fly "
                                  "unsigned, restart without --signing-key)")
    if isinstance(initial_timestamp, bool) or not isinstance(initial_timestamp, int) \
            or initial_timestamp < 0:
        raise SetupSigningRefused("initial_timestamp is not a timestamp")
    if initial_timestamp > now + WINDOW_TICKS:
        ahead_s = (initial_timestamp - now) / TICKS_PER_S
        raise SetupSigningRefused(f"initial_timestamp is {ahead_s:.0f} s ahead of the "
                                  f"vehicle's clock (at most {WINDOW_TICKS // TICKS_PER_S})")
    return key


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
        header), and OverflowError once the timestamp would exceed 48 bits."""
        n = len(frame)
        if n < _V2_OVERHEAD or frame[0] != STX_V2 or frame[2] or n != frame[1] + _V2_OVERHEAD:
            raise ValueError("not a whole unsigned MAVLink 2 frame")
        ts = self._clock_next()
        if ts > TIMESTAMP_MAX:
            raise OverflowError("signing timestamp exceeds 48 bits")
        body = (frame[:2] + b"\x01" + frame[3:-2]
                + _CRC_LINK_TS.pack((frame[-2] | frame[-1] << 8) ^ _CRC_DELTA[frame[1]],
                                    self._link, ts & 0xFFFFFFFF, ts >> 32))
        h = self._keyed.copy()
        h.update(body)
        return body + h.digest()[:_SIG_ONLY]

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
        return body + h.digest()[:_SIG_ONLY]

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
        return b"".join((a, h.digest()[:_SIG_ONLY], b, g.digest()[:_SIG_ONLY]))

    def sign_datagram(self, data: bytes) -> bytes:
        """A datagram of whole unsigned MAVLink 2 frames with every frame signed (each as
        :meth:`sign` does; ValueError if the datagram is anything else).

        Inlined per frame (no :meth:`sign` call, one join): in lockstep the sim signs a
        two-frame state datagram every step."""
        n = len(data)
        if n >= _V2_OVERHEAD and n == data[1] + _V2_OVERHEAD:
            return self.sign(data)                      # one frame: the common case
        keyed_copy = self._keyed.copy
        clock_next = self._clock_next
        pack = _CRC_LINK_TS.pack
        link = self._link
        parts = []
        i = 0
        while i < n:
            end = i + data[i + 1] + _V2_OVERHEAD if i + 1 < n else n + 1
            if end > n or data[i] != STX_V2 or data[i + 2]:
                raise ValueError("datagram does not hold whole unsigned MAVLink 2 frames")
            ts = clock_next()
            if ts > TIMESTAMP_MAX:
                raise OverflowError("signing timestamp exceeds 48 bits")
            body = b"".join((data[i:i + 2], b"\x01", data[i + 3:end - 2],
                             pack((data[end - 2] | data[end - 1] << 8) ^ _CRC_DELTA[data[i + 1]],
                                  link, ts & 0xFFFFFFFF, ts >> 32)))
            h = keyed_copy()
            h.update(body)
            parts.append(body)
            parts.append(h.digest()[:_SIG_ONLY])
            i = end
        return b"".join(parts)


class Verdict(enum.IntEnum):
    """What :meth:`Verifier.check` made of a frame."""

    ACCEPTED = 0
    UNSIGNED = 1          # MAVLink 1, or MAVLink 2 without the signed flag
    BAD_SIGNATURE = 2     # signature does not match the key (wrong key, or altered)
    REPLAYED = 3          # timestamp not newer than the last accepted one of its stream
    TOO_OLD = 4           # more than one minute behind the receiver's timestamp
    MALFORMED = 5         # not one whole frame


_REJECT_WORDS = {
    Verdict.UNSIGNED: "unsigned",
    Verdict.BAD_SIGNATURE: "badly signed",
    Verdict.REPLAYED: "replayed",
    Verdict.TOO_OLD: "too old",
    Verdict.MALFORMED: "malformed",
}
REPORT_INTERVAL_S = 10.0
"""Shortest time between two :meth:`Verifier.report` texts."""
_ACCEPTED = Verdict.ACCEPTED            # a module global: faster than the enum's attribute
_compare_digest = hmac.compare_digest


class Verifier:
    """Accepts incoming frames signed with one key, with replay protection, and counts the
    rest per reason and per source (system, component).

    Rules (mavlink.io "Message Signing", "Timestamp Handling", "Accepting Signed Packets"),
    in this order: the frame must be one whole MAVLink 2 frame with the signed flag; its
    signature must match; its timestamp must be greater than the last accepted timestamp
    of its stream (system, component, link id); and it must not be more than one minute
    (:data:`WINDOW_TICKS`) behind ``clock.now()``, for a new stream and a known one alike.
    An accepted frame sets its stream's timestamp and raises the clock
    (:meth:`SigningClock.observe`); a rejected one changes neither. The key is chosen by
    the frame's system id: one for all, until :meth:`rekey` gives some systems another.
    """

    def __init__(self, key: bytes, clock: SigningClock) -> None:
        # By system id: the copy method of the keyed hash state (key hashed once) a frame
        # from that system is checked against, one key for all until rekey; a list, so
        # the lookup costs one index per frame.
        self._copies = [hashlib.sha256(check_key(key)).copy] * 256
        self._clock = clock
        self._now = clock.now
        self._observe = clock.observe
        self._streams: dict[int, int] = {}       # sys << 16 | comp << 8 | link -> last ts
        self._pending: dict[tuple[int, int] | None, list[int]] = {}
        self._totals = [0] * len(Verdict)
        self._last_report_s: float | None = None

    def rekey(self, key: bytes, keep_systems: Collection[int] = ()) -> None:
        """From now on check frames from every system id except ``keep_systems`` against
        ``key``; those keep the key they were checked against. Stream timestamps, the
        clock and the counts carry over (a frame is still new only if its timestamp is
        newer than its stream's last). ValueError for an unusable key (:func:`check_key`)."""
        copy = hashlib.sha256(check_key(key)).copy
        for system in range(256):
            if system not in keep_systems:
                self._copies[system] = copy

    @property
    def totals(self) -> dict[Verdict, int]:
        """Frames seen since construction, by verdict."""
        return {v: self._totals[v] for v in Verdict}

    def check(self, frame: bytes) -> Verdict:
        """The verdict on one frame; rejections are counted for :meth:`report`."""
        return self._check(frame, self._now())

    def _check(self, frame: bytes, now: int) -> Verdict:
        """:meth:`check` with the receiver's timestamp ``now`` (``clock.now()``)."""
        n = len(frame)
        if n < _V2_OVERHEAD + SIGNATURE_LEN or frame[0] != STX_V2 \
                or not frame[2] & IFLAG_SIGNED:
            return self._reject(frame, _unsigned_or_malformed(frame))
        if n != frame[1] + 25:
            return self._reject(frame, Verdict.MALFORMED)
        h = self._copies[frame[5]]()
        h.update(frame[:-_SIG_ONLY])
        if not _compare_digest(h.digest()[:_SIG_ONLY], frame[-_SIG_ONLY:]):
            return self._reject(frame, Verdict.BAD_SIGNATURE)
        ts = int.from_bytes(frame[-12:-_SIG_ONLY], "little")
        stream = frame[5] << 16 | frame[6] << 8 | frame[-SIGNATURE_LEN]
        streams = self._streams
        if ts <= streams.get(stream, -1):
            return self._reject(frame, Verdict.REPLAYED)
        if ts + WINDOW_TICKS < now:
            return self._reject(frame, Verdict.TOO_OLD)
        streams[stream] = ts
        self._observe(ts)
        self._totals[0] += 1
        return _ACCEPTED

    def accept(self, frame: bytes) -> bool:
        """True if :meth:`check` accepts ``frame``."""
        return self.check(frame) is Verdict.ACCEPTED

    def filter(self, data: bytes) -> bytes:
        """The accepted frames of a datagram, concatenated in order (b"" if none; ``data``
        itself if all are accepted); bytes after the last whole frame count as one
        malformed frame.

        The verdicts are those of :meth:`check` on each frame in turn, with the receiver's
        timestamp read once per datagram (then raised by each frame accepted, as
        :meth:`SigningClock.observe` would). Written as one loop without a call per frame:
        in lockstep every step verifies one datagram on each side, on the critical path."""
        n = len(data)
        clock = self._clock
        newest = clock._last
        now = int(clock._wall() * TICKS_PER_S) - _EPOCH_TICKS
        if now < newest:
            now = newest
        streams = self._streams
        copies = self._copies
        accepted = 0
        kept: list[bytes] | None = None      # made at the first frame not accepted
        i = 0
        while i < n:
            if n - i < 3:
                end = 0
            elif data[i] == STX_V2:
                if data[i + 2] & IFLAG_SIGNED:
                    end = i + data[i + 1] + 25
                    if end <= n:
                        h = copies[data[i + 5]]()
                        h.update(data[i:end - _SIG_ONLY])
                        if not _compare_digest(h.digest()[:_SIG_ONLY], data[end - _SIG_ONLY:end]):
                            verdict = Verdict.BAD_SIGNATURE
                        else:
                            ts = int.from_bytes(data[end - 12:end - _SIG_ONLY], "little")
                            stream = data[i + 5] << 16 | data[i + 6] << 8 | data[end - 13]
                            if ts <= streams.get(stream, -1):
                                verdict = Verdict.REPLAYED
                            elif ts + WINDOW_TICKS < now:
                                verdict = Verdict.TOO_OLD
                            else:
                                streams[stream] = ts
                                if ts > now:
                                    now = ts
                                if ts > newest:
                                    newest = ts
                                accepted += 1
                                if kept is not None:
                                    kept.append(data[i:end])
                                i = end
                                continue
                else:
                    end = i + data[i + 1] + _V2_OVERHEAD
                    verdict = Verdict.UNSIGNED
            elif data[i] == STX_V1:
                end = i + data[i + 1] + _V1_OVERHEAD
                verdict = Verdict.UNSIGNED
            else:
                end = 0
            if kept is None:
                kept = [data[:i]] if i else []   # every frame before this one was accepted
            if end == 0 or end > n:
                self._reject(data[i:], Verdict.MALFORMED)
                break
            self._reject(data[i:end], verdict)
            i = end
        if accepted:
            self._totals[0] += accepted
            if newest > clock._last:
                clock._last = newest                     # SigningClock.observe, inlined
        return data if kept is None else b"".join(kept)

    def _reject(self, frame: bytes, verdict: Verdict) -> Verdict:
        self._totals[verdict] += 1
        source = _source(frame)
        counts = self._pending.get(source)
        if counts is None:
            counts = self._pending[source] = [0] * len(Verdict)
        counts[verdict] += 1
        return verdict

    def report(self, now_s: float, max_sources: int = 4) -> str | None:
        """A STATUSTEXT-ready summary of the frames rejected since the last report, or None
        if there were none or the last report was less than :data:`REPORT_INTERVAL_S` ago.

        ``now_s`` is any monotonic time in seconds. The text reads e.g. "signing: rejected
        12 unsigned, 1 badly signed messages from 255/190 (12), 7/1 (1)", sources by
        count, at most ``max_sources`` of them named ("?" for a frame too short to say).
        It can exceed STATUSTEXT's 50 characters; MAVLink 2 senders split it in chunks.
        """
        if not self._pending:
            return None
        if self._last_report_s is not None \
                and now_s - self._last_report_s < REPORT_INTERVAL_S:
            return None
        self._last_report_s = now_s
        pending, self._pending = self._pending, {}
        by_reason = [0] * len(Verdict)
        per_source = []
        for source, counts in pending.items():
            for v in range(1, len(Verdict)):
                by_reason[v] += counts[v]
            per_source.append((sum(counts), source))
        per_source.sort(key=lambda item: (-item[0], _source_text(item[1])))
        reasons = ", ".join(f"{by_reason[v]} {word}" for v, word in _REJECT_WORDS.items()
                            if by_reason[v])
        named = ", ".join(f"{_source_text(s)} ({count})"
                          for count, s in per_source[:max_sources])
        more = len(per_source) - max_sources
        if more > 0:
            named += f" and {more} more"
        return f"signing: rejected {reasons} messages from {named}"


def _unsigned_or_malformed(frame: bytes) -> Verdict:
    n = len(frame)
    if n >= 3 and frame[0] == STX_V2 and not frame[2] & IFLAG_SIGNED \
            and n == frame[1] + _V2_OVERHEAD:
        return Verdict.UNSIGNED
    if n >= 2 and frame[0] == STX_V1 and n == frame[1] + _V1_OVERHEAD:
        return Verdict.UNSIGNED
    return Verdict.MALFORMED


def _source(frame: bytes) -> tuple[int, int] | None:
    """(system, component) from a frame's header, or None if it has no header."""
    if len(frame) >= 7 and frame[0] == STX_V2:
        return frame[5], frame[6]
    if len(frame) >= 5 and frame[0] == STX_V1:
        return frame[3], frame[4]
    return None


def _source_text(source: tuple[int, int] | None) -> str:
    return "?" if source is None else f"{source[0]}/{source[1]}"
