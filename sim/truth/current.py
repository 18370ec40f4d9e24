"""Earth-fixed, irrotational ocean current: constant or first-order Gauss-Markov.

The current has a speed V_c (m/s) and a direction beta_c, the direction the water flows
towards, clockwise from north (typed in degrees, radians inside). Its earth-fixed velocity
is (V_N, V_E) = V_c (cos beta_c, sin beta_c); the truth models see it in the body frame
(``sim.truth.hydro``) and act on the velocity relative to the water.

Slow variation (Fossen 2021 sec. 10.3): speed and direction each follow a first-order
Gauss-Markov process about their mean, sampled exactly every ``sample_period_s``,

    x_{k+1} = mu + phi (x_k - mu) + sigma sqrt(1 - phi^2) w_k,   phi = exp(-h / tau),

w_k ~ N(0, 1) from a seeded generator, x_0 = mu, then clipped to mu +- bound_sigmas sigma
(the speed also to >= 0). ``sigma`` is the stationary standard deviation. Between samples
the earth-fixed velocity is interpolated linearly, so it is continuous and its acceleration
piecewise constant. The value at time t depends only on the parameters and t (samples are
drawn lazily, in order), so any two runs with one seed see the same current.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass, field

from autopilot.validation import fail, require_finite, require_positive

MAX_SAMPLES = 10_000_000  # 10^7 s at 1 s sampling: a bound on memory, far beyond any run


@dataclass(frozen=True)
class CurrentParams:
    """Current settings; the defaults are still water.

    Parameters
    ----------
    speed_m_s : float
        Mean speed (>= 0).
    direction_deg : float
        Mean direction the water flows towards, clockwise from north (finite).
    speed_sigma_m_s, direction_sigma_deg : float
        Stationary standard deviations of the Gauss-Markov variation (>= 0; both 0:
        constant current).
    speed_tau_s, direction_tau_s : float
        Correlation times (> 0).
    bound_sigmas : float
        Each process is clipped to mean +- bound_sigmas sigma (> 0).
    sample_period_s : float
        Sampling period of the processes (> 0).
    seed : int
        Seed of the generator.
    """

    speed_m_s: float = 0.0
    direction_deg: float = 0.0
    speed_sigma_m_s: float = 0.0
    direction_sigma_deg: float = 0.0
    speed_tau_s: float = 600.0
    direction_tau_s: float = 600.0
    bound_sigmas: float = 3.0
    sample_period_s: float = 1.0
    seed: int = 0

    def __post_init__(self) -> None:
        require_finite(self, "speed_m_s", "direction_deg", "speed_sigma_m_s",
                       "direction_sigma_deg")
        for name in ("speed_m_s", "speed_sigma_m_s", "direction_sigma_deg"):
            if getattr(self, name) < 0:
                fail(name, "a value >= 0", getattr(self, name))
        require_positive(self, "speed_tau_s", "direction_tau_s", "bound_sigmas",
                         "sample_period_s")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int):
            fail("seed", "an integer", self.seed)

    @property
    def varying(self) -> bool:
        """Whether speed or direction varies (a Gauss-Markov current)."""
        return self.speed_sigma_m_s > 0 or self.direction_sigma_deg > 0


@dataclass(frozen=True)
class ConstantCurrent:
    """A current of constant speed (m/s) and direction (deg, towards, from north)."""

    speed_m_s: float = 0.0
    direction_deg: float = 0.0
    varying = False
    v_n: float = field(init=False, repr=False)
    v_e: float = field(init=False, repr=False)

    def __post_init__(self) -> None:
        CurrentParams(speed_m_s=self.speed_m_s, direction_deg=self.direction_deg)
        beta = math.radians(self.direction_deg)
        object.__setattr__(self, "v_n", self.speed_m_s * math.cos(beta))
        object.__setattr__(self, "v_e", self.speed_m_s * math.sin(beta))

    def at(self, t: float) -> tuple[float, float, float, float]:
        """Earth-fixed velocity (m/s) and acceleration (m/s^2): (V_N, V_E, 0, 0)."""
        return self.v_n, self.v_e, 0.0, 0.0


class GaussMarkovCurrent:
    """A current whose speed and direction are seeded Gauss-Markov processes (see module)."""

    varying = True

    def __init__(self, params: CurrentParams) -> None:
        self.params = params
        p = params
        self._h = p.sample_period_s
        self._mu = (p.speed_m_s, math.radians(p.direction_deg))
        self._sigma = (p.speed_sigma_m_s, math.radians(p.direction_sigma_deg))
        self._phi = (math.exp(-p.sample_period_s / p.speed_tau_s),
                     math.exp(-p.sample_period_s / p.direction_tau_s))
        self._rng = random.Random(p.seed)
        self._speed = [p.speed_m_s]
        self._direction = [self._mu[1]]
        self._vn = [p.speed_m_s * math.cos(self._mu[1])]
        self._ve = [p.speed_m_s * math.sin(self._mu[1])]

    def _extend(self, k: int) -> None:
        """Draw samples up to index ``k`` (inclusive), in order."""
        if k >= MAX_SAMPLES:
            raise ValueError(f"current: time beyond {MAX_SAMPLES} samples")
        gauss = self._rng.gauss
        (mu_s, mu_d), (sd_s, sd_d), (ph_s, ph_d) = self._mu, self._sigma, self._phi
        gain_s, gain_d = sd_s * math.sqrt(1.0 - ph_s * ph_s), sd_d * math.sqrt(1.0 - ph_d * ph_d)
        bound = self.params.bound_sigmas
        lo_s, hi_s = max(0.0, mu_s - bound * sd_s), mu_s + bound * sd_s
        lo_d, hi_d = mu_d - bound * sd_d, mu_d + bound * sd_d
        speed, direction = self._speed[-1], self._direction[-1]
        while len(self._speed) <= k:
            speed = mu_s + ph_s * (speed - mu_s) + gain_s * gauss(0.0, 1.0)
            direction = mu_d + ph_d * (direction - mu_d) + gain_d * gauss(0.0, 1.0)
            speed = lo_s if speed < lo_s else (hi_s if speed > hi_s else speed)
            direction = lo_d if direction < lo_d else (hi_d if direction > hi_d else direction)
            self._speed.append(speed)
            self._direction.append(direction)
            self._vn.append(speed * math.cos(direction))
            self._ve.append(speed * math.sin(direction))

    def samples(self, n: int) -> tuple[list[float], list[float]]:
        """The first ``n`` samples: speeds (m/s) and directions (rad)."""
        self._extend(n - 1)
        return self._speed[:n], self._direction[:n]

    def at(self, t: float) -> tuple[float, float, float, float]:
        """Earth-fixed velocity (m/s) and acceleration (m/s^2) at time ``t`` (s, >= 0)."""
        s = t / self._h if t > 0.0 else 0.0
        k = int(s)
        if k + 1 >= len(self._vn):
            self._extend(k + 1)
        frac = s - k
        vn0, ve0 = self._vn[k], self._ve[k]
        dn, de = self._vn[k + 1] - vn0, self._ve[k + 1] - ve0
        return vn0 + frac * dn, ve0 + frac * de, dn / self._h, de / self._h


Current = ConstantCurrent | GaussMarkovCurrent


def make_current(params: CurrentParams | None = None) -> Current:
    """The current described by ``params`` (None: still water)."""
    if params is None:
        return ConstantCurrent()
    if not params.varying:
        return ConstantCurrent(params.speed_m_s, params.direction_deg)
    return GaussMarkovCurrent(params)


__all__ = ["ConstantCurrent", "Current", "CurrentParams", "GaussMarkovCurrent", "make_current"]
