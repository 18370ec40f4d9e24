"""`auv-experiment`: run plant and controller in one process (no sockets).

Examples::

    auv-experiment --scheme tsmc --reference line --json
    auv-experiment --scheme ntsmc --disturbance pulse --plots out/ --csv out/run.csv
    auv-experiment --reproduce out/paper
    auv-experiment --mission missions/square.yaml --scheme ntsmc --json
    auv-experiment --reference circle --initial-yaw-deg 0 --on-law-failure stop
    auv-experiment --vehicle remus100-prestero-2001 --mission survey --current 0.3 90 \
        --gains autopilot/control/gains-remus100-prestero-2001.yaml

In Python, :func:`run_experiment` takes the same arguments as a list of strings and returns
what ``--json`` prints, without printing (``auv-campaign`` flies its runs through it).

Exit status: 0 the run was clean (and, with --mission, every item was reached); 1 the law
reported a failure of its assumptions (the run stopped or fell back to the fallback law; the
JSON's ``law_failure`` says which) or, with --mission, an item was not reached; 2 bad input.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from autopilot.control.gains import SCHEMES
from autopilot.control.supervisor import POLICIES, SupervisorSettings
from autopilot.guidance.analytic import REFERENCES
from autopilot.navigation.options import add_navigation_args, nav_params_from_args
from autopilot.validation import ParameterError
from experiments.case import DEFAULT_INITIAL_YAW_DEG, Case, run_case
from experiments.runner import write_csv
from sim.disturbances import DISTURBANCES
from sim.options import (
    add_environment_args,
    current_from_args,
    plant_scale_from_args,
    sensors_from_args,
)


class _RaisingParser(argparse.ArgumentParser):
    """An argument parser that raises ParameterError instead of printing and exiting."""

    def error(self, message: str):  # type: ignore[override]
        raise ParameterError(message)

    def exit(self, status: int = 0, message: str | None = None):  # type: ignore[override]
        raise ParameterError(message or f"the options asked to exit ({status})")


def build_parser(parser_class: type[argparse.ArgumentParser] = argparse.ArgumentParser
                 ) -> argparse.ArgumentParser:
    """The parser of ``auv-experiment`` (of class ``parser_class``)."""
    ap = parser_class(
        prog="auv-experiment",
        description="Fly the REMUS model with a sliding-mode law in one process: the paper's "
                    "references and disturbances, metrics, CSV and plots; --reproduce runs "
                    "every case of the paper and writes REPORT.md.",
        epilog="exit status: 0 clean run (with --mission: and every item reached); 1 the law "
               "reported a failure of its assumptions, the run stopped or fell back (the "
               "JSON's law_failure says which), or with --mission an item was not reached; "
               "2 bad input.")
    ap.add_argument("--scheme", choices=SCHEMES, default="tsmc", help="control law")
    ap.add_argument("--reference", choices=REFERENCES, default="line",
                    help="the paper's analytic reference")
    ap.add_argument("--disturbance", choices=DISTURBANCES, default="none",
                    help="disturbance case of eqs. (62)-(64)")
    ap.add_argument("--duration", type=float, default=None, metavar="S",
                    help="simulated time in s (default 30; with --mission: the planned "
                         "mission time plus one lap of the final loiter)")
    ap.add_argument("--rate-hz", type=float, default=200.0,
                    help="controller rate, zero-order hold (default 200)")
    ap.add_argument("--substeps", type=int, default=4,
                    help="plant RK4 steps per control period (default 4)")
    ap.add_argument("--vehicle", default="remus100-paper",
                    help="the controller's nominal model: vehicle name (remus100-paper, "
                         "remus100-prestero, remus100-prestero-2001, remus100-fossen-2021) "
                         "or YAML path")
    ap.add_argument("--plant", default=None, metavar="VEHICLE",
                    help="the simulated vehicle (default: the --vehicle's name): a truth model "
                         "of sim/vehicles (remus100-prestero-2001, remus100-fossen-2021; "
                         "shaft and rudder, currents) first, else a force-input vehicle, or a "
                         "YAML path; its actuator interface must be the --vehicle's")
    ap.add_argument("--gains", default=None, metavar="YAML",
                    help="gains file (name of a shipped one or a path; 'paper': the paper's "
                         "section-5 gains); default: the file the --vehicle names, else the "
                         "paper's")
    ap.add_argument("--initial-yaw-deg", type=float, default=None,
                    help="initial heading in degrees from north (default: "
                         + ", ".join(f"{k} {v:g}" for k, v in DEFAULT_INITIAL_YAW_DEG.items())
                         + ")")
    ap.add_argument("--csv", type=Path, default=None, metavar="PATH",
                    help="write one row per control step")
    ap.add_argument("--plots", type=Path, default=None, metavar="DIR",
                    help="write PNG figures like the paper's Figs. 3-7")
    ap.add_argument("--json", action="store_true", help="print the metrics as one JSON object")
    ap.add_argument("--reproduce", type=Path, default=None, metavar="DIR",
                    help="run all paper cases, write figures and REPORT.md into DIR")
    ap.add_argument("--on-law-failure", choices=POLICIES, default=None,
                    help="when the law's assumptions fail: 'fallback' flies the vehicle's "
                         "fallback law until the law has been OK for "
                         f"{SupervisorSettings().recover_s:g} s (the vehicle's behaviour; "
                         "default) or 'stop' ends the run (the laws as published; "
                         "--reproduce always stops)")
    ap.add_argument("--mission", type=Path, default=None, metavar="PATH",
                    help="fly a mission YAML file (or a shipped mission's name) instead of "
                         "--reference; the JSON adds arrival times, tracking and "
                         "cross-track errors, mission time")
    ap.add_argument("--current-compensation", choices=("on", "off"), default=None,
                    help="current compensation, not in the paper: the laws estimate the "
                         "current (integral action on the position and sway errors) and use "
                         "the velocity relative to the water (default: the gains file's "
                         "kinematics.compensation, off)")
    add_environment_args(ap)
    add_navigation_args(ap)
    return ap


def _print_summary(s: dict) -> None:
    keys = ["s1_0", "s1_reach_s", "s2_reach_s", "eu_settle_s", "ev_settle_s", "pos_settle_s",
            "final_pos_error_m", "rms_pos_error_m", "max_abs_tau_u_N", "max_abs_tau_r_Nm"]
    print(f"{s['scheme']} on {s['reference']} with disturbance {s['disturbance']} "
          f"({s['vehicle']}, gains {s.get('gains', 'paper (section 5)')}, {s['rate_hz']:g} Hz): "
          f"{s['message']}")
    for k in keys:
        v = s.get(k)
        print(f"  {k:20s} {'-' if v is None else format(v, '.6g')}")


def _switch(value: str | None) -> bool | None:
    return None if value is None else value == "on"


def parse_argv(argv: Sequence[str]) -> argparse.Namespace:
    """The options of an ``auv-experiment`` argument list. Raises ParameterError (what
    argparse would print, e.g. an unknown option or a value out of its choices)."""
    return build_parser(_RaisingParser).parse_args(list(argv))


def case_from_args(args: argparse.Namespace) -> Case:
    """The paper-reference case of parsed options (not ``--mission``). Raises
    ParameterError."""
    return Case(scheme=args.scheme, reference=args.reference, disturbance=args.disturbance,
               duration_s=30.0 if args.duration is None else args.duration,
               rate_hz=args.rate_hz, substeps=args.substeps,
               vehicle=args.vehicle, initial_yaw_deg=args.initial_yaw_deg,
               gains=args.gains, on_law_failure=args.on_law_failure or "fallback",
               plant=args.plant, current=current_from_args(args),
               sensors=sensors_from_args(args),
               current_compensation=_switch(args.current_compensation),
               plant_scale=plant_scale_from_args(args),
               navigation=args.navigation, nav_params=nav_params_from_args(args))


def run_args(args: argparse.Namespace) -> dict[str, Any]:
    """Fly the one run that parsed ``auv-experiment`` options describe (a paper reference or,
    with ``--mission``, a mission), write ``--csv`` / ``--plots`` if given, and return the
    summary that ``--json`` prints. Raises ParameterError (bad input; ``--reproduce`` is not
    one run)."""
    if args.mission is not None:
        from experiments.mission_run import run_from_args
        return run_from_args(args)
    if args.reproduce is not None:
        raise ParameterError("--reproduce runs every paper case, not one run")
    case = case_from_args(args)
    result, summary = run_case(case)
    if args.csv is not None:
        args.csv.parent.mkdir(parents=True, exist_ok=True)
        write_csv(result, args.csv)
    if args.plots is not None:
        from autopilot.model.vehicle import load_vehicle
        from experiments.plots import standard_figures
        v = load_vehicle(case.vehicle)
        standard_figures([(case.scheme.upper(), {**result.columns, **result.extra})],
                         args.plots, f"{case.reference}_{case.disturbance}_{case.scheme}",
                         case.label, v.tau_u_max_N, v.tau_r_max_Nm)
    return summary


def run_experiment(argv: Sequence[str]) -> dict[str, Any]:
    """``auv-experiment ARGV --json`` as a function: fly the run, write its ``--csv`` /
    ``--plots`` if asked, and return the JSON object it prints (``--json`` itself changes
    nothing here), printing nothing.

    Raises
    ------
    ParameterError
        Bad input, as ``auv-experiment`` reports it with exit status 2.
    """
    return run_args(parse_argv(argv))


def exit_status(summary: dict[str, Any]) -> int:
    """The exit status of ``auv-experiment`` for a run's summary: 0 clean (with a mission:
    and every item reached), 1 otherwise."""
    ok = summary["mission_ok"] if "mission_ok" in summary else summary["ok"]
    return 0 if ok else 1


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.reproduce is not None and args.mission is None:
        if args.on_law_failure == "fallback":
            print("auv-experiment: error: --reproduce flies the laws as published "
                  "(--on-law-failure stop)", file=sys.stderr)
            return 2
        return _reproduce(args)
    try:
        summary = run_args(args)
    except ParameterError as exc:
        print(f"auv-experiment: error: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(summary))
    elif args.mission is not None:
        from experiments.mission_run import print_summary
        print_summary(summary)
    else:
        _print_summary(summary)
    return exit_status(summary)


def _reproduce(args: argparse.Namespace) -> int:
    try:
        case = case_from_args(args)
        if case.plant is not None or case.current is not None or case.sensors is not None \
                or case.current_compensation or case.plant_scale \
                or case.navigation != "direct":
            raise ParameterError("--reproduce flies the paper's cases on the --vehicle's "
                                 "own plant in still water with exact sensors (no --plant, "
                                 "--current, sensor, --plant-scale or navigation options)")
        from experiments.reproduce import reproduce
        out = reproduce(args.reproduce, case)
    except ParameterError as exc:
        print(f"auv-experiment: error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {out['report']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())


