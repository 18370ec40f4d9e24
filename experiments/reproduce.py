"""`auv-experiment --reproduce DIR`: every case of the paper, its figures and REPORT.md.

24 paper cases (TSMC, FTSMC, NTSMC x line, circle x none, constant, sinusoidal, pulse), each
figure overlaying the three schemes as the paper does, plus the SMC baseline (8 runs, in
the report only) and the circle started as printed (psi(0) = 0), which the laws refuse.
Every run uses the supervisor's policy ``stop``: the paper's laws as published end at the
first failure of their assumptions (e.g. SMC on the pulse). ``results.json`` keeps its
published format (one object per run, without the supervisor's keys).
"""

from __future__ import annotations

import datetime as _dt
import json
import platform
from dataclasses import replace
from pathlib import Path
from typing import Any

from autopilot.control.gains import TERMINAL_SCHEMES, load_gains, resolve_gains
from autopilot.control.theory import ftsm_settling_time, reaching_time, tsm_settling_time
from autopilot.model.vehicle import load_vehicle
from experiments.case import SUPERVISION_KEYS, Case, run_case
from experiments.plots import standard_figures
from experiments.progressbar import ProgressBar
from experiments.runner import RunResult
from sim.disturbances import DISTURBANCES

# Paper section 5, line reference, no disturbance. eu/ev "settle" are the reaching time
# plus the convergence times the text gives after reaching (0.5/0.25/0.6 s, 0.4/0.3/0.4 s).
PAPER = {
    "tsmc": {"s1_0": -0.75, "s1_reach_s": 1.5, "s2_reach_s": 5.2, "t_s1": 1.9,
             "eu_settle_s": 2.0, "ev_settle_s": 5.6},
    "ftsmc": {"s1_0": -0.70, "s1_reach_s": 1.4, "s2_reach_s": 5.2, "t_s1": 1.65,
              "eu_settle_s": 1.75, "ev_settle_s": 5.5},
    "ntsmc": {"s1_0": None, "s1_reach_s": 0.9, "s2_reach_s": 4.1, "t_s1": None,
              "eu_settle_s": 1.5, "ev_settle_s": 4.5},
}
# The paper's figure numbers of each (reference, disturbance) case: path, states,
# velocity errors, position errors, controls (None: the paper has no such figure).
PAPER_FIGS = {
    ("line", "none"): (3, 4, 5, 6, 7),
    ("circle", "none"): (8, None, 9, 10, 11),
    ("line", "constant"): (12, 13, 14, 15, 16),
    ("line", "sinusoidal"): (17, 18, 19, 20, 21),
    ("line", "pulse"): (22, 23, 24, 25, 26),
}
FIG_KINDS = ("path", "states", "velocity errors", "position errors", "controls")


def predictions(case: Case, result: RunResult, summary: dict[str, Any]) -> dict[str, Any]:
    """Appendix-A predictions for the surge channel: |S1(0)|/W1 and the settling time
    (A.4)/(A.7) from the measured eu~ at the reaching time."""
    cfg = load_gains(case.scheme, resolve_gains(load_vehicle(case.vehicle), case.gains))
    g = cfg.gains
    out: dict[str, Any] = {"s1_reach_pred_s": None, "eu_int_at_reach": None, "t_s1_pred_s": None}
    if case.scheme in ("tsmc", "ftsmc", "smc") and summary["s1_0"] is not None:
        out["s1_reach_pred_s"] = reaching_time(summary["s1_0"], g.W1)
    tr = summary["s1_reach_s"]
    if tr is not None and case.scheme in ("tsmc", "ftsmc"):
        k = int(round(tr * case.rate_hz))
        x1 = float(result.extra["eu_int_m"][k])
        out["eu_int_at_reach"] = x1
        if case.scheme == "tsmc":
            out["t_s1_pred_s"] = tsm_settling_time(x1, g.beta1, g.q1, g.p1, tr)
        else:
            out["t_s1_pred_s"] = ftsm_settling_time(x1, g.alpha1, g.beta1, g.q1, g.p1, tr)
    return out


def _fmt(x: Any, digits: int = 3) -> str:
    if x is None:
        return "-"
    if isinstance(x, bool):
        return "yes" if x else "**no**"
    if isinstance(x, float):
        return f"{x:.{digits}g}" if abs(x) < 1e-3 and x != 0 else f"{x:.{digits}f}"
    return str(x)


def _within(ours: float | None, paper: float | None, rel: float) -> str:
    if ours is None or paper is None:
        return ""
    return " ✓" if abs(ours - paper) <= rel * abs(paper) else " ✗"


