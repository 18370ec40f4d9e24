"""Sensor models on the truth state: a DVL, an AHRS and position fixes, each at its own rate
with its own time stamps, and the state the simulator emits from them.

A measurement of the truth state ``(x, y, psi, u, v, r)`` is, channel by channel,

    position (x, y)   + (b_N, b_E) + sigma_p w [+ outlier]   (m; a fix every
                                                    ``position_fix_period_s``, None: every
                                                    sample; valid at its sample, delivered
                                                    ``position_fix_latency_s`` later)
    velocity (u, v)   + (b_u, b_v) + sigma_v w     (m/s, body frame over ground: a DVL in
                                                    bottom lock, every 1/``dvl_rate_hz`` s)
    heading psi       + b_psi + d(t) + sigma_psi w (deg in the file, rad inside; not wrapped;
                                                    every 1/``ahrs_rate_hz`` s, as the yaw
    yaw rate r        + b_r + sigma_r w             rate: deg/s in the file, rad/s inside)

with w independent N(0, 1) draws from one seeded generator (per sample: the fix, then
heading, then DVL, then yaw rate; None rates: every sample). Seeded separately and all off
by default:

- DVL dropouts: bottom lock lost over the windows ``dvl_dropouts`` ((start_s, duration_s)
  pairs) and at random onsets, a Poisson process of ``dvl_dropout_rate_per_h`` per hour,
  each lasting ``dvl_dropout_s``. Without lock a DVL sample is marked invalid and carries
  NaN: it never reads as zero velocity.
- Fix outliers: a share ``fix_outlier_share`` of the fixes is off by ``fix_outlier_m`` more
  in a uniformly random direction (multipath), claiming the usual sigma.
- Heading bias drift: ``d(t)`` a first-order Gauss-Markov process of stationary standard
  deviation ``heading_bias_drift_deg`` and correlation time ``heading_bias_tau_s``,
  ``d_k+1 = a d_k + sigma sqrt(1 - a^2) w``, ``a = exp(-dt / tau)``, starting at 0.

:class:`SensorSuite` makes the records the navigation filter consumes
(:mod:`autopilot.navigation.measurements`). :class:`SensorModel` is what the laws read with
``navigation direct``: each channel held at its latest sample (the position at the latest
fix to arrive, the velocity at the latest valid DVL sample; before a channel's first sample,
the launch state), the whole delayed by ``latency_steps`` samples: the k-th output is the
(k - latency_steps)-th (the first one until that many exist). Typical figures are in the
shared vehicle note (DVL sigma 0.005-0.026 m/s, AHRS heading sigma 0.5-1 deg, acoustic fixes
at about 1 Hz). Everything defaults to off; then :meth:`SensorModel.measure` returns the
truth unchanged.
"""

from __future__ import annotations

import math
import random
from collections import deque
from dataclasses import dataclass
from typing import NamedTuple

from autopilot.navigation.measurements import AhrsSample, DvlSample, PositionFix
from autopilot.validation import fail, require_finite, require_positive

State = tuple[float, float, float, float, float, float]

_EPS_S = 1e-9  # fix instants are k * period; sample times carry float rounding
_SIGMAS = ("position_sigma_m", "velocity_sigma_m_s", "heading_sigma_deg",
           "yaw_rate_sigma_deg_s")
_BIASES = ("position_bias_north_m", "position_bias_east_m", "velocity_bias_surge_m_s",
           "velocity_bias_sway_m_s", "heading_bias_deg", "yaw_rate_bias_deg_s")
MAX_RATE_HZ = 1000.0
MAX_LATENCY_S = 60.0
MAX_DROPOUTS = 100
MAX_OUTLIER_M = 1.0e4


