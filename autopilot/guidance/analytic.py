"""The paper's analytic references (section 5), with exact derivatives.

Line:   xd = 0.5 t + 1,       yd = 0.25 t + 0.5
Circle: xd = 2 cos(t) - 3,    yd = 2 sin(t) + 1
"""

from __future__ import annotations

from dataclasses import dataclass
from math import cos, sin

from autopilot.control.reference import Reference, RefSample
from autopilot.validation import ParameterError, require_finite, require_positive

# Reference (the protocol these implement) is defined in autopilot.control.reference.
REFERENCES = ("line", "circle")


@dataclass(frozen=True)
class LineReference:
    """Straight line at constant velocity: ``xd = x0 + vx t``, ``yd = y0 + vy t``."""

    x0_m: float = 1.0
    y0_m: float = 0.5
    vx_m_s: float = 0.5
    vy_m_s: float = 0.25

    def __post_init__(self) -> None:
        require_finite(self, "x0_m", "y0_m", "vx_m_s", "vy_m_s")

    def sample(self, t: float) -> RefSample:
        return RefSample(self.x0_m + self.vx_m_s * t, self.y0_m + self.vy_m_s * t,
                         self.vx_m_s, self.vy_m_s, 0.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class CircleReference:
    """Circle ``xd = cx + R cos(w t)``, ``yd = cy + R sin(w t)`` (w > 0: clockwise seen
    from above in NED, i.e. north towards east)."""

    cx_m: float = -3.0
    cy_m: float = 1.0
    radius_m: float = 2.0
    omega_rad_s: float = 1.0

    def __post_init__(self) -> None:
        require_finite(self, "cx_m", "cy_m", "omega_rad_s")
        require_positive(self, "radius_m")

    def sample(self, t: float) -> RefSample:
        R, w = self.radius_m, self.omega_rad_s
        c, s = cos(w * t), sin(w * t)
        return RefSample(self.cx_m + R * c, self.cy_m + R * s,
                         -R * w * s, R * w * c,
                         -R * w * w * c, -R * w * w * s,
                         R * w ** 3 * s, -R * w ** 3 * c)


def paper_reference(name: str) -> LineReference | CircleReference:
    """The paper's reference ``name`` ('line' or 'circle')."""
    if name == "line":
        return LineReference()
    if name == "circle":
        return CircleReference()
    raise ParameterError(f"reference: expected one of {list(REFERENCES)}, got {name!r}")


__all__ = ["REFERENCES", "CircleReference", "LineReference", "Reference", "paper_reference"]
