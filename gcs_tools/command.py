"""What every ``auv-gcs`` subcommand shares: the expected-failure exception, exit codes and
the signal handling of long-running subcommands."""

from __future__ import annotations

import signal
import threading
from contextlib import contextmanager

EXIT_ERROR = 2
EXIT_INTERRUPTED = 130


class CommandError(Exception):
    """An expected failure of a subcommand; the message names the file, field or endpoint."""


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
