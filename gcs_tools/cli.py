"""``auv-gcs``: ground-station tools for the SITL MAVLink network.

Examples::

    auv-gcs log --out run.mcap                 # record until Ctrl-C
    auv-gcs log --out run.mcap --duration 60 --udp 127.0.0.1:14550
    auv-gcs recover run.mcap                   # -> run.recovered.mcap
    auv-gcs live                               # ws://127.0.0.1:8765 for Foxglove

Each subcommand lives in its own module, listed in :data:`COMMAND_MODULES`. A module
provides ``register(subparsers)``, which adds its subparser(s) with
``parser.set_defaults(run=function)``; ``function(args) -> int`` returns the exit status and
reports expected failures by raising :class:`CommandError` (printed without a traceback).
Modules should import heavy dependencies inside their run functions so that ``--help``
stays fast.

Every subcommand that joins the network (those with ``--udp``) also takes
``--signing-key FILE`` (added here, :func:`add_signing_option`); the key is loaded before
the subcommand runs and passed as ``args.key`` (None without the option).
"""

from __future__ import annotations

import argparse
import importlib
import sys

from gcs_tools.command import (
    EXIT_ERROR,
    EXIT_INTERRUPTED,
    CommandError,
    add_signing_option,
    load_signing_key,
)

COMMAND_MODULES = (
    "gcs_tools.mission.cli",      # upload, download, clear
    "gcs_tools.vehicle.cli",      # arm, disarm, mode, start, status, param
    "gcs_tools.mcaplog.cli",      # log, recover
    "gcs_tools.analysis.cli",     # analyze
    "gcs_tools.foxglove.cli",     # live (Foxglove WebSocket)
    "gcs_tools.signing.cli",      # keygen
)
"""Modules whose ``register(subparsers)`` adds subcommands, in help order."""


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="auv-gcs",
        description="Ground-station tools for the REMUS SITL MAVLink network (loopback UDP).")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    for p in sub.choices.values():
        if any("--udp" in action.option_strings for action in p._actions):
            add_signing_option(p)
    return ap


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``auv-gcs`` console script; returns the exit status."""
    ap = build_parser()
    args = ap.parse_args(argv)
    try:
        args.key = load_signing_key(args)
        return int(args.run(args) or 0)
    except CommandError as exc:
        print(f"auv-gcs {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_ERROR
    except OSError as exc:
        print(f"auv-gcs {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_ERROR
    except KeyboardInterrupt:
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
