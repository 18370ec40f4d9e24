"""Additive disturbances of paper eqs. (61)-(64): d1 acts on u' (m/s^2), d2 on r' (rad/s^2).

Each disturbance is a frozen dataclass callable as ``d(t) -> (d1, d2)``; the defaults are
the paper's values.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import cos, sin

from autopilot.validation import ParameterError, require_finite, require_positive

DISTURBANCES = ("none", "constant", "sinusoidal", "pulse")


@dataclass(frozen=True)
class NoDisturbance:
    """d1 = d2 = 0."""

    def __call__(self, t: float) -> tuple[float, float]:
        return 0.0, 0.0


@dataclass(frozen=True)
class ConstantDisturbance:
    """Eq. (62): d1 = 0.15, d2 = 0.05."""

    d1: float = 0.15
    d2: float = 0.05

    def __post_init__(self) -> None:
        require_finite(self, "d1", "d2")

    def __call__(self, t: float) -> tuple[float, float]:
        return self.d1, self.d2


@dataclass(frozen=True)
class SinusoidalDisturbance:
    """Eq. (63): d1 = a1 cos(w t), d2 = a2 sin(w t) with a1 = 0.15, a2 = 0.1, w = 1 rad/s."""

    a1: float = 0.15
    a2: float = 0.1
    omega_rad_s: float = 1.0

    def __post_init__(self) -> None:
        require_finite(self, "a1", "a2", "omega_rad_s")

    def __call__(self, t: float) -> tuple[float, float]:
        w = self.omega_rad_s * t
        return self.a1 * cos(w), self.a2 * sin(w)


@dataclass(frozen=True)
class PulseDisturbance:
    """Eq. (64): d1 = 1.5, d2 = 0.1 for t_on <= t < t_off (10 s to 11 s), else zero."""

    d1: float = 1.5
    d2: float = 0.1
    t_on_s: float = 10.0
    t_off_s: float = 11.0

    def __post_init__(self) -> None:
        require_finite(self, "d1", "d2", "t_on_s")
        require_positive(self, "t_off_s")
        if self.t_off_s <= self.t_on_s:
            raise ParameterError(
                f"field 't_off_s': expected a value > t_on_s = {self.t_on_s}, got {self.t_off_s}"
            )

    def __call__(self, t: float) -> tuple[float, float]:
        if self.t_on_s <= t < self.t_off_s:
            return self.d1, self.d2
        return 0.0, 0.0


Disturbance = NoDisturbance | ConstantDisturbance | SinusoidalDisturbance | PulseDisturbance


def paper_disturbance(name: str) -> Disturbance:
    """The paper's disturbance case ``name`` (one of :data:`DISTURBANCES`)."""
    table = {
        "none": NoDisturbance,
        "constant": ConstantDisturbance,
        "sinusoidal": SinusoidalDisturbance,
        "pulse": PulseDisturbance,
    }
    if name not in table:
        raise ParameterError(f"disturbance: expected one of {list(DISTURBANCES)}, got {name!r}")
    return table[name]()
