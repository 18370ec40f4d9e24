"""Taking a signing key, the vehicle's and the sim's way: from a key file or SETUP_SIGNING.

Only what the ``auv-autopilot`` and ``auv-sim`` processes need: read the key file given
by ``--signing-key FILE`` (:func:`load_key`), check a key before signing or verifying with
it (:func:`check_key`), and decide whether a key a SETUP_SIGNING message carries may be
applied (:func:`setup_signing_key`). Making keys, writing key files, passphrases and the
MAVProxy command are ground-side work, in ``gcs_tools.signing.keys`` (the ``autopilot``
package never imports ``gcs_tools``).

The secret is 32 bytes, kept in a key file as 64 hex characters.
"""

from __future__ import annotations

import os
import stat
from collections.abc import Sequence
from pathlib import Path

from autopilot.link.signing.clock import TICKS_PER_S, WINDOW_TICKS

KEY_LEN = 32
"""Length of the secret key in bytes."""


class KeyFileError(ValueError):
    """A key file cannot be used (missing, unsafe permissions, bad content, exists).

    The message names the file and says what is wrong; it never shows the key."""


def check_key(key: bytes) -> bytes:
    """``key`` as bytes if it is a usable secret: 32 bytes, not all zero (SETUP_SIGNING
    with an all-zero key means "disable signing", so it is no secret)."""
    if not isinstance(key, (bytes, bytearray)) or len(key) != KEY_LEN:
        raise ValueError(f"a signing key is {KEY_LEN} bytes")
    if not any(key):
        raise ValueError("an all-zero signing key means 'signing disabled'; refused")
    return bytes(key)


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


class SetupSigningRefused(ValueError):
    """Why a SETUP_SIGNING is not applied (a short text for a STATUSTEXT)."""


def setup_signing_key(secret_key: Sequence[int] | bytes, initial_timestamp: int,
                      now: int) -> bytes:
    """The key a SETUP_SIGNING carries (common.xml, message 256: ``secret_key`` uint8[32],
    ``initial_timestamp`` uint64 in signing units), if it may be applied at the receiver's
    timestamp ``now`` (:meth:`autopilot.link.signing.clock.SigningClock.now`).

    The caller has already checked that the message verified with the current key.
    Refused with :class:`SetupSigningRefused`: a key that is not 32 bytes; the all-zero
    key (common.xml: with a zero timestamp it means "disable signing", which would open
    the vehicle to every process); an ``initial_timestamp`` that is not an integer, or is
    more than :data:`~autopilot.link.signing.clock.WINDOW_TICKS` (one minute) ahead of
    ``now`` (it would push the vehicle's timestamps ahead of every other sender's clock,
    towards the 48-bit end).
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
