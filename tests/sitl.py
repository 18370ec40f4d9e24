"""Helpers for end-to-end tests: start auv-sim / auv-autopilot on a free loopback port,
always stop them (the project's one launcher, :mod:`gcs_tools.processes`), and a small
pymavlink ground station.
"""

from __future__ import annotations

from autopilot.link import ids
from gcs_tools.processes import Child, free_udp_port, module_cmd, start, started
from gcs_tools.vehicle.link import VehicleLink

__all__ = ["Child", "Gcs", "ManualClock", "free_udp_port", "handler_errors", "module_cmd",
           "processes", "start", "value_name"]


class ManualClock:
    """A wall clock (s) the test advances by hand (``clock.t += dt``)."""

    def __init__(self, t: float = 1000.0) -> None:
        self.t = t

    def __call__(self) -> float:
        return self.t


def processes(*specs: tuple[str, list[str]], tmp_path, settle_s: float = 0.3):
    """Start each (module, args) in order, logs in ``tmp_path``; stop all of them on exit,
    also on failure (:func:`gcs_tools.processes.started`)."""
    return started(*specs, log_dir=tmp_path, settle_s=settle_s)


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
