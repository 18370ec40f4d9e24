"""The identification report: every manoeuvre, truth beside the fitted model.

``write_report(idn, DIR)`` writes ``DIR/REPORT.md`` and one PNG per manoeuvre:

- the fit's error on every manoeuvre: the whole fitted model replayed with the record's
  inputs (:func:`experiments.identify.nominal.replay`), RMS and largest errors of speed,
  sway, yaw rate, heading and position, and whether the fit used the manoeuvre;
- the IMO figures (advance, transfer, tactical diameter, steady radius; zig-zag overshoot
  angles) of the truth and of the fitted model flying the same manoeuvre itself;
- the speed map (steady speed per shaft step) of both;
- where the fit departs: the manoeuvres whose steady radius, overshoot or heading differ by
  more than :data:`DEPART_RADIUS` / :data:`DEPART_OVERSHOOT_DEG` / :data:`DEPART_PSI_DEG`.

Figures: speed, sway, yaw rate and heading against time (truth, model replayed) and, for
turns and zig-zags, the path of the truth and of the model flying the manoeuvre.
"""

from __future__ import annotations

import re
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from experiments.identify.manoeuvres import Record  # noqa: E402
from experiments.identify.nominal import Replay, replay  # noqa: E402
from experiments.identify.run import Identification  # noqa: E402
from experiments.identify.vehicle_yaml import display_path  # noqa: E402

DEPART_RADIUS = 0.05
DEPART_OVERSHOOT_DEG = 2.0
DEPART_PSI_DEG = 10.0
PLOT_POINTS = 1500


