"""Benchmark: runs per second of a campaign, side by side.

1. a bare in-process loop over the campaign's runs (``run_experiment`` on each argument
   list, nothing stored): the cost of the runs themselves;
2. the local engine with 1 worker, then 2 workers (``auv-campaign run``: spec, worker
   processes, Parquet part files and manifest included);
3. a Dask cluster with 2 workers (a scheduler and two ``dask worker`` processes started
   here on 127.0.0.1 before the clock starts, stopped after).

Targets: engine overhead at most 10 % against the bare loop (1 worker vs bare), 2 workers
at least 1.7x one. The machine's other load counts: run it on an idle machine. The default
runs (32 of 120 s, about 0.8 s of CPU each, compiled) are long enough that a worker's start
(imports, kernels from the cache) does not set the figures; shorter runs measure that start.

    python benchmarks/bench_campaign.py                      # 2 schemes x 16 samples, 120 s
    python benchmarks/bench_campaign.py --samples 6 --duration 30
"""

from __future__ import annotations

import argparse
import os
import resource
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from experiments.campaign import cli  # noqa: E402
from experiments.campaign.spec import load_spec  # noqa: E402
from experiments.cli import run_experiment  # noqa: E402
from gcs_tools.processes import dask_cluster  # noqa: E402


def spec_file(d: Path, samples: int, duration: float) -> Path:
    data = {
        "name": "bench", "seed": 1,
        "base": {"mission": "square", "vehicle": "remus100-prestero-2001",
                 "gains": str(ROOT / "autopilot/control/gains-remus100-prestero-2001.yaml"),
                 "duration": duration},
        "sweep": {"scheme": ["tsmc", "ftsmc"]},
        "random": {"current": {"speed": {"uniform": [0.0, 0.3]},
                               "direction": {"uniform": [0, 360]}},
                   "position_sigma": {"uniform": [0.0, 0.5]},
                   "plant_scale": {"relative_uniform": 0.25}},
        "samples": samples,
    }
    path = d / "bench.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    return path


def cpu_s() -> float:
    """CPU seconds (user + system) of this process and its waited-for children."""
    me = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def timed(fn) -> tuple[float, float]:
    """(wall seconds, CPU seconds of this process and its children) of ``fn()``."""
    t, c = time.perf_counter(), cpu_s()
    fn()
    return time.perf_counter() - t, cpu_s() - c


def dask_run(spec: Path, out: Path, workers: int) -> tuple[float, float]:
    """(wall s, CPU s) of the campaign on a fresh local Dask cluster: the wall time without
    the cluster's start-up, the CPU time with it (the processes' whole lives)."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    c0 = cpu_s()
    with tempfile.TemporaryDirectory() as logs, \
            dask_cluster(workers, Path(logs), env=env) as address:
        wall, _ = timed(lambda: cli.run_campaign(spec, out, scheduler=address, quiet=True))
    return wall, cpu_s() - c0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--samples", type=int, default=16, help="draws per scheme (default 16)")
    ap.add_argument("--duration", type=float, default=120.0,
                    help="run length, s (default 120)")
    ap.add_argument("--no-dask", action="store_true", help="leave out the Dask cluster")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        spec = spec_file(d, args.samples, args.duration)
        runs = load_spec(spec).runs()
        n = len(runs)
        print(f"{n} runs (2 schemes x {args.samples} draws, square mission, "
              f"{args.duration:g} s each, remus100-prestero-2001), {os.cpu_count()} cores")
        figures = {"bare loop": timed(lambda: [run_experiment(r.argv) for r in runs])}
        for w in (1, 2):
            figures[f"local, {w} worker{'s' if w > 1 else ''}"] = timed(
                lambda w=w: cli.run_campaign(spec, d / f"local{w}", workers=w, quiet=True))
        if not args.no_dask:
            figures["Dask, 2 workers"] = dask_run(spec, d / "dask2", 2)
        print(f"{'':18s} {'wall s':>8s} {'runs/s':>8s} {'CPU s':>8s}")
        for name, (wall, cpu) in figures.items():
            print(f"{name:18s} {wall:8.2f} {n / wall:8.3f} {cpu:8.2f}")
        (bare, bare_cpu), (one, one_cpu), (two, _) = (
            figures["bare loop"], figures["local, 1 worker"], figures["local, 2 workers"])
        print(f"engine overhead, 1 worker vs bare loop: wall {100 * (one / bare - 1):+.1f} %, "
              f"CPU {100 * (one_cpu / bare_cpu - 1):+.1f} % (target <= 10 %)")
        print(f"speed-up, 2 workers vs 1: {one / two:.2f}x (target >= 1.7x)")
        if "Dask, 2 workers" in figures:
            print(f"Dask 2 workers vs local 2 workers: "
                  f"{figures['Dask, 2 workers'][0] / two:.2f}x the time")
        print(f"load average: {' '.join(f'{x:.1f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
