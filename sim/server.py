"""The `auv-sim` process: owns the UDP port, relays datagrams, integrates the plant.

Network: the sim binds 127.0.0.1:<port>. Every datagram it receives is relayed unchanged
to every other peer heard from within ``peer_timeout_s`` (a MAVLink hub), so the
autopilot and ground stations share one network by sending to this port. The hub
(:mod:`sim.hub`) registers at most ``max_peers`` peers (default 32; a new one evicts the
least recently heard, never the vehicle), limits each peer's input to ``peer_rate_hz``
datagrams per second of sim or wall time (burst ``peer_burst``), and relays from a bounded
queue in bounded chunks between physics steps, so no burst of traffic delays a step by
more than one chunk.

Per step the sim sends one datagram with LOCAL_POSITION_NED and ATTITUDE (time_boot_ms =
sim time) to every peer; GLOBAL_POSITION_INT at 10 Hz and SYSTEM_TIME at 1 Hz of sim time;
HEARTBEAT at 1 Hz wall time (and at once to a new peer), as MAV_TYPE_ONBOARD_CONTROLLER /
MAV_AUTOPILOT_INVALID so no ground station takes the sim for the vehicle, its
``custom_mode`` announcing the plant's actuator interface. It applies HIL_ACTUATOR_CONTROLS
(the wire contract of :mod:`autopilot.link.hil`) to any :class:`sim.plant.Plant`: forces
for the force-input plant, shaft and rudder fractions for a truth model; a command whose
interface marker is not the plant's is refused (actuators kept as they were, a STATUSTEXT
saying why), never flown. A plant with actuator states (a truth model) also reports its
actual shaft speed and rudder angle in ACTUATOR_OUTPUT_STATUS every
``actuator_report_steps`` steps. With sensor errors (:class:`sim.truth.SensorModel`) the
emitted position, heading, body velocity (as NED velocity rotated by the emitted heading)
and yaw rate are the measurement; without, the truth. With sensor errors the sim also
emits, each step, the sensor samples due (DVL, AHRS, position fixes as messages of their
own components) before the state and its ground truth after it
(:mod:`sim.sensor_link`).

Signing (``key``, :mod:`autopilot.link.signing`): the sim signs every frame it emits,
integrates only HIL_ACTUATOR_CONTROLS whose signature verifies with a new timestamp, and
reports the rejected ones in a STATUSTEXT at most every 10 s; it still relays every
datagram unchanged (the receivers verify). It binds ``host`` (default 127.0.0.1); another
address only as :func:`autopilot.link.udp.listen_policy` allows (a key, or ``insecure``,
whose warning is then repeated every :data:`INSECURE_WARNING_S`).

Clock modes: real time; ``speedup`` N (the same loop paced N times faster); lockstep
(step k is integrated only after the command whose ``time_usec`` is the sim time of step
k arrived; before the first command the sim holds step 0 and re-sends it every 0.1 s),
optionally also paced to at most ``max_speedup`` times real time.
Command timeout: in real time and ``speedup``, the last command acts for at most
``command_timeout_s`` of sim time (counted in steps from the step at which it arrived), so
a dead autopilot's command acts equally long at any speed-up; then the actuators are
zeroed and a STATUSTEXT sent. In lockstep no step ever uses a stale command: a step waits
up to ``command_timeout_s`` of wall time (sim time stands still while it waits) for its own
command, then the sim free-runs in real time with zero actuators until a command for the
current step arrives.
"""

from __future__ import annotations

import math
import random
import select
import socket
import sys
import time
from array import array
from dataclasses import dataclass
from typing import Any

from pymavlink.dialects.v20 import common as mavlink2

from autopilot.geo import ned_to_latlon
from autopilot.link import fastcodec, hil, ids, statustext
from autopilot.link.frame import msgid as frame_msgid
from autopilot.link.hil import sim_time_usec
from autopilot.link.signing.clock import SigningClock
from autopilot.link.signing.signer import Signer
from autopilot.link.signing.verifier import Verifier
from autopilot.link.udp import (
    is_loopback,
    listen_policy,
    new_link_id,
    new_parser,
    parse_datagram,
    set_buffers,
    wait_readable,
)
from sim.config import SimSettings
from sim.hub import RELAY_CHUNK, Hub, HubStats
from sim.plant import Plant
from sim.sensor_link import SensorLink
from sim.truth import SensorParams

MSG_HIL_ACTUATOR_CONTROLS = mavlink2.MAVLINK_MSG_ID_HIL_ACTUATOR_CONTROLS
HOLD_RESEND_S = 0.1
INSECURE_WARNING_S = 30.0
"""How often (wall s) an unsigned sim on a non-loopback address repeats its warning."""


