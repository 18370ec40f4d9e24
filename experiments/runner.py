"""Closed loop in one process: the controller sampled at a fixed rate with zero-order hold,
the plant integrated by fixed-step RK4 at a finer step.

This is the loop the SITL reproduces across two processes: at step k the controller reads
the state at ``t_k = k / rate``, its command is held over ``[t_k, t_k+1)`` while the plant
takes ``substeps`` RK4 steps.

The law runs under the vehicle's supervisor (:class:`autopilot.control.supervisor.LawSupervisor`):
with policy ``"fallback"`` (the default, what the vehicle does) a failure of the law's
assumptions hands the vehicle to the fallback law until the law has been OK for
``recover_s``; with policy ``"stop"`` (the paper's laws as published) the run ends at the
first failure.

Each step is the vehicle's actuated control step (:class:`autopilot.control.actuated.
ControlPath`): law, supervisor, allocation to the nominal vehicle's interface, with the
law's integral held against actuator saturation. The plant is any :class:`sim.plant.Plant`
(the force-input plant of eqs. (1)-(2), or a truth model with shaft and rudder commands in a
current); a pairing whose interfaces differ is refused. The controller sees the
plant's state through the sensor model (:class:`sim.truth.SensorModel`, exact by default)
or, with ``navigation`` "ekf", through the navigation filter fed by the sensors
(:class:`experiments.navigation.NavigatedSensors`); the series hold the true state.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from autopilot.control.actuated import ControlPath
from autopilot.control.controller import Controller
from autopilot.control.laws import LawStatus
from autopilot.control.supervisor import (
    FallbackEntered,
    LawResumed,
    LawStopped,
    LawSupervisor,
    Source,
    SupervisorEvent,
    SupervisorSettings,
)
from autopilot.navigation import NavParams
from experiments.navigation import (
    NAV_COLUMNS,
    NavigatedSensors,
    NavigationOutcome,
    check_navigation,
)
from sim.plant import Plant
from sim.plants import check_pairing
from sim.truth import SensorModel, SensorParams

CSV_COLUMNS = (
    "t_s", "x_m", "y_m", "psi_rad", "u_m_s", "v_m_s", "r_rad_s", "xd_m", "yd_m",
    "ud_m_s", "vd_m_s", "s1", "s2", "tau_u_N", "tau_r_Nm",
)


@dataclass
class RunResult:
    """Time series of one run, one row per control step (named arrays, CSV column names).

    ``tau_u_N`` / ``tau_r_Nm`` are the demands flown (the law's, or the fallback law's
    while it flies; ``extra["fallback"]`` is 1 at those steps); ``extra`` also holds what
    was available (``tau_u_av_N``, ``tau_r_av_Nm``) and the saturation of each channel
    (``surge_saturation``, ``yaw_saturation``: -1, 0, 1). With a truth plant
    (``interface`` "actuators") ``columns`` add ``rudder_deg`` and ``shaft_rpm`` (the
    actual actuators) and ``extra`` the wire commands ``shaft_cmd``, ``rudder_cmd``
    (fractions of the limits). ``ok`` is False when the law reported an assumption
    failure; ``message`` then says when and why and what followed, ``status`` and
    ``fail_time_s`` are those of the first failure, ``events`` lists what the supervisor did
    (policy ``on_law_failure``). With policy stop the series end before the failing step.
    ``actuator_columns`` names the plant's actual actuators among ``columns``
    (:attr:`sim.plant.Plant.actuator_columns`). With navigation "ekf" ``extra`` adds the
    estimate the laws flew on (:data:`experiments.navigation.NAV_COLUMNS`) and
    ``navigation`` holds the filter's status at the end.
    """

    columns: dict[str, np.ndarray]
    ok: bool
    message: str
    phi: float
    status: LawStatus = LawStatus.OK
    fail_time_s: float | None = None
    extra: dict[str, np.ndarray] = field(default_factory=dict)
    on_law_failure: str = "fallback"
    events: tuple[SupervisorEvent, ...] = ()
    fallback_time_s: float = 0.0
    interface: str = "force"
    actuator_columns: tuple[str, ...] = ()
    navigation: NavigationOutcome | None = None

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    @property
    def n(self) -> int:
        return len(self.columns["t_s"])

    @property
    def law_failure(self) -> str | None:
        """None (the law's assumptions held throughout), "stopped" or "fallback"."""
        if self.ok:
            return None
        return "stopped" if any(isinstance(e, LawStopped) for e in self.events) else "fallback"


def event_dict(event: SupervisorEvent) -> dict[str, object]:
    """One supervisor event as JSON: kind, time (s), and status and reason of a failure or
    the fallback's duration (s) of a resume."""
    if isinstance(event, LawResumed):
        return {"event": event.kind, "t_s": event.t_s, "fallback_s": event.fallback_s}
    return {"event": event.kind, "t_s": event.t_s, "status": event.status.name,
            "reason": event.reason}


def _failure_message(events: list[SupervisorEvent], fallback_time_s: float) -> str:
    first = events[0]
    assert isinstance(first, FallbackEntered | LawStopped)
    text = f"t = {first.t_s:.3f} s: {first.status.name}: {first.reason}"
    if isinstance(first, LawStopped):
        return text
    entries = sum(isinstance(e, FallbackEntered) for e in events)
    end = "law flying at the end" if isinstance(events[-1], LawResumed) else \
        "fallback flying at the end"
    return (f"{text}; fallback law {entries} time{'s' if entries > 1 else ''}, "
            f"{fallback_time_s:.3f} s in all, {end}")


def simulate(plant: Plant, controller: Controller, x0: tuple[float, ...],
             duration_s: float, substeps: int = 4,
             progress: Callable[[float], None] | None = None,
             supervision: SupervisorSettings | None = None,
             sensors: SensorParams | None = None, navigation: str = "direct",
             nav_params: NavParams | None = None) -> RunResult:
    """Run the closed loop for ``duration_s`` seconds from state ``x0``.

    Parameters
    ----------
    plant : Plant
        Truth model with its disturbance (force plant) or current (truth model).
    controller : Controller
        Law, reference and integral; its ``dt`` is the control period (s); its nominal
        vehicle's interface must be the plant's.
    x0 : tuple of 6 floats
        Initial (x, y, psi, u, v, r); a truth model starts with the rudder centred and the
        shaft at the speed that holds ``u`` (:meth:`sim.plant.Plant.start_state`).
    substeps : int
        RK4 steps per control period (default 4: 1.25 ms at 200 Hz).
    progress : callable, optional
        Called with the fraction done, about every 2 % of the run.
    supervision : SupervisorSettings, optional
        What to do when the law's assumptions fail (default: the vehicle's, policy
        fallback with recover_s 1 s and the default fallback gains).
    sensors : SensorParams, optional
        Errors of what the controller measures (default: exact).
    navigation : str
        "direct" (default): the laws see the sensors' state; "ekf": the estimate of the
        navigation filter with ``nav_params`` (default: its defaults).

    Raises
    ------
    ParameterError
        The vehicle's and the plant's actuator interfaces differ.
    """
    if substeps < 1:
        raise ValueError(f"substeps: expected an integer >= 1, got {substeps!r}")
    check_pairing(controller.vehicle, plant)
    check_navigation(navigation)
    settings = supervision if supervision is not None else SupervisorSettings()
    supervisor = LawSupervisor(settings, controller.vehicle)
    path = ControlPath(controller.vehicle, supervisor)
    # the wire commands and actual actuators are recorded for a plant with actuator states
    actuator_columns = plant.actuator_columns
    actuated = bool(actuator_columns)
    n_act = len(actuator_columns)
    sensor = SensorModel(sensors) if sensors is not None and not sensors.exact else None
    nav = NavigatedSensors(sensors, nav_params, x0[0], x0[1]) if navigation == "ekf" else None
    dt = controller.dt
    n_steps = int(round(duration_s / dt))
    # one tuple a step, made into arrays at the end (a list append costs a fraction of an
    # array row assignment)
    rows: list[tuple[float, ...]] = []
    # eu, ev, eu~, fallback flying, tau_u av, tau_r av, surge sat, yaw sat
    # [+ shaft_cmd, rudder_cmd, actuator columns]
    extra: list[tuple[float, ...]] = []
    nav_rows: list[tuple[float, ...]] = []
    add_row, add_extra, add_nav = rows.append, extra.append, nav_rows.append
    x = plant.start_state(x0)
    events: list[SupervisorEvent] = []
    every = max(1, n_steps // 50)
    fallback = Source.FALLBACK
    actuators = plant.actuators
    k = 0
    for k in range(n_steps):
        t = k * dt
        if nav is not None:
            xm = nav.measure(t, x)
            add_nav((xm[0], xm[1], xm[2], nav.sigma_m()))
        elif sensor is not None:
            xm = sensor.measure(t, x)
        else:
            xm = x if not actuated else x[:6]
        eu_int = controller.eu_int
        cmd = path.step(controller, t, xm)
        step = cmd.step
        assert step is not None
        if step.event is not None:
            events.append(step.event)
            if supervisor.stopped:
                break
        out, ref = step.law, step.ref
        add_row((t, x[0], x[1], x[2], x[3], x[4], x[5], ref.xd, ref.yd, out.ud, out.vd,
                 out.s1, out.s2, step.tau_u, step.tau_r))
        if actuated:
            add_extra((out.eu, out.ev, eu_int, 1.0 if step.source is fallback else 0.0,
                       cmd.tau_u_av_N, cmd.tau_r_av_Nm, cmd.surge_saturation,
                       cmd.yaw_saturation, cmd.c0, cmd.c1, *actuators(x)))
        else:
            add_extra((out.eu, out.ev, eu_int, 1.0 if step.source is fallback else 0.0,
                       cmd.tau_u_av_N, cmd.tau_r_av_Nm, cmd.surge_saturation,
                       cmd.yaw_saturation))
        x = plant.step(t, x, cmd.c0, cmd.c1, dt, substeps)
        if progress is not None and k % every == 0:
            progress(k / n_steps)
    else:
        k = n_steps
    if progress is not None:
        progress(1.0)
    rows_a = _table(rows, k, len(CSV_COLUMNS))
    extra_a = _table(extra, k, 10 + n_act if actuated else 8)
    nav_a = _table(nav_rows, k if nav is not None else 0, len(NAV_COLUMNS))
    fallback_time_s = float(np.count_nonzero(extra_a[:, 3])) * dt
    ok, message, status, fail_t = True, "completed", LawStatus.OK, None
    if events:
        first = events[0]
        assert isinstance(first, FallbackEntered | LawStopped)
        ok, status, fail_t = False, first.status, first.t_s
        message = _failure_message(events, fallback_time_s)
    cols = {name: rows_a[:, i].copy() for i, name in enumerate(CSV_COLUMNS)}
    names = ["eu_m_s", "ev_m_s", "eu_int_m", "fallback", "tau_u_av_N", "tau_r_av_Nm",
             "surge_saturation", "yaw_saturation"]
    if actuated:
        names += ["shaft_cmd", "rudder_cmd"]
        for i, name in enumerate(actuator_columns):
            cols[name] = extra_a[:, 10 + i].copy()
    ext = {name: extra_a[:, i].copy() for i, name in enumerate(names)}
    if nav is not None:
        ext.update({name: nav_a[:, i].copy() for i, name in enumerate(NAV_COLUMNS)})
    return RunResult(cols, ok, message, controller.cfg.gains.phi, status, fail_t, ext,
                     settings.policy, tuple(events), fallback_time_s, plant.interface,
                     actuator_columns, nav.outcome() if nav is not None else None)


def _table(rows: list[tuple[float, ...]], k: int, width: int) -> np.ndarray:
    """The first ``k`` rows as a float array of shape ``(k, width)``."""
    if k == 0:
        return np.empty((0, width))
    return np.array(rows[:k], dtype=float)


def csv_columns(result: RunResult) -> tuple[str, ...]:
    """The CSV's columns: :data:`CSV_COLUMNS`, then the plant's actual actuators (for a truth
    model the rudder angle in deg, positive to starboard, and the shaft speed in rpm)."""
    return CSV_COLUMNS + result.actuator_columns


def write_csv(result: RunResult, path) -> None:
    """Write the run as CSV with the columns of :func:`csv_columns`, in that order."""
    names = csv_columns(result)
    data = np.column_stack([result.columns[c] for c in names]) if result.n else \
        np.empty((0, len(names)))
    np.savetxt(path, data, delimiter=",", header=",".join(names), comments="",
               fmt="%.10g")
