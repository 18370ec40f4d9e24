"""Benchmark: the offline closed loop per 200 Hz step, compiled kernels against the loop
before them, and the kernels' compile and cache-load time.

For each case (FTSMC on Prestero's truth: the square with exact sensors, the square and the
survey with the typical sensor suite and the navigation EKF as in campaigns/robustness.yaml;
the square with the EKF on Fossen's truth) it flies the run once to warm up (kernels loaded)
and then ``--repeat`` times, and prints the CPU time per run (the best of the repeats: on a
shared machine the others' load only adds), the cost per control step and runs per second
of one core. "before" is the same script in a process of its own with ``--baseline``: a
checkout on PYTHONPATH (e.g. a worktree of main without the kernels) or, by default, this
checkout with NUMBA_DISABLE_JIT=1 (the kernels interpreted: their Python source).

    python benchmarks/bench_fastpath.py [--baseline /path/to/main-worktree] [--repeat 3]
    python benchmarks/bench_fastpath.py --compile-time

``--compile-time`` starts two fresh processes on an empty numba cache: the first compiles
every kernel as it imports them (and writes the cache), the second loads them; each prints
its import's CPU time and its first short run's beyond a warm one.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SENSORS = ["--navigation", "ekf", "--position-sigma", "0.5", "--fix-period", "1",
           "--velocity-sigma", "0.01", "--heading-sigma", "0.5", "--heading-bias", "1",
           "--yaw-rate-sigma", "0.1", "--current", "0.3", "45", "--current-compensation", "on"]
PRESTERO = ["--plant", "remus100-prestero-2001", "--vehicle", "remus100-prestero-2001"]
FOSSEN = ["--plant", "remus100-fossen-2021", "--vehicle", "remus100-fossen-2021"]
CASES = {
    "square, Prestero, exact sensors": ["--mission", "square", *PRESTERO],
    "square, Prestero, EKF + current": ["--mission", "square", *PRESTERO, *SENSORS],
    "survey, Prestero, EKF + current": ["--mission", "survey", *PRESTERO, *SENSORS],
    "square, Fossen, EKF + current": ["--mission", "square", *FOSSEN, *SENSORS],
}


def measure(repeat: int) -> dict[str, dict[str, float]]:
    """CPU seconds per run (best of ``repeat``) and control steps of every case."""
    from experiments.cli import run_experiment
    out = {}
    for label, argv in CASES.items():
        argv = [*argv, "--scheme", "ftsmc"]
        summary = run_experiment(argv)                    # warm-up: kernels loaded
        best = float("inf")
        for _ in range(repeat):
            t0 = time.process_time()
            run_experiment(argv)
            best = min(best, time.process_time() - t0)
        steps = round(summary["duration_s"] * summary["rate_hz"])
        out[label] = {"cpu_s": best, "steps": steps}
    return out


def _child(extra_env: dict[str, str], pythonpath: str | None, args: list[str]) -> str:
    env = {**os.environ, **extra_env}
    if pythonpath is not None:
        env["PYTHONPATH"] = pythonpath
    proc = subprocess.run([sys.executable, str(Path(__file__).resolve()), *args], env=env,
                          capture_output=True, text=True, check=True)
    return proc.stdout


def compile_time() -> None:
    # kernels compile (or load from the cache) when their modules are imported
    t0 = time.process_time()
    from experiments.cli import run_experiment
    imported = time.process_time() - t0
    argv = [*CASES["square, Prestero, EKF + current"], "--scheme", "ftsmc", "--duration", "5"]
    t0 = time.process_time()
    run_experiment(argv)
    first = time.process_time() - t0
    t0 = time.process_time()
    run_experiment(argv)
    second = time.process_time() - t0
    print(json.dumps({"import_s": imported, "first_s": first, "warm_s": second}))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--baseline", default=None, metavar="DIR",
                    help="checkout for 'before' (default: this one, NUMBA_DISABLE_JIT=1)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--compile-time", action="store_true")
    ap.add_argument("--measure", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--first-run", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.measure:
        print(json.dumps(measure(args.repeat)))
        return 0
    if args.first_run:
        compile_time()
        return 0
    if args.compile_time:
        with tempfile.TemporaryDirectory() as cache:
            env = {"NUMBA_CACHE_DIR": cache}
            cold = json.loads(_child(env, None, ["--first-run"]))
            warm = json.loads(_child(env, None, ["--first-run"]))
        for what, r in (("compile every kernel (empty cache)", cold),
                        ("load them from the cache", warm)):
            print(f"{what}: import {r['import_s']:.2f} s CPU, then the first 5 s run "
                  f"{r['first_s'] - r['warm_s']:+.2f} s beyond a warm one")
        print(f"compile time: {cold['import_s'] - warm['import_s']:.2f} s CPU per process "
              "with an empty cache, paid once per machine (the cache is on disk)")
        return 0
    env = {} if args.baseline else {"NUMBA_DISABLE_JIT": "1"}
    before = json.loads(_child(env, args.baseline, ["--measure", "--repeat", str(args.repeat)]))
    after = json.loads(_child({}, None, ["--measure", "--repeat", str(args.repeat)]))
    what = args.baseline or "this checkout, NUMBA_DISABLE_JIT=1"
    print(f"before: {what}; after: compiled kernels; FTSMC, best of {args.repeat} runs, "
          "CPU time of one process")
    print("| case | steps | before (us/step) | after (us/step) | speed-up | "
          "before (runs/s) | after (runs/s) |\n|---|---|---|---|---|---|---|")
    for label in CASES:
        b, a = before[label], after[label]
        n = a["steps"]
        print(f"| {label} | {n} | {b['cpu_s'] / n * 1e6:.1f} | {a['cpu_s'] / n * 1e6:.1f} | "
              f"{b['cpu_s'] / a['cpu_s']:.2f}x | {1 / b['cpu_s']:.3f} | {1 / a['cpu_s']:.3f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
