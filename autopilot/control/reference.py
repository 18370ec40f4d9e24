"""What the laws consume: the reference sample, and the protocol of anything that gives one.

:class:`Reference` lives here, beside the sample, so that control depends on no guidance
module: the paper's analytic references and the mission planner's references
(:mod:`autopilot.guidance`) implement it.
"""

from __future__ import annotations

from typing import NamedTuple, Protocol


class RefSample(NamedTuple):
    """Desired position (m) in NED and its first three time derivatives at one instant.

    ``xd1, xd2, xd3`` are velocity (m/s), acceleration (m/s^2) and jerk (m/s^3); the
    yaw law's Gamma term (eq. (17)) needs the jerk.
    """

    xd: float
    yd: float
    xd1: float
    yd1: float
    xd2: float
    yd2: float
    xd3: float
    yd3: float


class Reference(Protocol):
    """Anything that gives the desired position and its derivatives at time ``t`` (s)."""

    def sample(self, t: float) -> RefSample: ...
