"""Stage 5 of ``auv-gcs analyze``: figures of analysed runs (PNG, drawn by
:mod:`experiments.plots`, the paper figures' module, imported when drawing).

:func:`write_plots` overlays the runs of :class:`~gcs_tools.analysis.result.AnalysisResult`
objects: path, states, position errors, controls, velocity errors and sliding variables.
Series longer than :data:`MAX_PLOT_POINTS` are decimated.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from gcs_tools.analysis.result import AnalysisResult

MAX_PLOT_POINTS = 20_000
"""Series longer than this are decimated (every k-th sample) for the figures."""


def _every(n: int) -> int:
    return max(1, math.ceil(n / MAX_PLOT_POINTS))


def velocity_errors(result: AnalysisResult, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Surge and sway velocity errors ``eu = u - ud``, ``ev = v - vd`` (m/s) at the state
    samples of times ``t_s`` (desired velocities of eq. (9) with the logged or default KIN_*
    gains, :func:`autopilot.control.laws.kinematics`); NaN without a state or reference."""
    from autopilot.control.gains import KinematicGains
    from autopilot.control.laws import kinematics
    from autopilot.control.reference import RefSample

    tr = result.track
    k = KinematicGains(**result.kinematic_gains)
    idx = np.searchsorted(tr.t_s, t_s - 1e-9)
    eu = np.full(len(t_s), np.nan)
    ev = np.full(len(t_s), np.nan)
    for j, i in enumerate(idx.tolist()):
        if i >= tr.n or abs(tr.t_s[i] - t_s[j]) > 1e-6 or not math.isfinite(tr.xd_m[i]):
            continue
        ref = RefSample(tr.xd_m[i], tr.yd_m[i], tr.vxd_m_s[i], tr.vyd_m_s[i], tr.axd_m_s2[i],
                        tr.ayd_m_s2[i], 0.0, 0.0)
        x = (tr.x_m[i], tr.y_m[i], tr.psi_rad[i], tr.u_m_s[i], tr.v_m_s[i], tr.r_rad_s[i])
        kk = kinematics(k, result.vehicle, ref, x)
        eu[j], ev[j] = kk.eu, kk.ev
    return eu, ev


def write_plots(results: Sequence[AnalysisResult], out_dir: str | Path,
                prefix: str | None = None) -> list[Path]:
    """Figures of the runs overlaid, as PNG files in ``out_dir``.

    ``PREFIX_path.png`` (paths, the first run's reference, waypoints with acceptance
    circles), ``_states``, ``_position_errors`` (x - xd, y - yd), ``_controls`` (with the
    vehicle's limits dotted) and ``_sliding`` (eu, ev, S1, S2) against time; with the sim's
    actuator reports (actuator vehicles), ``_actuators`` (actual rudder angle and shaft
    speed of the runs that have them). ``prefix`` defaults to the file stem of a single
    run, ``comparison`` for several.

    Returns
    -------
    list of Path
        The files written.
    """
    from experiments import plots

    if not results:
        return []
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    prefix = prefix or (results[0].label if len(results) == 1 else "comparison")
    tracks, ctrls, slides = [], [], []
    for r in results:
        name = r.display_name
        k = _every(r.track.n)
        tracks.append((name, {key: v[::k] for key, v in r.columns().items()}))
        k = _every(len(r.controls.t_s))
        ctrls.append((name, {"t_s": r.controls.t_s[::k], "tau_u_N": r.controls.tau_u_N[::k],
                             "tau_r_Nm": r.controls.tau_r_Nm[::k]}))
        k = _every(len(r.sliding.t_s))
        ts = r.sliding.t_s[::k]
        eu, ev = velocity_errors(r, ts)
        slides.append((name, {"t_s": ts, "eu_m_s": eu, "ev_m_s": ev, "s1": r.sliding.s1[::k],
                              "s2": r.sliding.s2[::k]}))
    title = results[0].display_name if len(results) == 1 else f"{len(results)} runs"
    veh = results[0].vehicle
    acts = []
    for r in results:
        a = r.actuators
        if a is not None and a.t_s.size:
            k = _every(a.t_s.size)
            acts.append((r.display_name, {"t_s": a.t_s[::k], "rudder_deg": a.rudder_deg[::k],
                                          "shaft_rpm": a.shaft_rpm[::k]}))
    extra = [plots.plot_actuators(acts, out / f"{prefix}_actuators.png",
                                  f"{title}: actuators")] if acts else []
    return [
        plots.plot_path(tracks, out / f"{prefix}_path.png", f"{title}: path",
                        results[0].waypoint_circles()),
        plots.plot_states(tracks, out / f"{prefix}_states.png", f"{title}: states"),
        plots.plot_position_errors(tracks, out / f"{prefix}_position_errors.png",
                                   f"{title}: position errors"),
        plots.plot_controls(ctrls, out / f"{prefix}_controls.png", f"{title}: controls",
                            veh.tau_u_max_N, veh.tau_r_max_Nm),
        plots.plot_velocity_errors(slides, out / f"{prefix}_sliding.png",
                                   f"{title}: velocity errors, sliding variables"),
    ] + extra


__all__ = ["MAX_PLOT_POINTS", "velocity_errors", "write_plots"]
