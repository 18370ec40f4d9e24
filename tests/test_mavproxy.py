"""MAVProxy, started as a user would against the sim's port, flies a mission.

The user's commands are exactly those the README gives: `wp load FILE.waypoints`,
`arm throttle`, `mode AUTO`. MAVProxy is a real, unmodified ground station here.
"""

import math
import os
import queue
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from autopilot.link import ids
from tests.sitl import Gcs, free_udp_port, handler_errors, processes

MAVPROXY = shutil.which("mavproxy.py")
pytestmark = [pytest.mark.sitl, pytest.mark.mavproxy,
              pytest.mark.skipif(MAVPROXY is None, reason="MAVProxy not installed")]
MISSION = Path(__file__).resolve().parents[1] / "missions" / "square.waypoints"


class Console:
    """MAVProxy with a pipe for stdin and a reader thread for its output."""

    def __init__(self, port: int, cwd: Path, modules: str = "wp,mode,arm,cmdlong,link") -> None:
        self.p = subprocess.Popen(
            [sys.executable, MAVPROXY, f"--master=udpout:127.0.0.1:{port}", "--nowait",
             f"--default-modules={modules}"],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
            text=True, cwd=cwd, env={**os.environ, "PYTHONUNBUFFERED": "1"})
        self.lines: queue.Queue[str] = queue.Queue()
        self.transcript: list[str] = []
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.p.stdout:
            self.lines.put(line.rstrip())

    def send(self, command: str) -> None:
        self.p.stdin.write(command + "\n")
        self.p.stdin.flush()

    def expect(self, text: str, timeout: float = 15.0) -> str:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            try:
                line = self.lines.get(timeout=0.1)
            except queue.Empty:
                continue
            self.transcript.append(line)
            if text in line:
                return line
        raise AssertionError(f"MAVProxy never printed {text!r}; transcript:\n"
                             + "\n".join(self.transcript))

    def stop(self) -> None:
        if self.p.poll() is None:
            try:
                self.send("exit")
                self.p.wait(3)
            except (OSError, subprocess.TimeoutExpired):
                self.p.kill()
                self.p.wait()


# Free-running lockstep is more traffic than MAVProxy can read (README); paced to 4x it
# is the same deterministic run at a rate MAVProxy keeps up with.
@pytest.mark.parametrize("clock", [["--speedup", "4"], ["--lockstep", "--speedup", "4"]],
                         ids=["speedup4", "lockstep-paced4"])
@pytest.mark.wallclock
def test_mavproxy_uploads_arms_switches_to_auto_and_vehicle_moves(tmp_path, clock):
    port = free_udp_port()
    sim = ("sim.cli", ["--udp", str(port), *clock, "--quiet"])
    ap = ("autopilot.vehicle.cli", ["--connect", f"127.0.0.1:{port}", "--quiet"])
    with processes(sim, ap, tmp_path=tmp_path):
        watcher = Gcs(port, skip_sim_stream=False)   # it reads the sim's true state
        console = Console(port, tmp_path)
        try:
            console.expect("online system 1")
            console.send(f"wp load {MISSION}")
            console.expect("MISSION_ACK: TYPE_MISSION: ACCEPTED")
            # arming needs a vehicle state: the vehicle's first LOCAL_POSITION_NED says it
            # has one (a paced lockstep may start after MAVProxy sees the vehicle)
            assert watcher.wait_type("LOCAL_POSITION_NED", 10) is not None
            # The vehicle's side of each step, seen by an independent observer.
            console.send("arm throttle")
            armed = watcher.wait_type("HEARTBEAT", 10, where=lambda m: m.base_mode & 128)
            assert armed is not None, "\n".join(console.transcript)
            console.send("mode AUTO")
            auto = watcher.wait_type("HEARTBEAT", 10, where=lambda m: m.custom_mode == 3)
            assert auto is not None, "\n".join(console.transcript)
            console.expect("AUTO>")           # MAVProxy's prompt shows the vehicle's mode
            start = watcher.wait_type("LOCAL_POSITION_NED", 5, src=ids.SIM_SYSID)
            reached = watcher.wait_type("MISSION_ITEM_REACHED", 60, where=lambda m: m.seq == 0)
            now = watcher.wait_type("LOCAL_POSITION_NED", 5, src=ids.SIM_SYSID)
            hdl = handler_errors(watcher)
        finally:
            console.stop()
            watcher.close()
    assert reached is not None, "\n".join(console.transcript)
    assert hdl == 0, hdl          # no handler exception in the vehicle
    moved = math.hypot(now.x - start.x, now.y - start.y)
    assert moved > 50.0       # the first waypoint is 60 m north of the start
