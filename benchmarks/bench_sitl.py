"""Benchmark: lockstep SITL speed against a bare UDP ping-pong, and real-time jitter.

    python benchmarks/bench_sitl.py              # all placements, median of 5 runs each
    python benchmarks/bench_sitl.py --repeats 1  # quicker, noisier
    python benchmarks/bench_sitl.py --signing    # also the lockstep signed
    python benchmarks/bench_sitl.py --vehicles remus100-paper,remus100-prestero-2001
                                                 # the truth model beside the paper's

Prints, side by side in one run, for each placement of the two processes (both on one
CPU; one CPU each; left to the scheduler) and the way they wait for a datagram there
(sleep in select(), or poll first with the ``wait_readable`` the sim and autopilot use):
- ping-pong: round trips per second of a bare 80-byte UDP ping-pong between two Python
  processes (the ceiling for any two-process lockstep, where every step is a round trip);
- codec ping-pong: the same, but each side decodes what it receives and encodes its answer
  as the lockstep does (LOCAL_POSITION_NED + ATTITUDE one way, HIL_ACTUATOR_CONTROLS the
  other, with the fast codec), with no physics and no law: what a Python MAVLink
  lockstep could reach if everything else were free;
- lockstep: sim steps per second of auv-sim --lockstep with auv-autopilot flying the
  paper's line at 200 Hz, times real time, and the fraction of the ceiling.
The ceiling is the fastest bare ping-pong of any placement; the summary compares the
fastest lockstep with it. Then real time: p50/p99/max deviation of the autopilot's control
period from 5 ms (wall clock) with auv-sim in real time.

With ``--signing`` every lockstep run is followed by the same run with both processes
given one signing key (MAVLink 2 signing, docs/signing.md), so the two share the
machine's load as far as possible; the table adds the signed speed and its ratio to the
unsigned one of the same placement (medians of the runs), and the median over the pairs
of each signed run's speed over that of the unsigned run just before it ("pairs").

With ``--vehicles`` each placement runs the lockstep once per vehicle, interleaved: the
same name for the sim's plant and the autopilot's nominal model (a truth model of
``sim/vehicles`` with its gains file ``autopilot/control/gains-NAME.yaml`` where one is
shipped), one row per placement and vehicle.

Targets: >= 50x real time, >= 0.5 of the ceiling, p99 jitter < 1 ms; >= 50x real time on
remus100-prestero-2001 (rudder and propeller) too; signed lockstep >= 0.8 of unsigned.
"""

from __future__ import annotations

import argparse
import os
import re
import socket
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
from autopilot.link import fastcodec, hil  # noqa: E402
from autopilot.link.udp import wait_readable  # noqa: E402
from gcs_tools.processes import free_udp_port, module_cmd, start, wait_port_bound  # noqa: E402
from gcs_tools.signing.keys import new_key, write_key  # noqa: E402

ROUNDS = 30000
SPIN_S = 200e-6          # the sim's and autopilot's default --spin-us

# (label, sim CPU, autopilot CPU, poll first?)
PLACEMENTS = [
    ("one CPU, sleep", 0, 0, False),
    ("one CPU each, poll", 0, 1, True),
    ("scheduler, poll", None, None, True),
]


def _pin(cpu: int | None) -> None:
    if cpu is not None:
        os.sched_setaffinity(0, {cpu})