def _slug(name: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", name.lower()).strip("-")


def _fmt(x: float | None, spec: str = ".3g") -> str:
    return "-" if x is None or not np.isfinite(x) else format(x, spec)


def plot_record(rec: Record, rp: Replay, flown: Record | None, path: Path) -> Path:
    """Speed, sway, yaw rate and heading of truth and replayed model; the paths of truth
    and of the model flying the manoeuvre."""
    has_path = flown is not None
    k = max(1, rec.n // PLOT_POINTS)        # long records: every k-th sample
    fig, axes = plt.subplots(2, 3 if has_path else 2, figsize=(13 if has_path else 9, 6.4))
    ax = axes.ravel()
    t = rec.t[::k]
    st = rp.states[::k]
    series = [("u (m/s)", rec.u[::k], st[:, 3]), ("v (m/s)", rec.v[::k], st[:, 4]),
              ("r (deg/s)", np.degrees(rec.r[::k]), np.degrees(st[:, 5])),
              ("heading (deg)", np.degrees(rec.psi[::k]), np.degrees(st[:, 2]))]
    slots = [0, 1, 3, 4] if has_path else [0, 1, 2, 3]
    for slot, (label, truth, model) in zip(slots, series, strict=True):
        ax[slot].plot(t, truth, "k-", lw=1.6, label="truth")
        ax[slot].plot(t, model, "C1--", lw=1.3, label="model (replayed inputs)")
        ax[slot].set_xlabel("t (s)")
        ax[slot].set_ylabel(label)
        ax[slot].grid(alpha=0.3)
    ax[slots[0]].legend(fontsize=8)
    if has_path:
        assert flown is not None
        for slot in (2, 5):
            ax[slot].axis("off")
        pa = fig.add_subplot(1, 3, 3)
        j = max(1, flown.n // PLOT_POINTS)
        pa.plot(rec.y[::k], rec.x[::k], "k-", lw=1.6, label="truth")
        pa.plot(flown.y[::j], flown.x[::j], "C0-.", lw=1.3, label="model flying it")
        pa.set_aspect("equal", adjustable="datalim")
        pa.set_xlabel("east (m)")
        pa.set_ylabel("north (m)")
        pa.grid(alpha=0.3)
        pa.legend(fontsize=8)
    fig.suptitle(rec.name)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def departures(idn: Identification) -> list[str]:
    """The manoeuvres where the fitted model departs from the truth, with the figure."""
    out = []
    for rec, rp, tf, mf in zip(idn.records, idn.replays, idn.truth_figures,
                               idn.model_figures, strict=True):
        if rec.kind == "turn":
            a, b = tf.get("steady_radius_m"), mf.get("steady_radius_m")
            if a is not None and b is not None and abs(b - a) > DEPART_RADIUS * a:
                out.append(f"{rec.name}: steady radius {b:.3g} m, truth {a:.3g} m "
                           f"({100 * (b - a) / a:+.0f} %)")
        elif rec.kind == "zigzag":
            for k in ("overshoot1_deg", "overshoot2_deg"):
                a, b = tf.get(k), mf.get(k)
                if a is not None and b is not None and abs(b - a) > DEPART_OVERSHOOT_DEG:
                    out.append(f"{rec.name}: {k[:-4]} {b:.3g} deg, truth {a:.3g} deg")
        if rp.rms["psi_deg"] > DEPART_PSI_DEG:
            out.append(f"{rec.name}: heading RMS error {rp.rms['psi_deg']:.3g} deg (replayed "
                       "inputs)")
    return out


def markdown(idn: Identification, command: str) -> str:
    """REPORT.md's text."""
    info, v = idn.info, idn.vehicle
    lo, u0, hi = idn.speeds
    lines = [f"# Identification of {info.name}", "",
             f"`{command}` ({idn.timing_s.get('total_s', 0.0):.1f} s: flying "
             f"{idn.timing_s.get('fly_s', 0.0):.1f} s, fit {idn.timing_s.get('fit_s', 0.0):.1f}"
             f" s, validation {idn.timing_s.get('validate_s', 0.0):.1f} s)", "",
             f"Plant file `{display_path(info.path)}`, SHA-256 `{info.sha256}`; interface "
             f"{info.interface}; "
             f"fit speed {u0:g} m/s; speed range {lo:g} .. {hi:g} m/s; smallest turn radius "
             f"{v.turn_radius_min_m:g} m (truth's steady radius at "
             f"{idn.turn_radius['reserve_rudder_deg']:.3g} deg: "
             f"{idn.turn_radius['reserve_radius_m']:.4g} m, / 0.85).", "",
             "## Fitted model", "", "| product | value |", "|---|---|"]
    lines += [f"| {k} | {val:.6g} |" for k, val in idn.products.items()]
    lines += ["", "| coefficient | value |", "|---|---|"]
    for name in ("M1", "M2", "M3", "Xu_kg_s", "Yv_kg_s", "Nr_kg_m2_s", "a12", "a13", "a23"):
        lines.append(f"| {name} | {getattr(v, name):.6g} |")
    if v.actuators is not None:
        a = v.actuators
        lines += [f"| rudder N_delta (kg/rad) | {a.rudder_N_delta_kg_rad:.6g} |",
                  f"| thrust Kn (N s^2) | {a.thrust_Kn_N_s2:.6g} |",
                  f"| thrust Ku (N s^2/m) | {a.thrust_Ku_N_s2_m:.6g} |",
                  f"| rudder lag (s) | {a.rudder_time_constant_s:.3g} |",
                  f"| shaft lag (s) | {a.shaft_time_constant_s:.3g} |"]
    lines += ["", "Assumed (the data cannot separate them):", ""]
    lines += [f"- {k}: {text}" for k, text in idn.assumed.items()]
    lines += ["", "## The fit's error on every manoeuvre", "",
              "The whole fitted model replayed with each record's inputs (actual shaft and "
              "rudder; a force plant's forces); fit: the channels that used the record.", "",
              "| manoeuvre | fit | duration (s) | RMS u (m/s) | RMS v (m/s) | RMS r (deg/s) | "
              "RMS / max heading (deg) | RMS position (m) |", "|---|---|---|---|---|---|---|---|"]
    for rec, rp, fs, fy in zip(idn.records, idn.replays, idn.in_surge_fit, idn.in_sway_yaw_fit,
                               strict=True):
        used = ", ".join(c for c, f in (("surge", fs), ("sway-yaw", fy)) if f) or "validation"
        lines.append(f"| {rec.name} | {used} | {rec.t[-1]:.0f} | {rp.rms['u_m_s']:.3g} | "
                     f"{rp.rms['v_m_s']:.3g} | {rp.rms['r_deg_s']:.3g} | "
                     f"{rp.rms['psi_deg']:.3g} / {rp.max['psi_deg']:.3g} | "
                     f"{rp.rms['pos_m']:.3g} |")
    lines += ["", "## IMO figures: truth / model (the model flying the manoeuvre itself)", "",
              "| turning circle | advance (m) | transfer (m) | tactical diameter (m) | "
              "steady radius (m) |", "|---|---|---|---|---|"]
    for rec, tf, mf in zip(idn.records, idn.truth_figures, idn.model_figures, strict=True):
        if rec.kind == "turn":
            cells = [f"{_fmt(tf.get(k))} / {_fmt(mf.get(k))}" for k in
                     ("advance_m", "transfer_m", "tactical_diameter_m", "steady_radius_m")]
            lines.append(f"| {rec.name} | " + " | ".join(cells) + " |")
    lines += ["", "| zig-zag | first overshoot (deg) | second overshoot (deg) | note |",
              "|---|---|---|---|"]
    for rec, tf, mf in zip(idn.records, idn.truth_figures, idn.model_figures, strict=True):
        if rec.kind == "zigzag":
            cells = [f"{_fmt(tf.get(k))} / {_fmt(mf.get(k))}" for k in
                     ("overshoot1_deg", "overshoot2_deg")]
            lines.append(f"| {rec.name} | " + " | ".join(cells) + f" | "
                         f"{rec.meta.get('note', '')} |")
    lines += ["", "| speed step command | " + " | ".join(f"{lv:g}" for lv in
                                                       idn.speed_map.levels) + " |",
              "|---|" + "---|" * len(idn.speed_map.levels),
              "| truth (m/s) | " + " | ".join(f"{s:.3f}" for s in idn.speed_map.speeds) + " |",
              "| model (m/s) | " + " | ".join(f"{s:.3f}" for s in idn.model_speed_map.speeds)
              + " |", ""]
    dep = departures(idn)
    lines += ["## Where the fit departs", ""]
    lines += [f"- {d}" for d in dep] if dep else ["- nowhere beyond the thresholds"]
    lines += ["", f"(thresholds: steady radius {100 * DEPART_RADIUS:g} %, overshoot "
              f"{DEPART_OVERSHOOT_DEG:g} deg, heading RMS {DEPART_PSI_DEG:g} deg)", ""]
    return "\n".join(lines)


def write_report(idn: Identification, out_dir: Path, command: str) -> Path:
    """REPORT.md and the PNG figures under ``out_dir``; returns REPORT.md's path."""
    out_dir.mkdir(parents=True, exist_ok=True)
    figs = [plot_record(idn.sweep, replay(idn.vehicle, idn.sweep), None,
                        out_dir / "speed-steps.png")]
    for rec, rp, flown in zip(idn.records, idn.replays, idn.model_records, strict=True):
        if rec.kind in ("turn", "zigzag"):
            figs.append(plot_record(rec, rp, flown, out_dir / f"{_slug(rec.name)}.png"))
    text = markdown(idn, command)
    text += "\n## Figures\n\n" + "\n".join(f"![{f.stem}]({f.name})" for f in figs) + "\n"
    path = out_dir / "REPORT.md"
    path.write_text(text, encoding="utf-8")
    return path


__all__ = ["departures", "markdown", "plot_record", "write_report"]