@dataclass(frozen=True)
class SensorParams:
    """Measurement errors per channel; all zero / None by default (exact output).

    Parameters
    ----------
    position_sigma_m, velocity_sigma_m_s, heading_sigma_deg, yaw_rate_sigma_deg_s : float
        Standard deviations of the white noise, per axis (>= 0).
    position_bias_north_m, position_bias_east_m : float
        Constant position bias.
    velocity_bias_surge_m_s, velocity_bias_sway_m_s : float
        Constant body-frame velocity bias.
    heading_bias_deg, yaw_rate_bias_deg_s : float
        Constant heading and yaw-rate bias.
    position_fix_period_s : float or None
        Position fixes every this many seconds of sim time (> 0), held in between;
        None: a new position at every sample.
    latency_steps : int
        Output delay in samples (>= 0).
    seed : int
        Seed of the noise generator (and, derived from it, of the dropouts, outliers and
        heading drift).
    dvl_rate_hz, ahrs_rate_hz : float or None
        Sample rates (Hz, in (0, 1000]); None: every sample.
    position_fix_latency_s : float
        Delay of each fix from its time of validity to its delivery (s, in [0, 60]).
    dvl_dropouts : tuple of (start_s, duration_s)
        Windows without bottom lock (s; start >= 0, duration > 0; at most 100).
    dvl_dropout_rate_per_h : float
        Random lock losses per hour of sim time (>= 0, at most 3600).
    dvl_dropout_s : float
        Duration of each random lock loss (s, > 0).
    fix_outlier_share : float
        Share of fixes that are outliers (in [0, 1]).
    fix_outlier_m : float
        Size of an outlier's extra error (m, in [0, 1e4]).
    heading_bias_drift_deg : float
        Stationary standard deviation of the heading bias drift (deg, >= 0).
    heading_bias_tau_s : float
        Correlation time of that drift (s, > 0).
    """

    position_sigma_m: float = 0.0
    velocity_sigma_m_s: float = 0.0
    heading_sigma_deg: float = 0.0
    yaw_rate_sigma_deg_s: float = 0.0
    position_bias_north_m: float = 0.0
    position_bias_east_m: float = 0.0
    velocity_bias_surge_m_s: float = 0.0
    velocity_bias_sway_m_s: float = 0.0
    heading_bias_deg: float = 0.0
    yaw_rate_bias_deg_s: float = 0.0
    position_fix_period_s: float | None = None
    latency_steps: int = 0
    seed: int = 0
    dvl_rate_hz: float | None = None
    ahrs_rate_hz: float | None = None
    position_fix_latency_s: float = 0.0
    dvl_dropouts: tuple[tuple[float, float], ...] = ()
    dvl_dropout_rate_per_h: float = 0.0
    dvl_dropout_s: float = 30.0
    fix_outlier_share: float = 0.0
    fix_outlier_m: float = 10.0
    heading_bias_drift_deg: float = 0.0
    heading_bias_tau_s: float = 600.0

    def __post_init__(self) -> None:
        require_finite(self, *_SIGMAS, *_BIASES)
        for name in _SIGMAS:
            if getattr(self, name) < 0:
                fail(name, "a standard deviation >= 0", getattr(self, name))
        if self.position_fix_period_s is not None:
            require_positive(self, "position_fix_period_s")
        for name in ("latency_steps", "seed"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int):
                fail(name, "an integer", value)
        if self.latency_steps < 0:
            fail("latency_steps", "an integer >= 0", self.latency_steps)
        for name in ("dvl_rate_hz", "ahrs_rate_hz"):
            if getattr(self, name) is not None:
                require_positive(self, name)
                if getattr(self, name) > MAX_RATE_HZ:
                    fail(name, f"a rate <= {MAX_RATE_HZ:g} Hz", getattr(self, name))
        ranges = (("position_fix_latency_s", 0.0, MAX_LATENCY_S),
                  ("dvl_dropout_rate_per_h", 0.0, 3600.0),
                  ("fix_outlier_share", 0.0, 1.0), ("fix_outlier_m", 0.0, MAX_OUTLIER_M),
                  ("heading_bias_drift_deg", 0.0, 90.0))
        for name, lo, hi in ranges:
            require_finite(self, name)
            if not lo <= getattr(self, name) <= hi:
                fail(name, f"a value in [{lo:g}, {hi:g}]", getattr(self, name))
        require_positive(self, "dvl_dropout_s", "heading_bias_tau_s")
        self._check_dropouts()

    def _check_dropouts(self) -> None:
        w = self.dvl_dropouts
        if not isinstance(w, tuple) or len(w) > MAX_DROPOUTS:
            fail("dvl_dropouts", f"a tuple of at most {MAX_DROPOUTS} (start_s, duration_s)", w)
        for pair in w:
            ok = (isinstance(pair, tuple) and len(pair) == 2
                  and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                          and math.isfinite(v) for v in pair))
            if not ok or pair[0] < 0 or pair[1] <= 0:
                fail("dvl_dropouts", "(start_s >= 0, duration_s > 0) pairs", pair)

    @property
    def exact(self) -> bool:
        """Whether the measurement equals the truth (no error of any kind configured)."""
        return (all(getattr(self, n) == 0 for n in _SIGMAS + _BIASES)
                and self.position_fix_period_s is None and self.latency_steps == 0
                and self.dvl_rate_hz is None and self.ahrs_rate_hz is None
                and self.position_fix_latency_s == 0 and not self.dvl_dropouts
                and self.dvl_dropout_rate_per_h == 0 and self.fix_outlier_share == 0
                and self.heading_bias_drift_deg == 0)


