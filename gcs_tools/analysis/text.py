"""Text reports of analysed runs: :func:`comparison_table` (several runs side by side, a
Markdown table) and :func:`format_report` (one run in full), from
:attr:`~gcs_tools.analysis.result.AnalysisResult.summary`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from gcs_tools.analysis.result import AnalysisResult


def _fmt(v: Any, spec: str = ".3g") -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return format(v, spec)
    return str(v)


TABLE_COLUMNS: tuple[tuple[str, Callable[[dict], str]], ...] = (
    ("run", lambda s: s["label"]),
    ("scheme", lambda s: _fmt(s["scheme"])),
    ("reached", lambda s: f"{sum(1 for it in s['items'] if it['reached'])}/{len(s['items'])}"
     if s["items"] else "-"),
    ("mission time (s)", lambda s: _fmt(s["mission_time_flown_s"], ".2f")),
    ("tracking RMS / max (m)",
     lambda s: f"{_fmt(s['tracking_rms_m'])} / {_fmt(s['tracking_max_m'])}"),
    ("after 10 s RMS / max (m)",
     lambda s: f"{_fmt(s['tracking_rms_after_10s_m'])} / {_fmt(s['tracking_max_after_10s_m'])}"),
    ("cross-track RMS / max (m)",
     lambda s: f"{_fmt(s['cross_track_rms_m'])} / {_fmt(s['cross_track_max_m'])}"),
    ("S1 / S2 reach (s)", lambda s: f"{_fmt(s['s1_reach_s'])} / {_fmt(s['s2_reach_s'])}"),
    ("effort u (N^2 s) / r (N^2 m^2 s)",
     lambda s: f"{_fmt(s['effort_tau_u_N2s'])} / {_fmt(s['effort_tau_r_N2m2s'])}"),
    ("TV u (N) / r (N m)", lambda s: f"{_fmt(s['tv_tau_u_N'])} / {_fmt(s['tv_tau_r_Nm'])}"),
    ("saturated u / r (%)", lambda s: f"{100 * s['saturation_share_tau_u']:.1f} / "
                                      f"{100 * s['saturation_share_tau_r']:.1f}"),
    ("rudder TV/s / RMS rate (deg/s)",
     lambda s: "-" if s.get("rudder_activity_deg_s") is None else
     f"{_fmt(s['rudder_activity_deg_s'])} / {_fmt(s['rudder_rate_rms_deg_s'])}"),
)
"""(header, cell of a summary) of each column of :func:`comparison_table`."""


def comparison_table(results: Sequence[AnalysisResult]) -> str:
    """One Markdown table row per run (label = file stem) with the headline metrics."""
    rows = [[head for head, _ in TABLE_COLUMNS]]
    rows += [[cell(r.summary) for _, cell in TABLE_COLUMNS] for r in results]
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    lines = ["| " + " | ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)) + " |"
             for row in rows]
    lines.insert(1, "|" + "|".join("-" * (w + 2) for w in widths) + "|")
    return "\n".join(lines)


def format_report(result: AnalysisResult) -> str:
    """A multi-line text report of one run: the windows, every item, the metrics."""
    s = result.summary
    lines = [f"{s['file']}: {_fmt(s['scheme'])} (scheme from {_fmt(s['scheme_source'])}), "
             f"vehicle {s['vehicle']}",
             f"  window: sim {s['start_sim_s']:.3f} s ({s['start_source']}) to "
             f"{s['end_sim_s']:.3f} s, {s['duration_s']:.2f} s, {s['state_samples']} states at "
             f"{_fmt(s['state_rate_hz'], '.0f')} Hz",
             f"  reference {_fmt(s['reference_rate_hz'], '.0f')} Hz: {s['reference_matched']} "
             f"samples matched, {s['reference_interpolated']} interpolated, "
             f"{s['reference_missing']} without; controls from {s['controls_source']} at "
             f"{_fmt(s['controls_rate_hz'], '.0f')} Hz; S1/S2 at "
             f"{_fmt(s['sliding_rate_hz'], '.0f')} Hz, phi {s['phi']:g} ({s['phi_source']})"]
    for it in s["items"]:
        arr = _fmt(it["arrival_s"], ".3f")
        lines.append(f"  item {it['seq']:3d} {it['kind']:8s} reached {arr:>9s} s "
                     f"({_fmt(it['arrival_source'])}; from positions "
                     f"{_fmt(it['arrival_from_position_s'], '.3f')} s)  closest "
                     f"{_fmt(it['closest_m'], '.3f')} m (radius {it['acceptance_radius_m']:g})")
    for key in ("all_reached", "mission_time_flown_s", "tracking_rms_m", "tracking_max_m",
                "tracking_rms_after_10s_m", "tracking_max_after_10s_m", "cross_track_rms_m",
                "cross_track_max_m", "s1_reach_s", "s2_reach_s", "max_abs_tau_u_N",
                "max_abs_tau_r_Nm", "effort_tau_u_N2s", "effort_tau_r_N2m2s", "tv_tau_u_N",
                "tv_tau_r_Nm", "saturation_share_tau_u", "saturation_share_tau_r",
                "interface", "max_abs_rudder_deg", "max_shaft_rpm", "rudder_tv_deg",
                "rudder_activity_deg_s", "rudder_rate_rms_deg_s", "state_source",
                "navigation_error_rms_m", "navigation_error_max_m"):
        lines.append(f"  {key:26s} {_fmt(s.get(key), '.4g')}")
    for w in s["warnings"]:
        lines.append(f"  warning: {w}")
    return "\n".join(lines)


__all__ = ["TABLE_COLUMNS", "comparison_table", "format_report"]
