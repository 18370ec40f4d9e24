"""The ``auv-gcs log`` and ``auv-gcs recover`` subcommands (see :mod:`gcs_tools.cli`)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from gcs_tools.command import CommandError, stop_on_signals

LOG_EPILOG = """\
Joins the sim's port with a heartbeat every second and records every MAVLink message on the
network: channel /mavlink/<sysid>/<compid>/<MSGNAME> (JSON, jsonschema from pymavlink's
definitions) plus Foxglove channels /tf, /vehicle/pose, /vehicle/location, /reference/path,
/mission/waypoints and /log. Log time is sim time. SIGINT/SIGTERM finish the file; after a
crash run `auv-gcs recover FILE`.
"""


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``log`` and ``recover`` to the ``auv-gcs`` subparsers."""
    p = sub.add_parser("log", help="record the MAVLink network to an MCAP file",
                       description="Record the SITL MAVLink network to an MCAP file.",
                       epilog=LOG_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=Path, required=True, metavar="FILE", help="MCAP file to write")
    p.add_argument("--udp", default="127.0.0.1:14550", metavar="HOST:PORT",
                   help="the sim's loopback endpoint to join (default 127.0.0.1:14550)")
    p.add_argument("--duration", type=float, default=None, metavar="S",
                   help="stop after S seconds of wall time (default: until SIGINT/SIGTERM)")
    p.add_argument("--bind-port", type=int, default=0, metavar="PORT",
                   help="receive on this loopback port instead of an ephemeral one "
                        "(lets a test sender bypass the relay)")
    p.add_argument("--compression", choices=("zstd", "lz4", "none"), default="zstd",
                   help="chunk compression (default zstd)")
    p.add_argument("--chunk-kib", type=int, default=1024, metavar="KIB",
                   help="close chunks at this uncompressed size (default 1024)")
    p.add_argument("--flush-interval", type=float, default=0.5, metavar="S",
                   help="close the chunk and flush the file at least this often "
                        "(default 0.5 s: a crash loses at most about this much)")
    p.add_argument("--fsync", action="store_true",
                   help="fsync at every flush (also survives power loss)")
    p.add_argument("--no-foxglove", action="store_true",
                   help="record the MAVLink channels only")
    p.add_argument("--force", action="store_true", help="overwrite an existing FILE")
    p.add_argument("--quiet", action="store_true", help="no status line")
    p.set_defaults(run=run_log)

    r = sub.add_parser("recover", help="rewrite a truncated MCAP file with summary and indexes",
                       description="Read what is readable from a truncated or damaged MCAP "
                                   "file (schemas, channels, intact chunks, metadata) and "
                                   "write it to a complete file with summary and indexes.")
    r.add_argument("input", type=Path, metavar="IN", help="the damaged MCAP file")
    r.add_argument("--out", type=Path, default=None, metavar="OUT",
                   help="output file (default IN with .recovered.mcap)")
    r.add_argument("--compression", choices=("zstd", "lz4", "none"), default="zstd",
                   help="chunk compression of the output (default zstd)")
    r.add_argument("--force", action="store_true", help="overwrite an existing OUT")
    r.set_defaults(run=run_recover)


def run_log(args: argparse.Namespace) -> int:
    from autopilot.link import ids
    from autopilot.link.udp import parse_endpoint
    from gcs_tools.mcaplog.logger import LoggerSettings, run_logger

    try:
        remote = parse_endpoint(args.udp, ids.DEFAULT_PORT)
        settings = LoggerSettings(
            out=args.out, remote=remote, bind_port=args.bind_port, duration_s=args.duration,
            chunk_size=args.chunk_kib * 1024, flush_interval_s=args.flush_interval,
            compression=args.compression, fsync=args.fsync, overwrite=args.force,
            foxglove=not args.no_foxglove, status_interval_s=0.0 if args.quiet else 1.0,
            signing_key=getattr(args, "key", None))
    except ValueError as exc:
        raise CommandError(str(exc)) from None
    if args.out.parent and not args.out.parent.is_dir():
        raise CommandError(f"{args.out}: directory {args.out.parent} does not exist")
    try:
        with stop_on_signals() as stop:
            stats = run_logger(settings, stop=stop)
    except FileExistsError as exc:
        raise CommandError(str(exc)) from None
    print(f"wrote {stats.path}: {stats.messages} MAVLink messages, {stats.derived} Foxglove "
          f"messages, {stats.channels} channels, {stats.bytes_written / 2**20:.2f} MiB, "
          f"sim time {stats.sim_time_ns / 1e9:.3f} s, seq gaps {stats.seq_gaps}, "
          f"bad frames {stats.bad_frames}", file=sys.stderr)
    return 0


def run_recover(args: argparse.Namespace) -> int:
    from gcs_tools.mcaplog.recover import RecoveryError, recover

    try:
        rep = recover(args.input, args.out, compression=args.compression,
                      overwrite=args.force)
    except RecoveryError as exc:
        raise CommandError(str(exc)) from None
    state = "complete file" if rep.complete else f"stopped: {rep.stop_reason}"
    print(f"recovered {rep.output}: {rep.messages} messages on {rep.channels} channels from "
          f"{rep.chunks} chunks ({rep.readable_bytes} of {rep.size_bytes} bytes readable; "
          f"{state}); log time {rep.start_time_ns / 1e9:.3f}..{rep.end_time_ns / 1e9:.3f} s"
          + (f"; skipped {rep.bad_chunks} corrupt chunks" if rep.bad_chunks else "")
          + (f"; {rep.orphan_messages} messages without channel" if rep.orphan_messages
             else ""), file=sys.stderr)
    return 0
