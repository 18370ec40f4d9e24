"""Stage 4 of ``auv-gcs analyze``: the metrics of one run, assembled into its typed result.

:func:`analyze_file` runs the stages on one MCAP file (:mod:`~gcs_tools.analysis.reader`,
:mod:`~gcs_tools.analysis.alignment`, :mod:`~gcs_tools.analysis.arrivals`) and assembles an
:class:`~gcs_tools.analysis.result.AnalysisResult`: the time series of the window and a
JSON-ready summary with the metrics of ``auv-experiment`` plus control effort, total
variation and saturation share (:mod:`experiments.metrics`). The result types live in
:mod:`~gcs_tools.analysis.result`, the text reports (:func:`comparison_table` for several
runs side by side, :func:`format_report` for one run in full) in
:mod:`~gcs_tools.analysis.text`; both are re-exported here. Figures:
:mod:`~gcs_tools.analysis.plots`.

Scheme and parameters: ``CTRL_SCHEME`` (the scheme; else a scheme name in the file name),
``<SCHEME>_PHI`` (else :data:`DEFAULT_PHI`), ``KIN_*`` (for the velocity errors of the plots;
else the defaults), each the value logged last before the mission start, else the first
after it.

Metrics (``AnalysisResult.summary``; None where undefined)
-----------------------------------------------------------
- ``tracking_rms_m`` / ``tracking_max_m``: ``hypot(x - xd, y - yd)`` over the state
  samples with a reference; ``*_after_10s_m`` from t = 10 s on (as ``auv-experiment``).
- ``cross_track_rms_m`` / ``_max_m``: distance to the straight leg being flown
  (:mod:`~gcs_tools.analysis.arrivals`); loiters are excluded.
- ``items``, ``mission_time_flown_s``: :mod:`~gcs_tools.analysis.arrivals`.
- ``s1_reach_s`` / ``s2_reach_s``: first sample with ``|S| <= phi``.
- Controls: ``max_abs_*``, ``effort_*`` (integral of tau^2 dt, zero-order hold),
  ``tv_*`` (sum of ``|delta tau|``), ``saturation_share_*`` (fraction of samples with
  ``|tau| >=`` the vehicle's limit; 0 without a limit), over the control samples. For an
  actuator vehicle (``interface`` "actuators": HIL marker 1) the forces are the demanded
  NAMED_VALUE_FLOAT ``tau_u`` / ``tau_r`` and ``saturation_share_*`` the fraction of
  telemetry samples whose available force (``tau_*_av``) fell short of the demand
  (``tau_*_dem``) by more than :data:`SATURATION_TOL` of it.
- Actuators (the sim's ACTUATOR_OUTPUT_STATUS, when present): ``actuator_samples``,
  ``max_abs_rudder_deg``, ``max_shaft_rpm``; rudder activity (:func:`experiments.metrics.activity`):
  ``rudder_tv_deg`` (total variation), ``rudder_activity_deg_s`` (per second) and
  ``rudder_rate_rms_deg_s``; None without reports.
- Navigation: ``state_source`` (the truth channels 250/192 when logged) and
  ``navigation_error_*`` (:mod:`~gcs_tools.analysis.navigation`).
- Data quality: ``state_gaps`` / ``state_missing_steps`` (lost sim states), the logger's
  ``log_seq_gaps``, ``reference_matched`` / ``reference_interpolated`` /
  ``reference_missing`` (:mod:`~gcs_tools.analysis.alignment`), ``warnings``.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from autopilot.control.gains import SCHEMES
from autopilot.link import hil
from autopilot.model.vehicle import VehicleParams, load_vehicle
from autopilot.validation import ParameterError
from experiments import metrics
from gcs_tools.analysis.alignment import match_reference, paired_in_window
from gcs_tools.analysis.arrivals import (
    left_auto_us,
    mission_metrics,
    mission_start,
)
from gcs_tools.analysis.navigation import navigation_summary
from gcs_tools.analysis.reader import (
    AnalysisError,
    actuator_samples,
    decode_filters,
    hil_samples,
    json_number,
    missing_channels,
    named_values,
    param_at,
    parameters,
    read_channels,
    reference_samples,
    state_samples,
)
from gcs_tools.analysis.result import (
    ActuatorSeries,
    AnalysisResult,
    ControlSeries,
    SlidingSeries,
    TrackSeries,
)
from gcs_tools.analysis.text import TABLE_COLUMNS, comparison_table, format_report

DEFAULT_VEHICLE = "remus100-paper"
DEFAULT_PHI = 0.01
"""Boundary-layer width used for the reaching times when no ``<SCHEME>_PHI`` was logged."""
SETTLE_S = 10.0
"""Tracking statistics ``*_after_10s`` start this long after the mission start (as
``auv-experiment``: the vehicle at rest catches up with the reference first)."""
WINDOW_ENDS = ("log", "auto")
"""End of the analysis window: the end of the log, or when the vehicle leaves armed AUTO."""
SATURATION_TOL = 1e-3
"""An actuator vehicle's channel counts as saturated where ``|dem - av| > tol max(1, |dem|)``
(the two are float32 on the wire and equal up to rounding when not saturated)."""


# ------------------------------------------------------------------------- analysis

def scheme_from_name(stem: str) -> str | None:
    """A scheme name that is a word of ``stem`` (``square_ftsmc_200hz`` -> ``ftsmc``)."""
    words = set(re.split(r"[^a-z0-9]+", stem.lower()))
    for s in SCHEMES:
        if s in words:
            return s
    return None


def _rate_hz(t_s: np.ndarray) -> float | None:
    if len(t_s) < 2:
        return None
    d = float(np.median(np.diff(t_s)))
    return 1.0 / d if d > 0 else None


def _gaps(t_us: np.ndarray) -> tuple[int, int, float]:
    """(number of gaps, missing steps, step s) of a sample time series."""
    if t_us.size < 2:
        return 0, 0, math.nan
    d = np.diff(t_us)
    step = float(np.median(d))
    big = d > 1.5 * step
    return int(big.sum()), int(np.sum(np.rint(d[big] / step) - 1)), step * 1e-6


def _run_parameters(channels, path: Path, start_ns: int, end_ns: int, warnings: list[str]
                    ) -> tuple[str | None, str | None, float, str, dict[str, float]]:
    """(scheme, its source, phi, its source, KIN_* gains) in effect at the mission start."""
    params = parameters(channels)
    scheme, scheme_source = None, None
    code = param_at(params, "CTRL_SCHEME", start_ns)
    if code is not None and 0 <= int(code) < len(SCHEMES):
        scheme, scheme_source = SCHEMES[int(code)], "CTRL_SCHEME"
        values = {v for lt, n, v in params if n == "CTRL_SCHEME" and start_ns <= lt <= end_ns}
        if len(values | {code}) > 1:
            warnings.append("CTRL_SCHEME changed during the window: the scheme is the one at "
                            "the start")
    else:
        scheme = scheme_from_name(path.stem)
        scheme_source = "file name" if scheme else None
    phi, phi_source = DEFAULT_PHI, "default"
    if scheme is not None:
        v = param_at(params, f"{scheme.upper()}_PHI", start_ns)
        if v is not None and v > 0:
            phi, phi_source = v, f"{scheme.upper()}_PHI"
    kin = {}
    for k, default in (("kx", 0.5), ("ky", 0.5), ("lx", 2.0), ("ly", 2.0)):
        v = param_at(params, f"KIN_{k.upper()}", start_ns)
        kin[k] = v if v is not None else default
    return scheme, scheme_source, phi, phi_source, kin


def _load_vehicle(vehicle: VehicleParams | str | Path | None) -> VehicleParams:
    """``vehicle`` itself, or the shipped name / YAML path loaded (default
    :data:`DEFAULT_VEHICLE`)."""
    if isinstance(vehicle, VehicleParams):
        return vehicle
    try:
        return load_vehicle(vehicle if vehicle is not None else DEFAULT_VEHICLE)
    except ParameterError as exc:
        raise AnalysisError(f"vehicle: {exc}") from None


def analyze_file(path: str | Path, vehicle: VehicleParams | str | Path | None = None,
                 end: str = "log") -> AnalysisResult:
    """Analyse one MCAP log of a SITL run (the definitions: the docstrings of the modules
    of :mod:`gcs_tools.analysis`).

    Parameters
    ----------
    path : str or Path
        MCAP file written by ``auv-gcs log``.
    vehicle : VehicleParams, str or Path, optional
        Vehicle (object, shipped name or YAML path) whose ``tau_u_max_N`` /
        ``tau_r_max_Nm`` define saturation; default ``remus100-paper`` (no limits).
    end : {"log", "auto"}
        End of the window: the end of the log (default), or the last control step before
        the vehicle left armed AUTO (disarmed, another mode), if it did.

    Returns
    -------
    AnalysisResult

    Raises
    ------
    AnalysisError
        Missing file, not an MCAP file, or the needed channels are missing (the message
        names the file and the channels); a vehicle that cannot be loaded.
    """
    path = Path(path)
    if end not in WINDOW_ENDS:
        raise AnalysisError(f"end: expected one of {list(WINDOW_ENDS)}, got {end!r}")
    vehicle = _load_vehicle(vehicle)
    channels, metadata = read_channels(path, filters=decode_filters)
    missing = missing_channels(channels)
    if missing:
        raise AnalysisError(f"{path}: cannot analyse, missing " + "; ".join(missing))
    warnings: list[str] = []

    # state, controls, reference ------------------------------------------------------
    st_us, st = state_samples(channels, path)
    if st_us.size < 2:
        raise AnalysisError(f"{path}: fewer than two sim state samples")
    step_us = int(np.median(np.diff(st_us)))
    hil_rows = hil_samples(channels)
    if hil_rows is not None:
        hil_t_us, hil_cols = hil_rows
        hil_mode = hil_cols[:, 2]
    else:
        hil_t_us, hil_mode = np.empty(0, np.int64), np.empty(0)
    act_rows = actuator_samples(channels)
    actuated = act_rows is not None or (hil_rows is not None
                                        and bool(np.any(hil_cols[:, 3] == 1.0)))
    pt_us, pt = reference_samples(channels)

    # window --------------------------------------------------------------------------
    start = mission_start(channels, hil_t_us, hil_mode, step_us, pt_us, warnings)
    start_us = start.t_us
    start_ns = start_us * 1000
    win = st_us >= start_us
    if win.sum() < 2:
        raise AnalysisError(f"{path}: fewer than two sim state samples after the mission "
                            f"start at {start_us / 1e6:.3f} s")
    left_us = left_auto_us(hil_t_us, hil_mode, start_us)
    if end == "auto" and left_us is not None:
        win &= st_us < left_us
        if win.sum() < 2:
            raise AnalysisError(f"{path}: fewer than two sim state samples in armed AUTO")
    st_us, st = st_us[win], st[win]
    end_us = int(st_us[-1])
    end_ns = end_us * 1000
    t = (st_us - start_us) * 1e-6
    pt_win = (pt_us >= start_us) & (pt_us <= end_us)
    ref, interp = match_reference(st_us, pt_us[pt_win], pt[pt_win])
    if not np.isfinite(ref[:, 0]).any():
        raise AnalysisError(f"{path}: no reference sample (POSITION_TARGET_LOCAL_NED) after "
                            f"the mission start at {start_us / 1e6:.3f} s")
    pe = metrics.position_error(st[:, 0], st[:, 1], ref[:, 0], ref[:, 1])

    # controls ------------------------------------------------------------------------
    actuators = None
    forces: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    if actuated:
        forces = named_values(channels, ("tau_u", "tau_r", "tau_u_dem", "tau_u_av",
                                         "tau_r_dem", "tau_r_av"))
        if "tau_u" not in forces or "tau_r" not in forces:
            raise AnalysisError(f"{path}: an actuator vehicle's run without NAMED_VALUE_FLOAT "
                                "tau_u/tau_r (its forces)")
        controls = ControlSeries(*paired_in_window(forces["tau_u"], forces["tau_r"], start_us,
                                                   end_us), "NAMED_VALUE_FLOAT")
        at_t_us, at = act_rows if act_rows is not None else (np.empty(0, np.int64),
                                                            np.empty((0, 2)))
        aw = (at_t_us >= start_us) & (at_t_us <= end_us)
        if hil_rows is not None:
            cw = (hil_t_us >= start_us) & (hil_t_us <= end_us)
            cmd = ((hil_t_us[cw] - start_us) * 1e-6, hil_cols[cw, 0], hil_cols[cw, 1])
        else:
            cmd = (np.empty(0), np.empty(0), np.empty(0))
        actuators = ActuatorSeries((at_t_us[aw] - start_us) * 1e-6, at[aw, 0], at[aw, 1], *cmd)
        if act_rows is None:
            warnings.append("an actuator vehicle without the sim's ACTUATOR_OUTPUT_STATUS: no "
                            "rudder or shaft report")
    elif hil_rows is not None:
        cw = (hil_t_us >= start_us) & (hil_t_us <= end_us)
        controls = ControlSeries((hil_t_us[cw] - start_us) * 1e-6,
                                 hil_cols[cw, 0] * hil.TAU_U_FULL_SCALE_N,
                                 hil_cols[cw, 1] * hil.TAU_R_FULL_SCALE_NM,
                                 "HIL_ACTUATOR_CONTROLS")
    else:
        nv = named_values(channels, ("tau_u", "tau_r"))
        controls = ControlSeries(*paired_in_window(nv["tau_u"], nv["tau_r"], start_us, end_us),
                                 "NAMED_VALUE_FLOAT")
    nv = named_values(channels, ("s1", "s2"))
    if "s1" in nv and "s2" in nv:
        sliding = SlidingSeries(*paired_in_window(nv["s1"], nv["s2"], start_us, end_us))
    else:
        warnings.append("no NAMED_VALUE_FLOAT s1/s2 in the log: no reaching times")
        sliding = SlidingSeries(np.empty(0), np.empty(0), np.empty(0))

    # parameters, scheme --------------------------------------------------------------
    scheme, scheme_source, phi, phi_source, kin = _run_parameters(channels, path, start_ns,
                                                                  end_ns, warnings)

    # mission -------------------------------------------------------------------------
    mission_summary, xt, nav = mission_metrics(channels, start_ns, end_ns, vehicle, t,
                                               st[:, 0], st[:, 1], ref[:, 0], ref[:, 1],
                                               warnings)
    track = TrackSeries(t, st[:, 0], st[:, 1], st[:, 2], st[:, 3], st[:, 4], st[:, 5],
                        ref[:, 0], ref[:, 1], ref[:, 2], ref[:, 3], ref[:, 4], ref[:, 5],
                        interp, pe, xt)
    xt_f = track.cross_track_m[np.isfinite(track.cross_track_m)]

    # summary -------------------------------------------------------------------------
    act_summary = _actuator_summary(actuators, forces, start_us, end_us)
    has_ref = np.isfinite(pe)
    late = has_ref & (t >= SETTLE_S)
    gaps, lost, _ = _gaps(st_us)
    if gaps:
        warnings.append(f"{lost} sim state steps missing in {gaps} gaps (lost by the logger?)")
    if left_us is not None and end == "log":
        warnings.append(f"the vehicle left armed AUTO at {(left_us - start_us) * 1e-6:.3f} s "
                        "(window kept to the end of the log; end='auto' stops there)")
    stats = metadata.get("auv-gcs.log.stats", {})
    cu, cr = controls.tau_u_N, controls.tau_r_Nm
    ct = controls.t_s
    summary: dict[str, Any] = {
        "file": str(path),
        "label": path.stem,
        "scheme": scheme,
        "scheme_source": scheme_source,
        "vehicle": vehicle.name,
        "tau_u_max_N": vehicle.tau_u_max_N,
        "tau_r_max_Nm": vehicle.tau_r_max_Nm,
        "phi": phi,
        "phi_source": phi_source,
        "start_sim_s": start_us * 1e-6,
        "start_source": start.source,
        "end_sim_s": end_us * 1e-6,
        "end_rule": end,
        "left_auto_s": json_number((left_us - start_us) * 1e-6) if left_us is not None else None,
        "duration_s": (end_us - start_us) * 1e-6,
        "state_samples": int(len(t)),
        "state_rate_hz": json_number(_rate_hz(t)),
        "state_gaps": gaps,
        "state_missing_steps": lost,
        "reference_rate_hz": json_number(_rate_hz(pt_us[pt_win] * 1e-6)),
        "reference_matched": int(np.sum(has_ref & ~interp)),
        "reference_interpolated": int(np.sum(has_ref & interp)),
        "reference_missing": int(np.sum(~has_ref)),
        "reference_method": ("logged at every state sample" if not np.any(interp) else
                             "cubic Hermite interpolation (positions, velocities) between the "
                             "logged samples where none has the state's time"),
        "controls_source": controls.source,
        "controls_rate_hz": json_number(_rate_hz(ct)),
        "sliding_rate_hz": json_number(_rate_hz(sliding.t_s)),
        "tracking_rms_m": json_number(metrics.rms(pe[has_ref])),
        "tracking_max_m": json_number(metrics.max_abs(pe[has_ref])),
        "tracking_rms_after_10s_m": json_number(metrics.rms(pe[late])),
        "tracking_max_after_10s_m": json_number(metrics.max_abs(pe[late])),
        "cross_track_rms_m": json_number(metrics.rms(xt_f)),
        "cross_track_max_m": json_number(metrics.max_abs(xt_f)),
        "cross_track_samples": int(xt_f.size),
        **mission_summary,
        "s1_reach_s": metrics.first_time_within(sliding.t_s, sliding.s1, phi),
        "s2_reach_s": metrics.first_time_within(sliding.t_s, sliding.s2, phi),
        "max_abs_tau_u_N": json_number(metrics.max_abs(cu)),
        "max_abs_tau_r_Nm": json_number(metrics.max_abs(cr)),
        "effort_tau_u_N2s": metrics.control_effort(ct, cu),
        "effort_tau_r_N2m2s": metrics.control_effort(ct, cr),
        "tv_tau_u_N": metrics.total_variation(cu),
        "tv_tau_r_Nm": metrics.total_variation(cr),
        "saturation_share_tau_u": metrics.saturation_share(cu, vehicle.tau_u_max_N),
        "saturation_share_tau_r": metrics.saturation_share(cr, vehicle.tau_r_max_Nm),
        "interface": "actuators" if actuated else "force",
        **act_summary,
        **navigation_summary(channels, st_us, st, start_us, end_us),
        "log_messages": int(stats["messages"]) if "messages" in stats else None,
        "log_seq_gaps": int(stats["seq_gaps"]) if "seq_gaps" in stats else None,
        "warnings": warnings,
    }
    return AnalysisResult(path=path, label=path.stem, scheme=scheme, vehicle=vehicle,
                          start_sim_s=start_us * 1e-6, end_sim_s=end_us * 1e-6, track=track,
                          controls=controls, sliding=sliding, nav_items=tuple(nav),
                          kinematic_gains=kin, summary=summary, actuators=actuators)


def _saturated_share(dem: tuple[np.ndarray, np.ndarray] | None,
                     av: tuple[np.ndarray, np.ndarray] | None, start_us: int,
                     end_us: int) -> float | None:
    """Share of the window's samples (paired by time) where ``av`` fell short of ``dem``."""
    if dem is None or av is None:
        return None
    _, d, a = paired_in_window(dem, av, start_us, end_us)
    if d.size == 0:
        return None
    return float(np.mean(np.abs(d - a) > SATURATION_TOL * np.maximum(1.0, np.abs(d))))