def ping_pong(cpu_a: int | None, cpu_b: int | None, spin_s: float, codec: bool,
              rounds: int = ROUNDS) -> float:
    """Round trips per second between this process and a forked echo process.

    ``codec``: the echo side decodes a HIL_ACTUATOR_CONTROLS and answers with an encoded
    state datagram; this side decodes the state and encodes the next command."""
    port = free_udp_port()
    pid = os.fork()
    if pid == 0:                                  # the sim's side
        try:
            _pin(cpu_b)
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            s.bind(("127.0.0.1", port))
            s.setblocking(False)
            k = 0
            while True:
                if not wait_readable(s, 5.0, spin_s):
                    break
                data, addr = s.recvfrom(2048)
                if data == b"quit":
                    break
                if codec:
                    fastcodec.decode_hil(data)
                    data = fastcodec.encode_state(k & 255, 250, 191, 5 * k, 1.0, 2.0, 0.0,
                                                  0.5, 0.1, 0.2, 0.01)
                    k += 1
                s.sendto(data, addr)
        finally:
            os._exit(0)
    _pin(cpu_a)
    c = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    c.setblocking(False)
    dst = ("127.0.0.1", port)
    controls = hil.encode_controls(10.0, 1.0)
    msg = (fastcodec.encode_hil(0, 1, 1, 0, controls, 0, hil.FLAG_LOCKSTEP) if codec
           else b"x" * 80)
    time.sleep(0.2)

    def round_trip(k: int) -> bytes:
        c.sendto(msg, dst)
        if not wait_readable(c, 2.0, spin_s):
            raise RuntimeError("ping-pong: no answer")
        data, _ = c.recvfrom(2048)
        if codec:
            state = fastcodec.decode_state(data, 250)
            return fastcodec.encode_hil(k & 255, 1, 1, state[0] * 1000, controls, 0,
                                        hil.FLAG_LOCKSTEP)
        return msg

    for k in range(300):                          # warm-up
        msg = round_trip(k)
    t0 = time.perf_counter()
    for k in range(rounds):
        msg = round_trip(k)
    elapsed = time.perf_counter() - t0
    c.sendto(b"quit", dst)
    os.waitpid(pid, 0)
    c.close()
    os.sched_setaffinity(0, set(range(os.cpu_count() or 1)))
    return rounds / elapsed


def _run_pair(sim_args: list[str], ap_args: list[str], timeout: float) -> tuple[str, str]:
    """Run auv-sim (until it exits: its ``--duration``) and auv-autopilot joined to it;
    their outputs (stdout and stderr) once both have stopped."""
    port = free_udp_port()
    with tempfile.TemporaryDirectory(prefix="bench_sitl_") as logs:
        sim = start("sim", module_cmd("sim.cli", "--udp", str(port), *sim_args),
                    Path(logs) / "sim.log")
        ap = None
        try:
            wait_port_bound(port, sim)
            ap = start("autopilot", module_cmd("autopilot.vehicle.cli", "--connect",
                                               f"127.0.0.1:{port}", *ap_args),
                       Path(logs) / "autopilot.log")
            sim.proc.wait(timeout)
        finally:
            if ap is not None:
                ap.stop()
            sim.stop()
        return sim.output(), "" if ap is None else ap.output()


def _vehicle_args(vehicle: str) -> tuple[list[str], list[str]]:
    """(sim, autopilot) arguments that fly ``vehicle``: its plant, its nominal model and,
    where shipped, its gains."""
    gains = os.path.join(ROOT, "autopilot", "control", f"gains-{vehicle}.yaml")
    ap = ["--vehicle", vehicle] + (["--gains", gains] if os.path.exists(gains) else [])
    return ["--vehicle", vehicle], ap


