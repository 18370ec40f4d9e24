"""MAVLink 2 signing keys, the ground side: making keys, writing key files, passphrases.

What ``auv-gcs keygen`` and ``auv-run`` need to make the key file that ``auv-sim``,
``auv-autopilot`` and the ground tools read with ``--signing-key FILE``
(:func:`autopilot.link.signing.keys.load_key`, which stays with the vehicle's library:
the vehicle and the sim read key files, they never write them). A key file holds the
32-byte secret as 64 hex characters, mode 0600.

MAVProxy takes a key only as a passphrase (``signing key PASSPHRASE``):
:func:`key_from_passphrase` derives the same key, :func:`mavproxy_command` says what to
type.
"""

from __future__ import annotations

import hashlib
import os
import secrets
from pathlib import Path

from autopilot.link.signing.keys import KEY_LEN, KeyFileError, check_key


class PassphraseError(ValueError):
    """A passphrase MAVProxy could not take or derive a key from."""


def new_key() -> bytes:
    """32 random bytes from the operating system's CSPRNG (``secrets``)."""
    return secrets.token_bytes(KEY_LEN)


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


def write_key(path: str | os.PathLike, key: bytes, *, overwrite: bool = False) -> Path:
    """Write ``key`` to ``path`` as 64 hex characters and a newline, mode 0600, atomically:
    the file appears whole or not at all (written to a temporary file in the same
    directory, fsynced, then linked in place, or renamed over the old file when
    ``overwrite``). Without ``overwrite`` an existing ``path`` is left alone and
    :class:`~autopilot.link.signing.keys.KeyFileError` raised. Returns the path.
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
