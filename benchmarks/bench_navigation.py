"""Benchmark: the navigation filter's cost per 200 Hz control step.

The sensor records of a 300 s track (cruise at 1.3 m/s with a turn every 60 s) are made
first (:class:`sim.truth.SensorSuite`, the typical suite: fixes 0.5 m every 1 s, DVL 0.01 m/s
and AHRS 0.5 deg / 0.1 deg/s at every step, heading bias 1 deg); only the filter is timed:
``add_dvl``, ``add_ahrs``, ``add_fix`` and ``step`` per step (:class:`autopilot.navigation.
Navigator`, default parameters). Prints the mean over the run (median of repeats) for the
fixes on time and 0.5 s late (each late fix re-runs the epochs since its time of validity),
in process CPU time and in wall time (the two differ when other processes share the cores).
Target: <= 15 us per step on average.

The SITL's share (``--sitl``): per step, the sim's sensor messages of the same suite
(:class:`sim.sensor_link.SensorLink`: sampling, encoding) and the vehicle's navigation
(:func:`autopilot.link.fastcodec.decode_sensors` of the sensor datagram, as
``auv-autopilot`` does, then :class:`autopilot.vehicle.navigation_step.NavigationStep`:
decoding, checking, the filter), CPU time; then the lockstep speed of
auv-sim and auv-autopilot flying the paper's line on remus100-prestero-2001 for 60 s of
sim time, exact sensors and ``--navigation direct`` beside the typical suite and
``--navigation ekf``, interleaved, median of the repeats: steps per second of wall time and
the CPU time of both processes per step (``getrusage`` of the children, a 60 s run less a
10 s run so that their starts cancel; both processes sleep in select() for a datagram,
``--spin-us 0``, so the CPU time is their work, not their polling: less sensitive to other
load on the machine than the wall time).

    python benchmarks/bench_navigation.py
    python benchmarks/bench_navigation.py --sitl [--repeats 3]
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


TYPICAL = ["--position-sigma", "0.5", "--fix-period", "1", "--velocity-sigma", "0.01",
           "--heading-sigma", "0.5", "--heading-bias", "1", "--yaw-rate-sigma", "0.1"]
VEHICLE = "remus100-prestero-2001"


def sitl_parts(n: int = 20000) -> tuple[float, float]:
    """CPU seconds per step of the sim's sensor messages and of the vehicle's navigation
    (parse, decode, filter) on the typical suite and the benchmark's track."""
    from autopilot.link import fastcodec
    from autopilot.link.ids import SIM_SYSID
    from autopilot.navigation import NavParams
    from autopilot.vehicle.navigation_step import NavigationStep
    from sim.sensor_link import SensorLink

    p = SensorParams(position_sigma_m=0.5, position_fix_period_s=1.0, velocity_sigma_m_s=0.01,
                     heading_sigma_deg=0.5, heading_bias_deg=1.0, yaw_rate_sigma_deg_s=0.1,
                     seed=3)
    link = SensorLink(p, 0.0)
    track = _track(n)
    c0 = time.process_time()
    out = [link.frames(k, k * DT_S, x) for k, x in enumerate(track)]
    sim_s = (time.process_time() - c0) / n
    nav = NavigationStep(None, "ekf", NavParams())      # type: ignore[arg-type]
    nav._check = lambda navigator: None                 # no host: no failsafe texts
    decode, on_decoded = fastcodec.decode_sensors, nav.on_decoded
    c0 = time.process_time()
    for k, (meas, data) in enumerate(out):
        for compid, mtype, values in decode(data, SIM_SYSID) or ():
            on_decoded(compid, mtype, values)
        nav.on_state(k * DT_S, meas)
    veh_s = (time.process_time() - c0) / n
    assert nav.refused == 0 and nav.accepted > 2 * n
    return sim_s, veh_s


