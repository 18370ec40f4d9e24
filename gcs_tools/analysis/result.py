"""The typed result of ``auv-gcs analyze``: the time series of the analysis window and the
summary of one MCAP file.

:class:`AnalysisResult` is what :func:`gcs_tools.analysis.report.analyze_file` returns; its
``summary`` keys are listed in :mod:`~gcs_tools.analysis.report`. The text reports are in
:mod:`~gcs_tools.analysis.text`, the figures in :mod:`~gcs_tools.analysis.plots`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from autopilot.model.vehicle import VehicleParams
from gcs_tools.analysis.arrivals import NavItem


@dataclass(frozen=True)
class TrackSeries:
    """Vehicle state and reference at the sim's state samples of the analysis window.

    Attributes
    ----------
    t_s : ndarray, shape (n,)
        Time from the mission start (s).
    x_m, y_m, psi_rad, u_m_s, v_m_s, r_rad_s : ndarray, shape (n,)
        True state: north, east (m), yaw (rad), surge, sway (m/s), yaw rate (rad/s).
    xd_m, yd_m, vxd_m_s, vyd_m_s, axd_m_s2, ayd_m_s2 : ndarray, shape (n,)
        Reference position (m), velocity (m/s) and acceleration (m/s^2) in NED; NaN where
        none is available.
    ref_interpolated : ndarray of bool, shape (n,)
        True where the reference was interpolated rather than logged at that time.
    pos_error_m : ndarray, shape (n,)
        ``hypot(x - xd, y - yd)`` (m); NaN without a reference.
    cross_track_m : ndarray, shape (n,)
        Distance to the leg being flown (m); NaN outside the legs.
    """

    t_s: np.ndarray
    x_m: np.ndarray
    y_m: np.ndarray
    psi_rad: np.ndarray
    u_m_s: np.ndarray
    v_m_s: np.ndarray
    r_rad_s: np.ndarray
    xd_m: np.ndarray
    yd_m: np.ndarray
    vxd_m_s: np.ndarray
    vyd_m_s: np.ndarray
    axd_m_s2: np.ndarray
    ayd_m_s2: np.ndarray
    ref_interpolated: np.ndarray
    pos_error_m: np.ndarray
    cross_track_m: np.ndarray

    @property
    def n(self) -> int:
        return len(self.t_s)


@dataclass(frozen=True)
class ControlSeries:
    """Commanded controls of the analysis window.

    Attributes
    ----------
    t_s : ndarray
        Time from the mission start (s).
    tau_u_N, tau_r_Nm : ndarray
        Surge force (N) and yaw moment (N m) the autopilot commanded.
    source : str
        ``"HIL_ACTUATOR_CONTROLS"`` (every control step) or ``"NAMED_VALUE_FLOAT"``.
    """

    t_s: np.ndarray
    tau_u_N: np.ndarray
    tau_r_Nm: np.ndarray
    source: str


@dataclass(frozen=True)
class ActuatorSeries:
    """The sim's actual actuators and the autopilot's commands (actuator vehicles).

    Attributes
    ----------
    t_s : ndarray
        Time from the mission start (s) of the sim's reports.
    shaft_rpm, rudder_deg : ndarray
        Actual shaft speed (rpm) and rudder angle (deg, positive to starboard).
    cmd_t_s, shaft_cmd, rudder_cmd : ndarray
        Times (s) and the autopilot's commands as fractions of the limits (HIL channels 0,
        1); empty without HIL_ACTUATOR_CONTROLS.
    """

    t_s: np.ndarray
    shaft_rpm: np.ndarray
    rudder_deg: np.ndarray
    cmd_t_s: np.ndarray
    shaft_cmd: np.ndarray
    rudder_cmd: np.ndarray


@dataclass(frozen=True)
class SlidingSeries:
    """The law's sliding variables S1, S2 (NAMED_VALUE_FLOAT, telemetry rate).

    Attributes
    ----------
    t_s : ndarray
        Time from the mission start (s), samples where both were logged.
    s1, s2 : ndarray
        Sliding variables (S1 in m/s, S2 as defined by the scheme).
    """

    t_s: np.ndarray
    s1: np.ndarray
    s2: np.ndarray


@dataclass(frozen=True)
class AnalysisResult:
    """Everything :func:`analyze_file` found in one MCAP file.

    Attributes
    ----------
    path : Path
        The file.
    label : str
        The file's stem (the row label of :func:`comparison_table`).
    scheme : str or None
        The control scheme (CTRL_SCHEME if logged, else from the file name).
    vehicle : VehicleParams
        Vehicle whose actuator limits define saturation.
    start_sim_s, end_sim_s : float
        Sim time of the mission start and of the last state sample (s).
    track, controls, sliding : TrackSeries, ControlSeries, SlidingSeries
        The time series of the window (times from the mission start).
    actuators : ActuatorSeries or None
        The actual actuators and the commands of an actuator vehicle.
    nav_items : tuple of NavItem
        The mission's waypoints and loiters (empty without a mission).
    kinematic_gains : dict
        ``kx, ky, lx, ly`` of the desired velocities (logged KIN_* or the defaults).
    summary : dict
        JSON-ready metrics (see the module docstring and :mod:`~gcs_tools.analysis.arrivals`).
    """

    path: Path
    label: str
    scheme: str | None
    vehicle: VehicleParams
    start_sim_s: float
    end_sim_s: float
    track: TrackSeries
    controls: ControlSeries
    sliding: SlidingSeries
    nav_items: tuple[NavItem, ...]
    kinematic_gains: Mapping[str, float]
    summary: dict[str, Any] = field(repr=False)
    actuators: ActuatorSeries | None = None

    @property
    def display_name(self) -> str:
        """``label`` with the scheme, for legends: ``"run1 (tsmc)"``."""
        return f"{self.label} ({self.scheme})" if self.scheme else self.label

    def waypoint_circles(self) -> list[tuple[float, float, float]]:
        """(north, east, radius) of the mission's waypoints and loiters, for the path plot."""
        return [(it.north_m, it.east_m, it.radius_m) for it in self.nav_items]

    def columns(self) -> dict[str, np.ndarray]:
        """The track as the CSV-column arrays :mod:`experiments.plots` draws."""
        tr = self.track
        return {"t_s": tr.t_s, "x_m": tr.x_m, "y_m": tr.y_m, "psi_rad": tr.psi_rad,
                "u_m_s": tr.u_m_s, "v_m_s": tr.v_m_s, "r_rad_s": tr.r_rad_s,
                "xd_m": tr.xd_m, "yd_m": tr.yd_m}


__all__ = ["ActuatorSeries", "AnalysisResult", "ControlSeries", "SlidingSeries", "TrackSeries"]
