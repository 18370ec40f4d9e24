"""The nominal vehicle YAML that ``auv-identify --out`` writes (``--vehicle FILE`` takes it).

Every number comes with how it was found (comments); the ``identification:`` section holds
the provenance (command line, the plant file and its SHA-256, the fit speed), the manoeuvres
(which the fit used, which only validate), the fit's residuals on every one of them, the
fitted products and the values the data could not determine with the reason for each.
"""

from __future__ import annotations

import textwrap
from pathlib import Path
from typing import Any

import yaml

import sim
from experiments.identify.fit import M2A13_MIN
from experiments.identify.run import (
    SPEED_MAX_FORCE,
    SPEED_MAX_SHAFT,
    SPLINE_ROUNDING,
    SURGE_BAND,
    TURN_RESERVE,
    Identification,
)

ROOT = Path(sim.__file__).resolve().parents[1]


def display_path(path: Path | None) -> str | None:
    """``path`` relative to the project's root when it lies inside it (the shipped files),
    else as given."""
    if path is None:
        return None
    try:
        return Path(path).resolve().relative_to(ROOT).as_posix()
    except ValueError:
        return str(path)


def _g(x: float) -> float:
    """6 significant digits (what the shipped files carry)."""
    return float(f"{x:.6g}")


def identification_section(idn: Identification, command: str) -> dict[str, Any]:
    """The ``identification:`` mapping of the YAML (see the module text)."""
    info = idn.info
    mans = []
    for rec, rp, fs, fy, tf, mf in zip(idn.records, idn.replays, idn.in_surge_fit,
                                       idn.in_sway_yaw_fit, idn.truth_figures,
                                       idn.model_figures, strict=True):
        used = [c for c, f in (("surge", fs), ("sway-yaw", fy)) if f]
        entry: dict[str, Any] = {"name": rec.name, "fit": used or "validation",
                                 "duration_s": _g(float(rec.t[-1])),
                                 "rms": {k: _g(v) for k, v in rp.rms.items()},
                                 "max": {k: _g(v) for k, v in rp.max.items()}}
        if tf:
            entry["truth"] = {k: (None if v is None else _g(v)) for k, v in tf.items()}
            entry["model"] = {k: (None if v is None else _g(v)) for k, v in mf.items()}
        if rec.meta.get("note"):
            entry["note"] = rec.meta["note"]
        mans.append(entry)
    return {
        "tool": "auv-identify",
        "command": command,
        "plant": info.name,
        "plant_file": display_path(info.path),
        "plant_sha256": info.sha256,
        "speed_m_s": _g(idn.speeds[1]),
        "method": "output-error least squares (scipy.optimize.least_squares, trust region) "
                  "of eq. (2) and the nominal actuator map on the recorded inputs; surge "
                  "with the recorded sway and yaw rate, sway-yaw with the recorded surge "
                  "speed; start values by equation error",
        "fitted": {k: _g(v) for k, v in idn.products.items()},
        "assumed": dict(idn.assumed),
        "residual_units": {"u_m_s": "m/s", "v_m_s": "m/s", "r_deg_s": "deg/s",
                           "psi_deg": "deg", "pos_m": "m"},
        "manoeuvres": mans,
    }


def _speed_lines(idn: Identification) -> list[str]:
    lo, u0, hi = idn.speeds
    info = idn.info
    if info.force and not info.force_limited:
        return [f"# speed_min / speed_max: the plant file's range ({lo:g} .. {hi:g} m/s; no "
                "surge-force limit, so no top speed)."]
    frac = SPEED_MAX_FORCE if info.force else SPEED_MAX_SHAFT
    what = "surge-force limit" if info.force else "shaft limit"
    return [f"# speed_min {lo:g} m/s: the steady speed of the lowest speed step (10 % of the "
            "range; below it the records hold no data);",
            f"# speed_max {hi:g} m/s: the steady speed at {100 * frac:g} % of the {what} "
            f"(top speed {idn.speed_map.top_speed_m_s:.4g} m/s), so that the propeller keeps "
            "38 % of thrust over the drag above any planned speed;",
            f"# cruise {u0:g} m/s: the fit speed (guidance cruises at it by default)."]


