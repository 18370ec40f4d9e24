"""Benchmark: the vehicle's 200 Hz loop while a large plan is made beside it.

The core (:class:`autopilot.vehicle.core.AutopilotCore`, mission service attached) gets
one state every 5 ms of wall time, as from a real-time sim, flying LOITER; meanwhile
MISSION_START of a large mission is planned beside it. Printed per case: the plan's wall
time, and over the states that arrived while it ran, the p50 / p99 / max of

- *late*: how long after its due time a state was taken (the loop waiting for the
  interpreter, held by another thread),
- *step*: the time ``on_state`` + ``tick`` took.

Cases: the :class:`~autopilot.vehicle.planning.ProcessPlanner` the shell uses, the
:class:`~autopilot.vehicle.planning.ThreadPlanner` (a thread sharing the interpreter, at
Python's 5 ms switch interval and at 0.5 ms), and no plan at all.

    python benchmarks/bench_plan_loop.py [--waypoints 500] [--repeat 3]

500 waypoints is the vehicle's largest mission (``max_mission_items``).
"""

from __future__ import annotations

import argparse
import math
import random
import sys
import time

from autopilot.geo import DEFAULT_ORIGIN_DEG
from autopilot.mission import GeoOrigin, Mission, Waypoint, mission_to_items
from autopilot.model import load_vehicle
from autopilot.vehicle.core import AutopilotCore
from autopilot.vehicle.mission_service import MissionService
from autopilot.vehicle.modes import Mode
from autopilot.vehicle.planning import PlanJob, ProcessPlanner, ThreadPlanner
from autopilot.vehicle.settings import AutopilotSettings

DT = 0.005


def lawnmower(n: int, seed: int = 1) -> Mission:
    """``n`` waypoints within 4 km of the origin, 20-120 m apart, random turns."""
    rng = random.Random(seed)
    pts, p = [], (0.0, 0.0)
    for _ in range(n):
        d, a = rng.uniform(20.0, 120.0), rng.uniform(-math.pi, math.pi)
        q = (p[0] + d * math.cos(a), p[1] + d * math.sin(a))
        if math.hypot(*q) > 4000:
            q = (p[0] - d * math.cos(a), p[1] - d * math.sin(a))
        p = q
        pts.append(Waypoint(*p))
    return Mission(tuple(pts))


def pct(values: list[float], q: float) -> float:
    s = sorted(values)
    return s[min(len(s) - 1, int(q * len(s)))]


def run(mission: Mission, planner_cls, switch_s: float, plan: bool,
        repeat: int) -> str:
    v = load_vehicle("remus100-paper")
    missions = MissionService.default(v)
    planner = planner_cls()
    core = AutopilotCore(AutopilotSettings(guidance=missions.limits), v, lambda m: None,
                         missions=missions, send_hil=lambda *a: None, planner=planner)
    missions.restore(tuple(mission_to_items(mission, GeoOrigin(*DEFAULT_ORIGIN_DEG))))
    # Warm up: the worker's imports and first plan are not what is measured.
    warm = PlanJob(missions.plan_job("auto", 0.0, (0.0, 0.0, 0.0, 1.0, 0.0, 0.0)),
                   lambda outcome: None)
    planner.submit(warm)
    planner.wait_idle(120.0)
    planner.poll()
    sys.setswitchinterval(switch_s)
    late, steps = [], []
    t0 = time.perf_counter()
    k = 0
    x = (0.0, 0.0, 0.0, 1.0, 0.0, 0.0)

    def state() -> None:
        nonlocal k
        due = t0 + k * DT
        while (now := time.perf_counter()) < due:
            if due - now > 0.001:
                time.sleep(0.0005)
        begin = time.perf_counter()
        core.on_state(k * 5, x[0], x[1], x[3], 0.0, 0.0, 0.0, begin)
        core.tick(begin)
        end = time.perf_counter()
        if plan_running:
            late.append(begin - due)
            steps.append(end - begin)
        k += 1

    plan_running = False
    for _ in range(40):
        state()
    core.arm(True)
    core.set_mode(Mode.LOITER)
    for _ in range(40):
        state()
    plan_s = []
    for _ in range(repeat):
        if plan:
            core.start_mission(0 if core.mode is Mode.AUTO else None)
            plan_running = True
            start = time.perf_counter()
            before = core.flight
            while core.flight is before:
                state()
                if time.perf_counter() - start > 60:
                    return "plan not ready after 60 s"
            plan_s.append(time.perf_counter() - start)
            plan_running = False
            for _ in range(20):
                state()
        else:
            plan_running = True
            for _ in range(200):
                state()
    planner.close()
    sys.setswitchinterval(0.005)
    ms = 1e3
    plan_txt = f"{max(plan_s):6.3f}" if plan_s else "  none"
    return (f"plan (max) {plan_txt} s, {len(steps):5d} states: late p50 {pct(late, .5) * ms:.3f} "
            f"p99 {pct(late, .99) * ms:.3f} max {max(late) * ms:.3f} ms; step p50 "
            f"{pct(steps, .5) * ms:.3f} p99 {pct(steps, .99) * ms:.3f} max "
            f"{max(steps) * ms:.3f} ms")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--waypoints", type=int, default=500)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    mission = lawnmower(args.waypoints)
    print(f"{args.waypoints}-waypoint mission planned {args.repeat} times, states every "
          f"{DT * 1e3:g} ms of wall time")
    for label, cls, switch_s, plan in (
            ("process                 ", ProcessPlanner, 0.005, True),
            ("thread, switch 5 ms     ", ThreadPlanner, 0.005, True),
            ("thread, switch 0.5 ms   ", ThreadPlanner, 0.0005, True),
            ("no plan                 ", ProcessPlanner, 0.005, False)):
        print(f"{label}: {run(mission, cls, switch_s, plan, args.repeat)}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
