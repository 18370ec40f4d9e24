"""The figures of docs/navigation.md: every shipped-gains scheme on the square and the
survey with exact, typical and degraded sensors, ``direct`` and ``ekf``
(``python -m experiments.navigation_table --table``), and the dead-reckoning check
(``--dead-reckoning``)."""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

from experiments.mission_run import MissionCase, run_mission
from experiments.navigation import NavigatedSensors
from sim.truth import SensorParams

TYPICAL_SENSORS = dict(position_sigma_m=0.5, position_fix_period_s=1.0, velocity_sigma_m_s=0.01,
                       heading_sigma_deg=0.5, heading_bias_deg=1.0, yaw_rate_sigma_deg_s=0.1)
"""The typical suite: ``--position-sigma 0.5 --fix-period 1 --velocity-sigma 0.01
--heading-sigma 0.5 --heading-bias 1 --yaw-rate-sigma 0.1``."""
STRAIGHT_LEG_S = {"square": 60.0, "survey": 100.0}
"""Start of a 30 s stretch of straight leg on each mission (the second lane or side)."""
TABLE_VEHICLE = "remus100-prestero-2001"
TABLE_GAINS = "autopilot/control/gains-remus100-prestero-2001.yaml"


def table_conditions(mission: str) -> list[tuple[str, str, SensorParams | None]]:
    """(label, navigation, sensors) of the table's rows for ``mission``."""
    typ = SensorParams(**TYPICAL_SENSORS)
    slow = SensorParams(**{**TYPICAL_SENSORS, "position_fix_period_s": 10.0})
    start = STRAIGHT_LEG_S[mission]
    return [
        ("exact", "direct", None),
        ("typical", "direct", typ),
        ("typical", "ekf", typ),
        ("typical, 10 s fixes", "direct", slow),
        ("typical, 10 s fixes", "ekf", slow),
        ("typical + 5 % fixes 10 m off", "ekf",
         SensorParams(**TYPICAL_SENSORS, fix_outlier_share=0.05, fix_outlier_m=10.0)),
        (f"typical + DVL lost {start:g}-{start + 30:g} s", "ekf",
         SensorParams(**TYPICAL_SENSORS, dvl_dropouts=((start, 30.0),))),
        ("position sigma 0.5 only", "direct", SensorParams(position_sigma_m=0.5)),
        ("position sigma 0.5 only", "ekf", SensorParams(position_sigma_m=0.5)),
    ]


def table_row(mission: str, scheme: str, label: str, navigation: str,
              s: dict[str, Any]) -> str:
    """One markdown row of :func:`table` from a mission summary."""
    n_ok = sum(1 for it in s["items"] if it["reached"])
    law = "ok" if s["ok"] else f"{s['law_failure']} ({s['fallback_time_s']:.1f})"
    ne, ns = s.get("navigation_error"), s.get("navigation_status")

    def cell(v: float | None, spec: str) -> str:
        return "-" if v is None else format(v, spec)

    nav = "-" if ne is None else (f"{cell(ne['position_rms_m'], '.2f')} / "
                                  f"{cell(ne['position_max_m'], '.2f')}")
    fixes = "-" if ns is None else f"{ns['fixes_accepted']} / {ns['fixes_refused']}"
    return (f"| {mission} | {scheme} | {label} | {navigation} | {n_ok}/{len(s['items'])} | "
            f"{law} | {cell(s['tracking_rms_m'], '.2f')} | "
            f"{cell(s.get('rudder_activity_deg_s'), '.2f')} | {nav} | {fixes} |")


TABLE_HEADER = (
    "| mission | scheme | sensors | navigation | reached | law (fallback s) | tracking RMS (m) "
    "| rudder TV/s (deg/s) | navigation error RMS / max (m) | fixes accepted / refused |\n"
    "|---|---|---|---|---|---|---|---|---|---|")


def table(missions=("square", "survey"), schemes=("tsmc", "ftsmc", "ntsmc", "smc"),
          progress=None) -> str:
    """The markdown table of docs/navigation.md: every condition of
    :func:`table_conditions` on ``missions`` x ``schemes``, offline, the shipped gains."""
    lines = [TABLE_HEADER]
    for mission in missions:
        for scheme in schemes:
            for label, navigation, sensors in table_conditions(mission):
                if progress is not None:
                    progress(f"{mission} {scheme} {label} {navigation}")
                run = run_mission(MissionCase(mission, scheme=scheme, vehicle=TABLE_VEHICLE,
                                              gains=TABLE_GAINS, sensors=sensors,
                                              navigation=navigation))
                lines.append(table_row(mission, scheme, label, navigation, run.summary))
    return "\n".join(lines)


def dead_reckoning(seeds: range = range(40), duration_s: float = 120.0, speed_m_s: float = 1.5,
                   dt_s: float = 0.005) -> dict[str, float]:
    """Dead reckoning without fixes (but the one at the start) on a straight cruise at
    ``speed_m_s`` heading 40 deg, heading bias 1 deg, DVL noise 0.01 m/s, AHRS noise 0.5 deg
    and 0.1 deg/s, over ``seeds``: the largest and mean position error as a share of the
    distance run, and the share of runs with the truth inside the 3-sigma ellipse
    (squared Mahalanobis distance <= 9) of the filter's covariance at the end."""
    worst, total, inside = 0.0, 0.0, 0
    psi = math.radians(40.0)
    n = int(round(duration_s / dt_s))
    for seed in seeds:
        nav = NavigatedSensors(SensorParams(
            velocity_sigma_m_s=0.01, heading_sigma_deg=0.5, heading_bias_deg=1.0,
            yaw_rate_sigma_deg_s=0.1, position_fix_period_s=1e6, seed=seed), None, 0.0, 0.0)
        for k in range(n + 1):
            d = speed_m_s * k * dt_s
            truth = (d * math.cos(psi), d * math.sin(psi), psi, speed_m_s, 0.0, 0.0)
            nav.measure(k * dt_s, truth)
        est = nav.navigator.filter_estimate()
        err = np.array([est[0] - truth[0], est[1] - truth[1]])
        share = float(np.hypot(*err)) / (speed_m_s * duration_s)
        worst, total = max(worst, share), total + share
        P = nav.navigator.covariance()[:2, :2]
        inside += float(err @ np.linalg.solve(P, err)) <= 9.0
    return {"runs": len(seeds), "worst_error_share": worst,
            "mean_error_share": total / len(seeds), "inside_3sigma_share": inside / len(seeds)}


def main(argv: list[str] | None = None) -> int:
    import argparse
    import sys
    import time
    ap = argparse.ArgumentParser(prog="python -m experiments.navigation_table",
                                 description="The navigation table of docs/navigation.md.")
    ap.add_argument("--table", action="store_true", help="fly every condition")
    ap.add_argument("--dead-reckoning", action="store_true",
                    help="the dead-reckoning figures (120 s without fixes, 40 seeds)")
    ap.add_argument("--missions", default="square,survey", metavar="A,B")
    ap.add_argument("--schemes", default="tsmc,ftsmc,ntsmc,smc", metavar="A,B")
    args = ap.parse_args(argv)
    if args.dead_reckoning:
        print(json.dumps(dead_reckoning()))
        return 0
    if not args.table:
        ap.print_help()
        return 0
    t = time.perf_counter()
    print(table(tuple(m for m in args.missions.split(",") if m),
                tuple(x for x in args.schemes.split(",") if x),
                lambda text: print(f"  {text}", file=sys.stderr, flush=True)), flush=True)
    print(f"\n({time.perf_counter() - t:.1f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