class Readings(NamedTuple):
    """What the sensors deliver at one sample: a DVL and an AHRS sample when due (None
    otherwise) and the fixes arriving now (each with its own, earlier, time of validity)."""

    dvl: DvlSample | None
    ahrs: AhrsSample | None
    fixes: tuple[PositionFix, ...]


class _Schedule:
    """Instants ``k * period`` (None: every call), as the fixes have always been timed."""

    def __init__(self, period: float | None) -> None:
        self.period = period
        self._next = -math.inf

    def due(self, t: float) -> bool:
        if self.period is None:
            return True
        if t >= self._next - _EPS_S:
            self._next = (math.floor(t / self.period + _EPS_S) + 1) * self.period
            return True
        return False


class SensorSuite:
    """Stateful sensors sampling successive truth states (one call per sample, in time
    order): :meth:`sample` gives the records as measured, :meth:`measure` the same delayed
    by ``latency_steps`` samples (nothing until then)."""

    def __init__(self, params: SensorParams | None = None) -> None:
        p = params if params is not None else SensorParams()
        self.params = p
        self._gauss = random.Random(p.seed).gauss
        self._sig = (p.position_sigma_m, p.velocity_sigma_m_s,
                     math.radians(p.heading_sigma_deg), math.radians(p.yaw_rate_sigma_deg_s))
        self._bias = (p.position_bias_north_m, p.position_bias_east_m,
                      math.radians(p.heading_bias_deg), p.velocity_bias_surge_m_s,
                      p.velocity_bias_sway_m_s, math.radians(p.yaw_rate_bias_deg_s))
        self._fix_at = _Schedule(p.position_fix_period_s)
        self._dvl_at = _Schedule(None if p.dvl_rate_hz is None else 1.0 / p.dvl_rate_hz)
        self._ahrs_at = _Schedule(None if p.ahrs_rate_hz is None else 1.0 / p.ahrs_rate_hz)
        self._in_flight: deque[tuple[float, float, float]] = deque()
        # separate streams: switching one effect on leaves the others' draws unchanged
        self._outliers = random.Random(f"fix-outliers:{p.seed}")
        self._drift_rng = random.Random(f"heading-drift:{p.seed}")
        self._dropout_rng = random.Random(f"dvl-dropouts:{p.seed}")
        self._drift = 0.0
        self._t_ahrs = -math.inf
        self._windows = sorted((float(a), float(a) + float(d)) for a, d in p.dvl_dropouts)
        self._random_end = -math.inf
        self._next_onset = (self._exponential_onset(0.0) if p.dvl_dropout_rate_per_h > 0
                            else math.inf)
        self._delay: deque[Readings] = deque()
        self.outliers = 0
        """Fixes made outliers so far."""

    def _noise(self, sigma: float) -> float:
        return sigma * self._gauss(0.0, 1.0) if sigma > 0.0 else 0.0

    def _exponential_onset(self, after_s: float) -> float:
        rate_per_s = self.params.dvl_dropout_rate_per_h / 3600.0
        return after_s + self._dropout_rng.expovariate(rate_per_s)

    def bottom_lock(self, t: float) -> bool:
        """Whether the DVL has bottom lock at ``t`` (s); call in time order."""
        while t >= self._next_onset - _EPS_S:
            self._random_end = self._next_onset + self.params.dvl_dropout_s
            self._next_onset = self._exponential_onset(self._random_end)
        if t < self._random_end:
            return False
        return not any(a - _EPS_S <= t < b - _EPS_S for a, b in self._windows)

    def sample(self, t: float, x: tuple[float, ...]) -> Readings:
        """The records measured at sim time ``t`` (s) of the truth ``x`` (first six state
        components), fixes as they arrive (after ``position_fix_latency_s``)."""
        p = self.params
        sp, sv, sh, sr = self._sig
        bx, by, bh, bu, bv, br = self._bias
        if self._fix_at.due(t):
            fn, fe = x[0] + bx + self._noise(sp), x[1] + by + self._noise(sp)
            if p.fix_outlier_share > 0 and self._outliers.random() < p.fix_outlier_share:
                a = self._outliers.uniform(0.0, 2.0 * math.pi)
                fn, fe = fn + p.fix_outlier_m * math.cos(a), fe + p.fix_outlier_m * math.sin(a)
                self.outliers += 1
            self._in_flight.append((t, fn, fe))
        ahrs_due = self._ahrs_at.due(t)
        heading = 0.0
        if ahrs_due:
            heading = x[2] + bh
            if p.heading_bias_drift_deg > 0:
                heading += self._drift_step(t)
            heading += self._noise(sh)
        dvl = None
        if self._dvl_at.due(t):
            u, v = x[3] + bu + self._noise(sv), x[4] + bv + self._noise(sv)
            dvl = DvlSample(t, u, v, True, sv) if self.bottom_lock(t) else \
                DvlSample.lost(t, sv)
        ahrs = AhrsSample(t, heading, x[5] + br + self._noise(sr)) if ahrs_due else None
        fixes: tuple[PositionFix, ...] = ()
        flight = self._in_flight
        if flight and t >= flight[0][0] + p.position_fix_latency_s - _EPS_S:
            out = []
            while flight and t >= flight[0][0] + p.position_fix_latency_s - _EPS_S:
                tv, fn, fe = flight.popleft()
                out.append(PositionFix(tv, max(t, tv), fn, fe, sp))
            fixes = tuple(out)
        return Readings(dvl, ahrs, fixes)

    def _drift_step(self, t: float) -> float:
        p = self.params
        if self._t_ahrs > -math.inf:
            a = math.exp(-(t - self._t_ahrs) / p.heading_bias_tau_s)
            sigma = math.radians(p.heading_bias_drift_deg)
            self._drift = a * self._drift + sigma * math.sqrt(1.0 - a * a) * \
                self._drift_rng.gauss(0.0, 1.0)
        self._t_ahrs = t
        return self._drift

    def measure(self, t: float, x: tuple[float, ...]) -> Readings:
        """:meth:`sample`, delivered ``latency_steps`` samples later (empty until then)."""
        now = self.sample(t, x)
        k = self.params.latency_steps
        if k == 0:
            return now
        q = self._delay
        q.append(now)
        return q.popleft() if len(q) > k else Readings(None, None, ())


