"""Benchmark: the sim's hub under 200 registered idle peers and a 1,000-datagram burst.

    python benchmarks/bench_hub.py                    # this tree's sim
    python benchmarks/bench_hub.py --sim-root DIR     # another tree's sim/ (e.g. the old one)
    python benchmarks/bench_hub.py --repeats 1 --no-lockstep

Real time (auv-sim at 200 Hz, no autopilot): a reader process joins as the vehicle (it
sends zero commands, so the hub never evicts it) and records when each state datagram
arrives; 200 sockets of this process register with one datagram each and then stay idle
(they are read only after the measurement, from their 4 MB buffers, to count what reached
them); then a 1,000-datagram burst, either from one peer or 5 from each of the 200.
A baseline run (the reader alone, no burst) shows the machine's own scheduling noise.
Printed per case:
- the sim's own step timing (``--timing``: lateness of each real-time step after its
  scheduled wall time, p50/p99/max, and the longest interval between steps); the
  acceptance figure is the p99 lateness, target < 5 ms (one step period);
- the reader's view: the longest gap between state arrivals and the p99 arrival lateness
  (relative to the earliest), which also works for a sim without ``--timing``;
- datagrams of the burst that left the sim (counted at the 201 receivers) against the
  bound the peer limit allows, 1,000 x max_peers, and the hub's own counters.
Then the same burst (from all 200) with auv-autopilot flying the paper's line in real time:
how often the autopilot's state failsafe (no state for 0.5 s of wall time) tripped.
Lockstep (auv-sim --lockstep with auv-autopilot flying the paper's line, 60 s of sim time):
times real time with no other peer and with 200 idle peers registered before the run.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
from autopilot.link import fastcodec, hil, ids  # noqa: E402
from autopilot.link.udp import set_buffers  # noqa: E402
from gcs_tools.processes import Child, free_udp_port, module_cmd, start  # noqa: E402

PEERS = 200
BURST = 1000
DEFAULT_MAX_PEERS = 32


def _socket() -> socket.socket:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    set_buffers(s)
    s.bind(("127.0.0.1", 0))
    s.setblocking(False)
    return s


def _drain(s: socket.socket) -> list[bytes]:
    out = []
    while True:
        try:
            out.append(s.recv(65535))
        except BlockingIOError:
            return out


def _join(s: socket.socket, dst, first: bytes = b"join", timeout: float = 20.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        s.sendto(first, dst)
        time.sleep(0.05)
        if _drain(s):
            return
    raise RuntimeError("the sim did not answer")


def _zero_command() -> bytes:
    return fastcodec.encode_hil(0, ids.VEHICLE_SYSID, ids.VEHICLE_COMPID, 0,
                                hil.encode_controls(0.0, 0.0), 0, hil.FLAG_LOCKSTEP)


def _pct(values: list[float], q: float) -> float:
    return values[min(len(values) - 1, int(q * len(values)))]


def reader(port: int, seconds: float) -> None:
    """Child mode: join as the vehicle, record state arrivals for ``seconds``, print JSON."""
    dst = ("127.0.0.1", port)
    s = _socket()
    _join(s, dst, _zero_command())
    arrivals: list[tuple[float, int]] = []
    burst = 0
    end = time.monotonic() + seconds
    next_cmd = 0.0
    while (now := time.monotonic()) < end:
        if now >= next_cmd:               # a vehicle that keeps commanding zero: pinned
            s.sendto(_zero_command(), dst)
            next_cmd = now + 0.05
        for d in _drain(s):
            state = fastcodec.decode_state(d, ids.SIM_SYSID)
            if state is not None:
                arrivals.append((time.monotonic(), state[0]))
            elif d.startswith(b"burst"):
                burst += 1
        time.sleep(0.0002)
    s.close()
    offset = min(a - t / 1000.0 for a, t in arrivals)
    late = sorted(a - t / 1000.0 - offset for a, t in arrivals)
    gaps = [b[0] - a[0] for a, b in zip(arrivals, arrivals[1:], strict=False)]
    print(json.dumps({"states": len(arrivals), "late_p99_ms": _pct(late, 0.99) * 1e3,
                      "late_max_ms": late[-1] * 1e3, "gap_max_ms": max(gaps) * 1e3,
                      "burst": burst}), flush=True)


def _sim(sim_root: str, port: int, *args: str, log_dir: Path, nice: int = 0) -> Child:
    """``auv-sim --udp PORT ARGS`` from ``sim_root``'s sim/ package, output in
    ``log_dir/sim.log`` (read after it stops: its timing and hub lines)."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([sim_root, ROOT]))
    return start("sim", module_cmd("sim.cli", "--udp", str(port), *args),
                 log_dir / "sim.log", env=env, cwd=Path(sim_root), nice=nice)


