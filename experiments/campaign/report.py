"""`auv-campaign report DIR`: Markdown and PNG statistics of a campaign.

Sections (each always present; one says so when it has nothing to show):

1. the campaign: spec, hash, version and commit, runs flown and failed;
   the headline per scheme (pooled over every other condition): share of runs completed,
   median and 95th percentile of the cross-track and tracking errors, and the share
   completed for each value of every other swept key;
2. outcomes and failures per condition: runs that raised (their messages), the law's
   failures (fallback or stop, by status) and missions with an item not reached;
3. statistics per metric and condition: runs, median with a bootstrap 95 % interval
   (percentile method, 2,000 resamples, seeded), 95th percentile, worst;
4. distributions: a box plot and the empirical CDFs of each metric, a panel per
   combination of the other swept keys with the schemes side by side;
5. what drives each metric: Spearman's rank correlation of each drawn input with the
   metric within each condition, strongest (mean |rho| over conditions) first;
6. with common random numbers, a paired comparison of every two schemes on the same
   draws: median difference, the share of draws where the first is better (lower), and
   the Wilcoxon signed-rank p-value;
7. how to query the Parquet rows directly.

Metrics: tracking error RMS and max (to the reference), cross-track RMS and max (to the
legs), the rudder's activity (total variation per second) and the control energy
``integral tau_u^2 dt`` (``effort_tau_u_N2s``), with the paper reference's position error
for runs without a mission. Lower is better for every one.
"""

from __future__ import annotations

import itertools
import json
import math
from collections import Counter, defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from scipy import stats

from experiments.campaign.store import Store

METRICS = (
    ("tracking_rms_m", "tracking error RMS", "m"),
    ("tracking_max_m", "tracking error max", "m"),
    ("cross_track_rms_m", "cross-track error RMS", "m"),
    ("cross_track_max_m", "cross-track error max", "m"),
    ("rms_pos_error_m", "position error RMS (paper reference)", "m"),
    ("rudder_activity_deg_s", "rudder activity (total variation per second)", "deg/s"),
    ("effort_tau_u_N2s", "surge control energy (integral of tau_u^2)", "N^2 s"),
)
FIGURE_METRICS = ("tracking_rms_m", "cross_track_rms_m", "rms_pos_error_m",
                  "rudder_activity_deg_s", "effort_tau_u_N2s")
BOOTSTRAP_RESAMPLES = 2000
TOP_DRIVERS = 8
HEADLINE_METRICS = (
    ("cross_track_straight_rms_m", "cross-track RMS, straight legs (m)"),
    ("cross_track_rms_m", "cross-track RMS, all legs (m)"),
    ("tracking_rms_m", "tracking RMS (m)"),
)
SECTIONS = ("Campaign", "Headline per scheme", "Outcomes and failures", "Statistics",
            "Distributions", "What drives each metric", "Paired comparison of the schemes",
            "Querying the results")


def _values(rows: list[dict[str, Any]], metric: str) -> np.ndarray:
    return np.array([r[metric] for r in rows if r.get("status") == "ok"
                     and isinstance(r.get(metric), (int, float))
                     and math.isfinite(r[metric])], dtype=float)


def _g(x: float | None, spec: str = ".4g") -> str:
    return "-" if x is None or not math.isfinite(x) else format(x, spec)


def median_ci(x: np.ndarray, seed: int = 0) -> tuple[float, float]:
    """Bootstrap 95 % interval of the median (percentile method, seeded)."""
    if x.size < 2 or np.all(x == x[0]):
        return (float(x[0]), float(x[0])) if x.size else (math.nan, math.nan)
    res = stats.bootstrap((x,), np.median, confidence_level=0.95,
                          n_resamples=BOOTSTRAP_RESAMPLES, method="percentile",
                          random_state=np.random.default_rng(seed))
    return float(res.confidence_interval.low), float(res.confidence_interval.high)


def _outcome(r: dict[str, Any]) -> str:
    if r.get("status") != "ok":
        return "error"
    if r.get("law_failure") == "stopped":
        return "law stopped"
    if r.get("law_failure") == "fallback":
        return "law fell back"
    if r.get("mission_ok") is False:
        return "item missed"
    return "completed"


