"""A ground station's connection to the vehicle: heartbeats, waiting, commands, parameters.

Used by the `auv-gcs` subcommands, `auv-run` and the end-to-end tests. It joins the sim's
port as a GCS (system 255, component 190), sends a heartbeat every second while it
waits, and keeps what it received in ``backlog`` until a wait consumes it.

By default it drops the control loop's own traffic undecoded: the sim's per-step state
(LOCAL_POSITION_NED + ATTITUDE of system 250) and the autopilot's per-step
HIL_ACTUATOR_CONTROLS. The sim relays both to every peer, and in lockstep they arrive at
tens of thousands of datagrams a second, more than pymavlink can decode; a ground station
that decoded them fell behind by seconds and missed the vehicle's mission requests. The
vehicle's own telemetry (system 1) carries the state a ground station needs; the logger
records the loop. ``skip_sim_stream=False`` keeps everything (tests of the sim use it).

With ``key`` it signs what it sends and keeps only what verifies (:class:`MavUdp`).
"""

from __future__ import annotations

import time
from collections.abc import Callable

from pymavlink.dialects.v20 import common as mav

from autopilot.link import ids
from autopilot.link.statustext import Reassembler
from autopilot.link.udp import MavUdp, is_lockstep_traffic


def result_name(enum: str, value: int) -> str:
    """Name of a MAVLink enum value, e.g. result_name('MAV_RESULT', 4) -> 'MAV_RESULT_FAILED'."""
    entry = mav.enums.get(enum, {}).get(value)
    return entry.name if entry is not None else f"{enum} {value}"


