"""The reference sample the laws consume: desired position and three derivatives."""

from __future__ import annotations

from typing import NamedTuple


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