def _stop(child: Child | None) -> str:
    """Stop ``child`` (SIGTERM, then SIGKILL after 10 s) and return all it printed."""
    if child is None:
        return ""
    child.stop(timeout=10.0)
    return child.output()


def realtime_case(sim_root: str, senders: str, has_timing: bool, nice: int,
                  log_dir: Path) -> dict:
    """One real-time run with 200 idle peers and a burst from ``senders`` ('one' or 'all'),
    or ('none') the reader alone: the baseline of the machine's own scheduling noise."""
    port = free_udp_port()
    sim = _sim(sim_root, port, *(["--timing"] if has_timing else []), log_dir=log_dir,
               nice=nice)
    peers = [_socket() for _ in range(PEERS if senders != "none" else 1)]
    burster = _socket()
    rd = None
    try:
        dst = ("127.0.0.1", port)
        _join(peers[0], dst)
        rd = start("reader", [sys.executable, os.path.abspath(__file__), "--reader",
                              str(port), "4.0"], log_dir / "reader.log")
        time.sleep(1.0)
        for s in peers[1:]:
            s.sendto(b"join", dst)
        if senders == "one":
            burster.sendto(b"join", dst)
        time.sleep(0.8)
        for s in peers:                    # what the joins brought; count from here on
            _drain(s)
        _drain(burster)
        if senders == "one":
            for i in range(BURST):
                burster.sendto(b"burst %d" % i, dst)
        elif senders == "all":
            for k in range(BURST // PEERS):
                for i, s in enumerate(peers):
                    s.sendto(b"burst %d %d" % (i, k), dst)
        rd.proc.wait(timeout=30)
        lines = [ln for ln in rd.output().splitlines() if ln.startswith("{")]
        if rd.proc.returncode != 0 or not lines:
            raise RuntimeError(f"the reader failed ({rd.proc.returncode}):\n{rd.tail()}")
        view = json.loads(lines[-1])
        time.sleep(0.5)
        copies = view["burst"]
        for s in [*peers, burster]:
            copies += sum(1 for d in _drain(s) if d.startswith(b"burst"))
    finally:
        for s in [*peers, burster]:
            s.close()
        _stop(rd)
        err = _stop(sim)
    timing = re.search(r"timing: .*", err)
    hub = re.search(r"hub: .*", err)
    late = re.search(r"lateness p50 ([\d.]+) ms, p99 ([\d.]+) ms, max ([\d.]+) ms; "
                     r"interval p99 ([\d.]+) ms, max ([\d.]+) ms", err)
    return {"senders": senders, "view": view, "copies": copies,
            "timing": timing.group(0) if timing else "timing: (not reported by this sim)",
            "late_p99_ms": float(late.group(2)) if late else None,
            "hub": hub.group(0) if hub else "hub: (no counters in this sim)"}


def autopilot_case(sim_root: str, has_timing: bool, nice: int, log_dir: Path) -> dict:
    """Real time with auv-autopilot flying the paper's line: 200 idle peers, then 5 datagrams
    from each. Counts the autopilot's state failsafes (no state for 0.5 s wall)."""
    port = free_udp_port()
    sim = _sim(sim_root, port, *(["--timing"] if has_timing else []), log_dir=log_dir,
               nice=nice)
    peers = [_socket() for _ in range(PEERS)]
    ap = None
    try:
        dst = ("127.0.0.1", port)
        _join(peers[0], dst)
        ap = start("autopilot", module_cmd("autopilot.vehicle.cli", "--connect",
                                           f"127.0.0.1:{port}", "--reference", "line",
                                           "--autostart"),
                   log_dir / "autopilot.log", cwd=Path(ROOT))
        time.sleep(3.0)
        for s in peers[1:]:
            s.sendto(b"join", dst)
        time.sleep(0.5)
        for k in range(BURST // PEERS):
            for i, s in enumerate(peers):
                s.sendto(b"burst %d %d" % (i, k), dst)
        time.sleep(3.0)
    finally:
        ap_err = _stop(ap)
        for s in peers:
            s.close()
        err = _stop(sim)
    timing = re.search(r"timing: .*", err)
    return {"failsafes": len(re.findall(r"failsafe: no vehicle state", ap_err)),
            "timing": timing.group(0) if timing else "timing: (not reported by this sim)"}


def lockstep_speed(sim_root: str, idle_peers: int, log_dir: Path,
                   duration_s: float = 60.0) -> float:
    """Times real time of a lockstep run of the paper's line with ``idle_peers`` peers
    registered (one datagram each) before the autopilot starts."""
    port = free_udp_port()
    sim = _sim(sim_root, port, "--lockstep", "--duration", str(duration_s), log_dir=log_dir)
    peers = [_socket() for _ in range(idle_peers)]
    ap = None
    try:
        probe = _socket()
        _join(probe, ("127.0.0.1", port))
        probe.close()
        for s in peers:
            s.sendto(b"join", ("127.0.0.1", port))
        time.sleep(0.2)
        ap = start("autopilot", module_cmd("autopilot.vehicle.cli", "--connect",
                                           f"127.0.0.1:{port}", "--reference", "line",
                                           "--autostart", "--quiet"),
                   log_dir / "autopilot.log", cwd=Path(ROOT))
        sim.proc.wait(timeout=300)
    finally:
        _stop(ap)
        for s in peers:
            s.close()
        err = _stop(sim)
    m = re.search(r"([\d.]+)x real time", err)
    if not m:
        raise RuntimeError(f"no lockstep figure from auv-sim:\n{err}")
    return float(m.group(1))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sim-root", default=ROOT,
                    help="directory holding the sim/ package to run (default: this tree)")
    ap.add_argument("--repeats", type=int, default=3, help="runs per figure")
    ap.add_argument("--no-lockstep", action="store_true", help="skip the lockstep runs")
    ap.add_argument("--nice", type=int, default=0, metavar="N",
                    help="real-time runs: start the sim at this niceness (e.g. -10, as root) "
                         "to tell the hub's own cost from a shared machine's load")
    ap.add_argument("--reader", nargs=2, metavar=("PORT", "SECONDS"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.reader:
        reader(int(args.reader[0]), float(args.reader[1]))
        return
    root = os.path.abspath(args.sim_root)
    has_timing = "--timing" in subprocess.run(
        [sys.executable, "-m", "sim.cli", "--help"], cwd=root, capture_output=True, text=True,
        env=dict(os.environ, PYTHONPATH=os.pathsep.join([root, ROOT]))).stdout
    print(f"sim from {root}; {PEERS} idle peers, a {BURST}-datagram burst; "
          f"bound on burst copies out = {BURST} x max_peers ({DEFAULT_MAX_PEERS}) "
          f"= {BURST * DEFAULT_MAX_PEERS}")
    with tempfile.TemporaryDirectory(prefix="bench-hub-") as tmp:
        run(root, has_timing, args, Path(tmp))


def run(root: str, has_timing: bool, args: argparse.Namespace, log_dir: Path) -> None:
    """Every case, in turn; the processes' logs in ``log_dir`` (each run overwrites them)."""
    p99s = []
    for senders in ("none", "one", "all"):
        for _ in range(args.repeats):
            r = realtime_case(root, senders, has_timing, args.nice, log_dir)
            v = r["view"]
            who = {"none": "baseline: reader only, no burst",
                   "one": f"{PEERS} idle peers, burst from 1 sender",
                   "all": f"{PEERS} idle peers, burst from all {PEERS}"}[senders]
            print(f"real time, {who}: {r['timing']}")
            print(f"  reader: {v['states']} states, longest gap {v['gap_max_ms']:.1f} ms, "
                  f"arrival lateness p99 {v['late_p99_ms']:.1f} ms, max "
                  f"{v['late_max_ms']:.1f} ms; burst copies out {r['copies']} "
                  f"(bound {BURST * DEFAULT_MAX_PEERS})", flush=True)
            print(f"  {r['hub']}", flush=True)
            if r["late_p99_ms"] is not None and senders != "none":
                p99s.append(r["late_p99_ms"])
    if p99s:
        print(f"acceptance: worst p99 step lateness {max(p99s):.3f} ms [target < 5 ms]")
    for _ in range(args.repeats):
        r = autopilot_case(root, has_timing, args.nice, log_dir)
        print(f"real time with auv-autopilot, burst from all {PEERS}: autopilot state "
              f"failsafes {r['failsafes']}; sim {r['timing']}", flush=True)
    if not args.no_lockstep:
        for n in (0, PEERS):
            runs = sorted(lockstep_speed(root, n, log_dir) for _ in range(args.repeats))
            print(f"lockstep, {n:3} idle peers: {statistics.median(runs):5.1f}x real time "
                  f"(median; runs {', '.join(f'{x:.1f}' for x in runs)})", flush=True)


if __name__ == "__main__":
    main()