def lockstep(cpu_sim: int | None, cpu_ap: int | None, poll: bool,
             duration_s: float = 60.0, key_file: str | None = None,
             vehicle: str = "remus100-paper") -> tuple[float, float]:
    """(steps per second, times real time) of a lockstep run of the paper's line on
    ``vehicle`` (signed with ``key_file`` if given)."""
    spin = ["--spin-us", str(SPIN_S * 1e6 if poll else 0.0)]
    pin_sim = ["--cpu", str(cpu_sim)] if cpu_sim is not None else []
    pin_ap = ["--cpu", str(cpu_ap)] if cpu_ap is not None else []
    key = ["--signing-key", key_file] if key_file is not None else []
    sim_v, ap_v = _vehicle_args(vehicle)
    sim_err, _ = _run_pair(["--lockstep", "--duration", str(duration_s), *spin, *pin_sim,
                            *key, *sim_v],
                           ["--reference", "line", "--autostart", "--quiet", *spin, *pin_ap,
                            *key, *ap_v], 120)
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
    ap.add_argument("--repeats", type=int, default=5, help="runs per figure (median)")
    ap.add_argument("--signing", action="store_true",
                    help="also run every lockstep case signed, side by side")
    ap.add_argument("--vehicles", default="remus100-paper", metavar="A,B",
                    help="vehicles flown in lockstep, side by side (default remus100-paper)")
    ap.add_argument("--duration", type=float, default=60.0, metavar="S",
                    help="sim seconds of each lockstep run (default 60: about 1 s of wall "
                         "time; longer runs vary less)")
    ap.add_argument("--no-realtime", action="store_true", help="skip the real-time jitter run")
    args = ap.parse_args()
    vehicles = [v for v in args.vehicles.split(",") if v]
    if (os.cpu_count() or 1) < 2:
        sys.exit("bench_sitl: needs at least 2 CPUs for the placements")
    key_dir = tempfile.TemporaryDirectory() if args.signing else None
    key_file = (str(write_key(os.path.join(key_dir.name, "bench.key"), new_key()))
                if key_dir is not None else None)
    # Medians of a few runs: a VM's scheduling makes single runs vary by +-10 %.
    rows = []
    for label, cpu_sim, cpu_ap, poll in PLACEMENTS:
        spin = SPIN_S if poll else 0.0
        bare = statistics.median(ping_pong(cpu_ap, cpu_sim, spin, False)
                                 for _ in range(args.repeats))
        codec = statistics.median(ping_pong(cpu_ap, cpu_sim, spin, True)
                                  for _ in range(args.repeats))
        runs: dict[str, list] = {v: [] for v in vehicles}
        signed_runs: dict[str, list] = {v: [] for v in vehicles}
        for _ in range(args.repeats):          # interleaved: all see the same load
            for v in vehicles:
                runs[v].append(lockstep(cpu_sim, cpu_ap, poll, args.duration, vehicle=v))
                if key_file is not None:
                    signed_runs[v].append(lockstep(cpu_sim, cpu_ap, poll, args.duration,
                                                   key_file=key_file, vehicle=v))
        for v in vehicles:
            steps, speed = sorted(runs[v])[len(runs[v]) // 2]
            signed = (sorted(signed_runs[v])[len(signed_runs[v]) // 2] if signed_runs[v]
                      else None)
            # each signed run over the unsigned run just before it: the load of a shared
            # machine drifts, and a pair shares it best
            pair = (statistics.median(s[0] / u[0] for u, s in zip(runs[v], signed_runs[v],
                                                                  strict=True))
                    if signed_runs[v] else None)
            rows.append((label, v, bare, codec, steps, speed, signed, pair))
        print(f"  measured: {label}", file=sys.stderr, flush=True)
    if key_dir is not None:
        key_dir.cleanup()
    ceiling = max(r[2] for r in rows)
    print(f"median of {args.repeats} runs each; round trips or steps per second "
          f"(us per round trip or step)")
    vw = max(len(v) for v in vehicles)
    print(f"{'placement, wait':22} {'vehicle':{vw}} {'ping-pong':>16} {'codec ping-pong':>22} "
          f"{'lockstep SITL':>16} {'x real':>7} {'/ own':>6} {'/ ceiling':>9}"
          + (f" {'signed':>16} {'x real':>7} {'/ unsigned':>10} {'pairs':>6}"
             if args.signing else ""))
    for label, v, bare, codec, steps, speed, signed, pair in rows:
        line = (f"{label:22} {v:{vw}} {bare:8.0f} ({1e6 / bare:4.1f}) {codec:8.0f} "
                f"({1e6 / codec:4.1f}) {codec / bare:5.2f} {steps:8.0f} ({1e6 / steps:5.1f}) "
                f"{speed:6.1f}x {steps / bare:6.2f} {steps / ceiling:9.2f}")
        if signed is not None:
            line += (f" {signed[0]:8.0f} ({1e6 / signed[0]:5.1f}) {signed[1]:6.1f}x "
                     f"{signed[0] / steps:10.2f} {pair:6.2f}")
        print(line)
    print(f"ceiling (fastest bare ping-pong)  {ceiling:8.0f} round trips/s")
    for v in vehicles:
        mine = [r for r in rows if r[1] == v]
        best = max(mine, key=lambda r: r[4])
        print(f"{v}: fastest lockstep ({best[0]})  {best[4]:8.0f} steps/s = "
              f"{best[5]:.1f}x real time   [target >= 50]")
        print(f"  fraction of the ceiling         {best[4] / ceiling:8.2f}   [target >= 0.5]")
        if args.signing:
            fastest = max(mine, key=lambda r: r[6][0])
            print(f"  fastest signed lockstep ({fastest[0]})  {fastest[6][0]:8.0f} steps/s = "
                  f"{fastest[6][1]:.1f}x real time; / fastest unsigned "
                  f"{fastest[6][0] / best[4]:.2f}   [target >= 0.8]")
            print("  signed / unsigned, median of the pairs: "
                  + ", ".join(f"{r[0]} {r[7]:.2f}" for r in mine))
    print(f"  codec-only floor / ceiling      {max(r[3] for r in rows) / ceiling:8.2f}"
          f"   (no physics, no law)")
    if not args.no_realtime:
        print(f"real time, 200 Hz   {realtime_jitter()}   [target p99 < 1 ms]")


if __name__ == "__main__":
    main()
