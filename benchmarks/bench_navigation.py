"""Benchmark: the navigation filter's cost per 200 Hz control step.

The sensor records of a 300 s track (cruise at 1.3 m/s with a turn every 60 s) are made
first (:class:`sim.truth.SensorSuite`, the typical suite: fixes 0.5 m every 1 s, DVL 0.01 m/s
and AHRS 0.5 deg / 0.1 deg/s at every step, heading bias 1 deg); only the filter is timed:
``add_dvl``, ``add_ahrs``, ``add_fix`` and ``step`` per step (:class:`autopilot.navigation.
Navigator`, default parameters). Prints the mean over the run (median of repeats) for the
fixes on time and 0.5 s late (each late fix re-runs the epochs since its time of validity),
in process CPU time and in wall time (the two differ when other processes share the cores).
Target: <= 15 us per step on average.

    python benchmarks/bench_navigation.py
"""

from __future__ import annotations

import math
import statistics
import time

from autopilot.navigation import Navigator
from sim.truth import SensorParams, SensorSuite

DT_S = 0.005
DURATION_S = 300.0


def _track(n: int) -> list[tuple[float, float, float, float, float, float]]:
    """Cruise north at 1.3 m/s, turning at 0.1 rad/s for 10 s every 60 s."""
    x = [0.0, 0.0, 0.0, 1.3, 0.0, 0.0]
    out = []
    for k in range(n):
        t = k * DT_S
        r = 0.1 if t % 60.0 >= 50.0 else 0.0
        out.append((x[0], x[1], x[2], 1.3, 0.0, r))
        x = [x[0] + DT_S * 1.3 * math.cos(x[2]), x[1] + DT_S * 1.3 * math.sin(x[2]),
             x[2] + DT_S * r]
    return out


def readings(latency_s: float) -> list:
    p = SensorParams(position_sigma_m=0.5, position_fix_period_s=1.0, velocity_sigma_m_s=0.01,
                     heading_sigma_deg=0.5, heading_bias_deg=1.0, yaw_rate_sigma_deg_s=0.1,
                     position_fix_latency_s=latency_s, seed=3)
    suite = SensorSuite(p)
    n = int(round(DURATION_S / DT_S))
    return [(k * DT_S, suite.measure(k * DT_S, x)) for k, x in enumerate(_track(n))]


def bench(latency_s: float, repeats: int = 5) -> tuple[float, float]:
    """Median (CPU, wall) seconds per step."""
    data = readings(latency_s)
    cpu, wall = [], []
    for _ in range(repeats):
        nav = Navigator()
        add_dvl, add_ahrs, add_fix, step = nav.add_dvl, nav.add_ahrs, nav.add_fix, nav.step
        c0, w0 = time.process_time(), time.perf_counter()
        for t, (dvl, ahrs, fixes) in data:
            if dvl is not None:
                add_dvl(dvl)
            if ahrs is not None:
                add_ahrs(ahrs)
            for fix in fixes:
                add_fix(fix)
            step(t)
        cpu.append((time.process_time() - c0) / len(data))
        wall.append((time.perf_counter() - w0) / len(data))
    return statistics.median(cpu), statistics.median(wall)


def main() -> None:
    print("navigation filter, mean cost per 200 Hz step (median of 5 runs of 300 s) "
          "[target <= 15 us]")
    for latency in (0.0, 0.5):
        cpu, wall = bench(latency)
        print(f"  fixes {latency:.1f} s late: {cpu * 1e6:6.2f} us CPU, {wall * 1e6:6.2f} us wall")


if __name__ == "__main__":
    main()
