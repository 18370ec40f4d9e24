"""`auv-run` end to end: the one-command job flies, logs, analyses and can be watched live.

A short run (the square mission, one scheme, paced lockstep so a client can watch) with
``--live 0``: a Foxglove WebSocket client connects to the URL auv-run prints, subscribes
to the vehicle's pose and receives it; auv-run then finishes with the comparison table,
an MCAP file, and no process left behind.
"""

from __future__ import annotations

import asyncio
import json
import re
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest

from gcs_tools.foxglove.live import SUBPROTOCOL

pytestmark = pytest.mark.sitl


async def _poses(url: str, n: int) -> list[dict]:
    import websockets

    async with websockets.connect(url, subprotocols=[SUBPROTOCOL]) as ws:
        pose_id = None
        out: list[dict] = []
        deadline = time.monotonic() + 20
        while len(out) < n and time.monotonic() < deadline:
            msg = await asyncio.wait_for(ws.recv(), 10)
            if isinstance(msg, str):
                j = json.loads(msg)
                for c in j.get("channels", []):
                    if c["topic"] == "/vehicle/pose" and pose_id is None:
                        pose_id = c["id"]
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                            {"id": 1, "channelId": pose_id}]}))
            elif struct.unpack_from("<I", msg, 1)[0] == 1:
                out.append(json.loads(msg[13:]))
        return out


def test_auv_run_flies_logs_analyses_and_serves_live(tmp_path):
    out_dir = tmp_path / "run"
    p = subprocess.Popen([sys.executable, "-m", "gcs_tools.run", "square", "--scheme", "tsmc",
                          "--pace", "20", "--live", "0", "--loiter-laps", "0", "--no-plots",
                          "--out", str(out_dir)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        url = None
        err_lines = []
        deadline = time.monotonic() + 30
        while url is None and time.monotonic() < deadline:
            line = p.stderr.readline()
            if not line:
                break
            err_lines.append(line)
            m = re.search(r"live: (ws://127\.0\.0\.1:\d+)", line)
            if m:
                url = m.group(1)
        assert url is not None, "".join(err_lines)
        poses = asyncio.run(_poses(url, 5))
        assert len(poses) == 5 and all(q["frame_id"] == "ned" for q in poses)
        stdout, stderr = p.communicate(timeout=120)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    assert p.returncode == 0, stderr[-2000:]
    assert "| square-tsmc |" in stdout and "4/4" in stdout, stdout
    assert (out_dir / "square-tsmc.mcap").stat().st_size > 0
    # the autopilot kept its state in a directory of its own, removed after the run
    ap_log = (out_dir / "logs" / "square-tsmc-autopilot.log").read_text()
    kept = re.search(r"state: parameters and mission kept in (\S+)", ap_log)
    assert kept is not None, ap_log
    assert "auv-run-square-tsmc-state-" in kept.group(1) and not Path(kept.group(1)).exists()
    # no child left: each child writes its output to a file under out_dir/logs
    left = set()
    for fd in Path("/proc").glob("[0-9]*/fd/*"):
        try:
            if str(out_dir) in str(fd.readlink()):
                left.add(fd.parts[2])
        except OSError:
            pass
    assert left == set()