def lockstep(navigated: bool, duration_s: float = 60.0) -> tuple[float, float, int]:
    """(steps per wall second, CPU seconds of both processes, steps) of a lockstep run of
    the paper's line on :data:`VEHICLE`: exact sensors, ``direct``; or the typical suite
    and ``ekf``. The CPU time includes the processes' start (imports, planning)."""
    import os
    import re
    import resource
    import socket
    import subprocess
    import sys

    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    gains = os.path.join(root, "autopilot", "control", f"gains-{VEHICLE}.yaml")
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = str(s.getsockname()[1])
    sim_extra = TYPICAL if navigated else []
    ap_extra = ["--navigation", "ekf" if navigated else "direct"]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    sim = subprocess.Popen([sys.executable, "-m", "sim.cli", "--udp", port, "--lockstep",
                            "--duration", str(duration_s), "--vehicle", VEHICLE,
                            "--initial-speed", "1.5", "--spin-us", "0", *sim_extra],
                           stderr=subprocess.PIPE, text=True)
    time.sleep(0.3)
    ap = subprocess.Popen([sys.executable, "-m", "autopilot.vehicle.cli", "--connect",
                           f"127.0.0.1:{port}", "--reference", "line", "--autostart",
                           "--quiet", "--vehicle", VEHICLE, "--gains", gains, "--spin-us", "0",
                           *ap_extra],
                          stderr=subprocess.PIPE, text=True)
    try:
        _, sim_err = sim.communicate(timeout=600)
    finally:
        ap.terminate()
        ap.communicate(timeout=10)
        if sim.poll() is None:
            sim.kill()
            sim.wait()
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    m = re.search(r"lockstep (\d+) steps in ([\d.]+) s wall: (\d+) steps/s", sim_err)
    if not m:
        raise RuntimeError(f"no lockstep figure from auv-sim:\n{sim_err}")
    cpu = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
    return float(m.group(3)), cpu, int(m.group(1))


def main() -> None:
    import argparse
    import os

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sitl", action="store_true", help="also the SITL's share and speed")
    ap.add_argument("--repeats", type=int, default=3, help="lockstep runs of each (default 3)")
    args = ap.parse_args()
    print("navigation filter, mean cost per 200 Hz step (median of 5 runs of 300 s) "
          "[target <= 15 us]")
    for latency in (0.0, 0.5):
        cpu, wall = bench(latency)
        print(f"  fixes {latency:.1f} s late: {cpu * 1e6:6.2f} us CPU, {wall * 1e6:6.2f} us wall")
    if not args.sitl:
        return
    sim_s, veh_s = sitl_parts()
    print("SITL, CPU per step with the typical suite: sim sensor messages "
          f"{sim_s * 1e6:.1f} us, vehicle navigation (parse, decode, filter) {veh_s * 1e6:.1f} us")
    # speed: the 60 s runs (the sim's own count, from the first synced step); CPU per
    # step: the 60 s run less a 10 s run (their starts cancel), over the extra steps
    runs: dict[bool, list[tuple[float, float]]] = {False: [], True: []}
    for _ in range(args.repeats):
        for navigated in (False, True):
            speed, cpu_long, n_long = lockstep(navigated, 60.0)
            _, cpu_short, n_short = lockstep(navigated, 10.0)
            runs[navigated].append((speed, (cpu_long - cpu_short) / (n_long - n_short)))
    print(f"lockstep, paper's line on {VEHICLE}, 60 s of sim time, median of {args.repeats} "
          f"(load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs):")
    for navigated, label in ((False, "exact sensors, direct"), (True, "typical suite, ekf")):
        speed = statistics.median(r[0] for r in runs[navigated])
        cpu = statistics.median(r[1] for r in runs[navigated])
        print(f"  {label:22s} {speed:7.0f} steps/s = {speed * DT_S:5.1f}x real time; "
              f"{cpu * 1e6:6.1f} us CPU per step (both processes, 60 s run less 10 s run)")


if __name__ == "__main__":
    main()
