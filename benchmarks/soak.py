"""Soak: hours of lockstep sim time with everything attached; each process's RSS over time.

Starts ``auv-sim --lockstep``, the MCAP logger (``auv-gcs log``), the live bridge
(``auv-gcs live``) with a Foxglove WebSocket client attached (subscribed to every channel it
advertises) and ``auv-autopilot`` on a free loopback port, then, until ``--sim-hours`` of sim
time have passed: uploads the shipped missions (missions/*.yaml, in turn, over and over;
each upload replaces the mission being flown), arms and starts it, sets parameters (the law,
the loiter radius, the cruise speed, the GCS timeout: each cycle to another valid value),
and flies the mission to its end (or ``--cycle-min`` sim minutes). Every ``--every-min`` sim
minutes it prints a line with the RSS of each process; at the end the sim hours reached, the
wall time and each process's RSS at the start, after the first cycle (warm caches) and at
the end. It stops every process it started, also on Ctrl-C or an error.

    python benchmarks/soak.py                         # 2 sim hours
    python benchmarks/soak.py --sim-hours 1 --every-min 5
"""

from __future__ import annotations

import argparse
import asyncio
import json
import math
import os
import signal
import sys
import tempfile
import threading
import time
from pathlib import Path

from pymavlink.dialects.v20 import common as mav

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from autopilot.link import ids  # noqa: E402
from gcs_tools.mission.client import upload_blocking  # noqa: E402
from gcs_tools.mission.files import load_items  # noqa: E402
from gcs_tools.processes import (  # noqa: E402
    Child,
    free_udp_port,
    module_cmd,
    start,
    wait_port_bound,
)
from gcs_tools.vehicle.link import VehicleLink, result_name  # noqa: E402

SCHEME_CYCLE = (0.0, 1.0, 2.0)          # CTRL_SCHEME: tsmc, ftsmc, ntsmc


def rss_mb(pid: int) -> float | None:
    """VmRSS of ``pid`` in MB (/proc/PID/status), None if the process is gone."""
    try:
        with open(f"/proc/{pid}/status") as fh:
            for line in fh:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024.0
    except (OSError, ValueError):
        return None
    return None


def start_child(name: str, args: list[str], log_dir: Path) -> Child:
    """``python -m ARGS`` as ``name``, output in ``log_dir/<name>.log``, from this tree
    (cwd), in a process group of its own: a Ctrl-C reaches only the soak, which stops the
    children in its own order (the logger first)."""
    return start(name, module_cmd(*args), log_dir / f"{name}.log", new_session=True,
                 cwd=ROOT)


class WsClient:
    """A Foxglove WebSocket client in a thread: subscribes to every advertised channel and
    counts what arrives."""

    def __init__(self, url: str) -> None:
        self.url = url
        self.messages = 0
        self.bytes = 0
        self.channels = 0
        self.error: str | None = None
        self._stop = threading.Event()
        self.thread = threading.Thread(target=lambda: asyncio.run(self._run()), daemon=True)
        self.thread.start()

    async def _run(self) -> None:
        import websockets

        from gcs_tools.foxglove.live import SUBPROTOCOL
        try:
            async with websockets.connect(self.url, subprotocols=[SUBPROTOCOL],
                                          max_size=None) as ws:
                next_id = 1
                while not self._stop.is_set():
                    try:
                        msg = await asyncio.wait_for(ws.recv(), 0.5)
                    except TimeoutError:
                        continue
                    self.messages += 1
                    self.bytes += len(msg)
                    if isinstance(msg, str):
                        body = json.loads(msg)
                        if body.get("op") == "advertise":
                            subs = []
                            for ch in body["channels"]:
                                subs.append({"id": next_id, "channelId": ch["id"]})
                                next_id += 1
                            self.channels += len(subs)
                            await ws.send(json.dumps({"op": "subscribe",
                                                      "subscriptions": subs}))
        except Exception as exc:          # reported at the end, never kills the soak
            self.error = f"{type(exc).__name__}: {exc}"

    def close(self) -> None:
        self._stop.set()
        self.thread.join(5)


def _fmt(v: float | None) -> str:
    return f"{v:10.1f}" if v is not None else f"{'-':>10s}"


def wait_for(pred, timeout: float, step: float = 0.1) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if pred():
            return True
        time.sleep(step)
    return pred()


