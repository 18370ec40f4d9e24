"""What the navigation filter consumes: one record per sensor sample, validated.

Each record carries its own time stamp (s of sim time, the clock of the vehicle). Units in
the names; radians inside. The simulator's sensor models (:mod:`sim.truth.sensors`) make
them offline; a vehicle process decodes them from the wire. Every field is checked on
construction (:class:`autopilot.validation.ParameterError` naming the field), so a record
that exists is finite where it must be:

- :class:`DvlSample`: body-frame velocity over ground from a DVL in bottom lock; ``valid``
  False is a lost lock, whose velocity fields are NaN (a lost lock never reads as zero
  velocity);
- :class:`AhrsSample`: heading and yaw rate from the attitude and heading reference;
- :class:`PositionFix`: an acoustic (USBL/LBL) or surface position fix, valid at ``t_s`` and
  delivered at ``arrival_s = t_s + latency``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.validation import fail

MAX_SPEED_M_S = 20.0
"""Largest DVL velocity component accepted as a record (m/s; a REMUS cruises at 1.5)."""
MAX_YAW_RATE_RAD_S = 10.0
"""Largest yaw rate accepted as a record (rad/s)."""
MAX_POSITION_M = 1.0e7
"""Largest position component accepted (m from the origin; the mission range is far less)."""
MAX_SIGMA = 1.0e6
"""Largest standard deviation a record may claim (any unit)."""


# Each check first takes the common case, a float within its bounds, in one comparison
# (NaN and inf fail it and go on to the full check); records are made at every step.

def _number(name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        fail(name, "a number", value)
    assert isinstance(value, (int, float))
    return float(value)


def _finite(name: str, value: object, bound: float) -> None:
    if type(value) is float and -bound <= value <= bound:
        return
    v = _number(name, value)
    if not (math.isfinite(v) and abs(v) <= bound):
        fail(name, f"a finite number of magnitude <= {bound:g}", value)


def _time(name: str, value: object) -> None:
    if type(value) is float and 0.0 <= value < math.inf:
        return
    v = _number(name, value)
    if not (math.isfinite(v) and v >= 0.0):
        fail(name, "a finite time >= 0 s", value)


def _sigma(name: str, value: object) -> None:
    if type(value) is float and 0.0 <= value <= MAX_SIGMA:
        return
    v = _number(name, value)
    if not (math.isfinite(v) and 0.0 <= v <= MAX_SIGMA):
        fail(name, f"a standard deviation in [0, {MAX_SIGMA:g}]", value)


@dataclass(frozen=True, slots=True)
class DvlSample:
    """One DVL velocity sample.

    Parameters
    ----------
    t_s : float
        Time of validity (s, >= 0).
    u_m_s, v_m_s : float
        Surge and sway velocity over ground in the body frame (m/s, forward and starboard);
        finite and at most :data:`MAX_SPEED_M_S` in magnitude when ``valid``, NaN otherwise.
    valid : bool
        Bottom lock: True when the velocity was measured.
    sigma_m_s : float
        Standard deviation of the white noise on each component (m/s, >= 0) the sensor
        claims.
    """

    t_s: float
    u_m_s: float
    v_m_s: float
    valid: bool = True
    sigma_m_s: float = 0.0

    def __post_init__(self) -> None:
        _time("t_s", self.t_s)
        if not isinstance(self.valid, bool):
            fail("valid", "true or false", self.valid)
        for name in ("u_m_s", "v_m_s"):
            value = getattr(self, name)
            if self.valid:
                _finite(name, value, MAX_SPEED_M_S)
            elif not (isinstance(value, float) and math.isnan(value)):
                fail(name, "NaN (no bottom lock: no velocity)", value)
        _sigma("sigma_m_s", self.sigma_m_s)

    @staticmethod
    def lost(t_s: float, sigma_m_s: float = 0.0) -> DvlSample:
        """A sample without bottom lock at ``t_s``: invalid, velocity NaN."""
        return DvlSample(t_s, math.nan, math.nan, False, sigma_m_s)


@dataclass(frozen=True, slots=True)
class AhrsSample:
    """One heading and yaw-rate sample.

    Parameters
    ----------
    t_s : float
        Time of validity (s, >= 0).
    heading_rad : float
        Heading, clockwise from north (rad; any finite value, the filter wraps it).
    yaw_rate_rad_s : float
        Yaw rate about body z (rad/s), at most :data:`MAX_YAW_RATE_RAD_S` in magnitude.
    """

    t_s: float
    heading_rad: float
    yaw_rate_rad_s: float

    def __post_init__(self) -> None:
        _time("t_s", self.t_s)
        _finite("heading_rad", self.heading_rad, 1.0e6)
        _finite("yaw_rate_rad_s", self.yaw_rate_rad_s, MAX_YAW_RATE_RAD_S)


@dataclass(frozen=True, slots=True)
class PositionFix:
    """One horizontal position fix in the local NED frame.

    Parameters
    ----------
    t_s : float
        Time of validity: when the vehicle was where the fix says (s, >= 0).
    arrival_s : float
        When the fix reached the vehicle (s, >= ``t_s``): ``t_s`` plus the latency.
    north_m, east_m : float
        Position north and east of the origin (m), at most :data:`MAX_POSITION_M`.
    sigma_m : float
        Standard deviation the source claims on each axis (m, >= 0).
    """

    t_s: float
    arrival_s: float
    north_m: float
    east_m: float
    sigma_m: float = 0.0

    def __post_init__(self) -> None:
        _time("t_s", self.t_s)
        _time("arrival_s", self.arrival_s)
        if self.arrival_s < self.t_s:
            fail("arrival_s", f"a time >= t_s ({self.t_s!r})", self.arrival_s)
        _finite("north_m", self.north_m, MAX_POSITION_M)
        _finite("east_m", self.east_m, MAX_POSITION_M)
        _sigma("sigma_m", self.sigma_m)

    @property
    def latency_s(self) -> float:
        """How late the fix arrived (s)."""
        return self.arrival_s - self.t_s


__all__ = ["MAX_POSITION_M", "MAX_SPEED_M_S", "MAX_YAW_RATE_RAD_S", "MAX_SIGMA",
           "AhrsSample", "DvlSample", "PositionFix"]
