"""What every ``auv-gcs`` subcommand shares: the expected-failure exception, exit codes,
the signing-key option and the signal handling of long-running subcommands."""

from __future__ import annotations

import argparse
import signal
import threading
from contextlib import contextmanager
from pathlib import Path

EXIT_ERROR = 2
EXIT_INTERRUPTED = 130


class CommandError(Exception):
    """An expected failure of a subcommand; the message names the file, field or endpoint."""


def add_signing_option(p: argparse.ArgumentParser) -> None:
    """``--signing-key FILE``: the MAVLink 2 signing key of the network (docs/signing.md)."""
    p.add_argument("--signing-key", type=Path, default=None, metavar="FILE",
                   help="MAVLink 2 signing key file (auv-gcs keygen): sign what is sent; "
                        "the vehicle and the sim ignore unsigned messages when they have "
                        "a key")


def load_signing_key(args: argparse.Namespace) -> bytes | None:
    """The key of ``--signing-key`` (None if not given); CommandError if the file cannot be
    used (missing, readable by group or others, malformed)."""
    from autopilot.link.signing.keys import KeyFileError, load_key
    path = getattr(args, "signing_key", None)
    if path is None:
        return None
    try:
        return load_key(path)
    except KeyFileError as exc:
        raise CommandError(str(exc)) from None


@contextmanager
def stop_on_signals():
    """An Event set by SIGINT or SIGTERM while the block runs (handlers restored after)."""
    stop = threading.Event()

    def handler(signum, frame):
        stop.set()

    old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield stop
    finally:
        for s, h in old.items():
            signal.signal(s, h)