class SensorModel:
    """The state the laws read with ``navigation direct``: every channel held at its latest
    sample of a :class:`SensorSuite` (one call per emitted sample; module text)."""

    def __init__(self, params: SensorParams | None = None) -> None:
        p = params if params is not None else SensorParams()
        self.params = p
        self._exact = p.exact
        self._suite = SensorSuite(p)
        self._held: list[float] | None = None
        self._queue: deque[State] = deque(maxlen=p.latency_steps + 1)

    def measure(self, t: float, x: tuple[float, ...]) -> State:
        """The measurement emitted at sim time ``t`` (s) of the truth ``x`` (first six
        state components; further components are ignored)."""
        if self._exact:
            return (x[0], x[1], x[2], x[3], x[4], x[5])
        held = self._held
        if held is None:                 # the launch state, until each channel has a sample
            held = self._held = [x[0], x[1], x[2], x[3], x[4], x[5]]
        dvl, ahrs, fixes = self._suite.sample(t, x)
        if fixes:
            held[0], held[1] = fixes[-1].north_m, fixes[-1].east_m
        if ahrs is not None:
            held[2], held[5] = ahrs.heading_rad, ahrs.yaw_rate_rad_s
        if dvl is not None and dvl.valid:
            held[3], held[4] = dvl.u_m_s, dvl.v_m_s
        meas = (held[0], held[1], held[2], held[3], held[4], held[5])
        q = self._queue
        q.append(meas)
        return q[0]


__all__ = ["MAX_DROPOUTS", "MAX_LATENCY_S", "MAX_OUTLIER_M", "MAX_RATE_HZ", "Readings",
           "SensorModel", "SensorParams", "SensorSuite"]
