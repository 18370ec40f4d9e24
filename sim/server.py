"""The `auv-sim` process: owns the UDP port, relays datagrams, integrates the plant.

Network: the sim binds 127.0.0.1:<port>. Every datagram it receives is relayed unchanged
to every other peer heard from within ``peer_timeout_s`` (a MAVLink hub), so the
autopilot and any number of ground stations share one network by sending to this port.

Per step the sim sends one datagram with LOCAL_POSITION_NED and ATTITUDE (time_boot_ms =
sim time) to every peer; GLOBAL_POSITION_INT at 10 Hz and SYSTEM_TIME at 1 Hz of sim time;
HEARTBEAT at 1 Hz wall time, as MAV_TYPE_ONBOARD_CONTROLLER / MAV_AUTOPILOT_INVALID so no
ground station takes the sim for the vehicle. It applies HIL_ACTUATOR_CONTROLS (mapping in
:mod:`autopilot.link.hil`).

Clock modes: real time; ``speedup`` N (the same loop paced N times faster); lockstep
(step k is integrated only after the command whose ``time_usec`` is the sim time of step
k arrived; before the first command the sim holds step 0 and re-sends it every 0.1 s),
optionally also paced to at most ``max_speedup`` times real time.
No command for ``command_timeout_s``: actuators zeroed, a STATUSTEXT, and (lockstep) the
sim free-runs in real time until a command for the current step arrives.
"""

from __future__ import annotations

import math
import random
import socket
import sys
import time
from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mavlink2

from autopilot.geo import ned_to_latlon
from autopilot.link import fastcodec, ids
from autopilot.link.hil import decode_controls, sim_time_usec
from autopilot.link.udp import set_buffers, wait_readable
from autopilot.model.dynamics import State
from sim.config import SimSettings
from sim.plant import Plant

MSG_HIL_ACTUATOR_CONTROLS = mavlink2.MAVLINK_MSG_ID_HIL_ACTUATOR_CONTROLS
HOLD_RESEND_S = 0.1


@dataclass
class SimStats:
    steps: int = 0
    rx_datagrams: int = 0
    relayed: int = 0
    commands: int = 0
    bad_frames: int = 0
    rejected_commands: int = 0
    command_losses: int = 0


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def _peek_msgid(data: bytes) -> int:
    """Message id of the first frame of a datagram (-1 if it is not a MAVLink frame)."""
    if len(data) >= 10 and data[0] == 0xFD:
        return data[7] | (data[8] << 8) | (data[9] << 16)
    if len(data) >= 6 and data[0] == 0xFE:
        return data[5]
    return -1


