"""Benchmark: one controller step and one 30 s paper run at the default rate.

Prints the median over repeats. Targets (2-core machine): <= 10 us per step,
<= 0.5 s per 30 s run (200 Hz control, RK4 with 4 substeps).

    python benchmarks/bench_control.py
"""

from __future__ import annotations

import statistics
import time

from autopilot.control import RefSample, default_config
from autopilot.control.laws import make_law
from autopilot.model import load_vehicle
from experiments.case import Case, build
from experiments.runner import simulate


def bench_step(scheme: str, n: int = 20000, repeats: int = 7) -> float:
    law = make_law(default_config(scheme), load_vehicle("remus100-paper"))
    ref = RefSample(1.2, 0.6, 0.5, 0.25, 0.01, -0.02, 0.001, 0.002)
    x = (0.3, 0.1, 0.2, 0.8, 0.05, 0.02)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(n):
            law(ref, x, 0.01, 0.005)
        times.append((time.perf_counter() - t0) / n)
    return statistics.median(times)


def bench_run(scheme: str, repeats: int = 5) -> float:
    times = []
    for _ in range(repeats):
        plant, controller, x0, _ = build(Case(scheme=scheme))
        t0 = time.perf_counter()
        simulate(plant, controller, x0, 30.0, 4)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    print("scheme  step median (us)  30 s run median (s)   [targets: <= 10 us, <= 0.5 s]")
    for scheme in ("tsmc", "ftsmc", "ntsmc", "smc"):
        step = bench_step(scheme)
        run = bench_run(scheme)
        print(f"{scheme:6s}  {step * 1e6:15.2f}  {run:19.3f}")


if __name__ == "__main__":
    main()
