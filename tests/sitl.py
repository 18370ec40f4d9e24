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
from collections.abc import Iterator

from autopilot.link import ids
from gcs_tools.vehicle.link import VehicleLink


class ManualClock:
    """A wall clock (s) the test advances by hand (``clock.t += dt``)."""

    def __init__(self, t: float = 1000.0) -> None:
        self.t = t

    def __call__(self) -> float:
        return self.t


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


def wait_port_bound(port: int, proc: Proc, timeout_s: float = 15.0) -> None:
    """Return once a process has bound UDP ``port`` on 127.0.0.1 (our own bind fails);
    a loaded machine can take a second to start a Python process."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and proc.alive():
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            try:
                s.bind(("127.0.0.1", port))
            except OSError:
                return
        time.sleep(0.02)
    raise RuntimeError(f"port {port} not bound within {timeout_s} s: {proc.output()[-2000:]}")


@contextlib.contextmanager
def processes(*specs: tuple[str, list[str]], tmp_path, settle_s: float = 0.3
              ) -> Iterator[list[Proc]]:
    """Start each (module, args) in order; stop all of them on exit, also on failure.

    After starting the sim (``sim.cli --udp PORT``) wait until it has bound its port, so
    that what the test sends first is not lost on a slow start."""
    procs: list[Proc] = []
    try:
        for i, (module, args) in enumerate(specs):
            procs.append(Proc(module_cmd(module, *args),
                              tmp_path / f"{i}-{module.split('.')[0]}.log"))
            if module == "sim.cli" and "--udp" in args:
                wait_port_bound(int(args[args.index("--udp") + 1].rsplit(":", 1)[-1]),
                                procs[-1])
            time.sleep(settle_s)
        yield procs
    finally:
        for p in reversed(procs):
            p.stop()


class Gcs(VehicleLink):
    """The shared ground-station link, under the name the tests use."""

    def __init__(self, port: int, sysid: int = ids.GCS_SYSID, compid: int = ids.GCS_COMPID,
                 skip_sim_stream: bool = True, key: bytes | None = None):
        super().__init__(port, sysid=sysid, compid=compid, skip_sim_stream=skip_sim_stream,
                         key=key)


def handler_errors(gcs: Gcs, timeout: float = 5.0) -> float | None:
    """The vehicle's ``hdl_err`` NAMED_VALUE_FLOAT (exceptions its shell caught and
    survived; it must stay 0), from the next one heard; None if none came."""
    msg = gcs.wait(lambda m: m.get_type() == "NAMED_VALUE_FLOAT"
                   and m.get_srcSystem() == ids.VEHICLE_SYSID
                   and value_name(m) == "hdl_err", timeout)
    return None if msg is None else msg.value


def value_name(msg) -> str:
    """NAMED_VALUE_FLOAT.name as text (pymavlink gives bytes or str)."""
    name = msg.name
    return (name.decode(errors="replace") if isinstance(name, bytes) else name).rstrip("\0")
