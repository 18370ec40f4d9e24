"""Test doubles for the logger: a loopback relay like auv-sim's and a synthetic session.

:class:`LoopbackRelay` behaves like the sim's port (relays every datagram to every other peer
heard from in the last ``peer_timeout_s``), without a plant. :func:`synthetic_session`
encodes, with pymavlink's ``MAVLink(None, sysid, compid)``, the traffic of a sim and an
autopilot (system/component ids, rates and time fields as on the real network) plus a
ground station's mission upload. :func:`send_session` sends it over loopback UDP, paced.

Run a relay for benchmarks: ``python tests/mcap_doubles.py relay --port 14650``.
"""

from __future__ import annotations

import argparse
import math
import random
import select
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

from pymavlink.dialects.v20 import common as mavlink2

from autopilot.link import ids
from autopilot.link.udp import check_loopback


class LoopbackRelay:
    """Relay every datagram to every other recently heard peer (like auv-sim's port),
    optionally losing some: each datagram is dropped with probability ``drop`` and sent
    twice with probability ``duplicate``, decided per datagram and destination (so each
    direction sees that loss) from a seeded RNG.

    Parameters
    ----------
    port : int
        Loopback port to own; 0 picks a free one (see :attr:`port`).
    peer_timeout_s : float
        A peer is forgotten after this long without sending.
    drop, duplicate : float
        Fractions in [0, 1) (default 0: a perfect link).
    seed : int
        Seed of the loss decisions.

    Counters: ``received``, ``forwarded``, ``dropped``, ``duplicated`` (``relayed`` is the
    number of datagrams received and passed on). An exception in the relay thread is kept
    in ``error``.
    """

    def __init__(self, port: int = 0, peer_timeout_s: float = 10.0, drop: float = 0.0,
                 duplicate: float = 0.0, seed: int = 0) -> None:
        for name, value in (("drop", drop), ("duplicate", duplicate)):
            if not 0.0 <= value < 1.0:
                raise ValueError(f"{name}: expected a fraction in [0, 1), got {value!r}")
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
        self.sock.bind((ids.LOOPBACK, port))
        self.sock.setblocking(False)
        self.peer_timeout_s = peer_timeout_s
        self.drop = float(drop)
        self.duplicate = float(duplicate)
        self._rng = random.Random(seed)
        self._peers: dict[tuple[str, int], float] = {}
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.error: BaseException | None = None
        self.relayed = self.received = self.forwarded = self.dropped = self.duplicated = 0

    @property
    def port(self) -> int:
        return self.sock.getsockname()[1]

    @property
    def address(self) -> tuple[str, int]:
        return self.sock.getsockname()

    def peers(self) -> list[tuple[str, int]]:
        """Addresses heard from within ``peer_timeout_s``."""
        now = time.monotonic()
        with self._lock:
            return [a for a, t in self._peers.items() if now - t <= self.peer_timeout_s]

    def wait_for_peers(self, n: int, timeout: float = 5.0) -> bool:
        """Wait until at least ``n`` peers have been heard; False on timeout."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if len(self.peers()) >= n:
                return True
            time.sleep(0.01)
        return False

    def serve_forever(self) -> None:
        """Relay until :meth:`stop` (blocking; :meth:`start` runs it in a thread)."""
        sock = self.sock
        try:
            while not self._stop.is_set():
                ready, _, _ = select.select([sock], [], [], 0.05)
                if not ready:
                    continue
                while True:
                    try:
                        data, addr = sock.recvfrom(65535)
                    except (BlockingIOError, InterruptedError):
                        break
                    except ConnectionRefusedError:
                        continue      # ICMP from a peer that went away
                    self._relay(sock, data, addr)
        except BaseException as exc:  # surfaced to the test through .error
            self.error = exc

    def _relay(self, sock: socket.socket, data: bytes, addr: tuple[str, int]) -> None:
        now = time.monotonic()
        with self._lock:
            self._peers[addr] = now
            targets = [p for p, seen in self._peers.items()
                       if p != addr and now - seen < self.peer_timeout_s]
        self.received += 1
        for p in targets:
            if self.drop and self._rng.random() < self.drop:
                self.dropped += 1
                continue
            copies = 2 if self.duplicate and self._rng.random() < self.duplicate else 1
            self.duplicated += copies - 1
            for _ in range(copies):
                try:
                    sock.sendto(data, p)
                    self.forwarded += 1
                except OSError:
                    pass
        self.relayed += 1

    def start(self) -> LoopbackRelay:
        self._thread = threading.Thread(target=self.serve_forever, name="relay", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        """Stop and join the relay thread and close its socket."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5)
            if self._thread.is_alive():
                raise RuntimeError("relay thread did not stop")
        self.sock.close()

    def __enter__(self) -> LoopbackRelay:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()


