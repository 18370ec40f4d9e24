"""Benchmark: planning a 100-waypoint mission, and sampling its reference; the worst cases at
the bounds of planning.

Prints the median over repeats of the planning time (geometry, speed profile, minimum-jerk
spline, limit checks and re-timing passes) and the median time of one
``MissionReference.sample(t)`` call (the per-control-step cost). Targets:
< 50 ms per plan, < 5 us per sample.

Then the worst cases at the bounds of :mod:`autopilot.guidance.bounds`: the
longest go-to in the area at the lowest cruise speed, a plan at the knot limit, the most
navigation items, a refusal at the re-timing work limit, and refusals of inputs beyond the
bounds; for each the planning time (best of repeats) and the peak memory (tracemalloc, a
separate run: tracing slows the planner down).

    python benchmarks/bench_guidance.py [--bounds-only]
"""

from __future__ import annotations

import math
import random
import statistics
import sys
import time
import tracemalloc

import numpy as np

from autopilot.guidance import (
    GuidanceError,
    GuidanceLimits,
    StartState,
    bounds,
    plan_goto,
    plan_mission,
)
from autopilot.mission import Loiter, Mission, Waypoint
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


def _run(plan):
    """(reference or None, words of the refusal or '')."""
    try:
        return plan(), ""
    except GuidanceError as exc:
        return None, str(exc)


def bench_bound(plan, repeats: int = 3):
    """Best wall and CPU planning times (s) over ``repeats`` (CPU time does not count the
    waits of a loaded machine), peak traced memory (MB), result, refusal."""
    wall, cpu = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        ref, why = _run(plan)
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    tracemalloc.start()
    _run(plan)
    peak = tracemalloc.get_traced_memory()[1] / 1e6
    tracemalloc.stop()
    return min(wall), min(cpu), peak, ref, why


def bound_cases(limits: GuidanceLimits):
    """(name, plan) of the worst cases at the bounds."""
    R = bounds.MAX_RANGE_M
    slow = limits.replace(cruise_speed_m_s=0.5)
    edge = StartState(0.0, -R, math.pi / 2, 0.5)
    far = StartState(0.0, -bounds.MAX_START_RANGE_M, math.pi / 2, 1.5)
    # turns of the tightest circle (2 m: 16 knots a turn, the angle spacing) just within
    # the knot limit
    turns = (bounds.MAX_PLAN_KNOTS - 500) * limits.knot_angle_rad / (2 * math.pi)
    knots = Mission((Loiter(30.0, 0.0, 2.0, turns=turns), Waypoint(0.0, 0.0)))
    small = Mission(tuple(Waypoint(20.0 * (k % 25), 20.0 * (k // 25) + 5.0 * (k % 2))
                          for k in range(bounds.MAX_PLAN_NAV_ITEMS)))
    # the most loiters (each entry tries 48 Dubins paths), the rest waypoints
    every = bounds.MAX_PLAN_NAV_ITEMS // bounds.MAX_PLAN_LOITERS
    def serpentine(k: int) -> tuple[float, float]:
        col = k % 25 if (k // 25) % 2 == 0 else 24 - k % 25
        return 40.0 * (k // 25), 40.0 * col

    mixed = Mission(tuple(
        Loiter(*serpentine(k), 10.0 + (k % 7), k % 3 == 0, turns=0.25)
        if k % every == 0 else Waypoint(*serpentine(k))
        for k in range(bounds.MAX_PLAN_NAV_ITEMS)))
    # a survey near the knot limit with a jerk limit half its free jerk: re-timing passes
    lanes = lawnmower(200, 500.0, 20.0)
    free = plan_mission(lanes, StartState(0, 0, 0), limits)
    jerk = float(np.linalg.norm(free.spline.evaluate_segments(np.linspace(0, 1, 41), 3),
                                axis=2).max())
    retime = limits.replace(jerk_max_m_s3=0.5 * jerk, max_iterations=20)
    return [
        ("go-to 20 km across the area at 0.5 m/s",
         lambda: plan_goto((0.0, R), edge, slow)),
        ("go-to 30 km from the start limit, 1.5 m/s",
         lambda: plan_goto((0.0, R), far, limits)),
        (f"loiter at the knot limit ({turns:.0f} turns, 2 m)",
         lambda: plan_mission(knots, StartState(0, 0, 0), limits)),
        (f"{bounds.MAX_PLAN_NAV_ITEMS} waypoints, 20 m grid",
         lambda: plan_mission(small, StartState(0, 0, 0), limits)),
        (f"{bounds.MAX_PLAN_LOITERS} loiters + {len(mixed.items) - bounds.MAX_PLAN_LOITERS} "
         "waypoints, 40 m grid", lambda: plan_mission(mixed, StartState(0, 0, 0), limits)),
        ("200-lane survey, jerk limit 0.5 x free",
         lambda: plan_mission(lanes, StartState(0, 0, 0), retime)),
        ("go-to 1000 km", lambda: plan_goto((1e6, 0.0), StartState(0, 0, 0), limits)),
        ("go-to 1e15 m", lambda: plan_goto((1e15, 0.0), StartState(0, 0, 0), limits)),
        ("loiter 1e6 turns", lambda: plan_mission(
            Mission((Loiter(0.0, 0.0, 20.0, turns=1e6),)), StartState(0, 0, 0), limits)),
    ]


def bench_bounds(limits: GuidanceLimits) -> None:
    print(f"\nbounds: range {bounds.MAX_RANGE_M / 1e3:g} km, start within "
          f"{bounds.MAX_START_RANGE_M / 1e3:g} km, <= {bounds.MAX_PLAN_NAV_ITEMS} navigation "
          f"items, <= {bounds.MAX_PLAN_DURATION_S / 3600:g} h, <= {bounds.MAX_PLAN_KNOTS} knots "
          f"a pass, <= {bounds.MAX_PLAN_KNOT_WORK} knots of work")
    print(f"{'case':46s} {'knots':>6s} {'passes':>6s} {'plan (h)':>8s} {'wall (s)':>8s} "
          f"{'CPU (s)':>7s} {'peak (MB)':>9s}  result")
    for name, plan in bound_cases(limits):
        t, c, peak, ref, why = bench_bound(plan)
        if ref is not None:
            cols = (f"{ref.spline.n_segments + 1:6d} {ref.iterations:6d} "
                    f"{ref.mission_time_s / 3600:8.2f}")
            result = "planned"
        else:
            cols = f"{'-':>6s} {'-':>6s} {'-':>8s}"
            result = "refused: " + why[:70]
        print(f"{name:46s} {cols} {t:8.3f} {c:7.3f} {peak:9.1f}  {result}")


def main() -> None:
    limits = GuidanceLimits.for_vehicle(load_vehicle("remus100-paper"))
    if "--bounds-only" not in sys.argv:
        print("mission       waypoints  segments  passes  length (s)  plan median (ms)  "
              "sample median (us)   [targets: < 50 ms, < 5 us]")
        for mission in (random_mission(), lawnmower()):
            t_plan, ref = bench_plan(mission, limits)
            t_sample = bench_sample(ref)
            print(f"{mission.name:12s}  {len(mission.items):9d}  {ref.spline.n_segments:8d}  "
                  f"{ref.iterations:6d}  {ref.mission_time_s:10.0f}  {t_plan * 1e3:16.1f}  "
                  f"{t_sample * 1e6:18.2f}")
    else:
        plan_goto((100.0, 0.0), StartState(0, 0, 0), limits)     # warm-up (scipy.linalg)
    bench_bounds(limits)


if __name__ == "__main__":
    main()
