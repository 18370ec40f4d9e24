"""The navigation filter's parameters: noise figures, gates, history and the uncertainty
bound (:class:`NavParams`, a frozen dataclass checked on construction, loadable from YAML).

Degrees and degrees per second where a person types them; the filter converts once.
Every field has a documented range; a value outside it raises
:class:`autopilot.validation.ParameterError` naming the field.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from pathlib import Path

from autopilot.validation import fail, load_dataclass, require_finite

_RANGES: dict[str, tuple[float, float]] = {
    "epoch_s": (1e-3, 1.0),
    "history_s": (0.0, 60.0),
    "initial_position_sigma_m": (1e-3, 1e4),
    "heading_sigma_deg": (1e-3, 30.0),
    "yaw_rate_sigma_deg_s": (1e-4, 30.0),
    "heading_bias_sigma_deg": (1e-3, 45.0),
    "heading_bias_tau_s": (1.0, 1e7),
    "gyro_bias_sigma_deg_s": (1e-5, 10.0),
    "gyro_bias_walk_deg_s_sqrt_s": (0.0, 1.0),
    "dvl_sigma_floor_m_s": (1e-4, 1.0),
    "dvl_bias_sigma_m_s": (1e-5, 1.0),
    "dvl_bias_walk_m_s_sqrt_s": (0.0, 1.0),
    "dvl_accel_max_m_s2": (0.01, 100.0),
    "dvl_timeout_s": (0.01, 60.0),
    "dropout_velocity_walk_m_s_sqrt_s": (0.0, 10.0),
    "position_walk_m_sqrt_s": (0.0, 10.0),
    "heading_walk_deg_sqrt_s": (0.0, 10.0),
    "fix_sigma_floor_m": (1e-3, 1e3),
    "fix_gate_chi2": (1.0, 1e4),
    "heading_gate_chi2": (1.0, 1e4),
    "dvl_gate_chi2": (1.0, 1e4),
    "fix_timeout_s": (0.1, 1e5),
    "max_position_sigma_m": (1e-3, 1e5),
    "surge_tau_s": (0.0, 60.0),
    "sway_tau_s": (0.0, 60.0),
    "yaw_rate_tau_s": (0.0, 60.0),
    "correction_tau_s": (0.0, 600.0),
}
"""Closed range of each float field."""
FIELD_RANGES = _RANGES
"""The same, public (the vehicle's NAV_* parameters take their ranges from it)."""
RESET_AFTER_RANGE = (2, 1000)


@dataclass(frozen=True)
class NavParams:
    """Settings of :class:`autopilot.navigation.Navigator` (defaults in brackets).

    Filter timing
        ``epoch_s`` [0.05]: the covariance, heading and fix updates run once per epoch (s);
        the mean is integrated at every step. ``history_s`` [5]: how far back a late fix is
        still applied at its time of validity (s); older fixes are refused and counted.
    Prior
        ``initial_position_sigma_m`` [1]: the launch position's standard deviation (m).
        The heading starts at the first AHRS sample.
    AHRS
        ``heading_sigma_deg`` [0.5]: white noise on each heading sample (deg).
        ``yaw_rate_sigma_deg_s`` [0.1]: white noise on each yaw-rate sample (deg/s).
        ``heading_bias_sigma_deg`` [2]: the heading bias, a first-order Gauss-Markov
        process: its stationary standard deviation (deg, also the prior) and
        ``heading_bias_tau_s`` [3600] its correlation time (s).
        ``gyro_bias_sigma_deg_s`` [0.05]: prior of the yaw-rate bias (deg/s);
        ``gyro_bias_walk_deg_s_sqrt_s`` [1e-4]: its random walk (deg/s per sqrt(s)).
    DVL
        ``dvl_sigma_floor_m_s`` [0.002]: least noise assumed on a DVL sample (m/s; the sample's
        own ``sigma_m_s`` is used when larger). ``dvl_bias_sigma_m_s`` [0.005]: prior of the
        body-frame velocity bias (m/s); ``dvl_bias_walk_m_s_sqrt_s`` [1e-5]: its random walk.
        ``dvl_accel_max_m_s2`` [3]: the largest acceleration a valid sample may imply
        against the last one accepted (the DVL gate's allowance, m/s^2).
        ``dvl_timeout_s`` [1]: no valid sample for this long counts as a lost lock (s).
        ``dropout_velocity_walk_m_s_sqrt_s`` [0.1]: while the lock is lost the last velocity
        is held and its error (the DVL-bias states) taken as a random walk of this density
        (m/s per sqrt(s)): how fast the vehicle's speed may depart from it (the laws keep
        flying on the estimate), 0.55 m/s after 30 s at one sigma.
    Process noise floors (model error)
        ``position_walk_m_sqrt_s`` [0.005] (m per sqrt(s)), ``heading_walk_deg_sqrt_s``
        [0.002] (deg per sqrt(s)).
    Position fixes
        ``fix_sigma_floor_m`` [0.1]: least noise assumed on a fix (m; the fix's own
        ``sigma_m`` when larger). ``fix_timeout_s`` [30]: without an accepted fix for this
        long the absolute position is no longer reported good (s).
    Gates (chi-square thresholds on the squared Mahalanobis distance of the innovation)
        ``fix_gate_chi2`` [18.42]: 2 degrees of freedom, p = 1e-4. ``heading_gate_chi2``
        [15.14]: 1 dof, p = 1e-4. ``dvl_gate_chi2`` [18.42]: 2 dof. ``reset_after`` [5]:
        that many fixes refused in a row reset the position to the last of them (an
        integer in [2, 1000]); DVL samples likewise re-seed the gate.
    Uncertainty bound
        ``max_position_sigma_m`` [10]: above this horizontal standard deviation (m,
        ``sqrt(P_NN + P_EE)``) the status reports the position as not good.
    What the laws see
        ``surge_tau_s`` [0.05], ``sway_tau_s`` [0.5], ``yaw_rate_tau_s`` [0.02]: time
        constants (s) of the first-order smoothing of the bias-corrected DVL surge and sway
        velocity and yaw rate handed to the laws (0: none). ``correction_tau_s`` [3]: the
        jumps the heading and fix updates make in the position and heading are shown to
        the laws spread out, the remainder decaying with this time constant (s; 0: at
        once). The figures are what flew the shipped missions best on the
        remus100-prestero-2001 plant with the typical sensors (docs/navigation.md).
    """

    epoch_s: float = 0.05
    history_s: float = 5.0
    initial_position_sigma_m: float = 1.0
    heading_sigma_deg: float = 0.5
    yaw_rate_sigma_deg_s: float = 0.1
    heading_bias_sigma_deg: float = 2.0
    heading_bias_tau_s: float = 3600.0
    gyro_bias_sigma_deg_s: float = 0.05
    gyro_bias_walk_deg_s_sqrt_s: float = 1e-4
    dvl_sigma_floor_m_s: float = 0.002
    dvl_bias_sigma_m_s: float = 0.005
    dvl_bias_walk_m_s_sqrt_s: float = 1e-5
    dvl_accel_max_m_s2: float = 3.0
    dvl_timeout_s: float = 1.0
    dropout_velocity_walk_m_s_sqrt_s: float = 0.1
    position_walk_m_sqrt_s: float = 0.005
    heading_walk_deg_sqrt_s: float = 0.002
    fix_sigma_floor_m: float = 0.1
    fix_timeout_s: float = 30.0
    fix_gate_chi2: float = 18.42
    heading_gate_chi2: float = 15.14
    dvl_gate_chi2: float = 18.42
    reset_after: int = 5
    max_position_sigma_m: float = 10.0
    surge_tau_s: float = 0.05
    sway_tau_s: float = 0.5
    yaw_rate_tau_s: float = 0.02
    correction_tau_s: float = 3.0

    def __post_init__(self) -> None:
        names = [f.name for f in fields(self) if f.name != "reset_after"]
        require_finite(self, *names)
        for name in names:
            lo, hi = _RANGES[name]
            value = getattr(self, name)
            if not lo <= value <= hi:
                fail(name, f"a value in [{lo:g}, {hi:g}]", value)
        lo_i, hi_i = RESET_AFTER_RANGE
        n = self.reset_after
        if isinstance(n, bool) or not isinstance(n, int) or not lo_i <= n <= hi_i:
            fail("reset_after", f"an integer in [{lo_i}, {hi_i}]", n)

    @property
    def history_epochs(self) -> int:
        """Epoch records kept for late fixes: ``ceil(history_s / epoch_s)`` + 1."""
        return int(math.ceil(self.history_s / self.epoch_s - 1e-9)) + 1


def load_nav_params(path: str | Path) -> NavParams:
    """:class:`NavParams` from a YAML mapping of its fields (missing fields: defaults).

    Raises
    ------
    ParameterError
        Unreadable file, unknown field, wrong type or a value out of range (file and field
        named).
    """
    return load_dataclass(NavParams, Path(path))


__all__ = ["FIELD_RANGES", "RESET_AFTER_RANGE", "NavParams", "load_nav_params"]