def run(args) -> int:
    missions = sorted((ROOT / "missions").glob("*.yaml"))
    items_of = {m.name: load_items(m, args.vehicle) for m in missions}
    port = free_udp_port()
    # absolute: the children run from this tree, not from the caller's directory
    out_dir = Path(args.out).resolve() if args.out else Path(tempfile.mkdtemp(prefix="soak-"))
    out_dir.mkdir(parents=True, exist_ok=True)
    cpu = ["--cpu", "0"] if args.pin and (os.cpu_count() or 1) >= 2 else []
    paced = ["--speedup", f"{args.pace:g}"] if args.pace else []
    children: list[Child] = []
    ws: WsClient | None = None
    link: VehicleLink | None = None
    mcap = out_dir / "soak.mcap"
    t_wall0 = time.monotonic()
    status = 1
    try:
        children.append(start_child("sim", ["sim.cli", "--udp", str(port), "--lockstep",
                                            "--quiet", *paced, "--vehicle", args.vehicle,
                                            *cpu], out_dir))
        wait_port_bound(port, children[-1])
        children.append(start_child("logger", ["gcs_tools.cli", "log", "--out", str(mcap),
                                               "--udp", f"127.0.0.1:{port}", "--force",
                                               "--quiet"], out_dir))
        live = start_child("live", ["gcs_tools.cli", "live", "--udp", f"127.0.0.1:{port}",
                                    "--ws-port", "0", "--quiet"], out_dir)
        children.append(live)
        if not wait_for(lambda: "ws://" in live.output() or not live.alive(), 15):
            raise RuntimeError("auv-gcs live did not start:\n" + live.output())
        text = live.output()
        url = text[text.index("ws://"):].split()[0]
        ws = WsClient(url)
        link = VehicleLink(port)
        children.append(start_child("autopilot", ["autopilot.vehicle.cli", "--connect",
                                                  f"127.0.0.1:{port}", "--scheme", args.scheme,
                                                  "--vehicle", args.vehicle, *cpu], out_dir))
        if link.wait_vehicle(20) is None:
            raise RuntimeError("the autopilot did not come up:\n" + children[-1].output())
        procs = {c.name: c for c in children}
        pids = {c.name: c.proc.pid for c in children}
        pids["soak(gcs+ws)"] = os.getpid()
        rss_start = {n: rss_mb(p) for n, p in pids.items()}
        rss_warm: dict[str, float | None] | None = None
        pace = f" paced {args.pace:g}x" if args.pace else ""
        print(f"soak: {args.sim_hours:g} sim h, lockstep{pace}, port {port}, logs in {out_dir}",
              flush=True)
        print("  sim_h   wall_s  x_real  " + "  ".join(f"{n:>12s}" for n in pids)
              + "   mcap_MB  ws_msgs  cycles  psets", flush=True)
        target_s = args.sim_hours * 3600.0
        every_s = args.every_min * 60.0
        t_sim = 0.0
        next_print = every_s
        cycles = param_sets = param_refused = uploads_refused = 0
        stalls = []
        last_sim_wall = time.monotonic()
        base = {}
        for name in ("LOIT_RADIUS_M", "GUID_CRUISE", "FS_GCS_TMO"):
            pv = link.param_get(name)
            base[name] = pv.param_value if pv is not None else None

        def track(timeout: float) -> list:
            nonlocal t_sim, last_sim_wall
            msgs = link.poll(timeout)
            for m in msgs:
                if m.get_type() == "LOCAL_POSITION_NED" and m.get_srcSystem() == ids.VEHICLE_SYSID:
                    t = m.time_boot_ms / 1000.0
                    if t > t_sim:
                        t_sim = t
                        last_sim_wall = time.monotonic()
            link.backlog.clear()     # nothing waits on them: keep the soak's own RSS flat
            link.seen.clear()
            return msgs

        printed_at = [-1.0]

        def report_line() -> None:
            if printed_at[0] == t_sim:
                return
            printed_at[0] = t_sim
            wall = time.monotonic() - t_wall0
            cols = "  ".join(f"{(rss_mb(p) or float('nan')):9.1f} MB" for p in pids.values())
            size = mcap.stat().st_size / 1e6 if mcap.exists() else 0.0
            print(f"{t_sim / 3600:7.3f} {wall:8.1f} {t_sim / wall:7.1f}  {cols}  {size:8.1f} "
                  f"{ws.messages:8d} {cycles:7d} {param_sets:6d}", flush=True)

        while t_sim < target_s:
            m_path = missions[cycles % len(missions)]
            result = upload_blocking(link.link, items_of[m_path.name], timeout_s=60)
            if not result.ok:
                uploads_refused += 1
                print(f"  upload of {m_path.name} refused: {result.message}", flush=True)
            for cmd, p in ((mav.MAV_CMD_COMPONENT_ARM_DISARM, (1.0,)),
                           (mav.MAV_CMD_MISSION_START, ())):
                res = link.command(cmd, *p)
                if res != mav.MAV_RESULT_ACCEPTED:
                    print(f"  {m_path.name}: command {cmd}: {result_name('MAV_RESULT', res)} "
                          f"({link.last_status})", flush=True)
            sets = [("CTRL_SCHEME", SCHEME_CYCLE[cycles % len(SCHEME_CYCLE)])]
            for name, b in base.items():
                if b is not None:
                    sets.append((name, b * (1.0 + 0.1 * (cycles % 3))))
            for name, value in sets:
                pv = link.param_set(name, value)
                param_sets += 1
                if pv is None or not math.isclose(pv.param_value, value, rel_tol=1e-6):
                    param_refused += 1
            cycle_end = t_sim + args.cycle_min * 60.0
            done_at = None
            while t_sim < target_s:
                for m in track(0.05):
                    if m.get_type() == "STATUSTEXT" and m.get_srcSystem() == ids.VEHICLE_SYSID \
                            and "mission complete" in m.text and done_at is None:
                        done_at = t_sim
                if t_sim >= next_print:
                    report_line()
                    next_print += every_s
                if (done_at is not None and t_sim >= done_at + 30.0) or t_sim >= cycle_end:
                    break
                dead = [c.name for c in children if not c.alive()]
                if dead:
                    raise RuntimeError(f"{', '.join(dead)} exited:\n"
                                       + "\n".join(procs[n].output()[-3000:] for n in dead))
                if time.monotonic() - last_sim_wall > args.stall_s:
                    stalls.append(t_sim)
                    raise RuntimeError(f"sim time stuck at {t_sim:.1f} s for {args.stall_s:g} s "
                                       "of wall time")
            cycles += 1
            if rss_warm is None:
                rss_warm = {n: rss_mb(p) for n, p in pids.items()}
        report_line()
        rss_end = {n: rss_mb(p) for n, p in pids.items()}
        wall = time.monotonic() - t_wall0
        print(f"\nsim time {t_sim / 3600:.3f} h in {wall:.0f} s wall ({t_sim / wall:.1f}x real "
              f"time); {cycles} mission cycles ({len(missions)} missions), {uploads_refused} "
              f"uploads refused; {param_sets} parameter sets, {param_refused} not echoed as set")
        print(f"MCAP {mcap.stat().st_size / 1e6:.1f} MB; WebSocket client: {ws.messages} "
              f"messages, {ws.bytes / 1e6:.1f} MB on {ws.channels} channels"
              + (f", error {ws.error}" if ws.error else ""))
        print(f"{'process':>14s} {'RSS start':>10s} {'after 1st':>10s} {'end':>10s} "
              f"{'growth':>8s} {'since 1st':>10s} (MB)")
        for n in pids:
            s, w, e = rss_start[n], (rss_warm or {}).get(n), rss_end[n]
            g = f"{e - s:8.1f}" if s is not None and e is not None else f"{'-':>8s}"
            g1 = f"{e - w:10.1f}" if w is not None and e is not None else f"{'-':>10s}"
            print(f"{n:>14s} {_fmt(s)} {_fmt(w)} {_fmt(e)} {g} {g1}")
        status = 0
    except KeyboardInterrupt:
        print("\nsoak: interrupted", file=sys.stderr)
        status = 130
    except RuntimeError as exc:
        print(f"\nsoak: error: {exc}", file=sys.stderr)
    finally:
        if link is not None:
            try:
                link.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 0.0, retries=1)
            except OSError:
                pass
            link.close()
        if ws is not None:
            ws.close()
        # The logger first, with SIGINT, so that it finishes the MCAP file.
        for c in sorted(children, key=lambda c: 0 if c.name == "logger" else 1):
            c.stop(signal.SIGINT if c.name == "logger" else signal.SIGTERM, timeout=20.0)
        for c in children:
            if "Traceback" in c.output():
                print(f"soak: {c.name} printed a traceback:\n{c.output()[-2000:]}",
                      file=sys.stderr)
                status = status or 1
        if not args.keep and not args.out:
            for f in out_dir.iterdir():
                f.unlink()
            out_dir.rmdir()
    return status


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sim-hours", type=float, default=2.0, help="sim time to run (default 2)")
    ap.add_argument("--every-min", type=float, default=10.0,
                    help="print a line every this many sim minutes (default 10)")
    ap.add_argument("--cycle-min", type=float, default=15.0,
                    help="longest mission cycle in sim minutes (default 15)")
    ap.add_argument("--scheme", default="tsmc")
    ap.add_argument("--vehicle", default="remus100-paper")
    ap.add_argument("--pace", type=float, default=None, metavar="N",
                    help="hold lockstep to at most N x real time")
    ap.add_argument("--no-pin", dest="pin", action="store_false",
                    help="do not pin sim and autopilot to CPU 0")
    ap.add_argument("--stall-s", type=float, default=60.0,
                    help="give up when sim time does not advance for this many wall seconds")
    ap.add_argument("--out", default=None, help="keep the logs and the MCAP file here")
    ap.add_argument("--keep", action="store_true", help="keep the temporary directory")
    args = ap.parse_args(argv)
    if not (math.isfinite(args.sim_hours) and args.sim_hours > 0):
        ap.error("--sim-hours: expected a positive number")
    return run(args)


if __name__ == "__main__":
    sys.exit(main())
