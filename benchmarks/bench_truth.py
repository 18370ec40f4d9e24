"""Benchmark: one plant step (5 ms, 4 RK4 substeps) of each truth model.

Prints, per plant, the median and the best of many short batches (microseconds per step):
the best filters out preemption on a shared machine, the median shows it. Target:
<= 30 us per step for the actuator plants, so that the SITL keeps >= 50x real time at
200 Hz; the force plant (paper model) is printed for comparison.

    python benchmarks/bench_truth.py
"""

from __future__ import annotations

import statistics
import time

from autopilot.model import load_vehicle
from sim.force_plant import ForcePlant
from sim.truth import ActuatorPlant, CurrentParams, load_truth, make_current, truth_names

DT_S, SUBSTEPS = 0.005, 4


def bench(step, x, batch: int = 100, batches: int = 400) -> tuple[float, float]:
    """(median, best) time per call of ``x = step(t, x)`` in microseconds."""
    times = []
    t = 0.0
    for _ in range(batches):
        t0 = time.perf_counter()
        for _ in range(batch):
            x = step(t, x)
            t += DT_S
        times.append((time.perf_counter() - t0) / batch * 1e6)
    return statistics.median(times), min(times)


def main() -> None:
    force = ForcePlant(load_vehicle("remus100-paper"))
    cases = [("remus100-paper (force plant)",
              lambda t, x: force.step(t, x, 5.0, 0.1, DT_S, SUBSTEPS), (0, 0, 0, 1.0, 0, 0))]
    currents = (("still water", None), ("constant 0.3 m/s", CurrentParams(0.3, 90.0)),
                ("Gauss-Markov 0.3 m/s", CurrentParams(0.3, 90.0, speed_sigma_m_s=0.05,
                                                       direction_sigma_deg=5.0)))
    for name in truth_names():
        for label, params in currents:
            plant = ActuatorPlant(load_truth(name), make_current(params))
            x0 = plant.initial_state((0, 0, 0, 1.5, 0, 0), shaft_rpm=1400.0)
            cases.append((f"{name}, {label}",
                          lambda t, x, p=plant: p.step(t, x, 0.9, 0.3, DT_S, SUBSTEPS), x0))
    print("| plant | median (us/step) | best (us/step) |\n|---|---|---|")
    for label, step, x0 in cases:
        median, best = bench(step, x0)
        print(f"| {label} | {median:.1f} | {best:.1f} |")


if __name__ == "__main__":
    main()
