"""Helpers for end-to-end tests: start auv-sim / auv-autopilot on a free loopback port,
always stop them, and a small pymavlink ground station.
"""

from __future__ import annotations

import contextlib
import os
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterator

from pymavlink.dialects.v20 import common as mav

from autopilot.link import ids
from autopilot.link.udp import MavUdp


def free_udp_port() -> int:
    """A UDP port on 127.0.0.1 that was free a moment ago."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Proc:
    """A child process whose stderr goes to a file; :meth:`stop` always terminates it."""

    def __init__(self, args: list[str], log_path) -> None:
        self.args = args
        self.log_path = log_path
        self._log = open(log_path, "w")  # noqa: SIM115 - closed in stop()
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        self.p = subprocess.Popen(args, stdout=self._log, stderr=subprocess.STDOUT, env=env)

    def alive(self) -> bool:
        return self.p.poll() is None

    def stop(self, timeout: float = 5.0) -> int | None:
        if self.p.poll() is None:
            self.p.terminate()
            try:
                self.p.wait(timeout)
            except subprocess.TimeoutExpired:
                self.p.kill()
                self.p.wait()
        self._log.close()
        return self.p.returncode

    def output(self) -> str:
        self._log.flush()
        with open(self.log_path) as fh:
            return fh.read()


def module_cmd(module: str, *args: str) -> list[str]:
    return [sys.executable, "-m", module, *args]


@contextlib.contextmanager
def processes(*specs: tuple[str, list[str]], tmp_path, settle_s: float = 0.3
              ) -> Iterator[list[Proc]]:
    """Start each (module, args) in order; stop all of them on exit, also on failure."""
    procs: list[Proc] = []
    try:
        for i, (module, args) in enumerate(specs):
            procs.append(Proc(module_cmd(module, *args),
                              tmp_path / f"{i}-{module.split('.')[0]}.log"))
            time.sleep(settle_s)
        yield procs
    finally:
        for p in reversed(procs):
            p.stop()


class Gcs:
    """A pymavlink ground station (system 255) on the sim's port; heartbeats at 1 Hz
    while it waits."""

    def __init__(self, port: int, sysid: int = ids.GCS_SYSID, compid: int = ids.GCS_COMPID):
        self.link = MavUdp(("127.0.0.1", port), sysid, compid)
        self.mav = self.link.mav
        self._next_hb = 0.0
        self.seen: list = []          # everything received
        self.backlog: list = []       # received but not yet consumed by wait()
        self.heartbeat()

    def heartbeat(self) -> None:
        self.link.send(self.mav.heartbeat_encode(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID,
                                                 0, 0, mav.MAV_STATE_ACTIVE))
        self._next_hb = time.monotonic() + 1.0

    def send(self, msg) -> None:
        self.link.send(msg)

    def poll(self, timeout: float = 0.05) -> list:
        if time.monotonic() >= self._next_hb:
            self.heartbeat()
        msgs = self.link.recv(timeout)
        self.seen.extend(msgs)
        self.backlog.extend(msgs)
        return msgs

    def wait(self, pred: Callable[[object], bool], timeout: float = 10.0):
        """First not yet consumed message satisfying ``pred`` within ``timeout`` s, else
        None. It and every message received before it count as consumed."""
        deadline = time.monotonic() + timeout
        while True:
            for i, m in enumerate(self.backlog):
                if pred(m):
                    del self.backlog[:i + 1]
                    return m
            self.backlog.clear()
            if time.monotonic() >= deadline:
                return None
            self.poll(0.05)

    def wait_type(self, mtype: str, timeout: float = 10.0, src: int | None = ids.VEHICLE_SYSID,
                  where: Callable[[object], bool] = lambda m: True):
        return self.wait(lambda m: m.get_type() == mtype
                         and (src is None or m.get_srcSystem() == src) and where(m), timeout)

    def command(self, cmd: int, *params: float, timeout: float = 5.0, retries: int = 3) -> int:
        """COMMAND_LONG to the vehicle; the MAV_RESULT of its COMMAND_ACK (-1: none)."""
        p = list(params) + [0.0] * (7 - len(params))
        for attempt in range(retries):
            self.send(self.mav.command_long_encode(ids.VEHICLE_SYSID, ids.VEHICLE_COMPID, cmd,
                                                   attempt, *p))
            ack = self.wait_type("COMMAND_ACK", timeout / retries,
                                 where=lambda m: m.command == cmd)
            if ack is not None:
                return ack.result
        return -1

    def close(self) -> None:
        self.link.close()
