"""Benchmark: planning a 100-waypoint mission, and sampling its reference.

Prints the median over repeats of the planning time (geometry, speed profile, minimum-jerk
spline, limit checks and re-timing passes) and the median time of one
``MissionReference.sample(t)`` call (the per-control-step cost). Targets (issue 3):
< 50 ms per plan, < 5 us per sample.

    python benchmarks/bench_guidance.py
"""

from __future__ import annotations

import math
import random
import statistics
import time

from autopilot.guidance import GuidanceLimits, StartState, plan_mission
from autopilot.mission import Mission, Waypoint
from autopilot.model import load_vehicle


def random_mission(n: int = 100, seed: int = 1) -> Mission:
    """Random walk of ``n`` waypoints 5-200 m apart in random directions."""
    rng = random.Random(seed)
    pts, p = [], (0.0, 0.0)
    for _ in range(n):
        d, a = rng.uniform(5.0, 200.0), rng.uniform(-math.pi, math.pi)
        p = (p[0] + d * math.cos(a), p[1] + d * math.sin(a))
        pts.append(Waypoint(*p))
    return Mission(tuple(pts), name=f"random{n}")


def lawnmower(n: int = 100, lane_m: float = 100.0, spacing_m: float = 20.0) -> Mission:
    """``n`` waypoints of a survey: lanes of ``lane_m`` metres, ``spacing_m`` apart."""
    pts = []
    for k in range(n // 2):
        far = lane_m if k % 2 == 0 else 0.0
        pts += [Waypoint(far, spacing_m * k), Waypoint(far, spacing_m * (k + 1))]
    return Mission(tuple(pts[:n]), name=f"lawnmower{n}")


def bench_plan(mission: Mission, limits: GuidanceLimits, repeats: int = 9):
    start = StartState(0.0, 0.0, 0.0, 0.0)
    plan_mission(mission, start, limits)        # warm-up (imports scipy.linalg once)
    times, ref = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        ref = plan_mission(mission, start, limits)
        times.append(time.perf_counter() - t0)
    return statistics.median(times), ref


def bench_sample(ref, n: int = 50000, repeats: int = 7) -> float:
    end = ref.junction_s + ref.final_loiter.lap_s
    ts = [end * k / n for k in range(n)]        # spline segments and the final circle
    sample = ref.sample
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for t in ts:
            sample(t)
        times.append((time.perf_counter() - t0) / n)
    return statistics.median(times)


def main() -> None:
    limits = GuidanceLimits.for_vehicle(load_vehicle("remus100-paper"))
    print("mission       waypoints  segments  passes  length (s)  plan median (ms)  "
          "sample median (us)   [targets: < 50 ms, < 5 us]")
    for mission in (random_mission(), lawnmower()):
        t_plan, ref = bench_plan(mission, limits)
        t_sample = bench_sample(ref)
        print(f"{mission.name:12s}  {len(mission.items):9d}  {ref.spline.n_segments:8d}  "
              f"{ref.iterations:6d}  {ref.mission_time_s:10.0f}  {t_plan * 1e3:16.1f}  "
              f"{t_sample * 1e6:18.2f}")


if __name__ == "__main__":
    main()
