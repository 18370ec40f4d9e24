"""One experiment case (scheme x reference x disturbance ...): build, run, summarise."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np

from autopilot.control.controller import Controller
from autopilot.control.gains import (
    SCHEMES,
    ControllerConfig,
    KinematicGains,
    load_gains,
    resolve_gains,
)
from autopilot.control.supervisor import POLICIES, SupervisorSettings
from autopilot.guidance.analytic import REFERENCES, paper_reference
from autopilot.model.vehicle import VehicleParams, load_vehicle
from autopilot.navigation import NavParams
from autopilot.validation import ParameterError
from experiments import metrics
from experiments.navigation import check_navigation, navigation_summary
from experiments.runner import RunResult, event_dict, simulate
from sim.disturbances import DISTURBANCES
from sim.plant import Plant
from sim.plants import make_plant
from sim.truth import CurrentParams, PlantScale, SensorParams

# The paper starts every run at rest with psi(0) = 0. For its circle that gives
# ud(0) = -0.49 m/s, which breaks the laws' assumption ud > 0; our default for the
# circle is the reference's initial direction of motion instead (see README).
DEFAULT_INITIAL_YAW_DEG = {"line": 0.0, "circle": 90.0}

POS_SETTLE_TOL_M = 0.05
VEL_SETTLE_TOL_M_S = 0.01

# The keys summarize() adds about the law supervisor (see :func:`supervision_summary`).
SUPERVISION_KEYS = ("on_law_failure", "law_failure", "law_events", "fallback_time_s")


@dataclass(frozen=True)
class Case:
    """Settings of one offline run (defaults: the paper's line case with TSMC).

    ``on_law_failure``: what happens when the law's assumptions fail, ``"fallback"`` (the
    vehicle's behaviour, the default) or ``"stop"`` (the laws as published; the paper
    reproduction), see :mod:`autopilot.control.supervisor`.
    ``plant``: the simulated vehicle (:func:`sim.plants.make_plant`; None: the ``vehicle``'s
    name, a truth model if there is one of that name); ``current`` (truth models only) and
    ``sensors``: the environment (None: still water, exact measurements).
    ``current_compensation``: the current compensation on or off in place of the gains file's
    ``kinematics.compensation`` (None: the file's, off by default).
    ``plant_scale``: factors on the truth model's coefficients, ``((name, factor), ...)``
    (:func:`sim.truth.scale_truth`; default none).
    ``gains``: a gains file (name or path; ``"paper"``: the paper's section-5 gains); None:
    the file the vehicle names (:func:`autopilot.control.gains.resolve_gains`), else the
    paper's.
    ``navigation``: what the laws see, "direct" (the sensors' state, the default) or "ekf"
    (the navigation filter's estimate, with ``nav_params``; None: its defaults).
    """

    scheme: str = "tsmc"
    reference: str = "line"
    disturbance: str = "none"
    duration_s: float = 30.0
    rate_hz: float = 200.0
    substeps: int = 4
    vehicle: str = "remus100-paper"
    initial_yaw_deg: float | None = None
    gains: str | None = None
    on_law_failure: str = "fallback"
    plant: str | None = None
    current: CurrentParams | None = None
    sensors: SensorParams | None = None
    current_compensation: bool | None = None
    plant_scale: PlantScale = ()
    navigation: str = "direct"
    nav_params: NavParams | None = None

    def __post_init__(self) -> None:
        check_compensation(self.current_compensation)
        check_navigation(self.navigation)
        checks = (("scheme", SCHEMES), ("reference", REFERENCES), ("disturbance", DISTURBANCES),
                  ("on_law_failure", POLICIES))
        for name, allowed in checks:
            if getattr(self, name) not in allowed:
                raise ParameterError(
                    f"{name}: expected one of {list(allowed)}, got {getattr(self, name)!r}")
        for name in ("duration_s", "rate_hz"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ParameterError(f"{name}: expected a finite value > 0, got {value!r}")
        if not isinstance(self.substeps, int) or self.substeps < 1:
            raise ParameterError(f"substeps: expected an integer >= 1, got {self.substeps!r}")
        if self.initial_yaw_deg is not None and not math.isfinite(self.initial_yaw_deg):
            raise ParameterError(f"initial_yaw_deg: expected a finite angle, "
                                 f"got {self.initial_yaw_deg!r}")

    @property
    def yaw0_deg(self) -> float:
        if self.initial_yaw_deg is not None:
            return self.initial_yaw_deg
        return DEFAULT_INITIAL_YAW_DEG[self.reference]

    @property
    def label(self) -> str:
        return f"{self.reference}/{self.disturbance}/{self.scheme}"


def build(case: Case) -> tuple[Plant, Controller, tuple[float, ...], VehicleParams]:
    """Plant, controller and initial state for ``case``. Raises ParameterError."""
    vehicle = load_vehicle(case.vehicle)
    cfg = with_compensation(load_gains(case.scheme, resolve_gains(vehicle, case.gains)),
                            case.current_compensation)
    controller = Controller(cfg, vehicle, paper_reference(case.reference), case.rate_hz)
    plant = make_plant(case.plant or case.vehicle, case.current, case.disturbance,
                       case.plant_scale)
    x0 = (0.0, 0.0, math.radians(case.yaw0_deg), 0.0, 0.0, 0.0)
    return plant, controller, x0, vehicle


def run_case(case: Case, progress: Callable[[float], None] | None = None
             ) -> tuple[RunResult, dict[str, Any]]:
    """Run ``case`` and return the time series and its summary (see :func:`summarize`).

    Raises ParameterError (bad input, or a vehicle and plant whose interfaces differ)."""
    plant, controller, x0, vehicle = build(case)
    result = simulate(plant, controller, x0, case.duration_s, case.substeps, progress,
                      SupervisorSettings(case.on_law_failure), case.sensors,
                      case.navigation, case.nav_params)
    out = summarize(case, result, vehicle)
    gains = resolve_gains(vehicle, case.gains)
    if gains is not None:                   # the paper's runs keep their published keys
        out["gains"] = str(gains)
    out.update(environment_summary(plant.name, vehicle, case.current, case.sensors,
                                   result, controller.cfg.kinematics, case.plant_scale))
    out.update(navigation_summary(result.columns, result.extra, result.navigation,
                                  case.nav_params))
    return result, out


def check_compensation(on: bool | None) -> None:
    """Refuse a compensation switch that is not None, True or False."""
    if on is not None and not isinstance(on, bool):
        raise ParameterError(f"current_compensation: expected true or false, got {on!r}")


def with_compensation(cfg: ControllerConfig, on: bool | None) -> ControllerConfig:
    """``cfg`` with the current compensation on or off (None: unchanged)."""
    if on is None:
        return cfg
    return replace(cfg, kinematics=replace(cfg.kinematics, compensation=on))


def _num(x: float | None) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)


def summarize(case: Case, r: RunResult, vehicle: VehicleParams) -> dict[str, Any]:
    """The metrics of one run as a JSON-ready dict (None where undefined)."""
    t = r["t_s"]
    pe = metrics.position_error(r["x_m"], r["y_m"], r["xd_m"], r["yd_m"])
    n = r.n
    out: dict[str, Any] = {
        "scheme": case.scheme,
        "reference": case.reference,
        "disturbance": case.disturbance,
        "vehicle": vehicle.name,
        "rate_hz": case.rate_hz,
        "duration_s": case.duration_s,
        "initial_yaw_deg": case.yaw0_deg,
        "s1_0": _num(float(r["s1"][0])) if n else None,
        "s2_0": _num(float(r["s2"][0])) if n else None,
        "s1_reach_s": metrics.first_time_within(t, r["s1"], r.phi),
        "s2_reach_s": metrics.first_time_within(t, r["s2"], r.phi),
        "eu_settle_s": metrics.last_time_outside(t, r.extra["eu_m_s"], VEL_SETTLE_TOL_M_S),
        "ev_settle_s": metrics.last_time_outside(t, r.extra["ev_m_s"], VEL_SETTLE_TOL_M_S),
        "pos_settle_s": metrics.last_time_outside(t, pe, POS_SETTLE_TOL_M),
        "final_pos_error_m": _num(float(pe[-1])) if n else None,
        "rms_pos_error_m": _num(metrics.rms(pe)),
        "max_pos_error_last_10s_m": _num(metrics.max_abs(pe[t >= t[-1] - 10.0])) if n else None,
        "max_abs_tau_u_N": _num(metrics.max_abs(r["tau_u_N"])),
        "max_abs_tau_r_Nm": _num(metrics.max_abs(r["tau_r_Nm"])),
        "effort_tau_u_N2s": metrics.control_effort(t, r["tau_u_N"]),
        "effort_tau_r_N2m2s": metrics.control_effort(t, r["tau_r_Nm"]),
        "tv_tau_u_N": metrics.total_variation(r["tau_u_N"]),
        "tv_tau_r_Nm": metrics.total_variation(r["tau_r_Nm"]),
        "saturation_share_tau_u": metrics.saturation_share(r["tau_u_N"], vehicle.tau_u_max_N),
        "saturation_share_tau_r": metrics.saturation_share(r["tau_r_Nm"], vehicle.tau_r_max_Nm),
        "ok": r.ok,
        "message": r.message,
    }
    if r.fail_time_s is not None:
        out["fail_time_s"] = r.fail_time_s
        out["fail_status"] = r.status.name
    out.update(supervision_summary(r))
    return out


def environment_summary(plant: str, vehicle: VehicleParams, current: CurrentParams | None,
                        sensors: SensorParams | None, r: RunResult,
                        kinematics: KinematicGains | None = None,
                        scale: PlantScale = ()) -> dict[str, Any]:
    """The plant, current and sensors of a run and its actuator metrics, as JSON.

    Empty for a force run of the vehicle's own plant in still water with exact sensors (the
    paper's runs keep their published keys). Otherwise ``plant``, ``current`` and
    ``sensors`` (their fields, or None), ``current_compensation`` (whether it flew) with
    its ``ki``, ``kv``, and with coefficient factors on the truth ``plant_scale``
    (``{name: factor}``); with actuators: the share of control steps whose
    surge / yaw command saturated (``saturation_share_tau_u`` / ``_tau_r``, from the
    allocation's flags: the force limits of :func:`summarize` are None), the rudder's
    activity (:func:`experiments.metrics.activity`: ``rudder_tv_deg``,
    ``rudder_activity_deg_s`` = total variation per second, ``rudder_rate_rms_deg_s``) and
    the largest rudder angle and shaft speed.
    """
    out: dict[str, Any] = {}
    comp = kinematics is not None and kinematics.compensation
    if plant != vehicle.name or current is not None or sensors is not None \
            or r.interface == "actuators" or comp or scale:
        out["plant"] = plant
        if scale:
            out["plant_scale"] = dict(scale)
        out["current_compensation"] = comp
        if comp:
            assert kinematics is not None
            out["current_compensation_gains"] = {"ki": kinematics.ki, "kv": kinematics.kv}
        out["current"] = asdict(current) if current is not None else None
        out["sensors"] = asdict(sensors) if sensors is not None else None
    if r.interface == "actuators":
        t = r["t_s"]
        tv, per_s, rms_rate = metrics.activity(t, r["rudder_deg"])
        out.update({
            # the force limits are None: saturation is the allocation's
            "saturation_share_tau_u": metrics.share_nonzero(r.extra["surge_saturation"]),
            "saturation_share_tau_r": metrics.share_nonzero(r.extra["yaw_saturation"]),
            "rudder_tv_deg": tv,
            "rudder_activity_deg_s": per_s,
            "rudder_rate_rms_deg_s": rms_rate,
            "max_abs_rudder_deg": _num(metrics.max_abs(r["rudder_deg"])),
            "max_shaft_rpm": _num(float(np.max(r["shaft_rpm"]))) if r.n else None,
        })
    return out


def supervision_summary(r: RunResult) -> dict[str, Any]:
    """What the law supervisor did in run ``r`` (the keys of :data:`SUPERVISION_KEYS`).

    - ``on_law_failure``: the policy, "fallback" or "stop";
    - ``law_failure``: None (the law's assumptions held), "stopped" or "fallback";
    - ``law_events``: each event, ``{"event": "fallback" | "stopped", "t_s", "status",
      "reason"}`` or ``{"event": "resumed", "t_s", "fallback_s"}``;
    - ``fallback_time_s``: the time (s) the fallback law flew.
    """
    return {"on_law_failure": r.on_law_failure, "law_failure": r.law_failure,
            "law_events": [event_dict(e) for e in r.events],
            "fallback_time_s": r.fallback_time_s}


def case_dict(case: Case) -> dict[str, Any]:
    return asdict(case)
