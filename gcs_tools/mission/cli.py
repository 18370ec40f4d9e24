"""`auv-gcs upload | download | clear` (see gcs_tools.cli)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from gcs_tools.command import CommandError
from gcs_tools.vehicle.cli import add_common, connect


def _progress(verb: str):
    def show(seq: int, total: int) -> None:
        print(f"{verb} item {seq + 1}/{total}", file=sys.stderr, flush=True)
    return show


def run_upload(args) -> int:
    from gcs_tools.mission.client import upload_blocking
    from gcs_tools.mission.files import MissionFileError, load_items
    try:
        items = load_items(args.file, args.vehicle)
    except MissionFileError as exc:
        raise CommandError(f"{exc} (nothing was sent)") from None
    with connect(args) as link:
        result = upload_blocking(link.link, items, timeout_s=args.upload_timeout,
                                 progress=None if args.quiet else _progress("sent"))
        if not result.ok:
            why = f" ({'; '.join(result.vehicle_text)})" if result.vehicle_text else ""
            raise CommandError(f"upload of {args.file} refused: {result.message}{why}; "
                               "the vehicle keeps its previous mission")
    print(f"uploaded {len(items)} items from {args.file} ({result.elapsed_s:.2f} s, "
          f"{result.resends} re-sends)")
    return 0


def run_download(args) -> int:
    from gcs_tools.mission.client import download_blocking
    from gcs_tools.mission.files import items_to_waypoints
    with connect(args) as link:
        result = download_blocking(link.link, timeout_s=args.upload_timeout,
                                   progress=None if args.quiet else _progress("received"))
    if not result.ok:
        raise CommandError(f"download failed: {result.message}")
    text = items_to_waypoints(result.items)
    if args.file is None:
        sys.stdout.write(text)
    else:
        args.file.write_text(text, encoding="utf-8")
        print(f"wrote {len(result.items)} items to {args.file}")
    return 0


def run_clear(args) -> int:
    from gcs_tools.mission.client import clear_blocking
    with connect(args) as link:
        result = clear_blocking(link.link)
    if not result.ok:
        raise CommandError(f"clear failed: {result.message}")
    print("mission cleared")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add upload, download and clear."""
    p = sub.add_parser("upload", help="upload a mission (.yaml, .plan, .waypoints)",
                       description="Upload a mission file over the MAVLink mission protocol: "
                                   "YAML (missions/), QGroundControl .plan, QGC WPL 110 "
                                   ".waypoints. The file is checked before anything is sent.")
    p.add_argument("file", type=Path, metavar="FILE")
    p.add_argument("--vehicle", default="remus100-paper",
                   help="vehicle whose speed range YAML missions are checked against")
    p.add_argument("--upload-timeout", type=float, default=60.0, metavar="S")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    add_common(p)
    p.set_defaults(run=run_upload)
    p = sub.add_parser("download", help="download the vehicle's mission (QGC WPL 110)",
                       description="Download the mission; write it as QGC WPL 110 to FILE "
                                   "or stdout.")
    p.add_argument("file", type=Path, nargs="?", default=None, metavar="FILE")
    p.add_argument("--upload-timeout", type=float, default=60.0, metavar="S")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    add_common(p)
    p.set_defaults(run=run_download)
    p = sub.add_parser("clear", help="clear the vehicle's mission (MISSION_CLEAR_ALL)",
                       description="Clear the vehicle's mission.")
    add_common(p)
    p.set_defaults(run=run_clear)