def headline(rows: list[dict[str, Any]], swept: list[str]) -> list[str]:
    """Markdown of the headline per scheme, pooled over every other condition: runs, the
    share completed (every item reached, no fallback, no stop, no error), the median and
    95th percentile of :data:`HEADLINE_METRICS` over the runs that did not raise; then the
    share completed per scheme for each value of every other swept key."""
    if "scheme" not in swept:
        return ["No scheme sweep: no headline per scheme.", ""]
    by_scheme: dict[str, list[dict[str, Any]]] = {}
    for r in rows:
        by_scheme.setdefault(str(r["opt_scheme"]), []).append(r)
    head = ["| scheme | runs | completed |"] + [f" {t}: median / p95 |"
                                                for _, t in HEADLINE_METRICS]
    lines = ["".join(head), "|---|---|---|" + "---|" * len(HEADLINE_METRICS)]
    for scheme, rs in by_scheme.items():
        done = sum(1 for r in rs if _outcome(r) == "completed")
        cells = [f"| {scheme.upper()} | {len(rs)} | {100 * done / len(rs):.1f} % |"]
        for name, _ in HEADLINE_METRICS:
            x = _values(rs, name)
            cells.append(f" {_g(float(np.median(x)), '.3g')} / "
                         f"{_g(float(np.percentile(x, 95)), '.3g')} |" if x.size else " - |")
        lines.append("".join(cells))
    others = [k for k in swept if k != "scheme"]
    cols = [(k, v) for k in others for v in dict.fromkeys(r.get(f"opt_{k}") for r in rows)]
    if cols:
        lines += ["", "Share of runs completed, by the value of each other swept key:", "",
                  "| scheme |" + "".join(f" {k}={v} |" for k, v in cols),
                  "|---|" + "---|" * len(cols)]
        for scheme, rs in by_scheme.items():
            cells = [f"| {scheme.upper()} |"]
            for k, v in cols:
                sub = [r for r in rs if r.get(f"opt_{k}") == v]
                done = sum(1 for r in sub if _outcome(r) == "completed")
                cells.append(f" {100 * done / len(sub):.1f} % ({len(sub)}) |" if sub
                             else " - |")
            lines.append("".join(cells))
    return lines + [""]


def _law_reason(r: dict[str, Any]) -> str | None:
    events = json.loads(r["law_events"]) if isinstance(r.get("law_events"), str) else []
    first = next((e for e in events if e.get("event") in ("fallback", "stopped")), None)
    return None if first is None else f"law {first['event']}: {first.get('status')}"


def _drivers(rows: list[dict[str, Any]]) -> list[str]:
    """Inputs that were drawn: numeric opt_/scale_ columns that vary within a condition
    (seeds left out: a seed's value says nothing by its size)."""
    by_cond = defaultdict(list)
    for r in rows:
        by_cond[r["condition"]].append(r)
    names = sorted({k for r in rows for k in r
                    if k.startswith(("opt_", "scale_")) and not k.endswith("_seed")})
    out = []
    for n in names:
        for group in by_cond.values():
            vals = {r.get(n) for r in group if isinstance(r.get(n), (int, float))}
            if len(vals) > 1:
                out.append(n)
                break
    return out


def _panels(labels: list[str]) -> dict[str, list[tuple[str, str]]]:
    """The figure panels: one per combination of the swept keys other than the scheme
    (``"all"`` when the scheme is the only one), each a list of (label, scheme or label)."""
    panels: dict[str, list[tuple[str, str]]] = {}
    for lab in labels:
        parts = lab.split(", ")
        scheme = next((p[len("scheme="):] for p in parts if p.startswith("scheme=")), None)
        rest = ", ".join(p for p in parts if not p.startswith("scheme=")) or "all"
        panels.setdefault(rest if scheme else "all", []).append(
            (lab, scheme.upper() if scheme else lab))
    return panels


