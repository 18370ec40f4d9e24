"""`auv-identify`: the laws' nominal model of a plant, identified by standard manoeuvres.

    auv-identify remus100-fossen-2021 --out my-fossen.yaml
    auv-identify sim/vehicles/remus100-prestero-2001.yaml --report out/ident
    auv-identify my-truth.yaml --speed 1.2 --zigzag 10/10 --zigzag 15/20 --out mine.yaml

Flies the manoeuvres of IMO MSC.137(76) open-loop on the plant (a truth model or a force
vehicle, by name or YAML path: speed steps over the shaft range, turning circles at several
rudder angles and speeds, 10/10 and 20/20 zig-zags), fits eq. (2) and the nominal actuator
map about the fit speed by output-error least squares, derives the speed range and the
smallest turn radius, and writes a nominal vehicle YAML that ``--vehicle FILE`` takes
(``--out``) and a report with every manoeuvre, truth beside the fitted model (``--report``).
How: :mod:`experiments.identify.run`.

Exit status: 0 done; 2 bad input (unknown plant, a speed outside the plant's range, a
manoeuvre it cannot fly: the message names it).
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

from autopilot.validation import ParameterError


def _pair(text: str, what: str) -> tuple[float, float]:
    sep = "/" if what == "zigzag" else "@"
    try:
        a, b = (float(x) for x in text.split(sep))
    except ValueError:
        words = "rudder deg / heading deg" if what == "zigzag" else "rudder deg @ speed m/s"
        raise argparse.ArgumentTypeError(f"expected A{sep}B ({words}), got {text!r}") from None
    return a, b


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="auv-identify", description=__doc__.split("\n")[0],
                                 epilog="exit status: 0 done; 2 bad input (named)")
    ap.add_argument("plant", help="the plant: a truth model (remus100-prestero-2001, "
                    "remus100-fossen-2021), a force vehicle (remus100-paper) or a YAML path")
    ap.add_argument("--out", type=Path, default=None, metavar="FILE.yaml",
                    help="write the identified nominal vehicle here")
    ap.add_argument("--report", type=Path, default=None, metavar="DIR",
                    help="write REPORT.md and a PNG per manoeuvre (truth beside the model)")
    ap.add_argument("--speed", type=float, default=None, metavar="M_S",
                    help="fit speed (default: the cruise, 1.5 m/s clipped into the plant's "
                         "range)")
    ap.add_argument("--zigzag", action="append", default=None, metavar="A/B",
                    type=lambda s: _pair(s, "zigzag"),
                    help="a zig-zag, rudder A deg / heading B deg (repeatable; default 10/10 "
                         "and 20/20, the rudder clipped to its limit)")
    ap.add_argument("--turn", action="append", default=[], metavar="DEG@M_S",
                    type=lambda s: _pair(s, "turn"),
                    help="an extra turning circle, rudder DEG at approach speed M_S "
                         "(repeatable; validation only)")
    ap.add_argument("--name", default=None, help="the vehicle's name (default: PLANT-identified)")
    ap.add_argument("--gains", default=None, metavar="NAME|PATH",
                    help="the gains file the vehicle names (written as its 'gains' field)")
    return ap


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from experiments.identify.run import Settings, identify
    from experiments.identify.vehicle_yaml import to_yaml
    command = "auv-identify " + " ".join(shlex.quote(a) for a in
                                         (sys.argv[1:] if argv is None else argv))
    try:
        settings = Settings(args.plant, speed_m_s=args.speed,
                            zigzags=tuple(args.zigzag) if args.zigzag else None,
                            turns=tuple(args.turn), name=args.name, gains=args.gains)
        idn = identify(settings)
    except ParameterError as exc:
        print(f"auv-identify: error: {exc}", file=sys.stderr)
        return 2
    print(f"identified {idn.info.name} about {idn.speeds[1]:g} m/s in "
          f"{idn.timing_s['total_s']:.1f} s ({len(idn.records)} manoeuvres)")
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(to_yaml(idn, command), encoding="utf-8")
        print(f"wrote {args.out}")
    if args.report is not None:
        from experiments.identify.report import write_report
        path = write_report(idn, args.report, command)
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
