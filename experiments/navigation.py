"""Offline navigation (``auv-experiment --navigation ekf``): the sensors of
:class:`sim.truth.SensorSuite` feed an :class:`autopilot.navigation.Navigator`, whose
estimate is what the laws see; the runner's series stay on the truth.

:func:`navigation_summary` adds to the JSON of such a run the navigation error (estimate
minus truth, after the first control step) and what the filter counted.
"""

from __future__ import annotations

import math
from dataclasses import asdict
from typing import Any, NamedTuple

import numpy as np

from autopilot.navigation import NAVIGATION_MODES, Navigator, NavParams, NavStatus
from autopilot.validation import ParameterError
from sim.truth import SensorParams, SensorSuite

NAV_COLUMNS = ("nav_x_m", "nav_y_m", "nav_psi_rad", "nav_sigma_m")
"""The estimate the laws flew on, per control step, and its horizontal standard deviation
``sqrt(P_NN + P_EE)`` (``RunResult.extra`` of an ekf run)."""


def check_navigation(mode: str) -> None:
    """Refuse an unknown navigation mode."""
    if mode not in NAVIGATION_MODES:
        raise ParameterError(f"navigation: expected one of {list(NAVIGATION_MODES)}, "
                             f"got {mode!r}")


class NavigatedSensors:
    """The sensors and the filter of one run: :meth:`measure` takes the truth at a control
    step and returns the estimate ``(N, E, psi, u, v, r)`` (``north_m``, ``east_m``: the
    launch position the vehicle knows)."""

    def __init__(self, sensors: SensorParams | None, params: NavParams | None,
                 north_m: float, east_m: float, t0_s: float = 0.0) -> None:
        self.suite = SensorSuite(sensors)
        self.navigator = Navigator(params, north_m, east_m, t0_s)

    def measure(self, t: float, x: tuple[float, ...]) -> tuple[float, ...]:
        dvl, ahrs, fixes = self.suite.measure(t, x)
        nav = self.navigator
        if dvl is not None:
            nav.add_dvl(dvl)
        if ahrs is not None:
            nav.add_ahrs(ahrs)
        for fix in fixes:
            nav.add_fix(fix)
        return nav.step(t)

    def sigma_m(self) -> float:
        """The filter's horizontal standard deviation now (m)."""
        return self.navigator.position_sigma_m()

    def outcome(self) -> NavigationOutcome:
        """The filter's status and the outliers made, now."""
        return NavigationOutcome(self.navigator.status(), self.suite.outliers)


def _num(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


class NavigationOutcome(NamedTuple):
    """What an ekf run's filter reported at the end, and how many fix outliers the sensors
    made (to compare with the fixes it refused)."""

    status: NavStatus
    fix_outliers: int


def navigation_summary(columns: dict[str, np.ndarray], extra: dict[str, np.ndarray],
                       outcome: NavigationOutcome | None,
                       params: NavParams | None) -> dict[str, Any]:
    """The navigation keys of a run's JSON: empty for ``direct``; for ``ekf``
    ``navigation`` "ekf", ``nav_params`` (the filter's fields), ``navigation_error``
    (position error ``hypot`` of estimate minus truth: RMS and max (m); heading error
    wrapped: RMS and max (deg); the share of steps with the truth inside the 3-sigma
    circle of ``nav_sigma_m``) and ``navigation_status`` (the filter's counters, the fix
    outliers the sensors made, its final and largest horizontal uncertainty)."""
    if outcome is None:
        return {}
    status = outcome.status
    e = np.hypot(extra["nav_x_m"] - columns["x_m"], extra["nav_y_m"] - columns["y_m"])
    dpsi = (extra["nav_psi_rad"] - columns["psi_rad"] + math.pi) % (2 * math.pi) - math.pi
    deg = np.degrees(np.abs(dpsi))
    n = len(e)
    inside = float(np.mean(e <= 3.0 * extra["nav_sigma_m"])) if n else math.nan
    return {
        "navigation": "ekf",
        "nav_params": asdict(params if params is not None else NavParams()),
        "navigation_error": {
            "position_rms_m": _num(float(np.sqrt(np.mean(e * e)))) if n else None,
            "position_max_m": _num(float(np.max(e))) if n else None,
            "heading_rms_deg": _num(float(np.sqrt(np.mean(deg * deg)))) if n else None,
            "heading_max_deg": _num(float(np.max(deg))) if n else None,
            "inside_3sigma_share": _num(inside),
        },
        "navigation_status": {
            "fixes_accepted": status.fixes_accepted,
            "fixes_refused": status.fixes_refused,
            "fix_outliers_made": outcome.fix_outliers,
            "fixes_out_of_window": status.fixes_out_of_window,
            "fixes_dropped": status.fixes_dropped,
            "position_resets": status.position_resets,
            "heading_refused": status.heading_refused,
            "dvl_refused": status.dvl_refused,
            "final_pos_horiz_accuracy_m": _num(status.pos_horiz_accuracy_m),
            "max_pos_horiz_accuracy_m": _num(float(np.max(extra["nav_sigma_m"])))
            if n else None,
            "final_flags": int(status.flags),
        },
    }


__all__ = ["NAV_COLUMNS", "NavigatedSensors", "NavigationOutcome", "check_navigation",
           "navigation_summary"]