@dataclass(frozen=True)
class SentMessage:
    """One encoded message of a synthetic session.

    ``sim_time_ns`` is the sim time at which it is sent (pacing); ``time_field_ns`` the value
    of its own ``time_boot_ms``/``time_usec`` in ns, None if it has neither.
    """

    sysid: int
    compid: int
    name: str
    data: bytes
    sim_time_ns: int
    time_field_ns: int | None

    @property
    def topic(self) -> str:
        return f"/mavlink/{self.sysid}/{self.compid}/{self.name}"


WAYPOINTS_NED = ((0.0, 0.0, 2.0), (20.0, 0.0, 2.0), (20.0, 20.0, 4.0), (0.0, 20.0, 4.0))
ORIGIN_DEG = (41.5243, -70.6712)  # Woods Hole


def synthetic_session(duration_s: float = 5.0, rate_hz: float = 200.0,
                      telemetry_hz: float = 10.0, mission: bool = True) -> list[SentMessage]:
    """Encoded traffic of a sim (250/191), an autopilot (1/1) and a GCS (255/190).

    Per control step the sim sends LOCAL_POSITION_NED, ATTITUDE, GLOBAL_POSITION_INT and the
    autopilot HIL_ACTUATOR_CONTROLS; at ``telemetry_hz`` the autopilot sends SYS_STATUS,
    LOCAL_POSITION_NED, ATTITUDE, GLOBAL_POSITION_INT, POSITION_TARGET_LOCAL_NED,
    NAV_CONTROLLER_OUTPUT, MISSION_CURRENT and NAMED_VALUE_FLOAT s1, s2, tau_u, tau_r; once a
    second HEARTBEATs, SYSTEM_TIME, HOME_POSITION, GPS_GLOBAL_ORIGIN and a STATUSTEXT. With
    ``mission`` the GCS first uploads :data:`WAYPOINTS_NED` (MISSION_COUNT, MISSION_ITEM_INT,
    answered by MISSION_REQUEST_INT and MISSION_ACK). The vehicle circles (radius 20 m,
    1.5 m/s, 3 m deep); all time fields are sim time.
    """
    sim = mavlink2.MAVLink(None, ids.SIM_SYSID, ids.SIM_COMPID)
    ap = mavlink2.MAVLink(None, ids.VEHICLE_SYSID, ids.VEHICLE_COMPID)
    gcs = mavlink2.MAVLink(None, ids.GCS_SYSID, ids.GCS_COMPID)
    out: list[SentMessage] = []

    def emit(link: mavlink2.MAVLink, msg, t_ns: int) -> None:
        fields = msg.get_fieldnames()
        if "time_boot_ms" in fields:
            tf = msg.time_boot_ms * 1_000_000
        elif "time_usec" in fields:
            tf = msg.time_usec * 1_000
        else:
            tf = None
        out.append(SentMessage(link.srcSystem, link.srcComponent, msg.get_type(),
                               bytes(msg.pack(link)), t_ns, tf))
        link.seq = (link.seq + 1) % 256  # pack() does not advance it (send() would)

    def heartbeats(t_ns: int) -> None:
        emit(sim, sim.heartbeat_encode(mavlink2.MAV_TYPE_ONBOARD_CONTROLLER,
                                       mavlink2.MAV_AUTOPILOT_INVALID, 0, 0,
                                       mavlink2.MAV_STATE_ACTIVE), t_ns)
        emit(ap, ap.heartbeat_encode(mavlink2.MAV_TYPE_SUBMARINE, mavlink2.MAV_AUTOPILOT_GENERIC,
                                     mavlink2.MAV_MODE_FLAG_SAFETY_ARMED
                                     | mavlink2.MAV_MODE_FLAG_AUTO_ENABLED, 0,
                                     mavlink2.MAV_STATE_ACTIVE), t_ns)
        emit(gcs, gcs.heartbeat_encode(mavlink2.MAV_TYPE_GCS, mavlink2.MAV_AUTOPILOT_INVALID,
                                       0, 0, mavlink2.MAV_STATE_ACTIVE), t_ns)

    heartbeats(0)
    if mission:
        n = len(WAYPOINTS_NED)
        emit(gcs, gcs.mission_count_encode(1, 1, n, 0), 0)
        for seq, (x, y, z) in enumerate(WAYPOINTS_NED):
            emit(ap, ap.mission_request_int_encode(ids.GCS_SYSID, ids.GCS_COMPID, seq, 0), 0)
            emit(gcs, gcs.mission_item_int_encode(
                1, 1, seq, mavlink2.MAV_FRAME_LOCAL_NED, mavlink2.MAV_CMD_NAV_WAYPOINT,
                int(seq == 0), 1, 0.0, 2.0, 0.0, math.nan, int(round(x * 1e4)),
                int(round(y * 1e4)), z, 0), 0)
        emit(ap, ap.mission_ack_encode(ids.GCS_SYSID, ids.GCS_COMPID,
                                       mavlink2.MAV_MISSION_ACCEPTED, 0), 0)
    steps = int(round(duration_s * rate_hz))
    tele_every = max(int(round(rate_hz / telemetry_hz)), 1)
    second_every = max(int(round(rate_hz)), 1)
    radius, speed, depth = 20.0, 1.5, 3.0
    lat0, lon0 = ORIGIN_DEG
    for k in range(1, steps + 1):
        t_ns = int(round(k * 1e9 / rate_hz))
        ms, us = t_ns // 1_000_000, t_ns // 1_000
        t = t_ns / 1e9
        a = speed * t / radius
        n_, e_ = radius * math.sin(a), radius * (1 - math.cos(a))
        vn, ve = speed * math.cos(a), speed * math.sin(a)
        yaw = math.atan2(ve, vn)
        roll, pitch = 0.02 * math.sin(t), -0.01
        lat = lat0 + math.degrees(n_ / 6378137.0)
        lon = lon0 + math.degrees(e_ / (6378137.0 * math.cos(math.radians(lat0))))
        gpi = dict(time_boot_ms=ms, lat=int(lat * 1e7), lon=int(lon * 1e7), alt=-depth * 1000,
                   relative_alt=int(-depth * 1000), vx=int(vn * 100), vy=int(ve * 100), vz=0,
                   hdg=int(math.degrees(yaw) % 360 * 100))
        emit(sim, sim.local_position_ned_encode(ms, n_, e_, depth, vn, ve, 0.0), t_ns)
        emit(sim, sim.attitude_encode(ms, roll, pitch, yaw, 0.0, 0.0, speed / radius), t_ns)
        emit(sim, sim.global_position_int_encode(**{**gpi, "alt": int(gpi["alt"])}), t_ns)
        tau_u, tau_r = 20.0 + math.sin(t), 2.0 * math.cos(t)
        emit(ap, ap.hil_actuator_controls_encode(us, [tau_u, tau_r] + [0.0] * 14,
                                                 mavlink2.MAV_MODE_FLAG_AUTO_ENABLED, 0), t_ns)
        if k % tele_every == 0:
            emit(ap, ap.sys_status_encode(0, 0, 0, 100, 16000, 100, 90, 0, 0, 0, 0, 0, 0),
                 t_ns)
            emit(ap, ap.local_position_ned_encode(ms, n_, e_, depth, vn, ve, 0.0), t_ns)
            emit(ap, ap.attitude_encode(ms, roll, pitch, yaw, 0.0, 0.0, speed / radius), t_ns)
            emit(ap, ap.global_position_int_encode(**{**gpi, "alt": int(gpi["alt"])}), t_ns)
            a_ref = a + 0.05
            emit(ap, ap.position_target_local_ned_encode(
                ms, mavlink2.MAV_FRAME_LOCAL_NED, 0, radius * math.sin(a_ref),
                radius * (1 - math.cos(a_ref)), depth, speed * math.cos(a_ref),
                speed * math.sin(a_ref), 0.0, 0.0, 0.0, 0.0, yaw + 0.05, speed / radius),
                t_ns)
            emit(ap, ap.nav_controller_output_encode(roll, pitch, int(math.degrees(yaw)),
                                                     int(math.degrees(yaw)), 5, 0.0, 0.0, 0.1),
                 t_ns)
            emit(ap, ap.mission_current_encode(1), t_ns)
            for name, value in ((b"s1", 0.01 * math.sin(t)), (b"s2", 0.02 * math.cos(t)),
                                (b"tau_u", tau_u), (b"tau_r", tau_r)):
                emit(ap, ap.named_value_float_encode(ms, name, value), t_ns)
        if k % second_every == 0:
            heartbeats(t_ns)
            emit(sim, sim.system_time_encode(0, ms), t_ns)
            emit(ap, ap.home_position_encode(int(lat0 * 1e7), int(lon0 * 1e7), 0, 0.0, 0.0,
                                             0.0, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, us),
                 t_ns)
            emit(ap, ap.gps_global_origin_encode(int(lat0 * 1e7), int(lon0 * 1e7), 0, us),
                 t_ns)
            emit(ap, ap.statustext_encode(mavlink2.MAV_SEVERITY_INFO,
                                          f"t={t:.0f} s on track".encode(), 0, 0), t_ns)
    return out