class SimServer:
    """The simulator loop. ``run()`` blocks until ``stop()`` or the configured duration."""

    def __init__(self, settings: SimSettings, plant: Plant, log=None) -> None:
        self.s = settings
        self.plant = plant
        self.log = log if log is not None else (lambda text: print(text, file=sys.stderr))
        self.dt = settings.dt
        self.x: State = (settings.initial_x_m, settings.initial_y_m,
                         math.radians(settings.initial_yaw_deg), 0.0, 0.0, 0.0)
        self.k = 0
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        set_buffers(self.sock)
        self.sock.bind((ids.LOOPBACK, settings.port))
        self.sock.setblocking(False)
        self.peers: dict[tuple[str, int], float] = {}
        self.mav = mavlink2.MAVLink(None, srcSystem=ids.SIM_SYSID, srcComponent=ids.SIM_COMPID)
        self.parser = mavlink2.MAVLink(None)
        self.parser.robust_parsing = True
        self.rng = random.Random(settings.seed)
        self.stats = SimStats()
        self.cmd = (0.0, 0.0)
        self.cmd_step: int | None = None      # step whose command is held in self.cmd
        self.last_cmd_wall: float | None = None
        self.commands_lost = False
        self.synced = False                   # lockstep: received a command for a step
        self._running = False
        self.lockstep_wall: float | None = None   # wall time from first to last synced step
        self.lockstep_steps = 0
        self._next_hb = 0.0
        self._next_gpi_k = 0
        self._next_systime_k = 0
        self.start_unix = time.time()

    # -- network -------------------------------------------------------------------------
    @property
    def port(self) -> int:
        return self.sock.getsockname()[1]

    def _send_all(self, data: bytes, exclude=None) -> None:
        for addr in self.peers:
            if addr != exclude:
                try:
                    self.sock.sendto(data, addr)
                except OSError:
                    pass

    def _expire_peers(self, now: float) -> None:
        dead = [a for a, seen in self.peers.items() if now - seen > self.s.peer_timeout_s]
        for a in dead:
            del self.peers[a]

    def service(self, timeout: float, spin_s: float = 0.0) -> None:
        """Receive and relay every waiting datagram, waiting up to ``timeout`` s (the first
        ``spin_s`` of it polling)."""
        if timeout > 0 and not wait_readable(self.sock, timeout, spin_s):
            return
        now = time.monotonic()
        while True:
            try:
                data, addr = self.sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                return
            except ConnectionResetError:
                continue
            self.stats.rx_datagrams += 1
            if addr not in self.peers and addr[0] != ids.LOOPBACK:
                continue  # only loopback peers exist on this network
            self.peers[addr] = now
            self._send_all(data, exclude=addr)
            self.stats.relayed += max(0, len(self.peers) - 1)
            msgid = _peek_msgid(data)
            if msgid == MSG_HIL_ACTUATOR_CONTROLS:
                fast = fastcodec.decode_hil(data)
                if fast is not None:
                    if fast[0] == ids.VEHICLE_SYSID:
                        self._apply_command(fast[1], fast[2], now)
                else:
                    self._handle_command_datagram(data, now)

    def _handle_command_datagram(self, data: bytes, now: float) -> None:
        """Slow path: pymavlink decodes a datagram the fast codec did not take."""
        try:
            msgs = self.parser.parse_buffer(data) or []
        except Exception:
            self.stats.bad_frames += 1
            self.parser = mavlink2.MAVLink(None)
            self.parser.robust_parsing = True
            return
        for m in msgs:
            if m.get_type() != "HIL_ACTUATOR_CONTROLS":
                if m.get_type() == "BAD_DATA":
                    self.stats.bad_frames += 1
                continue
            if m.get_srcSystem() == ids.VEHICLE_SYSID:
                self._apply_command(m.time_usec, m.controls, now)

    def _apply_command(self, time_usec: int, controls, now: float) -> None:
        tau_u, tau_r, ok = decode_controls(controls)
        if not ok:
            self.stats.rejected_commands += 1
            self._statustext(mavlink2.MAV_SEVERITY_WARNING,
                             "sim: non-finite actuator command ignored")
            return
        self.stats.commands += 1
        self.cmd = (tau_u, tau_r)
        # The autopilot only knows sim time to the millisecond (time_boot_ms), so the
        # command belongs to the step whose time is nearest (exact for rates <= 1 kHz).
        self.cmd_step = round(time_usec * self.s.rate_hz / 1e6)
        self.last_cmd_wall = now
        if self.commands_lost and self.s.clock != "lockstep":
            self.commands_lost = False
            self._statustext(mavlink2.MAV_SEVERITY_INFO, "sim: actuator commands resumed")

    # -- emission ------------------------------------------------------------------------
    def _pack(self, msg) -> bytes:
        """Pack with this sender's sequence number and advance it (pack() alone does not)."""
        data = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) % 256
        return data

    def _statustext(self, severity: int, text: str) -> None:
        msg = self.mav.statustext_encode(severity, text.encode()[:50])
        self._send_all(self._pack(msg))
        self.log(text)

    def _heartbeat(self) -> None:
        msg = self.mav.heartbeat_encode(mavlink2.MAV_TYPE_ONBOARD_CONTROLLER,
                                        mavlink2.MAV_AUTOPILOT_INVALID, 0, 0,
                                        mavlink2.MAV_STATE_ACTIVE)
        self._send_all(self._pack(msg))

    def measured(self) -> tuple[float, float, float]:
        """Emitted (x, y, psi): the state plus the configured measurement noise."""
        x, y, psi = self.x[0], self.x[1], self.x[2]
        if self.s.position_noise_m > 0:
            x += self.rng.gauss(0.0, self.s.position_noise_m)
            y += self.rng.gauss(0.0, self.s.position_noise_m)
        if self.s.yaw_noise_rad > 0:
            psi += self.rng.gauss(0.0, self.s.yaw_noise_rad)
        return x, y, psi

    def emit_state(self) -> None:
        """LOCAL_POSITION_NED + ATTITUDE of the current step, one datagram to every peer."""
        _, _, psi_true, u, v, r = self.x
        x, y, psi = self.measured()
        c, s = math.cos(psi_true), math.sin(psi_true)
        vx, vy = u * c - v * s, u * s + v * c
        tms = int(round(self.k * self.dt * 1000.0))
        mav = self.mav
        buf = fastcodec.encode_state(mav.seq, ids.SIM_SYSID, ids.SIM_COMPID, tms, x, y,
                                     self.s.depth_m, vx, vy, _wrap(psi), r)
        mav.seq = (mav.seq + 2) % 256
        self._send_all(buf)
        extra = b""
        if self.k >= self._next_gpi_k:
            self._next_gpi_k = self.k + max(1, round(self.s.rate_hz / 10.0))
            lat, lon = ned_to_latlon(x, y, self.s.origin_lat_deg, self.s.origin_lon_deg)
            hdg = int(round(math.degrees(psi) % 360.0 * 100)) % 36000
            extra += self._pack(mav.global_position_int_encode(
                tms, int(round(lat * 1e7)), int(round(lon * 1e7)),
                int(round(-self.s.depth_m * 1000)), int(round(-self.s.depth_m * 1000)),
                int(round(vx * 100)), int(round(vy * 100)), 0, hdg))
        if self.k >= self._next_systime_k:
            self._next_systime_k = self.k + max(1, round(self.s.rate_hz))
            unix_us = int(self.start_unix * 1e6) + sim_time_usec(self.k * self.dt)
            extra += self._pack(mav.system_time_encode(unix_us, tms))
        if extra:   # separate datagram: the state datagram stays on the fast path
            self._send_all(extra)

    # -- stepping ------------------------------------------------------------------------
    @property
    def t(self) -> float:
        return self.k * self.dt

    def step(self, tau: tuple[float, float]) -> None:
        """Integrate step k with ``tau`` held, advance to k + 1 and emit the new state."""
        x = self.plant.step(self.t, self.x, tau[0], tau[1], self.dt, self.s.substeps)
        if not math.isfinite(x[0] + x[1] + x[2] + x[3] + x[4] + x[5]):  # NaN/inf propagate
            self._statustext(mavlink2.MAV_SEVERITY_CRITICAL,
                             "sim: non-finite state, vehicle stopped")
            x = (self.x[0], self.x[1], self.x[2], 0.0, 0.0, 0.0)
        self.x = x
        self.k += 1
        self.stats.steps += 1
        self.emit_state()

    def _command_for_realtime(self, now: float) -> tuple[float, float]:
        if self.last_cmd_wall is None:
            return (0.0, 0.0)
        if now - self.last_cmd_wall > self.s.command_timeout_s:
            self._lose_commands()
            return (0.0, 0.0)
        return self.cmd

    def _lose_commands(self) -> None:
        if not self.commands_lost:
            self.commands_lost = True
            self.stats.command_losses += 1
            self._statustext(mavlink2.MAV_SEVERITY_WARNING,
                             f"sim: no actuator command for {self.s.command_timeout_s:g} s,"
                             " actuators zeroed")

    def stop(self) -> None:
        self._running = False

    def _done(self) -> bool:
        return self.s.duration_s is not None and self.t >= self.s.duration_s - 1e-9

    def run(self) -> SimStats:
        """Run until :meth:`stop` (or ``duration_s`` of sim time)."""
        self._running = True
        s = self.s
        speed = f" x{s.speedup:g}" if s.clock == "speedup" else (
            f" at most x{s.max_speedup:g}" if s.max_speedup else "")
        self.log(f"auv-sim: {self.plant.vehicle.name} on 127.0.0.1:{self.port}, "
                 f"{s.clock}{speed}, {s.rate_hz:g} Hz")
        lockstep = s.clock == "lockstep"
        spin = s.spin_us * 1e-6
        period = self.dt / (s.speedup if s.clock == "speedup" else 1.0)
        paced = self.dt / s.max_speedup if lockstep and s.max_speedup else None
        self.emit_state()
        next_step = time.monotonic() + period
        last_hold_send = time.monotonic()
        wait_start = first_sync = next_paced = time.monotonic()
        while self._running and not self._done():
            now = time.monotonic()
            if now >= self._next_hb:
                self._next_hb = now + 1.0
                self._heartbeat()
                self._expire_peers(now)
            if lockstep:
                if self.cmd_step == self.k:
                    if paced is not None and self.synced and now < next_paced:
                        self._serve_until(next_paced)   # relay while the pace holds us
                        continue
                    if self.commands_lost:
                        self.commands_lost = False
                        self._statustext(mavlink2.MAV_SEVERITY_INFO, "sim: lockstep resumed")
                    if not self.synced:
                        self.synced = True
                        first_sync = next_paced = now
                    if paced is not None:
                        next_paced += paced
                        if now - next_paced > 0.5:     # fell far behind: don't catch up
                            next_paced = now + paced
                    self.step(self.cmd)
                    self.lockstep_steps += 1
                    wait_start = time.monotonic()
                    self.lockstep_wall = wait_start - first_sync
                    continue
                if not self.synced:
                    # Hold step 0 until an autopilot answers; re-send for late joiners.
                    if now - last_hold_send >= HOLD_RESEND_S:
                        last_hold_send = now
                        self.emit_state()
                    self.service(min(HOLD_RESEND_S, max(0.0, self._next_hb - now)))
                    continue
                if not self.commands_lost:
                    if now - wait_start < s.command_timeout_s:
                        self.service(min(s.command_timeout_s - (now - wait_start),
                                         max(0.0, self._next_hb - now)), spin)
                        continue
                    self._lose_commands()
                    next_step = now
            # Real-time pacing (also lockstep free-run without commands).
            if now >= next_step:
                tau = (0.0, 0.0) if lockstep else self._command_for_realtime(now)
                self.step(tau)
                next_step += period
                if now - next_step > 0.5:        # fell far behind: don't try to catch up
                    next_step = now + period
                continue
            self._serve_until(next_step)
        self._running = False
        return self.stats

    def _serve_until(self, deadline: float) -> None:
        """Relay datagrams until the monotonic time ``deadline`` (s), sleeping in select()
        but for the last millisecond, which is busy-waited for low jitter."""
        wait = deadline - time.monotonic()
        if wait > 0.002:
            self.service(wait - 0.001)
        else:
            self.service(0.0)
            while time.monotonic() < deadline:
                pass

    def close(self) -> None:
        self.sock.close()
