"""Ground stations against each sim clock: MAVProxy's mission upload, `auv-gcs live`'s rates.

1. MAVProxy (if installed), started as the README says, loads ``missions/square.waypoints``
   (``wp load``) against ``auv-sim`` in each clock: ``--speedup 4``, free-running
   ``--lockstep`` and paced ``--lockstep --speedup N``. Printed: the time from the command
   to MAVProxy's "MISSION_ACK ... ACCEPTED", or that none came within ``--timeout``.
2. ``auv-gcs live`` against ``--speedup 4`` and ``--lockstep``: a Foxglove WebSocket client
   subscribes to every channel for ``--seconds``. Printed: channels, messages a second on
   a few streams, and sim seconds per wall second seen in the vehicle's pose stamps.

Examples::

    python benchmarks/bench_ground_stations.py
    python benchmarks/bench_ground_stations.py --paces 10 40 --seconds 6
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import queue
import re
import shutil
import struct
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from gcs_tools.processes import free_udp_port, started  # noqa: E402

WAYPOINTS = ROOT / "missions" / "square.waypoints"


def _started(*specs: tuple[str, list[str]], logdir: Path):
    """The project's launcher; the children import this tree's packages (cwd)."""
    return started(*specs, log_dir=logdir, cwd=ROOT)


def mavproxy_upload(clock: list[str], timeout_s: float, logdir: Path) -> float | None:
    """Seconds from `wp load` to MAVProxy's accepted MISSION_ACK; None if none came."""
    mavproxy = shutil.which("mavproxy.py")
    port = free_udp_port()
    with _started(("sim.cli", ["--udp", str(port), *clock, "--quiet"]),
                  ("autopilot.vehicle.cli", ["--connect", f"127.0.0.1:{port}", "--quiet"]),
                  logdir=logdir):
        # Not the launcher's start(): this MAVProxy is driven through its console, so it
        # needs a stdin pipe (and its stdout read live, line by line), not a log file.
        p = subprocess.Popen([sys.executable, mavproxy, f"--master=udpout:127.0.0.1:{port}",
                              "--nowait", "--default-modules=wp,mode,arm,cmdlong,link"],
                             stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                             stderr=subprocess.STDOUT, text=True, cwd=logdir,
                             env=dict(os.environ, PYTHONUNBUFFERED="1"))
        lines: queue.Queue[str] = queue.Queue()
        threading.Thread(target=lambda: [lines.put(x) for x in p.stdout], daemon=True).start()

        def expect(text: str, until: float) -> bool:
            while time.monotonic() < until:
                try:
                    if text in lines.get(timeout=0.1):
                        return True
                except queue.Empty:
                    pass
            return False

        try:
            if not expect("online system 1", time.monotonic() + 30):
                return None
            t0 = time.monotonic()
            p.stdin.write(f"wp load {WAYPOINTS}\n")
            p.stdin.flush()
            ok = expect("MISSION_ACK: TYPE_MISSION: ACCEPTED", t0 + timeout_s)
            return time.monotonic() - t0 if ok else None
        finally:
            p.kill()
            p.wait()


async def _client(ws_port: int, seconds: float) -> dict:
    import websockets

    counts: dict[str, int] = {}
    pose_stamps: list[tuple[float, int]] = []
    async with websockets.connect(f"ws://127.0.0.1:{ws_port}",
                                  subprotocols=["foxglove.websocket.v1"]) as ws:
        channels: dict[int, str] = {}
        end = time.monotonic() + seconds + 1.0
        started_at = None
        while time.monotonic() < end:
            try:
                msg = await asyncio.wait_for(ws.recv(), 0.5)
            except TimeoutError:
                continue
            if isinstance(msg, str):
                j = json.loads(msg)
                if j.get("op") == "advertise":
                    new = {c["id"]: c["topic"] for c in j["channels"]}
                    channels.update(new)
                    await ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                        {"id": cid, "channelId": cid} for cid in new]}))
                continue
            if started_at is None:
                started_at = time.monotonic()
                end = started_at + seconds
            _, sub, t_ns = struct.unpack_from("<BIQ", msg)
            topic = channels.get(sub, "?")
            counts[topic] = counts.get(topic, 0) + 1
            if topic == "/vehicle/pose":
                pose_stamps.append((time.monotonic(), t_ns))
    return {"channels": len(channels), "counts": counts, "seconds": seconds,
            "pose_stamps": pose_stamps}


def live_rates(clock: list[str], seconds: float, logdir: Path) -> dict:
    port = free_udp_port()
    with _started(("sim.cli", ["--udp", str(port), *clock, "--quiet"]),
                  ("autopilot.vehicle.cli", ["--connect", f"127.0.0.1:{port}", "--reference",
                                             "line", "--autostart", "--quiet"]),
                  ("gcs_tools.cli", ["live", "--udp", f"127.0.0.1:{port}", "--ws-port", "0",
                                     "--quiet"]), logdir=logdir) as (_, _, live):
        deadline = time.monotonic() + 10
        while (m := re.search(r"ws://127\.0\.0\.1:(\d+)", live.output())) is None:
            if time.monotonic() > deadline or not live.alive():
                raise RuntimeError("auv-gcs live did not start: " + live.output())
            time.sleep(0.1)
        return asyncio.run(_client(int(m.group(1)), seconds))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--paces", type=float, nargs="*", default=[10.0, 20.0, 40.0],
                    help="lockstep paces (x real time) to try MAVProxy against")
    ap.add_argument("--timeout", type=float, default=30.0, help="MAVProxy upload timeout (s)")
    ap.add_argument("--seconds", type=float, default=4.0, help="live client window (s)")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        logdir = Path(tmp)
        if shutil.which("mavproxy.py") is None:
            print("MAVProxy not installed: upload part skipped")
        else:
            print("MAVProxy `wp load missions/square.waypoints`, time to the accepted ACK:")
            clocks = [["--speedup", "4"], ["--lockstep"]] + [
                ["--lockstep", "--speedup", f"{n:g}"] for n in args.paces]
            for clock in clocks:
                t = mavproxy_upload(clock, args.timeout, logdir)
                shown = f"{t:.2f} s" if t is not None else f"no ACK in {args.timeout:g} s"
                print(f"  auv-sim {' '.join(clock):28s} {shown}", flush=True)
        print(f"auv-gcs live, a client subscribed to every channel for {args.seconds:g} s:")
        for clock in (["--speedup", "4"], ["--lockstep"]):
            r = live_rates(clock, args.seconds, logdir)
            rate = {t: n / r["seconds"] for t, n in r["counts"].items()}
            st = r["pose_stamps"]
            factor = ((st[-1][1] - st[0][1]) / 1e9 / (st[-1][0] - st[0][0])
                      if len(st) > 1 and st[-1][0] > st[0][0] else float("nan"))
            print(f"  auv-sim {' '.join(clock):14s} {r['channels']} channels; msgs/s: "
                  f"/vehicle/pose {rate.get('/vehicle/pose', 0):.0f}, "
                  f"/mavlink/250/191/LOCAL_POSITION_NED "
                  f"{rate.get('/mavlink/250/191/LOCAL_POSITION_NED', 0):.0f}, "
                  f"/log {rate.get('/log', 0):.1f}; sim {factor:.1f} s per wall s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