def expected_log_times(msgs: Iterable[SentMessage],
                       sources: Iterable[tuple[int, int]] = (
                           (ids.SIM_SYSID, ids.SIM_COMPID),
                           (ids.VEHICLE_SYSID, ids.VEHICLE_COMPID))) -> list[int]:
    """Log times the time rule of :mod:`gcs_tools.mcaplog` gives ``msgs`` received in order."""
    trusted = frozenset(sources)
    now = 0
    out = []
    for m in msgs:
        if m.time_field_ns is not None and (m.sysid, m.compid) in trusted:
            now = max(now, m.time_field_ns)
        out.append(now)
    return out


def send_session(msgs: Sequence[SentMessage], target: tuple[str, int],
                 realtime_factor: float | None = None, rate_msgs_s: float | None = None,
                 sock: socket.socket | None = None, stop: threading.Event | None = None,
                 on_sent=None) -> float:
    """Send ``msgs`` to ``target`` (loopback), one per datagram, paced; return wall seconds.

    Pacing: by sim time at ``realtime_factor`` x real time, or at ``rate_msgs_s`` messages
    per second, or as fast as possible if neither. ``on_sent(i, wall_monotonic)`` is called
    after message ``i`` is sent (for loss-window bookkeeping); ``stop`` ends early.
    """
    target = (check_loopback(target[0]), int(target[1]))
    own = sock is None
    if own:
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.bind((ids.LOOPBACK, 0))
    start = time.perf_counter()
    try:
        for i, m in enumerate(msgs):
            if stop is not None and not i & 255 and stop.is_set():
                break
            if realtime_factor is not None:
                due = m.sim_time_ns / 1e9 / realtime_factor
            elif rate_msgs_s is not None:
                due = i / rate_msgs_s
            else:
                due = 0.0
            lag = due - (time.perf_counter() - start)
            if lag > 0.001:
                time.sleep(lag)
            try:
                sock.sendto(m.data, target)
            except OSError:
                pass
            if on_sent is not None:
                on_sent(i, time.monotonic())
    finally:
        if own:
            sock.close()
    return time.perf_counter() - start


