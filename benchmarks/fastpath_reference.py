"""Equality of the offline loop across code versions: every shipped mission x scheme x plant.

Flies every mission of ``missions/`` (the YAML files; the .plan and .waypoints files are the
same missions in other formats) with TSMC, FTSMC, NTSMC and SMC on the paper plant
(remus100-paper), on Prestero's and on Fossen's truth (each with its own identified nominal
and gains), plus, per truth and mission, FTSMC with the typical sensor suite, the navigation
EKF and a 0.3 m/s current with compensation on; and saves every series (each control step's
row, every ``STRIDE``-th row and the last) and the summary's numbers.

    python benchmarks/fastpath_reference.py --dump /tmp/new.npz [--duration 30]
    python benchmarks/fastpath_reference.py --compare /tmp/main.npz /tmp/new.npz
    python benchmarks/fastpath_reference.py --golden /tmp/main30.npz \
        tests/data/fastpath_main_30s.json --duration 30

Run ``--dump`` once with another checkout on PYTHONPATH (e.g. a worktree of main) and once
with this one, then ``--compare``: it prints the largest difference of each run, relative
``|a - b| / max(|a|, |b|, 1)`` (absolute below magnitude 1), and fails above 1e-9.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

SCHEMES = ("tsmc", "ftsmc", "ntsmc", "smc")
MISSIONS = ("line", "hairpin", "loiter", "square", "survey")
TRUTHS = ("remus100-prestero-2001", "remus100-fossen-2021")
SENSORS = ["--navigation", "ekf", "--position-sigma", "0.5", "--fix-period", "1",
           "--velocity-sigma", "0.01", "--heading-sigma", "0.5", "--heading-bias", "1",
           "--yaw-rate-sigma", "0.1", "--sensor-seed", "7", "--current", "0.3", "120",
           "--current-compensation", "on"]
STRIDE = 20
TOL = 1e-9


def cases() -> list[tuple[str, list[str]]]:
    """(label, auv-experiment options) of every compared run."""
    out = []
    for mission in MISSIONS:
        for scheme in SCHEMES:
            out.append((f"paper/{mission}/{scheme}",
                        ["--mission", mission, "--scheme", scheme,
                         "--vehicle", "remus100-paper"]))
            for truth in TRUTHS:
                out.append((f"{truth}/{mission}/{scheme}",
                            ["--mission", mission, "--scheme", scheme, "--plant", truth,
                             "--vehicle", truth]))
        for truth in TRUTHS:
            out.append((f"{truth}/{mission}/ftsmc/ekf+current",
                        ["--mission", mission, "--scheme", "ftsmc", "--plant", truth,
                         "--vehicle", truth, *SENSORS]))
    return out


def _numbers(summary: dict, prefix: str = "") -> dict[str, float]:
    out: dict[str, float] = {}
    for k, v in summary.items():
        if isinstance(v, bool) or v is None:
            continue
        if isinstance(v, (int, float)):
            out[prefix + k] = float(v)
        elif isinstance(v, dict):
            out.update(_numbers(v, f"{prefix}{k}."))
        elif isinstance(v, list):
            for i, item in enumerate(v):
                if isinstance(item, dict):
                    out.update(_numbers(item, f"{prefix}{k}[{i}]."))
    return out


def run(options: list[str]) -> tuple[dict[str, np.ndarray], dict[str, float]]:
    """Series (every STRIDE-th row and the last) and summary numbers of one run."""
    from autopilot.navigation.options import nav_params_from_args
    from experiments.cli import parse_argv
    from experiments.mission_run import MissionCase, run_mission
    from sim.options import current_from_args, plant_scale_from_args, sensors_from_args

    args = parse_argv(options)
    case = MissionCase(mission=str(args.mission), scheme=args.scheme, vehicle=args.vehicle,
                       duration_s=args.duration, plant=args.plant,
                       current=current_from_args(args), sensors=sensors_from_args(args),
                       current_compensation=(None if args.current_compensation is None
                                             else args.current_compensation == "on"),
                       plant_scale=plant_scale_from_args(args), navigation=args.navigation,
                       nav_params=nav_params_from_args(args))
    r = run_mission(case)
    series = {**r.result.columns, **r.result.extra}
    n = r.result.n
    idx = np.unique(np.r_[np.arange(0, n, STRIDE), n - 1]) if n else np.arange(0)
    return {k: np.asarray(v, dtype=float)[idx] for k, v in series.items()}, \
        _numbers(r.summary)


def dump(path: Path, duration: float | None) -> None:
    arrays: dict[str, np.ndarray] = {}
    numbers: dict[str, dict[str, float]] = {}
    for label, options in cases():
        if duration is not None:
            options = [*options, "--duration", str(duration)]
        try:
            series, nums = run(options)
        except Exception as exc:            # a refused pairing (e.g. loiter on Fossen)
            numbers[label] = {"error": str(exc)}  # type: ignore[dict-item]
            print(f"{label}: {exc}", file=sys.stderr)
            continue
        for k, v in series.items():
            arrays[f"{label}|{k}"] = v
        numbers[label] = nums
        print(label, len(next(iter(series.values()))), file=sys.stderr)
    np.savez_compressed(path, **arrays, _numbers=np.array(json.dumps(numbers)))


def difference(a: float | np.ndarray, b: float | np.ndarray) -> float:
    """Largest ``|a - b| / max(|a|, |b|, 1)`` (NaN where exactly one is NaN: inf)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape != b.shape:
        return math.inf
    both = np.isnan(a) & np.isnan(b)
    if np.any(np.isnan(a) != np.isnan(b)):
        return math.inf
    a, b = a[~both], b[~both]
    if a.size == 0:
        return 0.0
    return float(np.max(np.abs(a - b) / np.maximum(np.maximum(np.abs(a), np.abs(b)), 1.0)))


