"""Sensor errors on the state the simulator emits: noise, bias, slow position fixes, latency.

A measurement of the truth state ``(x, y, psi, u, v, r)`` is, channel by channel,

    position (x, y)   + (b_N, b_E) + sigma_p w     (m; fixes every ``position_fix_period_s``,
                                                    held in between; None: every sample)
    velocity (u, v)   + (b_u, b_v) + sigma_v w     (m/s, body frame, as a DVL measures)
    heading psi       + b_psi + sigma_psi w        (deg in the file, rad inside; not wrapped)
    yaw rate r        + b_r + sigma_r w            (deg/s in the file, rad/s inside)

with w independent N(0, 1) draws from one seeded generator, then delayed by
``latency_steps`` samples: the k-th output is the (k - latency_steps)-th measurement (the
first one until that many exist). Typical figures are in the shared vehicle note (DVL
sigma 0.005-0.026 m/s, AHRS heading sigma 0.5-1 deg, acoustic fixes at about 1 Hz).
Everything defaults to off; then :meth:`SensorModel.measure` returns the truth unchanged.
"""

from __future__ import annotations

import math
import random
from collections import deque
from dataclasses import dataclass

from autopilot.validation import fail, require_finite, require_positive

State = tuple[float, float, float, float, float, float]

_EPS_S = 1e-9  # fix instants are k * period; sample times carry float rounding
_SIGMAS = ("position_sigma_m", "velocity_sigma_m_s", "heading_sigma_deg",
           "yaw_rate_sigma_deg_s")
_BIASES = ("position_bias_north_m", "position_bias_east_m", "velocity_bias_surge_m_s",
           "velocity_bias_sway_m_s", "heading_bias_deg", "yaw_rate_bias_deg_s")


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
        Seed of the noise generator.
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

    @property
    def exact(self) -> bool:
        """Whether the measurement equals the truth (no error of any kind configured)."""
        return (all(getattr(self, n) == 0 for n in _SIGMAS + _BIASES)
                and self.position_fix_period_s is None and self.latency_steps == 0)


class SensorModel:
    """Stateful measurement of successive truth samples (one call per emitted sample)."""

    def __init__(self, params: SensorParams | None = None) -> None:
        p = params if params is not None else SensorParams()
        self.params = p
        self._exact = p.exact
        self._gauss = random.Random(p.seed).gauss
        self._sig = (p.position_sigma_m, p.velocity_sigma_m_s,
                     math.radians(p.heading_sigma_deg), math.radians(p.yaw_rate_sigma_deg_s))
        self._bias = (p.position_bias_north_m, p.position_bias_east_m,
                      math.radians(p.heading_bias_deg), p.velocity_bias_surge_m_s,
                      p.velocity_bias_sway_m_s, math.radians(p.yaw_rate_bias_deg_s))
        self._period = p.position_fix_period_s
        self._next_fix = -math.inf
        self._fix = (0.0, 0.0)
        self._queue: deque[State] = deque(maxlen=p.latency_steps + 1)

    def _noise(self, sigma: float) -> float:
        return sigma * self._gauss(0.0, 1.0) if sigma > 0.0 else 0.0

    def measure(self, t: float, x: State) -> State:
        """The measurement emitted at sim time ``t`` (s) of the truth ``x`` (first six
        state components; further components are ignored)."""
        if self._exact:
            return (x[0], x[1], x[2], x[3], x[4], x[5])
        sp, sv, sh, sr = self._sig
        bx, by, bh, bu, bv, br = self._bias
        if self._period is None or t >= self._next_fix - _EPS_S:
            self._fix = (x[0] + bx + self._noise(sp), x[1] + by + self._noise(sp))
            if self._period is not None:
                self._next_fix = (math.floor(t / self._period + _EPS_S) + 1) * self._period
        meas = (self._fix[0], self._fix[1], x[2] + bh + self._noise(sh),
                x[3] + bu + self._noise(sv), x[4] + bv + self._noise(sv),
                x[5] + br + self._noise(sr))
        q = self._queue
        q.append(meas)
        return q[0]


__all__ = ["SensorModel", "SensorParams"]
