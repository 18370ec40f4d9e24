"""`auv-gcs keygen FILE [--passphrase P] [--force]` (see gcs_tools.cli).

Writes a MAVLink 2 signing key file (64 hex characters, mode 0600) for ``--signing-key``:
random by default, or derived from a passphrase as MAVProxy's ``signing key PASSPHRASE``
derives it (gcs_tools.signing.keys.key_from_passphrase), so a MAVProxy user types the same
passphrase and signs with the same key.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from gcs_tools.command import CommandError


def run_keygen(args) -> int:
    from autopilot.link.signing.keys import KeyFileError
    from gcs_tools.signing.keys import (
        PassphraseError,
        key_from_passphrase,
        mavproxy_command,
        new_key,
        write_key,
    )
    mavproxy = None
    if args.passphrase is None:
        key = new_key()
    else:
        try:
            key = key_from_passphrase(args.passphrase)
            mavproxy = mavproxy_command(args.passphrase)
        except PassphraseError as exc:
            raise CommandError(f"{exc}; nothing written") from None
    try:
        path = write_key(args.file, key, overwrite=args.force)
    except KeyFileError as exc:
        raise CommandError(f"{exc} (use --force to replace it)") from None
    print(f"wrote signing key {path} (mode 0600); pass it as --signing-key {path}")
    if mavproxy is not None:
        print(f"MAVProxy (module signing, loaded by default): type  {mavproxy}")
    else:
        print("MAVProxy takes a key only as a passphrase: to use MAVProxy, make the key "
              "with --passphrase")
    print(f"pymavlink: conn.setup_signing(bytes.fromhex(open({str(path)!r}).read().strip()), "
          "sign_outgoing=True)")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add keygen."""
    p = sub.add_parser(
        "keygen", help="write a MAVLink 2 signing key file",
        description="Write a MAVLink 2 signing key file: the 32-byte secret as 64 hex "
                    "characters, mode 0600 (a key file others can read is refused by "
                    "--signing-key). Random, or from --passphrase the key MAVProxy's "
                    "'signing key PASSPHRASE' derives (SHA-256 of the ASCII passphrase). "
                    "A passphrase given here is visible to other users in the process "
                    "list and kept in the shell history.")
    p.add_argument("file", type=Path, metavar="FILE")
    p.add_argument("--passphrase", metavar="P",
                   help="derive the key from this ASCII passphrase, as MAVProxy does")
    p.add_argument("--force", action="store_true", help="replace FILE if it exists")
    p.set_defaults(run=run_keygen)
