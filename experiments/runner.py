"""Closed loop in one process: the controller sampled at a fixed rate with zero-order hold,
the plant integrated by fixed-step RK4 at a finer step.

This is the loop the SITL reproduces across two processes: at step k the controller reads
the state at ``t_k = k / rate``, its command is held over ``[t_k, t_k+1)`` while the plant
takes ``substeps`` RK4 steps.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from autopilot.control.controller import Controller
from autopilot.control.laws import LawStatus
from autopilot.model.dynamics import State
from sim.plant import Plant

CSV_COLUMNS = (
    "t_s", "x_m", "y_m", "psi_rad", "u_m_s", "v_m_s", "r_rad_s", "xd_m", "yd_m",
    "ud_m_s", "vd_m_s", "s1", "s2", "tau_u_N", "tau_r_Nm",
)


@dataclass
class RunResult:
    """Time series of one run, one row per control step (named arrays, CSV column names).

    ``tau_u_N`` / ``tau_r_Nm`` are the law's commands; the plant applies them saturated
    to the vehicle's limits. ``ok`` is False when a law reported an assumption failure;
    ``message`` then says when and why, and the series stop at that step.
    """

    columns: dict[str, np.ndarray]
    ok: bool
    message: str
    phi: float
    status: LawStatus = LawStatus.OK
    fail_time_s: float | None = None
    extra: dict[str, np.ndarray] = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    @property
    def n(self) -> int:
        return len(self.columns["t_s"])


def simulate(plant: Plant, controller: Controller, x0: State, duration_s: float,
             substeps: int = 4, progress: Callable[[float], None] | None = None) -> RunResult:
    """Run the closed loop for ``duration_s`` seconds from state ``x0``.

    Parameters
    ----------
    plant : Plant
        Truth model with its disturbance and limits.
    controller : Controller
        Law, reference and integral; its ``dt`` is the control period (s).
    x0 : tuple of 6 floats
        Initial (x, y, psi, u, v, r).
    substeps : int
        RK4 steps per control period (default 4: 1.25 ms at 200 Hz).
    progress : callable, optional
        Called with the fraction done, about every 2 % of the run.
    """
    if substeps < 1:
        raise ValueError(f"substeps: expected an integer >= 1, got {substeps!r}")
    dt = controller.dt
    n_steps = int(round(duration_s / dt))
    rows = np.empty((n_steps, len(CSV_COLUMNS)))
    extra = np.empty((n_steps, 3))      # eu, ev, eu~
    x = tuple(float(a) for a in x0)
    ok, message, status, fail_t = True, "completed", LawStatus.OK, None
    every = max(1, n_steps // 50)
    k = 0
    for k in range(n_steps):
        t = k * dt
        eu_int = controller.eu_int
        out, ref = controller.update(t, x)
        if out.status is not LawStatus.OK:
            ok, status, fail_t = False, out.status, t
            message = f"t = {t:.3f} s: {out.status.name}: {out.reason}"
            break
        rows[k] = (t, x[0], x[1], x[2], x[3], x[4], x[5], ref.xd, ref.yd, out.ud, out.vd,
                   out.s1, out.s2, out.tau_u, out.tau_r)
        extra[k] = (out.eu, out.ev, eu_int)
        x = plant.step(t, x, out.tau_u, out.tau_r, dt, substeps)
        if progress is not None and k % every == 0:
            progress(k / n_steps)
    else:
        k = n_steps
    if progress is not None:
        progress(1.0)
    cols = {name: rows[:k, i].copy() for i, name in enumerate(CSV_COLUMNS)}
    ext = {"eu_m_s": extra[:k, 0].copy(), "ev_m_s": extra[:k, 1].copy(),
           "eu_int_m": extra[:k, 2].copy()}
    return RunResult(cols, ok, message, controller.cfg.gains.phi, status, fail_t, ext)


def write_csv(result: RunResult, path) -> None:
    """Write the run as CSV with exactly the columns of :data:`CSV_COLUMNS`."""
    data = np.column_stack([result.columns[c] for c in CSV_COLUMNS]) if result.n else \
        np.empty((0, len(CSV_COLUMNS)))
    np.savetxt(path, data, delimiter=",", header=",".join(CSV_COLUMNS), comments="",
               fmt="%.10g")
