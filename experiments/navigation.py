"""Offline navigation (``auv-experiment --navigation ekf``): the sensors of
:class:`sim.truth.SensorSuite` feed an :class:`autopilot.navigation.Navigator`, whose
estimate is what the laws see; the runner's series stay on the truth.

:func:`navigation_summary` adds to the JSON of such a run the navigation error (estimate
minus truth, after the first control step) and what the filter counted.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict
from typing import Any, NamedTuple

import numpy as np

from autopilot.navigation import NAVIGATION_MODES, Navigator, NavParams, NavStatus
from autopilot.validation import ParameterError
from sim.truth import SensorParams, SensorSuite

NAV_COLUMNS = ("nav_x_m", "nav_y_m", "nav_psi_rad", "nav_sigma_m")
"""The estimate the laws flew on, per control step, and its horizontal standard deviation
``sqrt(P_NN + P_EE)`` (``RunResult.extra`` of an ekf run)."""


def check_navigation(mode: str) -> None:
    """Refuse an unknown navigation mode."""
    if mode not in NAVIGATION_MODES:
        raise ParameterError(f"navigation: expected one of {list(NAVIGATION_MODES)}, "
                             f"got {mode!r}")


class NavigatedSensors:
    """The sensors and the filter of one run: :meth:`measure` takes the truth at a control
    step and returns the estimate ``(N, E, psi, u, v, r)`` (``north_m``, ``east_m``: the
    launch position the vehicle knows)."""

    def __init__(self, sensors: SensorParams | None, params: NavParams | None,
                 north_m: float, east_m: float, t0_s: float = 0.0) -> None:
        self.suite = SensorSuite(sensors)
        self.navigator = Navigator(params, north_m, east_m, t0_s)

    def measure(self, t: float, x: tuple[float, ...]) -> tuple[float, ...]:
        dvl, ahrs, fixes = self.suite.measure(t, x)
        nav = self.navigator
        if dvl is not None:
            nav.add_dvl(dvl)
        if ahrs is not None:
            nav.add_ahrs(ahrs)
        for fix in fixes:
            nav.add_fix(fix)
        return nav.step(t)

    def sigma_m(self) -> float:
        """The filter's horizontal standard deviation now (m)."""
        return self.navigator.position_sigma_m()

    def outcome(self) -> NavigationOutcome:
        """The filter's status and the outliers made, now."""
        return NavigationOutcome(self.navigator.status(), self.suite.outliers)


def _num(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


class NavigationOutcome(NamedTuple):
    """What an ekf run's filter reported at the end, and how many fix outliers the sensors
    made (to compare with the fixes it refused)."""

    status: NavStatus
    fix_outliers: int


def navigation_summary(columns: dict[str, np.ndarray], extra: dict[str, np.ndarray],
                       outcome: NavigationOutcome | None,
                       params: NavParams | None) -> dict[str, Any]:
    """The navigation keys of a run's JSON: empty for ``direct``; for ``ekf``
    ``navigation`` "ekf", ``nav_params`` (the filter's fields), ``navigation_error``
    (position error ``hypot`` of estimate minus truth: RMS and max (m); heading error
    wrapped: RMS and max (deg); the share of steps with the truth inside the 3-sigma
    circle of ``nav_sigma_m``) and ``navigation_status`` (the filter's counters, the fix
    outliers the sensors made, its final and largest horizontal uncertainty)."""
    if outcome is None:
        return {}
    status = outcome.status
    e = np.hypot(extra["nav_x_m"] - columns["x_m"], extra["nav_y_m"] - columns["y_m"])
    dpsi = (extra["nav_psi_rad"] - columns["psi_rad"] + math.pi) % (2 * math.pi) - math.pi
    deg = np.degrees(np.abs(dpsi))
    n = len(e)
    inside = float(np.mean(e <= 3.0 * extra["nav_sigma_m"])) if n else math.nan
    return {
        "navigation": "ekf",
        "nav_params": asdict(params if params is not None else NavParams()),
        "navigation_error": {
            "position_rms_m": _num(float(np.sqrt(np.mean(e * e)))) if n else None,
            "position_max_m": _num(float(np.max(e))) if n else None,
            "heading_rms_deg": _num(float(np.sqrt(np.mean(deg * deg)))) if n else None,
            "heading_max_deg": _num(float(np.max(deg))) if n else None,
            "inside_3sigma_share": _num(inside),
        },
        "navigation_status": {
            "fixes_accepted": status.fixes_accepted,
            "fixes_refused": status.fixes_refused,
            "fix_outliers_made": outcome.fix_outliers,
            "fixes_out_of_window": status.fixes_out_of_window,
            "fixes_dropped": status.fixes_dropped,
            "position_resets": status.position_resets,
            "heading_refused": status.heading_refused,
            "dvl_refused": status.dvl_refused,
            "final_pos_horiz_accuracy_m": _num(status.pos_horiz_accuracy_m),
            "max_pos_horiz_accuracy_m": _num(float(np.max(extra["nav_sigma_m"])))
            if n else None,
            "final_flags": int(status.flags),
        },
    }


__all__ = ["NAV_COLUMNS", "NavigatedSensors", "NavigationOutcome", "check_navigation",
           "dead_reckoning", "navigation_summary", "table"]


# ----------------------------------------------------------------------------- the table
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
    from experiments.mission_run import MissionCase, run_mission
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
    ap = argparse.ArgumentParser(prog="python -m experiments.navigation",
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