@dataclass
class SimStats(HubStats):
    """The hub's counters (:class:`sim.hub.HubStats`) and the sim's own."""

    steps: int = 0
    commands: int = 0
    bad_frames: int = 0
    rejected_commands: int = 0
    command_losses: int = 0


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


class SimServer:
    """The simulator loop. ``run()`` blocks until ``stop()`` or the configured duration.

    ``clock`` is the wall clock (s, monotonic); ``timing`` records the wall time of every
    real-time step for :meth:`timing_report`. ``key`` signs the link (see the module);
    ``host`` is the address bound, refused (ValueError, before any socket exists) unless
    loopback, signed or ``insecure``.
    """

    def __init__(self, settings: SimSettings, plant: Plant, log=None,
                 clock=time.monotonic, timing: bool = False,
                 sensors: SensorParams | None = None, key: bytes | None = None,
                 host: str = ids.LOOPBACK, insecure: bool = False) -> None:
        self.insecure_warning = listen_policy(host, key is not None, insecure)
        self.s = settings
        self.plant = plant
        self.log = log if log is not None else (lambda text: print(text, file=sys.stderr))
        self.clock = clock
        self.dt = settings.dt
        # 6 states for a force plant, 8 with the actuators (shaft, rudder) of a truth model
        self.x: Any = plant.start_state((
            settings.initial_x_m, settings.initial_y_m, math.radians(settings.initial_yaw_deg),
            settings.initial_speed_m_s, 0.0, 0.0))
        self.interface = plant.interface
        self._decode = hil.decoder(plant.interface)
        self.actuated = plant.interface == hil.INTERFACE_ACTUATORS
        self.sensors = SensorLink(sensors, settings.depth_m) \
            if sensors is not None and not sensors.exact else None
        if self.sensors is not None and (settings.position_noise_m > 0
                                         or settings.yaw_noise_rad > 0):
            raise ValueError("sensor errors: give either the sensor model's options or "
                             "position_noise_m / yaw_noise_rad, not both")
        self._refusal_said = False
        self.k = 0
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        set_buffers(self.sock)
        self.sock.bind((host, settings.port))
        self.sock.setblocking(False)
        self.host = host
        self.mav = mavlink2.MAVLink(None, srcSystem=ids.SIM_SYSID, srcComponent=ids.SIM_COMPID)
        self.parser = new_parser()
        self.text_ids = statustext.TextIds()
        self.rng = random.Random(settings.seed)
        self.stats = SimStats()
        self.hub = Hub(self.sock, self.dt, max_peers=settings.max_peers,
                       peer_timeout_s=settings.peer_timeout_s, rate_hz=settings.peer_rate_hz,
                       burst=settings.peer_burst, clock=clock, log=self.log, stats=self.stats,
                       loopback_only=is_loopback(host))
        self.peers = self.hub.peers
        self._send_all = self.hub.send_all    # the sim's own datagrams, to every peer
        self.signer: Signer | None = None
        self.verifier: Verifier | None = None
        if key is not None:
            signing_clock = SigningClock(time.time)
            self.signer = Signer(key, signing_clock, new_link_id())
            self.verifier = Verifier(key, signing_clock)
            sign, send_all = self.signer.sign_datagram, self.hub.send_all
            self._send_all = lambda data: send_all(sign(data))
        self._next_insecure_warning = 0.0
        self.cmd = (0.0, 0.0)
        self.cmd_step: int | None = None      # step whose command is held in self.cmd
        self.last_cmd_k: int | None = None    # step at which the last command arrived
        self.commands_lost = False
        self.synced = False                   # lockstep: received a command for a step
        self._running = False
        self.lockstep_wall: float | None = None   # wall time from first to last synced step
        self.lockstep_steps = 0
        self.step_due = array("d") if timing else None    # real time: scheduled wall time
        self.step_wall = array("d") if timing else None   # and actual wall time of a step
        self._next_hb = 0.0
        self._next_gpi_k = 0
        self._next_systime_k = 0
        self.start_unix = time.time()

    # -- network -------------------------------------------------------------------------
    @property
    def port(self) -> int:
        return self.sock.getsockname()[1]

    def service(self, timeout: float, spin_s: float = 0.0) -> None:
        """Relay queued datagrams, receive waiting ones (applying actuator commands) and
        queue them for relaying, waiting up to ``timeout`` s for one (the first ``spin_s``
        of it polling). Bounded work: at least one relay chunk while the queue is not
        empty and the step's relay budget lasts, more only while nothing is waiting to be
        read and time remains, then at most one receive batch (:mod:`sim.hub`)."""
        hub = self.hub
        if hub.queue:
            clock = self.clock
            end = clock() + timeout
            if hub.relay(RELAY_CHUNK):
                poll = select.select
                sock = (self.sock,)
                while (hub.queue and clock() < end and not poll(sock, (), (), 0.0)[0]
                       and hub.relay(RELAY_CHUNK)):
                    pass
            timeout = end - clock()
        if timeout > 0 and not wait_readable(self.sock, timeout, spin_s):
            return
        n_peers = len(self.peers)
        hub.receive(self.k, self._on_datagram)
        if len(self.peers) > n_peers:
            self._heartbeat()     # a new peer learns the plant's interface at once

    def _on_datagram(self, data: bytes, addr) -> None:
        """An accepted datagram: apply it if it is the vehicle's actuator command (with a
        key: only its frames that verify)."""
        if frame_msgid(data) == MSG_HIL_ACTUATOR_CONTROLS:    # the first frame's
            if self.verifier is not None:
                data = self.verifier.filter(data)
                if not data:
                    return
            fast = fastcodec.decode_hil(data)
            if fast is not None:
                if fast[0] == ids.VEHICLE_SYSID:
                    self._apply_command(fast[1], fast[2], addr)
            else:
                self._handle_command_datagram(data, addr)

    def _handle_command_datagram(self, data: bytes, addr) -> None:
        """Slow path: pymavlink decodes a datagram the fast codec did not take."""
        msgs, bad = parse_datagram(self.parser, data)
        self.stats.bad_frames += bad
        for m in msgs:
            if m.get_type() != "HIL_ACTUATOR_CONTROLS":
                continue
            if m.get_srcSystem() == ids.VEHICLE_SYSID:
                self._apply_command(m.time_usec, m.controls, addr)

    def _apply_command(self, time_usec: int, controls, addr) -> None:
        err = hil.pairing_error(hil.controls_interface(controls), self.interface)
        if err is not None:
            # Never flown: the actuators keep their command, lockstep does not advance.
            self.stats.rejected_commands += 1
            if not self._refusal_said:
                self._refusal_said = True
                self.log(f"sim: refused HIL_ACTUATOR_CONTROLS: {err}")
                self._statustext(mavlink2.MAV_SEVERITY_CRITICAL, "sim: " + err)
            return
        a, b, ok = self._decode(controls)
        if not ok:
            self.stats.rejected_commands += 1
            self._statustext(mavlink2.MAV_SEVERITY_WARNING,
                             "sim: non-finite actuator command ignored")
            return
        self.stats.commands += 1
        self.cmd = (a, b)
        # The autopilot only knows sim time to the millisecond (time_boot_ms), so the
        # command belongs to the step whose time is nearest (exact for rates <= 1 kHz).
        self.cmd_step = round(time_usec * self.s.rate_hz / 1e6)
        self.last_cmd_k = self.k
        self.hub.pinned = addr        # the vehicle: never evicted by the peer limit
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
        """STATUSTEXT to every peer (in chunks if longer than 50 characters), and the log."""
        for msg in statustext.encode(text, severity, self.text_ids):
            self._send_all(self._pack(msg))
        self.log(text)

    def _signing_duties(self, now: float) -> None:
        """Once a second: report rejected commands (at most every 10 s, the verifier's
        rule) and repeat the insecure-listening warning every :data:`INSECURE_WARNING_S`."""
        if self.verifier is not None:
            text = self.verifier.report(now)
            if text is not None:
                self._statustext(mavlink2.MAV_SEVERITY_WARNING, f"sim: {text}")
        if self.insecure_warning is not None and now >= self._next_insecure_warning:
            self._next_insecure_warning = now + INSECURE_WARNING_S
            self._statustext(mavlink2.MAV_SEVERITY_CRITICAL, f"sim: {self.insecure_warning}")

    def _heartbeat(self) -> None:
        msg = self.mav.heartbeat_encode(mavlink2.MAV_TYPE_ONBOARD_CONTROLLER,
                                        mavlink2.MAV_AUTOPILOT_INVALID, 0,
                                        hil.sim_custom_mode(self.interface),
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
        tms = int(round(self.k * self.dt * 1000.0))
        if self.sensors is not None:
            (x, y, psi, u, v, r), samples = self.sensors.frames(self.k, self.t, self.x)
            psi_v = psi            # the body velocity as the vehicle measures it
            if samples:            # before the state that makes the vehicle use them
                self._send_all(samples)
        else:
            _, _, psi_v, u, v, r = self.x[:6]
            x, y, psi = self.measured()
        c, s = math.cos(psi_v), math.sin(psi_v)
        vx, vy = u * c - v * s, u * s + v * c
        mav = self.mav
        buf = fastcodec.encode_state(mav.seq, ids.SIM_SYSID, ids.SIM_COMPID, tms, x, y,
                                     self.s.depth_m, vx, vy, _wrap(psi), r, self.signer)
        mav.seq = (mav.seq + 2) % 256
        self.hub.send_all(buf)          # signed as it was encoded
        if self.sensors is not None:    # the truth, for loggers (sim/sensor_link.py)
            self.hub.send_all(self.sensors.truth(tms, self.x, self.signer))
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
        if self.actuated and self.k % self.s.actuator_report_steps == 0:
            rudder_deg, shaft_rpm = self.plant.actuators(self.x)
            report = fastcodec.encode_actuator_status(
                mav.seq, ids.SIM_SYSID, ids.SIM_COMPID, *hil.encode_actuator_status(
                    self.t, shaft_rpm, rudder_deg))
            mav.seq = (mav.seq + 1) % 256
            if extra:
                self._send_all(extra)
            # its own datagram, which the vehicle can drop unread (autopilot/vehicle/cli.py)
            self._send_all(report)
        elif extra:   # separate datagram: the state datagram stays on the fast path
            self._send_all(extra)

    # -- stepping ------------------------------------------------------------------------
    @property
    def t(self) -> float:
        return self.k * self.dt

    def step(self, tau: tuple[float, float]) -> None:
        """Integrate step k with ``tau`` held, advance to k + 1 and emit the new state."""
        x: Any = self.plant.step(self.t, self.x, tau[0], tau[1], self.dt, self.s.substeps)
        if not math.isfinite(sum(x)):  # NaN/inf propagate
            self._statustext(mavlink2.MAV_SEVERITY_CRITICAL,
                             "sim: non-finite state, vehicle stopped")
            x = (self.x[0], self.x[1], self.x[2], 0.0, 0.0, 0.0) + (0.0,) * (len(x) - 6)
        self.x = x
        self.k += 1
        self.stats.steps += 1
        self.hub.new_step()
        self.emit_state()

    def _command_for_realtime(self) -> tuple[float, float]:
        """The command for step k (real time, speed-up): the last one received, if step k
        ends within ``command_timeout_s`` of sim time of the step it arrived at."""
        if self.last_cmd_k is None:
            return (0.0, 0.0)
        if (self.k + 1 - self.last_cmd_k) * self.dt > self.s.command_timeout_s + 1e-9:
            self._lose_commands()
            return (0.0, 0.0)
        return self.cmd

    def _lose_commands(self) -> None:
        if not self.commands_lost:
            self.commands_lost = True
            self.stats.command_losses += 1
            self._statustext(mavlink2.MAV_SEVERITY_WARNING,
                             f"sim: no actuator command for {self.s.command_timeout_s:g} s"
                             + (" (wall)" if self.s.clock == "lockstep" else " of sim time")
                             + ", actuators zeroed")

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
        self.log(f"auv-sim: {self.plant.name} ({self.interface}) on "
                 f"{self.host}:{self.port}, {s.clock}{speed}, {s.rate_hz:g} Hz"
                 + (", signed" if self.verifier is not None else ""))
        lockstep = s.clock == "lockstep"
        spin = s.spin_us * 1e-6
        period = self.dt / (s.speedup if s.clock == "speedup" else 1.0)
        paced = self.dt / s.max_speedup if lockstep and s.max_speedup else None
        clock = self.clock
        self.emit_state()
        next_step = clock() + period
        last_hold_send = clock()
        wait_start = first_sync = next_paced = clock()
        while self._running and not self._done():
            now = clock()
            if now >= self._next_hb:
                self._next_hb = now + 1.0
                self.hub.expire(now)
                self._heartbeat()
                self._signing_duties(now)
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
                    wait_start = clock()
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
                if self.step_due is not None and self.step_wall is not None:
                    self.step_due.append(next_step)
                    self.step_wall.append(now)
                tau = (0.0, 0.0) if lockstep else self._command_for_realtime()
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
        clock = self.clock
        wait = deadline - clock()
        if wait > 0.002:
            self.service(wait - 0.001)
        else:
            self.service(0.0)
            hub = self.hub
            while clock() < deadline:
                if hub.queue:
                    hub.relay(RELAY_CHUNK)

    def timing_report(self) -> str:
        """Real-time step statistics: lateness of each step after its scheduled wall time
        and the wall time between consecutive steps (ms)."""
        due, wall = self.step_due, self.step_wall
        if due is None or wall is None or len(wall) < 3:
            return "timing: too few real-time steps"
        late = sorted(w - d for w, d in zip(wall, due, strict=True))
        gaps = sorted(b - a for a, b in zip(wall, wall[1:], strict=False))

        def pct(values, q):
            return values[min(len(values) - 1, int(q * len(values)))] * 1e3
        return (f"timing: {len(wall)} steps, lateness p50 {pct(late, 0.5):.3f} ms, "
                f"p99 {pct(late, 0.99):.3f} ms, max {late[-1] * 1e3:.3f} ms; "
                f"interval p99 {pct(gaps, 0.99):.3f} ms, max {gaps[-1] * 1e3:.3f} ms")

    def close(self) -> None:
        self.sock.close()
