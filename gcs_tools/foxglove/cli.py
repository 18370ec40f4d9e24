"""``auv-gcs live``: serve the network live to Foxglove or Lichtblick (WebSocket)."""

from __future__ import annotations

import argparse
import sys

from gcs_tools.command import CommandError, stop_on_signals


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "live", help="serve the network live to Foxglove / Lichtblick (WebSocket)",
        description="Join the sim's port and serve its traffic over the Foxglove WebSocket "
                    "protocol (foxglove.websocket.v1) on 127.0.0.1, with the channels "
                    "'auv-gcs log' writes. In Foxglove or Lichtblick: Open connection, "
                    "Foxglove WebSocket, ws://127.0.0.1:8765. Runs until Ctrl-C.")
    p.add_argument("--udp", default="127.0.0.1:14550", metavar="HOST:PORT",
                   help="the sim's endpoint (loopback only; default 127.0.0.1:14550)")
    p.add_argument("--ws-port", type=int, default=8765, metavar="PORT",
                   help="WebSocket port on 127.0.0.1 (default 8765; 0 = any free port)")
    p.add_argument("--max-rate-hz", type=float, default=30.0, metavar="HZ",
                   help="most messages per channel and second sent (default 30)")
    p.add_argument("--quiet", action="store_true", help="no status line")
    p.set_defaults(run=run_live_cmd)


def run_live_cmd(args: argparse.Namespace) -> int:
    from autopilot.link import ids
    from autopilot.link.udp import parse_endpoint
    from gcs_tools.foxglove.live import LiveSettings, run_live

    try:
        settings = LiveSettings(remote=parse_endpoint(args.udp, ids.DEFAULT_PORT),
                                ws_port=args.ws_port, max_rate_hz=args.max_rate_hz,
                                signing_key=getattr(args, "key", None))
    except ValueError as exc:
        raise CommandError(str(exc)) from None

    def ready(port: int) -> None:
        print(f"live: serving ws://127.0.0.1:{port} (Foxglove WebSocket) from "
              f"{settings.remote[0]}:{settings.remote[1]}", file=sys.stderr, flush=True)

    with stop_on_signals() as stop:
        run_live(settings, stop=stop, ready=ready,
                 status_stream=None if args.quiet else sys.stderr)
    return 0