def to_yaml(idn: Identification, command: str) -> str:
    """The vehicle file: comments, the fields of :class:`autopilot.model.vehicle.
    VehicleParams` and the ``identification:`` section."""
    v = idn.vehicle
    info = idn.info
    p = idn.products
    tr = idn.turn_radius
    truth_full = next((f.get("steady_radius_m") for r, f in zip(idn.records,
                       idn.truth_figures, strict=True) if r.kind == "turn"
                       and abs(r.spec["rudder_deg"] - info.rudder_limit_deg) < 1e-9
                       and abs(r.spec["speed_m_s"] - idn.speeds[1]) < 1e-9), None)
    lines = [
        f"# Nominal model of {info.name} for the laws: eq. (2) identified from the plant by "
        "manoeuvres",
        f"# ({command}; plant file {display_path(info.path)}, SHA-256 "
        f"{info.sha256[:16]}...).",
        f"# Fitted about {idn.speeds[1]:g} m/s by output-error least squares: surge on the "
        f"speed steps within {SURGE_BAND[0]:g} .. {SURGE_BAND[1]:g} x that speed and the "
        "full-rudder turning circle,",
        "# sway and yaw on the full-rudder turning circle at that speed; the other "
        "manoeuvres validate (identification.manoeuvres:",
        "# rms and max errors of the whole model replayed with each record's inputs, and the "
        "IMO figures of truth and model).",
        "# The records fix only each equation's inertia times its terms (identification."
        "fitted); the inertias the data cannot",
        "# fix are the plant file's (identification.assumed). a12, a13, a23 are given: they "
        "do not follow from the inertias here.",
        f"# The fit keeps M2 a13 >= {M2A13_MIN:g} (the laws divide by M3 (M2 a13 u + ud)): "
        f"M2 a13 = {p['M2 a13']:.4g}.",
        f"# Full-rudder steady turn at {idn.speeds[1]:g} m/s: model {tr['model_full_rudder_m']:.4g}"
        f" m, truth {truth_full if truth_full is None else format(truth_full, '.4g')} m.",
        *_speed_lines(idn),
        f"# turn_radius_min {v.turn_radius_min_m:g} m: the truth's steady radius at "
        f"{100 * TURN_RESERVE:.3g} % of the rudder ({tr['reserve_rudder_deg']:.3g} deg) at the "
        f"fit speed, {tr['reserve_radius_m']:.4g} m, / {SPLINE_ROUNDING:g} (the planner's "
        "spline rounds its arcs",
        "# down to about 0.85 of the floor): the reference's tightest turn leaves a third of "
        "the rudder to the laws.",
    ]
    body: dict[str, Any] = {
        "name": v.name, "description": v.description, "source": v.source,
        "m_kg": _g(v.m_kg), "Iz_kg_m2": _g(v.Iz_kg_m2), "Xu_kg_s": _g(v.Xu_kg_s),
        "Yv_kg_s": _g(v.Yv_kg_s), "Nr_kg_m2_s": _g(v.Nr_kg_m2_s), "Xudot_kg": _g(v.Xudot_kg),
        "Yvdot_kg": _g(v.Yvdot_kg), "Nrdot_kg_m2": _g(v.Nrdot_kg_m2),
        "a12_kg": _g(v.a12), "a13_kg": _g(v.a13), "a23_kg": _g(v.a23),
        "tau_u_max_N": v.tau_u_max_N, "tau_r_max_Nm": v.tau_r_max_Nm,
        "speed_min_m_s": v.speed_min_m_s, "speed_max_m_s": v.speed_max_m_s,
        "cruise_speed_m_s": _g(v.cruise_speed_m_s or idn.speeds[1]),
        "turn_radius_min_m": v.turn_radius_min_m,
    }
    if v.gains is not None:
        body["gains"] = v.gains
    act = v.actuators
    act_lines: list[str] = []
    if act is not None:
        body["actuators"] = {
            "rudder_max_deg": _g(act.rudder_max_deg),
            "rudder_N_delta_kg_rad": _g(act.rudder_N_delta_kg_rad),
            "rudder_time_constant_s": _g(act.rudder_time_constant_s),
            "shaft_speed_max_rpm": _g(act.shaft_speed_max_rpm),
            "reverse_allowed": act.reverse_allowed,
            "thrust_Kn_N_s2": _g(act.thrust_Kn_N_s2),
            "thrust_Ku_N_s2_m": _g(act.thrust_Ku_N_s2_m),
            "thrust_deduction": 0.0, "wake_fraction": 0.0,
            "shaft_time_constant_s": _g(act.shaft_time_constant_s),
        }
        act_lines = [
            "# actuators: rudder limit and shaft limit measured (full commands held); the "
            "rudder's moment N_delta u^2 delta (positive",
            "# angle turns to starboard: the wire's sign) and the thrust map Kn n^2 + Ku n u "
            "fitted with the rest; the lags are first-order",
            "# fits of the actual rudder and shaft to their commands (the allocation ignores "
            "them). Authority at the rudder limit: "
            + ", ".join(f"{act.rudder_moment_Nm(act.rudder_max_rad, s):.3g} N m at {s:g} m/s"
                        for s in (0.5, 1.0, 1.5)) + ".",
        ]
    text = "\n".join(lines) + "\n" + yaml.safe_dump(
        body, sort_keys=False, default_flow_style=False, width=100)
    if act_lines:
        text = text.replace("actuators:\n", "\n".join(act_lines) + "\nactuators:\n", 1)
    return text + "# How it was made (not used by the laws):\n" + _section_text(
        identification_section(idn, command))


def _flow(value: Any) -> str:
    return yaml.safe_dump(value, default_flow_style=True, width=1 << 20, sort_keys=False).strip()


def _section_text(sec: dict[str, Any]) -> str:
    """The identification mapping: scalars and texts in block style, the fitted products,
    the units and each manoeuvre on one line."""
    flow_keys = ("fitted", "residual_units", "manoeuvres")
    head = {k: v for k, v in sec.items() if k not in flow_keys}
    text = "identification:\n" + textwrap.indent(
        yaml.safe_dump(head, sort_keys=False, default_flow_style=False, width=96), "  ")
    text += f"  fitted: {_flow(sec['fitted'])}\n"
    text += f"  residual_units: {_flow(sec['residual_units'])}\n"
    text += "  manoeuvres:\n" + "".join(f"  - {_flow(m)}\n" for m in sec["manoeuvres"])
    return text


__all__ = ["identification_section", "to_yaml"]
