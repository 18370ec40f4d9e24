"""Settings of the `auv-autopilot` process (all of them exposed as MAVLink parameters)."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from autopilot.control.fallback import FallbackGains
from autopilot.control.gains import SCHEMES, ControllerConfig, default_config
from autopilot.geo import DEFAULT_ORIGIN_DEG
from autopilot.navigation import NAVIGATION_MODES, NavParams
from autopilot.validation import fail, require_finite, require_positive

GCS_FAILSAFE_ACTIONS = ("none", "loiter", "standby")
NAV_FAILSAFE_ACTIONS = ("none", "loiter", "standby")


def _default_laws() -> dict[str, ControllerConfig]:
    return {s: default_config(s) for s in SCHEMES}


@dataclass(frozen=True)
class AutopilotSettings:
    """How the autopilot flies and what it tells ground stations.

    Parameters
    ----------
    scheme : str
        Active law: 'tsmc', 'ftsmc', 'ntsmc' or 'smc'.
    laws : mapping scheme -> ControllerConfig
        Gains of every law (kept for all, so switching scheme keeps tuned gains).
    rate_hz : float
        Control rate; the law runs on the sim-time instants k / rate_hz (default 200). Every
        law's switching gains satisfy W / (phi rate_hz) <= 1 (the boundary layer is not
        crossed in one control step).
    telem_rate_hz : float
        Default rate (sim time) of the ground-station telemetry (default 10).
    state_timeout_s : float
        Wall-clock age of the last state after which the failsafe zeroes the actuators.
    gcs_failsafe : str
        Action when ground-station heartbeats stop for ``gcs_timeout_s`` (after one was
        heard): 'none', 'loiter' or 'standby'.
    fallback : FallbackGains
        The safe fallback law used while a sliding-mode law's assumptions fail.
    recover_s : float
        Sim time the sliding-mode law must report OK before it takes over again.
    guidance : object
        Guidance limits (speeds, acceleration, loiter radius), see autopilot.guidance.
    origin_lat_deg, origin_lon_deg : float
        Geodetic origin of the local NED frame (GPS_GLOBAL_ORIGIN, HOME_POSITION).
    max_mission_items : int
        Largest mission accepted; a larger MISSION_COUNT gets MAV_MISSION_NO_SPACE.
    nav_mode : str
        What the laws fly on (:mod:`autopilot.vehicle.navigation_step`): 'direct' (the
        measured state, default) or 'ekf' (the navigation filter's estimate); fixed for
        the process (``--navigation``).
    navigation : NavParams
        The filter's settings (``--nav-params``; NAV_* parameters).
    nav_failsafe : str
        Action when the filter's position uncertainty exceeds
        ``navigation.max_position_sigma_m``: 'none', 'loiter' or 'standby' (default).
    """

    scheme: str = "tsmc"
    laws: Mapping[str, ControllerConfig] = field(default_factory=_default_laws)
    rate_hz: float = 200.0
    telem_rate_hz: float = 10.0
    state_timeout_s: float = 0.5
    gcs_failsafe: str = "none"
    gcs_timeout_s: float = 5.0
    fallback: FallbackGains = field(default_factory=FallbackGains)
    recover_s: float = 1.0
    guidance: Any = None
    origin_lat_deg: float = DEFAULT_ORIGIN_DEG[0]
    origin_lon_deg: float = DEFAULT_ORIGIN_DEG[1]
    max_mission_items: int = 500
    nav_mode: str = "direct"
    navigation: NavParams = field(default_factory=NavParams)
    nav_failsafe: str = "standby"

    def __post_init__(self) -> None:
        if self.scheme not in SCHEMES:
            fail("scheme", f"one of {list(SCHEMES)}", self.scheme)
        if set(self.laws) != set(SCHEMES):
            fail("laws", f"gains for each of {list(SCHEMES)}", sorted(self.laws))
        require_positive(self, "rate_hz", "telem_rate_hz", "state_timeout_s", "gcs_timeout_s",
                         "recover_s")
        if self.rate_hz > 1000:
            fail("rate_hz", "at most 1000 Hz", self.rate_hz)
        if self.telem_rate_hz > self.rate_hz:
            fail("telem_rate_hz", f"at most the control rate {self.rate_hz:g} Hz",
                 self.telem_rate_hz)
        if self.gcs_failsafe not in GCS_FAILSAFE_ACTIONS:
            fail("gcs_failsafe", f"one of {list(GCS_FAILSAFE_ACTIONS)}", self.gcs_failsafe)
        for scheme, cfg in self.laws.items():
            # The sampled boundary layer: S_(k+1) = (1 - W dt / phi) S_k inside |S| < phi
            # must not change sign in one control step (see autopilot.vehicle.parameters).
            g = cfg.gains
            for w in ("W1", "W2"):
                step = getattr(g, w) / (g.phi * self.rate_hz)
                if step > 1.0:
                    fail(f"laws[{scheme}].gains.{w}",
                         f"{w} / (phi rate) <= 1: {w} <= {g.phi * self.rate_hz:g} with phi "
                         f"{g.phi:g} at {self.rate_hz:g} Hz (the boundary layer is crossed in "
                         "one control step)", getattr(g, w))
        require_finite(self, "origin_lat_deg", "origin_lon_deg")
        if self.nav_mode not in NAVIGATION_MODES:
            fail("nav_mode", f"one of {list(NAVIGATION_MODES)}", self.nav_mode)
        if not isinstance(self.navigation, NavParams):
            fail("navigation", "NavParams", self.navigation)
        if self.nav_failsafe not in NAV_FAILSAFE_ACTIONS:
            fail("nav_failsafe", f"one of {list(NAV_FAILSAFE_ACTIONS)}", self.nav_failsafe)
        if not isinstance(self.max_mission_items, int) or not 1 <= self.max_mission_items <= 65535:
            fail("max_mission_items", "an integer in 1..65535", self.max_mission_items)

    @property
    def law(self) -> ControllerConfig:
        return self.laws[self.scheme]

    def replace(self, **changes: Any) -> AutopilotSettings:
        return dataclasses.replace(self, **changes)