def reproduce(out_dir: Path, base: Case, show_progress: bool = True) -> dict[str, Any]:
    """Run every case, write figures, ``results.json`` and ``REPORT.md`` under ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    fig_dir = out_dir / "figures"
    # The laws as published: a run stops at the first failure of the law's assumptions.
    base = replace(base, on_law_failure="stop")
    groups = [(ref, dist) for ref in ("line", "circle") for dist in DISTURBANCES]
    jobs: list[tuple[str, Case]] = []
    for ref, dist in groups:
        for scheme in TERMINAL_SCHEMES:
            jobs.append(("paper", replace(base, scheme=scheme, reference=ref, disturbance=dist,
                                          initial_yaw_deg=None)))
    for ref, dist in groups:
        jobs.append(("smc", replace(base, scheme="smc", reference=ref, disturbance=dist,
                                    initial_yaw_deg=None)))
    for scheme in TERMINAL_SCHEMES:
        jobs.append(("circle-yaw0", replace(base, scheme=scheme, reference="circle",
                                            disturbance="none", initial_yaw_deg=0.0)))
    results: dict[tuple[str, str], list[tuple[Case, RunResult, dict]]] = {}
    rows: list[tuple[str, dict[str, Any]]] = []
    bar = ProgressBar(len(jobs), "reproduce") if show_progress else None
    for i, (kind, case) in enumerate(jobs):
        if bar:
            bar.update(i, case.label + ("" if kind == "paper" else f" ({kind})"))
        result, summary = run_case(case)
        for key in SUPERVISION_KEYS:      # results.json keeps its published format
            del summary[key]
        summary.update(predictions(case, result, summary))
        rows.append((kind, summary))
        if kind == "paper":
            results.setdefault((case.reference, case.disturbance), []).append(
                (case, result, summary))
    if bar:
        bar.update(len(jobs), "figures")
    figures: dict[tuple[str, str], list[Path]] = {}
    vehicle = load_vehicle(base.vehicle)
    for (ref, dist), runs in results.items():
        series = [(c.scheme.upper(), {**r.columns, **r.extra}) for c, r, _ in runs]
        figures[(ref, dist)] = standard_figures(
            series, fig_dir, f"{ref}_{dist}", f"{ref}, disturbance {dist}",
            vehicle.tau_u_max_N, vehicle.tau_r_max_Nm)
    if bar:
        bar.__exit__(None, None, None)
    (out_dir / "results.json").write_text(
        json.dumps([{"kind": k, **s} for k, s in rows], indent=1), encoding="utf-8")
    report = render_report(base, rows, figures, out_dir)
    (out_dir / "REPORT.md").write_text(report, encoding="utf-8")
    return {"rows": rows, "report": out_dir / "REPORT.md"}


def render_report(base: Case, rows, figures, out_dir: Path) -> str:
    """REPORT.md: headline comparison with the paper, all cases, SMC, psi(0)=0 circle."""
    paper_rows = {(s["reference"], s["disturbance"], s["scheme"]): s for k, s in rows
                  if k == "paper"}
    lines = [
        "# Reproduction of Elmokadem et al. (2017): terminal sliding-mode control of REMUS",
        "",
        f"Generated {_dt.datetime.now().isoformat(timespec='seconds')} on "
        f"{platform.python_implementation()} {platform.python_version()} by "
        f"`auv-experiment --reproduce {out_dir}`.",
        f"Vehicle `{base.vehicle}`, controller {base.rate_hz:g} Hz with zero-order hold, plant "
        f"RK4 with {base.substeps} substeps per control period, {base.duration_s:g} s per run.",
        "The laws fly as published: a run stops at the first failure of a law's assumptions "
        "(policy `stop`; the vehicle, and offline runs by default, switch to the fallback "
        "law instead).",
        "",
        "## Headline: line reference, no disturbance (paper section 5)",
        "",
        "✓ / ✗: within 10 % of the paper's value or not.",
        "",
        "| metric | TSMC paper | TSMC ours | FTSMC paper | FTSMC ours | NTSMC paper | NTSMC ours |",
        "|---|---|---|---|---|---|---|",
    ]
    metrics = [("S1(0)", "s1_0"), ("S1 reaching time (s)", "s1_reach_s"),
               ("S2 reaching time (s)", "s2_reach_s"),
               ("surge settling t_s1 by (A.4)/(A.7) (s)", "t_s1"),
               ("eu settles, last \\|eu\\| > 0.01 (s)", "eu_settle_s"),
               ("ev settles, last \\|ev\\| > 0.01 (s)", "ev_settle_s")]
    for title, key in metrics:
        cells = [title]
        for scheme in TERMINAL_SCHEMES:
            s = paper_rows[("line", "none", scheme)]
            ours = s.get("t_s1_pred_s") if key == "t_s1" else s.get(key)
            paper = PAPER[scheme][key]
            cells += [_fmt(paper), _fmt(ours) + _within(ours, paper, 0.10)]
        lines.append("| " + " | ".join(cells) + " |")
    pred = [f"{sc.upper()} {_fmt(paper_rows[('line', 'none', sc)]['s1_reach_pred_s'])} s"
            for sc in ("tsmc", "ftsmc")]
    lines += [
        "",
        "Predicted S1 reaching time |S1(0)|/W1 (eq. 60): " + ", ".join(pred) + ". "
        "The final position error on the line is "
        + ", ".join(f"{sc.upper()} {_fmt(paper_rows[('line', 'none', sc)]['final_pos_error_m'])} m"
                    for sc in TERMINAL_SCHEMES) + ".",
        "",
        "## All paper cases",
        "",
        "Times in s, errors in m, controls in N and N m. 'last 10 s' is the largest position "
        "error over the last 10 s of the run.",
        "",
        _table_header(),
    ]
    lines += [_table_row(s) for k, s in rows if k == "paper"]
    lines += [
        "",
        "## Conventional SMC baseline (not in the paper)",
        "",
        "Linear surfaces S1 = eu + lambda1 eu~, S2 = ev' + lambda2 ev on the same desired "
        "velocities, lambda1 = lambda2 = 1, W1 = 0.5, W2 = 0.25 (FTSMC without its terminal "
        "terms).",
        "",
        _table_header(),
    ]
    lines += [_table_row(s) for k, s in rows if k == "smc"]
    lines += [
        "",
        "## The circle started as printed (psi(0) = 0)",
        "",
        "The paper starts at rest with psi(0) = 0. The circle's first reference point "
        "(-1, 1) then lies behind the vehicle and eq. (9) gives ud(0) < 0, which breaks the "
        "laws' assumption ud > 0; the laws refuse to run. The circle cases above start "
        "with psi(0) = 90 deg, the reference's initial direction of motion.",
        "",
        "| scheme | ok | message |",
        "|---|---|---|",
    ]
    lines += [f"| {s['scheme'].upper()} | {_fmt(s['ok'])} | {s['message']} |"
              for k, s in rows if k == "circle-yaw0"]
    lines += ["", "## Figures", "",
              "Each figure overlays TSMC, FTSMC and NTSMC like the paper's.", "",
              "| case | " + " | ".join(FIG_KINDS) + " |", "|---|" + "---|" * len(FIG_KINDS)]
    for (ref, dist), paths in figures.items():
        nums = PAPER_FIGS.get((ref, dist), (None,) * 5)
        cells = [f"{ref}, {dist}"]
        for pth, num in zip(paths, nums, strict=True):
            label = f"Fig. {num}" if num else "(extra)"
            cells.append(f"[{label}]({pth.relative_to(out_dir).as_posix()})")
        lines.append("| " + " | ".join(cells) + " |")
    lines.append("")
    return "\n".join(lines)


def _table_header() -> str:
    cols = ["reference", "disturbance", "scheme", "ok", "S1(0)", "S1 reach", "S2 reach",
            "eu settle", "ev settle", "pos settle", "final err", "RMS err", "last 10 s",
            "max \\|tau_u\\|", "max \\|tau_r\\|"]
    return "| " + " | ".join(cols) + " |\n|" + "---|" * len(cols)


def _table_row(s: dict[str, Any]) -> str:
    cells = [s["reference"], s["disturbance"], s["scheme"].upper(), _fmt(s["ok"]),
             _fmt(s["s1_0"]), _fmt(s["s1_reach_s"]), _fmt(s["s2_reach_s"]),
             _fmt(s["eu_settle_s"]), _fmt(s["ev_settle_s"]), _fmt(s["pos_settle_s"]),
             _fmt(s["final_pos_error_m"]), _fmt(s["rms_pos_error_m"]),
             _fmt(s["max_pos_error_last_10s_m"]), _fmt(s["max_abs_tau_u_N"], 1),
             _fmt(s["max_abs_tau_r_Nm"], 1)]
    if not s["ok"]:
        cells[3] = f"**no**: {s['message']}"
    return "| " + " | ".join(cells) + " |"