class LoggerProcess:
    """``auv-gcs log`` in a subprocess; always killed on exit of the ``with`` block.

    Parameters
    ----------
    out : Path
        MCAP file to write.
    args : sequence of str
        Further ``auv-gcs log`` arguments (``--udp``, ``--bind-port``, ...).
    """

    def __init__(self, out: Path, args: Sequence[str] = ()) -> None:
        self.cmd = [sys.executable, "-m", "gcs_tools.cli", "log", "--out", str(out),
                    *args]
        self.proc: subprocess.Popen | None = None
        self.stderr = ""

    def __enter__(self) -> LoggerProcess:
        self.proc = subprocess.Popen(self.cmd, stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True)
        return self

    def send_signal(self, signum: int) -> None:
        self.proc.send_signal(signum)

    def wait(self, timeout: float = 20.0) -> int:
        """Wait for exit, collect stderr, return the exit status."""
        _out, self.stderr = self.proc.communicate(timeout=timeout)
        return self.proc.returncode

    def stop(self, signum: int = signal.SIGINT, timeout: float = 20.0) -> int:
        self.send_signal(signum)
        return self.wait(timeout)

    def __exit__(self, *exc) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.kill()
            self.proc.communicate(timeout=10)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python tests/mcap_doubles.py")
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("relay", help="run a loopback relay until killed")
    r.add_argument("--port", type=int, required=True)
    args = ap.parse_args(argv)
    if args.cmd == "relay":
        relay = LoopbackRelay(args.port)
        try:
            relay.serve_forever()
        except KeyboardInterrupt:
            pass
        finally:
            relay.sock.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