def compare(pa: Path, pb: Path) -> int:
    a, b = np.load(pa), np.load(pb)
    na, nb = json.loads(str(a["_numbers"])), json.loads(str(b["_numbers"]))
    worst, bad = 0.0, 0
    for label in na:
        if "error" in na[label] or "error" in nb.get(label, {"error": ""}):
            same = na[label] == nb.get(label)
            print(f"{label}: refused in {'both' if same else 'one only'}")
            bad += not same
            continue
        keys = [k for k in a.files if k.startswith(label + "|")]
        d = max([difference(a[k], b[k]) if k in b.files else math.inf for k in keys]
                + [difference(v, nb[label].get(k, math.nan)) for k, v in na[label].items()])
        worst = max(worst, d)
        bad += d > TOL
        print(f"{label}: {d:.3g}")
    print(f"largest difference {worst:.3g} (relative, absolute below 1); "
          f"{bad} run(s) beyond {TOL:g}")
    return 1 if bad else 0


def golden(pa: Path, out: Path, duration: float) -> None:
    """The options, final row and top-level summary numbers of every run of a dump made
    with ``--duration``, for tests/test_fastpath.py."""
    a = np.load(pa)
    na = json.loads(str(a["_numbers"]))
    options = dict(cases())
    data = {}
    for label, nums in na.items():
        if "error" in nums:
            continue
        last = {k.split("|", 1)[1]: float(a[k][-1]) for k in a.files
                if k.startswith(label + "|")}
        data[label] = {"options": [*options[label], "--duration", str(duration)],
                       "last": last,
                       "summary": {k: v for k, v in nums.items() if "[" not in k}}
    out.write_text(json.dumps(data, indent=0, sort_keys=True) + "\n")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dump", type=Path)
    ap.add_argument("--duration", type=float, default=None)
    ap.add_argument("--compare", type=Path, nargs=2)
    ap.add_argument("--golden", type=Path, nargs=2, metavar=("DUMP", "JSON"),
                    help="write the test data of a dump made with --duration")
    args = ap.parse_args(argv)
    if args.dump:
        dump(args.dump, args.duration)
    if args.golden:
        golden(*args.golden, args.duration)
    if args.compare:
        return compare(*args.compare)
    return 0


if __name__ == "__main__":
    sys.exit(main())
