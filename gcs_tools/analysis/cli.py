"""The ``auv-gcs analyze`` subcommand (see :mod:`gcs_tools.cli`); the analysis itself is
:mod:`gcs_tools.analysis` (its stages: reader, alignment, arrivals, report, plots).

Examples::

    auv-gcs analyze run.mcap                       # report of one run
    auv-gcs analyze tsmc.mcap ntsmc.mcap --plots out/cmp   # one comparison table, overlays
    auv-gcs analyze run.mcap --json                # the summary as a JSON object
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from gcs_tools.command import CommandError

EPILOG = """\
Reads the sim's true state (LOCAL_POSITION_NED + ATTITUDE of 250/191), the autopilot's
reference (POSITION_TARGET_LOCAL_NED), controls (HIL_ACTUATOR_CONTROLS), sliding variables
(NAMED_VALUE_FLOAT s1, s2), the uploaded mission and its MISSION_ITEM_REACHED, from the
mission start (first armed AUTO control step) to the end of the log. With several files:
one comparison table (rows: file stem and scheme), figures overlaid. --json prints one
object per file (a list for several). For the reference at every control step, log with
`auv-autopilot --telem-rate-hz 200` or SET_MESSAGE_INTERVAL of POSITION_TARGET_LOCAL_NED
(and NAMED_VALUE_FLOAT); at the default 10 Hz the reference is interpolated.
"""


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``analyze`` to the ``auv-gcs`` subparsers."""
    p = sub.add_parser("analyze", help="metrics and figures of logged runs (MCAP)",
                       description="Tracking, cross-track, arrival, reaching and control "
                                   "metrics of logged SITL runs.",
                       epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("files", type=Path, nargs="+", metavar="FILE",
                   help="MCAP file(s) written by `auv-gcs log`")
    p.add_argument("--plots", type=Path, default=None, metavar="DIR",
                   help="write PNG figures (path, states, errors, controls, sliding "
                        "variables) to DIR")
    p.add_argument("--json", action="store_true",
                   help="print the summary as JSON (a list for several files)")
    p.add_argument("--vehicle", default="remus100-paper", metavar="NAME",
                   help="vehicle name or YAML whose actuator limits define saturation "
                        "(default remus100-paper: no limits)")
    p.add_argument("--end", choices=("log", "auto"), default="log",
                   help="end of the analysis window: the end of the log (default) or when "
                        "the vehicle leaves armed AUTO (disarm, mode change)")
    p.set_defaults(run=run_analyze)


def run_analyze(args: argparse.Namespace) -> int:
    from gcs_tools.analysis import (
        AnalysisError,
        analyze_files,
        comparison_table,
        format_report,
        write_plots,
    )

    try:
        results = analyze_files(args.files, args.vehicle, args.end)
    except AnalysisError as exc:
        raise CommandError(str(exc)) from None
    if args.plots is not None:
        for path in write_plots(results, args.plots):
            print(f"wrote {path}", file=sys.stderr)
    if args.json:
        summaries = [r.summary for r in results]
        print(json.dumps(summaries[0] if len(summaries) == 1 else summaries))
    elif len(results) == 1:
        print(format_report(results[0]))
    else:
        print(comparison_table(results))
        for r in results:
            for w in r.summary["warnings"]:
                print(f"warning: {r.label}: {w}", file=sys.stderr)
    return 0
