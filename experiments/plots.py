"""Figures in the layout of the paper's Figs. 3-7 (path, states, velocity errors,
position errors, controls), overlaying any number of runs.

A run is ``(label, series)`` where ``series`` maps the CSV column names (``t_s``,
``x_m``, ...) plus ``eu_m_s`` and ``ev_m_s`` to arrays. Matplotlib runs headless (Agg).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

Series = Mapping[str, np.ndarray]
Run = tuple[str, Series]
STYLES = ("-", "--", "-.", ":")


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_path(runs: Sequence[Run], path: Path, title: str = "",
              waypoints: Sequence[tuple[float, float, float]] | None = None) -> Path:
    """Vehicle paths against the reference, east to the right and north up (m).

    ``waypoints`` are ``(north, east, acceptance radius)`` triples drawn with circles.
    """
    fig, ax = plt.subplots(figsize=(6.4, 5.6))
    ref = runs[0][1]
    ax.plot(ref["yd_m"], ref["xd_m"], color="k", lw=2.2, alpha=0.35, label="reference")
    for i, (label, s) in enumerate(runs):
        ax.plot(s["y_m"], s["x_m"], STYLES[i % 4], lw=1.3, label=label)
    if waypoints:
        for k, (n, e, radius) in enumerate(waypoints):
            ax.add_patch(plt.Circle((e, n), radius, fill=False, color="tab:red", lw=0.8))
            ax.plot(e, n, "x", color="tab:red", ms=5)
            ax.annotate(str(k), (e, n), textcoords="offset points", xytext=(4, 4), fontsize=7)
    ax.set_xlabel("east y (m)")
    ax.set_ylabel("north x (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title or "path")
    return _save(fig, path)


def _panels(runs: Sequence[Run], path: Path, panels, title: str,
            limits: Mapping[str, float | None] | None = None) -> Path:
    fig, axes = plt.subplots(len(panels), 1, figsize=(7.0, 1.9 * len(panels) + 0.6),
                             sharex=True, squeeze=False)
    for ax, (key, ylabel, ref_key) in zip(axes[:, 0], panels, strict=True):
        if ref_key is not None:
            s0 = runs[0][1]
            ax.plot(s0["t_s"], s0[ref_key], color="k", lw=2.0, alpha=0.3, label="desired")
        for i, (label, s) in enumerate(runs):
            ax.plot(s["t_s"], s[key], STYLES[i % 4], lw=1.1, label=label)
        lim = (limits or {}).get(key)
        if lim is not None:
            for sign in (1, -1):
                ax.axhline(sign * lim, color="tab:red", lw=0.8, ls=":")
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize=8, ncol=min(4, len(runs) + 1))
    axes[0, 0].set_title(title)
    axes[-1, 0].set_xlabel("t (s)")
    return _save(fig, path)


def plot_states(runs: Sequence[Run], path: Path, title: str = "states") -> Path:
    """x, y, psi, u, v, r against time (paper Fig. 4)."""
    panels = [("x_m", "x (m)", "xd_m"), ("y_m", "y (m)", "yd_m"), ("psi_rad", "psi (rad)", None),
              ("u_m_s", "u (m/s)", None), ("v_m_s", "v (m/s)", None),
              ("r_rad_s", "r (rad/s)", None)]
    return _panels(runs, path, panels, title)


def plot_velocity_errors(runs: Sequence[Run], path: Path,
                         title: str = "velocity errors and sliding variables") -> Path:
    """eu, ev and the sliding variables S1, S2 against time (paper Fig. 5)."""
    panels = [("eu_m_s", "e_u (m/s)", None), ("ev_m_s", "e_v (m/s)", None),
              ("s1", "S1", None), ("s2", "S2", None)]
    return _panels(runs, path, panels, title)


def plot_position_errors(runs: Sequence[Run], path: Path, title: str = "position errors") -> Path:
    """xe = x - xd and ye = y - yd against time (paper Fig. 6)."""
    derived = [(label, {**s, "xe_m": s["x_m"] - s["xd_m"], "ye_m": s["y_m"] - s["yd_m"]})
               for label, s in runs]
    return _panels(derived, path, [("xe_m", "x_e (m)", None), ("ye_m", "y_e (m)", None)], title)


def plot_controls(runs: Sequence[Run], path: Path, title: str = "controls",
                  tau_u_max_N: float | None = None, tau_r_max_Nm: float | None = None) -> Path:
    """Commanded surge force and yaw moment against time, limits dotted (paper Fig. 7)."""
    panels = [("tau_u_N", "tau_u (N)", None), ("tau_r_Nm", "tau_r (N m)", None)]
    return _panels(runs, path, panels, title,
                   limits={"tau_u_N": tau_u_max_N, "tau_r_Nm": tau_r_max_Nm})


def plot_actuators(runs: Sequence[Run], path: Path, title: str = "actuators",
                   rudder_max_deg: float | None = None,
                   shaft_max_rpm: float | None = None) -> Path:
    """Actual rudder angle (deg, positive to starboard) and shaft speed (rpm) against time,
    limits dotted (runs on a truth model; ``rudder_deg``, ``shaft_rpm``)."""
    panels = [("rudder_deg", "rudder (deg)", None), ("shaft_rpm", "shaft (rpm)", None)]
    return _panels(runs, path, panels, title,
                   limits={"rudder_deg": rudder_max_deg, "shaft_rpm": shaft_max_rpm})


def standard_figures(runs: Sequence[Run], out_dir: Path, prefix: str, title: str,
                     tau_u_max_N: float | None = None, tau_r_max_Nm: float | None = None,
                     waypoints=None) -> list[Path]:
    """The five paper-style figures for ``runs`` as ``out_dir/prefix_*.png``, and
    ``prefix_actuators.png`` when every run has ``rudder_deg`` and ``shaft_rpm``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    figures = [
        plot_path(runs, out_dir / f"{prefix}_path.png", f"{title}: path", waypoints),
        plot_states(runs, out_dir / f"{prefix}_states.png", f"{title}: states"),
        plot_velocity_errors(runs, out_dir / f"{prefix}_velocity_errors.png",
                             f"{title}: velocity errors, sliding variables"),
        plot_position_errors(runs, out_dir / f"{prefix}_position_errors.png",
                             f"{title}: position errors"),
        plot_controls(runs, out_dir / f"{prefix}_controls.png", f"{title}: controls",
                      tau_u_max_N, tau_r_max_Nm),
    ]
    if runs and all("rudder_deg" in s and "shaft_rpm" in s for _, s in runs):
        figures.append(plot_actuators(runs, out_dir / f"{prefix}_actuators.png",
                                      f"{title}: actuators"))
    return figures
