"""Settings of the `auv-sim` process, validated on construction."""

from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.geo import DEFAULT_ORIGIN_DEG
from autopilot.validation import ParameterError, fail, require_finite, require_positive
from sim.hub import DEFAULT_MAX_PEERS, DEFAULT_PEER_BURST, DEFAULT_PEER_RATE_HZ

CLOCK_MODES = ("realtime", "speedup", "lockstep")
MAX_PEERS_LIMIT = 1024


def _is_int(value) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


@dataclass(frozen=True)
class SimSettings:
    """How the simulator runs.

    Parameters
    ----------
    port : int
        UDP port on 127.0.0.1 the sim owns (default 14550).
    rate_hz : float
        Step rate; state is emitted once per step (default 200).
    substeps : int
        RK4 steps per sim step.
    clock : str
        'realtime', 'speedup' (``speedup`` times real time) or 'lockstep' (step k is
        integrated only after the command for step k arrived).
    command_timeout_s : float
        Real time and speed-up: sim time for which the last actuator command acts (counted
        from the step at which it arrived); then the actuators are zeroed and a STATUSTEXT
        sent. Lockstep: wall time a step waits for its own command before the sim
        free-runs in real time with zero actuators until commands return. At least one
        step (``1 / rate_hz``).
    peer_timeout_s : float
        A peer that sent nothing for this long (wall clock) is no longer relayed to.
    max_peers : int
        Most peers relayed to at once (default 32); a new peer beyond it evicts the least
        recently heard one, never the vehicle (see :mod:`sim.hub`).
    peer_rate_hz, peer_burst : float, int
        Per-peer input rate limit: a token bucket of ``peer_burst`` datagrams (default
        400) refilled at ``peer_rate_hz`` datagrams per second of sim time or wall time,
        whichever advanced more (default 4000, twice what a 1 kHz autopilot sends, so a
        lockstep autopilot is never limited at any speed). Input over it is dropped.
    origin_lat_deg, origin_lon_deg : float
        Geodetic origin of the local NED frame (for GLOBAL_POSITION_INT).
    position_noise_m, yaw_noise_rad : float
        Standard deviations of white measurement noise on the emitted state (default 0).
    seed : int
        Seed of the noise generator; same seed, same run.
    spin_us : float
        Lockstep: how long (microseconds) the sim busy-polls for the step's command before
        it sleeps in select() (0: never poll). See ``autopilot.link.udp.wait_readable``.
    max_speedup : float or None
        Lockstep only: integrate at most ``max_speedup`` times faster than real time
        (None: as fast as the autopilot answers). The run is the same; only the wall
        clock differs, so ground stations that cannot read a free-running lockstep
        (MAVProxy, QGroundControl) can join a deterministic run.
    actuator_report_steps : int
        A truth model's ACTUATOR_OUTPUT_STATUS (actual shaft speed and rudder angle) every
        this many steps (default 4: 50 Hz at 200 Hz, 2.5 samples per rudder time constant).
    """

    port: int = 14550
    rate_hz: float = 200.0
    substeps: int = 4
    clock: str = "realtime"
    speedup: float = 1.0
    command_timeout_s: float = 1.0
    peer_timeout_s: float = 10.0
    max_peers: int = DEFAULT_MAX_PEERS
    peer_rate_hz: float = DEFAULT_PEER_RATE_HZ
    peer_burst: int = DEFAULT_PEER_BURST
    origin_lat_deg: float = DEFAULT_ORIGIN_DEG[0]
    origin_lon_deg: float = DEFAULT_ORIGIN_DEG[1]
    initial_x_m: float = 0.0
    initial_y_m: float = 0.0
    initial_yaw_deg: float = 0.0
    initial_speed_m_s: float = 0.0
    depth_m: float = 0.0
    position_noise_m: float = 0.0
    yaw_noise_rad: float = 0.0
    seed: int = 0
    duration_s: float | None = None
    spin_us: float = 200.0
    max_speedup: float | None = None
    actuator_report_steps: int = 4

    def __post_init__(self) -> None:
        if not (isinstance(self.port, int) and 0 < self.port < 65536):
            fail("port", "an integer in 1..65535", self.port)
        require_positive(self, "rate_hz", "speedup", "command_timeout_s", "peer_timeout_s",
                         "peer_rate_hz")
        if not (_is_int(self.max_peers) and 2 <= self.max_peers <= MAX_PEERS_LIMIT):
            fail("max_peers", f"an integer in 2..{MAX_PEERS_LIMIT} (the vehicle and at least "
                 "one ground station)", self.max_peers)
        if not (_is_int(self.peer_burst) and self.peer_burst >= 1):
            fail("peer_burst", "an integer >= 1 (datagrams)", self.peer_burst)
        if not isinstance(self.substeps, int) or self.substeps < 1:
            fail("substeps", "an integer >= 1", self.substeps)
        if not _is_int(self.actuator_report_steps) or self.actuator_report_steps < 1:
            fail("actuator_report_steps", "an integer >= 1", self.actuator_report_steps)
        if self.clock not in CLOCK_MODES:
            fail("clock", f"one of {list(CLOCK_MODES)}", self.clock)
        require_finite(self, "origin_lat_deg", "origin_lon_deg", "initial_x_m", "initial_y_m",
                       "initial_yaw_deg", "depth_m", "position_noise_m", "yaw_noise_rad")
        if not (math.isfinite(self.initial_speed_m_s) and 0.0 <= self.initial_speed_m_s <= 3.0):
            fail("initial_speed_m_s", "a surge speed in 0..3 m/s (the REMUS 100 tops out at "
                 "2.5 m/s)", self.initial_speed_m_s)
        if abs(self.origin_lat_deg) >= 89.0:
            fail("origin_lat_deg", "a latitude within +-89 deg", self.origin_lat_deg)
        if not (math.isfinite(self.spin_us) and 0.0 <= self.spin_us <= 1e6):
            fail("spin_us", "a value in 0..1e6 microseconds", self.spin_us)
        if self.max_speedup is not None:
            if self.clock != "lockstep":
                fail("max_speedup", "None unless clock is 'lockstep' (use speedup)",
                     self.max_speedup)
            if not (isinstance(self.max_speedup, int | float)
                    and math.isfinite(self.max_speedup) and self.max_speedup > 0):
                fail("max_speedup", "a positive finite factor", self.max_speedup)
        if self.position_noise_m < 0 or self.yaw_noise_rad < 0:
            raise ParameterError("noise: expected standard deviations >= 0")
        if self.duration_s is not None and not (math.isfinite(self.duration_s)
                                                and self.duration_s > 0):
            fail("duration_s", "a finite value > 0", self.duration_s)
        if self.rate_hz > 1000:
            fail("rate_hz", "at most 1000 (state timestamps are whole milliseconds)",
                 self.rate_hz)
        if self.command_timeout_s * self.rate_hz < 1.0 - 1e-9:
            fail("command_timeout_s", f"at least one step ({1.0 / self.rate_hz:g} s)",
                 self.command_timeout_s)

    @property
    def dt(self) -> float:
        return 1.0 / self.rate_hz