class VehicleLink:
    """A pymavlink ground station on the sim's loopback port."""

    def __init__(self, port: int, host: str = "127.0.0.1", sysid: int = ids.GCS_SYSID,
                 compid: int = ids.GCS_COMPID, target: tuple[int, int] = (ids.VEHICLE_SYSID,
                                                                          ids.VEHICLE_COMPID),
                 heartbeat_type: int = mav.MAV_TYPE_GCS, skip_sim_stream: bool = True,
                 key: bytes | None = None) -> None:
        self.link = MavUdp((host, port), sysid, compid, key=key)
        if skip_sim_stream:
            self.link.skip = is_lockstep_traffic
        self.mav = self.link.mav
        self.target = target
        self.heartbeat_type = heartbeat_type
        self._next_hb = 0.0
        self.seen: list = []
        self.backlog: list = []
        self.last_status: str | None = None
        self._chunks = Reassembler()
        self.heartbeat()

    # -- low level -------------------------------------------------------------------
    def heartbeat(self) -> None:
        self.link.send(self.mav.heartbeat_encode(self.heartbeat_type, mav.MAV_AUTOPILOT_INVALID,
                                                 0, 0, mav.MAV_STATE_ACTIVE))
        self._next_hb = time.monotonic() + 1.0

    def send(self, msg) -> None:
        self.link.send(msg)

    def heartbeat_if_due(self) -> None:
        """Send the 1 Hz heartbeat if a second has passed since the last one."""
        if time.monotonic() >= self._next_hb:
            self.heartbeat()

    def poll(self, timeout: float = 0.05) -> list:
        """Receive what is waiting (up to ``timeout`` s); heartbeat when due."""
        self.heartbeat_if_due()
        msgs = self.link.recv(timeout)
        for m in msgs:
            if m.get_type() == "STATUSTEXT" and m.get_srcSystem() == self.target[0]:
                text = self._chunks.feed((m.get_srcSystem(), m.get_srcComponent()), m.text,
                                         getattr(m, "id", 0), getattr(m, "chunk_seq", 0),
                                         time.monotonic())
                if text is not None:
                    self.last_status = text
        self.seen.extend(msgs)
        self.backlog.extend(msgs)
        if len(self.seen) > 100_000:
            del self.seen[:50_000]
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
            self.poll(min(0.05, max(0.0, deadline - time.monotonic())))

    def wait_type(self, mtype: str, timeout: float = 10.0, src: int | None = ids.VEHICLE_SYSID,
                  where: Callable[[object], bool] = lambda m: True):
        """Next message of type ``mtype`` from system ``src`` (None: any) within ``timeout``."""
        return self.wait(lambda m: m.get_type() == mtype
                         and (src is None or m.get_srcSystem() == src) and where(m), timeout)

    # -- vehicle operations ------------------------------------------------------------
    def wait_vehicle(self, timeout: float = 10.0):
        """The vehicle's HEARTBEAT, or None if it does not show up in time."""
        return self.wait_type("HEARTBEAT", timeout,
                              where=lambda m: m.get_srcComponent() == self.target[1])

    def command(self, cmd: int, *params: float, timeout: float = 3.0, retries: int = 3) -> int:
        """COMMAND_LONG with retries (confirmation counts up); the MAV_RESULT of the
        vehicle's COMMAND_ACK, or -1 if none came. MAV_RESULT_TEMPORARILY_REJECTED ("retrying
        later should work", common.xml; e.g. arming before the vehicle's first state) is
        retried every 0.1 s until ``timeout`` has passed, then returned."""
        p = [float(v) for v in params] + [0.0] * (7 - len(params))
        deadline = time.monotonic() + timeout
        attempt = 0
        while attempt < retries:
            self.send(self.mav.command_long_encode(self.target[0], self.target[1], cmd,
                                                   attempt, *p))
            ack = self.wait_type("COMMAND_ACK", timeout / retries, src=self.target[0],
                                 where=lambda m: m.command == cmd)
            if ack is None:
                attempt += 1
                continue
            if ack.result != mav.MAV_RESULT_TEMPORARILY_REJECTED \
                    or time.monotonic() + 0.1 > deadline:
                return ack.result
            self.poll(0.1)
            attempt = 0                 # a new command, not a retransmission
        return -1

    def param_set(self, name: str, value: float, timeout: float = 3.0, retries: int = 3):
        """PARAM_SET, then the PARAM_VALUE echo (None if none came)."""
        for _ in range(retries):
            self.send(self.mav.param_set_encode(self.target[0], self.target[1], name.encode(),
                                                float(value), mav.MAV_PARAM_TYPE_REAL32))
            pv = self.wait_type("PARAM_VALUE", timeout / retries, src=self.target[0],
                                where=lambda m: m.param_id == name)
            if pv is not None:
                return pv
        return None

    def param_get(self, name: str, timeout: float = 3.0, retries: int = 3):
        for _ in range(retries):
            self.send(self.mav.param_request_read_encode(self.target[0], self.target[1],
                                                         name.encode(), -1))
            pv = self.wait_type("PARAM_VALUE", timeout / retries, src=self.target[0],
                                where=lambda m: m.param_id == name)
            if pv is not None:
                return pv
        return None

    def param_list(self, timeout: float = 5.0) -> dict[str, float]:
        """All parameters (re-requests missing indices once the stream pauses)."""
        values: dict[int, tuple[str, float]] = {}
        count = None
        self.send(self.mav.param_request_list_encode(self.target[0], self.target[1]))
        deadline = time.monotonic() + timeout
        quiet_since = time.monotonic()
        while time.monotonic() < deadline:
            got = False
            for m in self.poll(0.05):
                if m.get_type() == "PARAM_VALUE" and m.get_srcSystem() == self.target[0]:
                    values[m.param_index] = (m.param_id, m.param_value)
                    count = m.param_count
                    got = True
            if count is not None and len(values) >= count:
                break
            if got:
                quiet_since = time.monotonic()
            elif count is not None and time.monotonic() - quiet_since > 0.3:
                for i in range(count):
                    if i not in values:
                        self.send(self.mav.param_request_read_encode(
                            self.target[0], self.target[1], b"", i))
                quiet_since = time.monotonic()
        return {name: value for _, (name, value) in sorted(values.items())}

    def close(self) -> None:
        self.link.close()

    def __enter__(self) -> VehicleLink:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
