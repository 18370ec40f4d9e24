"""Benchmark: lockstep SITL speed against a bare UDP ping-pong, and real-time jitter.

    python benchmarks/bench_sitl.py            # pinned to one CPU, the default below
    python benchmarks/bench_sitl.py --no-pin   # let the scheduler place the processes

Prints, side by side in one run:
- ping-pong: round trips per second between two Python processes on loopback UDP, each
  waiting in select() like the sim and the autopilot do (the ceiling for any two-process
  lockstep, where every step is one round trip);
- lockstep: sim steps per second of auv-sim --lockstep with auv-autopilot flying the
  paper's line at 200 Hz, times real time, and the fraction of the ping-pong ceiling;
- real time: p50/p99/max deviation of the autopilot's control period from 5 ms (wall
  clock), auv-sim in real time.

Targets (issue 4): >= 50x real time, >= 0.5 of the ceiling, p99 jitter < 1 ms.
Lockstep is strictly sequential (the sim waits for the autopilot and vice versa), so on
this 2-CPU machine both processes run best on the same CPU: a wake-up then costs a
context switch instead of a cross-CPU interrupt and an idle exit.
"""

from __future__ import annotations

import argparse
import os
import re
import select
import socket
import statistics
import subprocess
import sys
import time

ROUNDS = 20000


def _pin(cpu: int | None) -> None:
    if cpu is not None:
        os.sched_setaffinity(0, {cpu})


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def ping_pong(cpu: int | None, rounds: int = ROUNDS, size: int = 80) -> float:
    """Round trips per second between this process and a forked echo process."""
    port = _free_port()
    pid = os.fork()
    if pid == 0:                                  # echo side
        _pin(cpu)
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.bind(("127.0.0.1", port))
        while True:
            select.select([s], [], [], 5.0)
            data, addr = s.recvfrom(2048)
            if data == b"quit":
                os._exit(0)
            s.sendto(data, addr)
    _pin(cpu)
    c = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    time.sleep(0.2)
    msg = b"x" * size
    for _ in range(200):                          # warm-up
        c.sendto(msg, ("127.0.0.1", port))
        select.select([c], [], [], 1.0)
        c.recvfrom(2048)
    t0 = time.perf_counter()
    for _ in range(rounds):
        c.sendto(msg, ("127.0.0.1", port))
        select.select([c], [], [], 1.0)
        c.recvfrom(2048)
    elapsed = time.perf_counter() - t0
    c.sendto(b"quit", ("127.0.0.1", port))
    os.waitpid(pid, 0)
    if cpu is not None:
        os.sched_setaffinity(0, set(range(os.cpu_count() or 1)))
    return rounds / elapsed


def _run_pair(sim_args: list[str], ap_args: list[str], timeout: float) -> tuple[str, str]:
    port = str(_free_port())
    sim = subprocess.Popen([sys.executable, "-m", "sim.cli", "--udp", port, *sim_args],
                           stderr=subprocess.PIPE, text=True)
    time.sleep(0.3)
    ap = subprocess.Popen([sys.executable, "-m", "autopilot.cli", "--connect",
                           f"127.0.0.1:{port}", *ap_args], stderr=subprocess.PIPE, text=True)
    try:
        _, sim_err = sim.communicate(timeout=timeout)
    finally:
        ap.terminate()
        _, ap_err = ap.communicate(timeout=10)
        if sim.poll() is None:
            sim.kill()
    return sim_err, ap_err


def lockstep(cpu: int | None, duration_s: float = 60.0) -> tuple[float, float]:
    """(steps per second, times real time) of a lockstep run of the paper's line."""
    pin = ["--cpu", str(cpu)] if cpu is not None else []
    sim_err, _ = _run_pair(["--lockstep", "--duration", str(duration_s), *pin],
                           ["--reference", "line", "--autostart", "--quiet", *pin], 120)
    m = re.search(r"lockstep (\d+) steps in ([\d.]+) s wall: (\d+) steps/s, ([\d.]+)x", sim_err)
    if not m:
        raise RuntimeError(f"no lockstep figure from auv-sim:\n{sim_err}")
    return float(m.group(3)), float(m.group(4))


def realtime_jitter(duration_s: float = 20.0) -> str:
    """The autopilot's control-period statistics with auv-sim in real time."""
    _, ap_err = _run_pair(["--duration", str(duration_s), "--quiet"],
                          ["--reference", "line", "--autostart", "--quiet", "--timing"],
                          duration_s + 30)
    m = re.search(r"timing: .*", ap_err)
    return m.group(0) if m else f"no timing line:\n{ap_err}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--no-pin", action="store_true", help="do not pin the processes")
    ap.add_argument("--cpu", type=int, default=0, help="CPU to pin both processes to")
    ap.add_argument("--repeats", type=int, default=5, help="runs per figure (median)")
    args = ap.parse_args()
    cpu = None if args.no_pin else args.cpu
    where = "unpinned" if cpu is None else f"both on CPU {cpu}"
    # Medians of a few runs: a VM's scheduling makes single runs vary by +-10 %.
    pp = statistics.median(ping_pong(cpu) for _ in range(args.repeats))
    runs = sorted(lockstep(cpu) for _ in range(args.repeats))
    steps, speed = runs[len(runs) // 2]
    print(f"placement                 {where}, median of {args.repeats} runs")
    print(f"UDP ping-pong ceiling     {pp:10.0f} round trips/s ({1e6 / pp:.1f} us)")
    print(f"lockstep SITL (200 Hz)    {steps:10.0f} steps/s     ({1e6 / steps:.1f} us/step)")
    print(f"  times real time         {speed:10.1f} x           [target >= 50]")
    print(f"  fraction of ceiling     {steps / pp:10.2f}             [target >= 0.5]")
    print(f"real time, 200 Hz         {realtime_jitter()}   [target p99 < 1 ms]")


if __name__ == "__main__":
    main()