def _figures(rows_by_label: dict[str, list[dict[str, Any]]], metrics: list[tuple],
             out: Path) -> list[str]:
    """A box plot and an empirical CDF of each metric: one panel per combination of the
    other swept keys, the schemes side by side in each (small multiples)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    lines = []
    panels = _panels(list(rows_by_label))
    ncols = min(4, len(panels))
    nrows = -(-len(panels) // ncols)
    for name, title, unit in metrics:
        if name not in FIGURE_METRICS:
            continue
        if not any(_values(rs, name).size for rs in rows_by_label.values()):
            continue
        pooled = np.concatenate([_values(rs, name) for rs in rows_by_label.values()])
        # heavy tails (a failed run is 100x a good one): a log axis shows both
        log = bool(pooled.min() > 0 and pooled.max() > 100 * pooled.min())
        files = []
        for kind in ("box", "cdf"):
            width = max(6.0, 0.9 * max(len(v) for v in panels.values()) + 2) if ncols == 1 \
                else 4.2 * ncols
            fig, axes = plt.subplots(nrows, ncols, figsize=(width, 3.4 * nrows + 0.6),
                                     squeeze=False)
            for ax, (panel, members) in zip(axes.flat, panels.items(), strict=False):
                data = [_values(rows_by_label[lab], name) for lab, _ in members]
                names = [short for _, short in members]
                if kind == "box":
                    ax.boxplot([d if d.size else np.array([np.nan]) for d in data],
                               showfliers=True)
                    ax.set_xticks(range(1, len(names) + 1), names,
                                  rotation=0 if ncols > 1 else 30,
                                  ha="center" if ncols > 1 else "right", fontsize=8)
                    ax.set_ylabel(unit + (", log scale" if log else ""), fontsize=8)
                    if log:
                        ax.set_yscale("log")
                    ax.grid(True, axis="y", alpha=0.3)
                else:
                    for short, d in zip(names, data, strict=True):
                        if d.size:
                            xs = np.sort(d)
                            ax.step(np.r_[xs[0], xs],
                                    np.r_[0.0, np.arange(1, xs.size + 1) / xs.size],
                                    where="post", label=short)
                    ax.set_xlabel(unit + (", log scale" if log else ""), fontsize=8)
                    if log:
                        ax.set_xscale("log")
                    ax.set_ylabel("share of runs", fontsize=8)
                    ax.grid(True, alpha=0.3)
                    ax.legend(fontsize=7)
                if len(panels) > 1:
                    ax.set_title(panel.replace(", ", "\n"), fontsize=7)
                ax.tick_params(labelsize=7)
            for ax in list(axes.flat)[len(panels):]:
                ax.set_visible(False)
            fig.suptitle(title if kind == "box" else f"{title}: empirical CDF", fontsize=10)
            fig.tight_layout()
            fname = f"{kind}_{name}.png"
            fig.savefig(out / fname, dpi=90)
            plt.close(fig)
            files.append(fname)
        lines += [f"### {title}", "", f"![{title}: box plot]({files[0]})", "",
                  f"![{title}: CDF]({files[1]})", ""]
    return lines or ["No metric with values to plot.", ""]


def _paired(rows: list[dict[str, Any]], metrics: list[tuple], crn: bool,
            swept: list[str]) -> list[str]:
    if not crn:
        return ["The draws differ between conditions (common_random_numbers: false): no "
                "paired comparison.", ""]
    if "scheme" not in swept:
        return ["No scheme sweep: nothing to pair.", ""]
    groups: dict[str, dict[str, dict[int, dict[str, Any]]]] = defaultdict(dict)
    for r in rows:
        if r.get("status") != "ok":
            continue
        rest = ", ".join(p for p in r["label"].split(", ") if not p.startswith("scheme="))
        groups[rest or "all"].setdefault(r["opt_scheme"], {})[r["sample"]] = r
    lines = []
    for name, title, unit in metrics:
        table = ["| condition | A vs B | pairs | median A - B (" + unit + ") | A better | "
                 "Wilcoxon p |", "|---|---|---|---|---|---|"]
        for group, by_scheme in groups.items():
            for a, b in itertools.combinations(sorted(by_scheme), 2):
                common = sorted(set(by_scheme[a]) & set(by_scheme[b]))
                pairs = [(by_scheme[a][s].get(name), by_scheme[b][s].get(name))
                         for s in common]
                d = np.array([x - y for x, y in pairs if isinstance(x, (int, float))
                              and isinstance(y, (int, float))
                              and math.isfinite(x) and math.isfinite(y)], dtype=float)
                if not d.size:
                    continue
                try:
                    p = float(stats.wilcoxon(d).pvalue) if np.any(d != 0) else 1.0
                except ValueError:
                    p = math.nan
                table.append(f"| {group} | {a} vs {b} | {d.size} | {_g(float(np.median(d)))} "
                             f"| {100 * np.mean(d < 0):.0f} % | {_g(p, '.3g')} |")
        if len(table) > 2:
            lines += [f"### {title}", "", *table, ""]
    return lines or ["No metric with paired values.", ""]


def _complete(rows: list[dict[str, Any]]) -> tuple[list[dict[str, Any]], list[int]]:
    """The rows of the samples (draws) that every condition has recorded, and those
    samples: what a campaign stopped early can compare condition against condition."""
    conditions = {r["condition"] for r in rows}
    by_sample: dict[int, set[int]] = defaultdict(set)
    for r in rows:
        by_sample[r["sample"]].add(r["condition"])
    keep = sorted(s for s, c in by_sample.items() if c == conditions)
    kept = set(keep)
    return [r for r in rows if r["sample"] in kept], keep


def _ranges(xs: list[int]) -> str:
    """``[0, 1, 2, 5]`` as ``0-2, 5``."""
    out: list[str] = []
    for _, g in itertools.groupby(enumerate(xs), lambda t: t[1] - t[0]):
        run = [x for _, x in g]
        out.append(str(run[0]) if len(run) == 1 else f"{run[0]}-{run[-1]}")
    return ", ".join(out) or "none"


def write_report(store: Store, out: Path, complete_draws: bool = False) -> Path:
    """Write ``out/REPORT.md`` and its figures for the campaign in ``store``; with
    ``complete_draws``, over the draws every condition has flown only."""
    out.mkdir(parents=True, exist_ok=True)
    manifest = store.manifest()
    spec = manifest["spec"]
    rows = store.rows()
    n_recorded = len(rows)
    n_failed = sum(1 for r in rows if r["status"] != "ok")
    samples: list[int] | None = None
    if complete_draws:
        rows, samples = _complete(rows)
    by_label: dict[str, list[dict[str, Any]]] = {}
    for r in rows:
        by_label.setdefault(r["label"], []).append(r)
    metrics = [m for m in METRICS if any(_values(rs, m[0]).size for rs in by_label.values())]
    if any(m[0] == "tracking_rms_m" for m in metrics):   # missions: the same as tracking
        metrics = [m for m in metrics if m[0] != "rms_pos_error_m"]
    scope = "" if samples is None else (
        f" This report covers the {len(samples)} draws that every condition has flown "
        f"({len(rows)} runs: samples {_ranges(samples)}); the campaign resumes with the "
        "same command.")
    lines = [f"# Campaign {manifest['name']}", "",
             f"{n_recorded} of {manifest['runs']} runs recorded, {n_failed} failed.{scope} Spec "
             f"sha256 `{manifest['spec_sha256'][:16]}`, package {manifest['package_version']}"
             f", commit `{manifest.get('git_commit')}`.", "",
             f"## {SECTIONS[0]}", "", "```yaml", yaml.safe_dump(spec, sort_keys=False).strip(),
             "```", "", "Every metric: lower is better.", ""]
    lines += [f"## {SECTIONS[1]}", "", *headline(rows, list(spec.get("sweep") or {}))]
    lines += [f"## {SECTIONS[2]}", "",
              "| condition | runs | completed | law fell back | law stopped | item missed | "
              "error | failure rate |", "|---|---|---|---|---|---|---|---|"]
    reasons: Counter[tuple[str, str]] = Counter()
    for label, rs in by_label.items():
        c = Counter(_outcome(r) for r in rs)
        rate = 1.0 - c["completed"] / len(rs)
        lines.append(f"| {label} | {len(rs)} | {c['completed']} | {c['law fell back']} | "
                     f"{c['law stopped']} | {c['item missed']} | {c['error']} | "
                     f"{100 * rate:.1f} % |")
        for r in rs:
            if r["status"] != "ok":
                reasons[(label, "error: " + str(r["error"])[:160])] += 1
            elif (why := _law_reason(r)) is not None:
                reasons[(label, why)] += 1
            elif r.get("mission_ok") is False:
                reasons[(label, "item not reached")] += 1
    lines += ["", "Reasons:", ""]
    if reasons:
        lines += ["| condition | reason | runs |", "|---|---|---|"]
        lines += [f"| {lab} | {why.replace('|', '/')} | {n} |"
                  for (lab, why), n in sorted(reasons.items())]
    else:
        lines.append("None: every run completed.")
    lines += ["", f"## {SECTIONS[3]}", "",
              "Over the runs that did not raise; interval: bootstrap 95 % of the median.", ""]
    for name, title, unit in metrics:
        lines += [f"### {title} ({unit}), `{name}`", "",
                  "| condition | runs | median | 95 % interval | 95th percentile | worst |",
                  "|---|---|---|---|---|---|"]
        for i, (label, rs) in enumerate(by_label.items()):
            x = _values(rs, name)
            if not x.size:
                continue
            lo, hi = median_ci(x, seed=i)
            lines.append(f"| {label} | {x.size} | {_g(float(np.median(x)))} | "
                         f"[{_g(lo)}, {_g(hi)}] | {_g(float(np.percentile(x, 95)))} | "
                         f"{_g(float(np.max(x)))} |")
        lines.append("")
    if not metrics:
        lines += ["No run with metrics.", ""]
    lines += [f"## {SECTIONS[4]}", "", *_figures(by_label, metrics, out)]
    lines += [f"## {SECTIONS[5]}", ""]
    drivers = _drivers(rows)
    if not drivers:
        lines += ["Nothing was drawn at random.", ""]
    for name, title, _unit in metrics if drivers else []:
        per: dict[str, list[float]] = defaultdict(list)
        for rs in by_label.values():
            ok = [r for r in rs if r["status"] == "ok" and isinstance(r.get(name), float)
                  and math.isfinite(r[name])]
            y = np.array([r[name] for r in ok])
            for d in drivers:
                x = np.array([r.get(d) if isinstance(r.get(d), (int, float)) else np.nan
                              for r in ok], dtype=float)
                m = np.isfinite(x)
                if m.sum() >= 3 and np.ptp(x[m]) > 0 and np.ptp(y[m]) > 0:
                    per[d].append(float(stats.spearmanr(x[m], y[m]).statistic))
        ranked = sorted(per.items(), key=lambda kv: -abs(float(np.mean(kv[1]))))
        lines += [f"### {title}", "", "| input | mean rho | lowest | highest | conditions |",
                  "|---|---|---|---|---|"]
        lines += [f"| `{d}` | {np.mean(v):+.2f} | {min(v):+.2f} | {max(v):+.2f} | {len(v)} |"
                  for d, v in ranked[:TOP_DRIVERS]]
        lines.append("")
    swept = list(spec.get("sweep") or {})
    lines += [f"## {SECTIONS[6]}", "",
              *_paired(rows, metrics, bool(spec.get("common_random_numbers", True)), swept)]
    query = ("SELECT label, count(*) AS runs, median(cross_track_rms_m) AS xt_median FROM "
             f"read_parquet('{store.runs_dir}/*.parquet', union_by_name=true) "
             "GROUP BY label ORDER BY xt_median")
    lines += [f"## {SECTIONS[7]}", "", "Every row is in the Parquet part files, e.g. with "
              "DuckDB (`pip install duckdb`; `union_by_name`: a part file of failed runs "
              "only has no metric columns):", "", "```bash",
              f"python -c \"import duckdb; print(duckdb.sql(\\\"{query}\\\"))\"", "```", ""]
    path = out / "REPORT.md"
    path.write_text("\n".join(lines), encoding="utf-8")
    return path