def _actuator_summary(act: ActuatorSeries | None, nv: Mapping[str, Any], start_us: int,
                      end_us: int) -> dict[str, Any]:
    """The actuator metrics of the summary (module docstring); None for a force vehicle."""
    out: dict[str, Any] = dict.fromkeys(
        ("actuator_samples", "max_abs_rudder_deg", "max_shaft_rpm", "rudder_tv_deg",
         "rudder_activity_deg_s", "rudder_rate_rms_deg_s"))
    if act is None:
        return out
    for ch in ("u", "r"):
        share = _saturated_share(nv.get(f"tau_{ch}_dem"), nv.get(f"tau_{ch}_av"), start_us,
                                 end_us)
        if share is not None:
            out[f"saturation_share_tau_{ch}"] = share
    out["actuator_samples"] = int(act.t_s.size)
    if act.t_s.size:
        tv, per_s, rms_rate = metrics.activity(act.t_s, act.rudder_deg)
        out.update(max_abs_rudder_deg=json_number(metrics.max_abs(act.rudder_deg)),
                   max_shaft_rpm=json_number(float(np.max(act.shaft_rpm))),
                   rudder_tv_deg=json_number(tv), rudder_activity_deg_s=json_number(per_s),
                   rudder_rate_rms_deg_s=json_number(rms_rate))
    return out


def analyze_files(paths: Iterable[str | Path], vehicle: VehicleParams | str | None = None,
                  end: str = "log") -> list[AnalysisResult]:
    """:func:`analyze_file` of each path (the vehicle loaded once)."""
    vehicle = _load_vehicle(vehicle)
    return [analyze_file(p, vehicle, end) for p in paths]


__all__ = [
    "DEFAULT_PHI", "DEFAULT_VEHICLE", "SETTLE_S", "TABLE_COLUMNS", "WINDOW_ENDS",
    "ActuatorSeries", "AnalysisResult", "ControlSeries", "SATURATION_TOL", "SlidingSeries",
    "TrackSeries", "analyze_file",
    "analyze_files", "comparison_table", "format_report", "scheme_from_name",
]
