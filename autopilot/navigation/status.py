"""What the navigation filter reports: :class:`NavFlags` (the bits of MAVLink's
ESTIMATOR_STATUS_FLAGS) and :class:`NavStatus` (flags, innovation test ratios, uncertainty,
bias estimates and counters, as ArduPilot's EKF reports them in ESTIMATOR_STATUS)."""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntFlag


class NavFlags(IntFlag):
    """Status bits, with the values of MAVLink's ESTIMATOR_STATUS_FLAGS."""

    ATTITUDE = 1             # heading known (an AHRS sample seen)
    VELOCITY_HORIZ = 2       # DVL in bottom lock
    POS_HORIZ_REL = 8        # position good relative to the start (within the bound)
    POS_HORIZ_ABS = 16       # ... and a fix accepted within fix_timeout_s
    CONST_POS_MODE = 128     # dead reckoning without DVL and without recent fixes
    GPS_GLITCH = 1024        # the last fix was refused by the gate


@dataclass(frozen=True)
class NavStatus:
    """What the filter reports (ESTIMATOR_STATUS and more).

    ``pos_horiz_ratio``, ``vel_ratio``, ``heading_ratio`` (ESTIMATOR_STATUS ``mag_ratio``):
    test ratios ``sqrt(d2 / gate)`` of the last fix, DVL sample and heading update (> 1:
    refused; 0 before the first). ``pos_horiz_accuracy_m``: ``sqrt(P_NN + P_EE)`` (m);
    ``position_cov_m2``: ``(P_NN, P_NE, P_EE)``; ``heading_sigma_rad``; the bias estimates;
    the counters of fixes accepted, refused by the gate, out of the history window,
    dropped, and of position resets, heading updates refused, DVL samples refused;
    ``time_since_fix_s`` (None before the first accepted fix).
    """

    t_s: float
    flags: NavFlags
    pos_horiz_ratio: float
    vel_ratio: float
    heading_ratio: float
    pos_horiz_accuracy_m: float
    position_cov_m2: tuple[float, float, float]
    heading_sigma_rad: float
    heading_bias_rad: float
    gyro_bias_rad_s: float
    dvl_bias_m_s: tuple[float, float]
    fixes_accepted: int
    fixes_refused: int
    fixes_out_of_window: int
    fixes_dropped: int
    position_resets: int
    heading_refused: int
    dvl_refused: int
    time_since_fix_s: float | None

    @property
    def position_good(self) -> bool:
        """The horizontal uncertainty is within ``max_position_sigma_m``."""
        return bool(self.flags & NavFlags.POS_HORIZ_REL)


__all__ = ["NavFlags", "NavStatus"]
