"""Offline missions: `auv-experiment --mission missions/NAME.yaml --scheme S`.

The mission is planned (:func:`autopilot.guidance.plan_mission`) from the start pose of the
file (``start:``; without one: at rest at the origin heading north), flown with the same
closed loop as the paper's cases (:func:`experiments.runner.simulate`: ZOH control
at ``rate_hz``, RK4 plant), and the progress tracker of the autopilot
(:class:`autopilot.mission.MissionProgress`) is run on the flown positions at every control
step, as the SITL autopilot does to send MISSION_ITEM_REACHED.

The default duration is the planned mission time (start to the final loiter) plus one lap of
the final loiter. The summary is :func:`experiments.case.summarize` plus the mission
metrics of :func:`mission_metrics`.

``python -m experiments.mission_run --table`` flies every shipped mission with
TSMC, FTSMC and NTSMC on both force vehicles and prints the table of the README. With a
truth model (``--vehicle remus100-prestero-2001``, or ``--plant``/``--current``/``--gains``)
it prints, per condition, the realistic table of the docs (:func:`actuator_table`): still
water; with ``--current SPEED DIR`` also that current with the compensation off and on
(the gains file's ki, kv)::

    python -m experiments.mission_run --table --vehicle remus100-prestero-2001 \
        --gains autopilot/control/gains-remus100-prestero-2001.yaml --current 0.3 90
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from autopilot.control.controller import Controller
from autopilot.control.gains import SCHEMES, TERMINAL_SCHEMES, load_gains, resolve_gains
from autopilot.control.supervisor import POLICIES, SupervisorSettings
from autopilot.guidance.bounds import GuidanceError
from autopilot.guidance.limits import GuidanceLimits, load_limits
from autopilot.guidance.mission_reference import MissionReference, StartState
from autopilot.guidance.planner import plan_mission
from autopilot.mission import Loiter, Mission, MissionProgress, Waypoint, load_mission
from autopilot.model.vehicle import VehicleParams, load_vehicle
from autopilot.navigation import NavParams
from autopilot.navigation.options import nav_params_from_args
from autopilot.validation import ParameterError
from experiments import metrics
from experiments.case import (
    check_compensation,
    environment_summary,
    summarize,
    with_compensation,
)
from experiments.navigation import check_navigation, navigation_summary
from experiments.runner import RunResult, simulate, write_csv
from sim.disturbances import DISTURBANCES
from sim.options import current_from_args, plant_scale_from_args, sensors_from_args
from sim.plants import make_plant
from sim.truth import CurrentParams, PlantScale, SensorParams

# Tracking error statistics exclude the first seconds, in which the vehicle (at rest)
# catches up with a reference that starts at the lowest planned speed.
SETTLE_S = 10.0
MISSIONS_DIR = Path(__file__).resolve().parents[1] / "missions"
SHIPPED = ("survey", "square", "hairpin", "loiter", "line")
STRAIGHT_TOL_M = 0.01
"""The reference is on a straight leg where it is within this distance of it (m)."""


@dataclass(frozen=True)
class MissionCase:
    """Settings of one offline mission run.

    ``duration_s`` None: planned mission time plus one lap of the final loiter.
    ``initial_yaw_deg`` overrides the start heading of the file; ``guidance`` is an
    optional YAML file of :class:`GuidanceLimits` fields. ``on_law_failure``: "fallback"
    (the vehicle's behaviour, default) or "stop" (see :mod:`autopilot.control.supervisor`).
    ``plant``, ``current``, ``sensors``, ``current_compensation``, ``plant_scale``: the
    simulated vehicle, its environment, the current compensation and the factors on the
    truth's coefficients, as in :class:`experiments.case.Case`; ``navigation``,
    ``nav_params``: what the laws see, likewise.
    """

    mission: str
    scheme: str = "tsmc"
    vehicle: str = "remus100-paper"
    rate_hz: float = 200.0
    substeps: int = 4
    duration_s: float | None = None
    disturbance: str = "none"
    gains: str | None = None
    initial_yaw_deg: float | None = None
    guidance: str | None = None
    on_law_failure: str = "fallback"
    plant: str | None = None
    current: CurrentParams | None = None
    sensors: SensorParams | None = None
    current_compensation: bool | None = None
    plant_scale: PlantScale = ()
    navigation: str = "direct"
    nav_params: NavParams | None = None

    def __post_init__(self) -> None:
        check_compensation(self.current_compensation)
        check_navigation(self.navigation)
        for name, allowed in (("scheme", SCHEMES), ("disturbance", DISTURBANCES),
                              ("on_law_failure", POLICIES)):
            if getattr(self, name) not in allowed:
                raise ParameterError(
                    f"{name}: expected one of {list(allowed)}, got {getattr(self, name)!r}")
        if not (isinstance(self.rate_hz, (int, float)) and math.isfinite(self.rate_hz)
                and self.rate_hz > 0):
            raise ParameterError(f"rate_hz: expected a finite value > 0, got {self.rate_hz!r}")
        if self.duration_s is not None and not (math.isfinite(self.duration_s)
                                                and self.duration_s > 0):
            raise ParameterError(f"duration_s: expected a finite value > 0, got "
                                 f"{self.duration_s!r}")
        if not isinstance(self.substeps, int) or self.substeps < 1:
            raise ParameterError(f"substeps: expected an integer >= 1, got {self.substeps!r}")


@dataclass(frozen=True)
class _SummaryView:
    """What :func:`experiments.case.summarize` reads of a case."""

    scheme: str
    reference: str
    disturbance: str
    rate_hz: float
    duration_s: float
    yaw0_deg: float


@dataclass(frozen=True)
class MissionRun:
    """Everything one mission run produced."""

    case: MissionCase
    mission: Mission
    vehicle: VehicleParams
    limits: GuidanceLimits
    reference: MissionReference
    result: RunResult
    summary: dict[str, Any]
    planning_time_s: float


def start_state(mission: Mission, initial_yaw_deg: float | None = None) -> StartState:
    """The file's start pose (default: at rest at the origin heading north)."""
    s = mission.start
    north, east, yaw, speed = (s.north_m, s.east_m, s.yaw_rad, s.speed_m_s) if s else \
        (0.0, 0.0, 0.0, 0.0)
    if initial_yaw_deg is not None:
        yaw = math.radians(initial_yaw_deg)
    return StartState(north, east, yaw, speed)


def resolve_mission_path(name_or_path: str) -> Path:
    """A mission file path, or the name of a shipped mission (``square`` ...)."""
    p = Path(name_or_path)
    if p.is_file():
        return p
    shipped = MISSIONS_DIR / f"{name_or_path}.yaml"
    if shipped.is_file():
        return shipped
    raise ParameterError(f"{name_or_path}: no such mission file; shipped missions: "
                         f"{list(SHIPPED)} in {MISSIONS_DIR}")


def waypoint_circles(mission: Mission) -> list[tuple[float, float, float]]:
    """(north, east, acceptance radius) of every waypoint, for the path plot."""
    return [(w.north_m, w.east_m, w.acceptance_radius_m) for _, w in mission.waypoints]


def mission_metrics(mission: Mission, ref: MissionReference, r: RunResult,
                    loiter_acceptance_m: float = 2.0) -> dict[str, Any]:
    """Mission metrics of a run.

    - ``items``: per navigation item, the planned arrival, the flown arrival (progress
      tracker on the flown positions at every control step), the closest approach (m;
      to the circle for a loiter) and whether it was reached within its radius;
    - ``tracking_*``: distance to the reference (RMS, max; all, and from t0 + 10 s);
    - ``cross_track_*``: distance to the straight leg towards the waypoint the reference
      is flying to (previous waypoint, loiter exit or start -> waypoint), over the legs'
      planned windows (not during loiters);
    - ``cross_track_straight_*``: the same where the reference itself is on the straight
      leg (within :data:`STRAIGHT_TOL_M`), i.e. without the turns the planner rounds through
      the waypoints;
    - ``mission_time_s`` (planned, start to final loiter) and ``mission_time_flown_s``
      (the flown arrival at, or completion of, the last navigation item).
    """
    t, x, y = r["t_s"], r["x_m"], r["y_m"]
    pe = metrics.position_error(x, y, r["xd_m"], r["yd_m"])
    late = t >= ref.t0 + SETTLE_S
    progress = MissionProgress(mission, loiter_acceptance_m=loiter_acceptance_m)
    for tk, xk, yk in zip(t.tolist(), x.tolist(), y.tolist(), strict=True):
        progress.update(tk, xk, yk)
    reached = progress.reached_times
    completed = progress.completed_times
    items = []
    for seq, item in enumerate(mission.items):
        if not isinstance(item, Waypoint | Loiter):
            continue
        d = np.hypot(x - item.north_m, y - item.east_m)
        if isinstance(item, Loiter):
            d = np.abs(d - item.radius_m)
            radius = loiter_acceptance_m
        else:
            radius = item.acceptance_radius_m
        plan = ref.items[seq]
        items.append({
            "seq": seq, "kind": item.kind, "north_m": item.north_m, "east_m": item.east_m,
            "acceptance_radius_m": radius,
            "loiter_radius_m": item.radius_m if isinstance(item, Loiter) else None,
            "planned_arrival_s": plan.arrival_s, "arrival_s": reached.get(seq),
            "completed_s": completed.get(seq),
            "closest_m": float(d.min()) if d.size else None,
            "reached": seq in reached})
    xt = np.full(len(t), np.nan)
    ref_xt = np.full(len(t), np.nan)
    for leg in ref.legs:
        m = (t >= leg.t_start_s) & (t < leg.t_end_s)
        if np.any(m):
            xt[m] = leg.cross_track(x[m], y[m])
            ref_xt[m] = leg.cross_track(r["xd_m"][m], r["yd_m"][m])
    straight = xt[np.isfinite(xt) & (ref_xt <= STRAIGHT_TOL_M)]
    xt = xt[np.isfinite(xt)]
    nav = [it for it in items if it["reached"]]
    last = items[-1] if items else None
    flown = None
    if last is not None and last["reached"]:
        flown = (last["completed_s"] if last["completed_s"] is not None
                 else last["arrival_s"]) - ref.t0
    return {
        "items": items,
        "all_reached": bool(items) and len(nav) == len(items),
        "tracking_rms_m": _num(metrics.rms(pe)),
        "tracking_max_m": _num(metrics.max_abs(pe)),
        "tracking_rms_after_10s_m": _num(metrics.rms(pe[late])),
        "tracking_max_after_10s_m": _num(metrics.max_abs(pe[late])),
        "cross_track_rms_m": _num(metrics.rms(xt)),
        "cross_track_max_m": _num(metrics.max_abs(xt)),
        "cross_track_straight_rms_m": _num(metrics.rms(straight)),
        "cross_track_straight_max_m": _num(metrics.max_abs(straight)),
        "mission_time_s": ref.mission_time_s,
        "mission_time_flown_s": flown,
        "final_loiter_start_s": ref.final_loiter_start_s,
    }


def _num(x: float | None) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)


def run_mission(case: MissionCase, progress: Callable[[float], None] | None = None
                ) -> MissionRun:
    """Plan and fly ``case``. Raises ParameterError (MissionError, GuidanceError)."""
    vehicle = load_vehicle(case.vehicle)
    path = resolve_mission_path(case.mission)
    mission = load_mission(path, vehicle)
    limits = load_limits(vehicle, case.guidance)
    start = start_state(mission, case.initial_yaw_deg)
    t_plan = time.perf_counter()
    ref = plan_mission(mission, start, limits)
    planning_time = time.perf_counter() - t_plan
    gains = resolve_gains(vehicle, case.gains)
    cfg = with_compensation(load_gains(case.scheme, gains), case.current_compensation)
    controller = Controller(cfg, vehicle, ref, case.rate_hz)
    plant = make_plant(case.plant or case.vehicle, case.current, case.disturbance,
                       case.plant_scale)
    x0 = (start.north_m, start.east_m, start.yaw_rad, start.speed_m_s, 0.0, 0.0)
    duration = case.duration_s if case.duration_s is not None else ref.suggested_duration_s
    result = simulate(plant, controller, x0, duration, case.substeps, progress,
                      SupervisorSettings(case.on_law_failure), case.sensors,
                      case.navigation, case.nav_params)
    view = _SummaryView(case.scheme, f"mission:{mission.name or path.stem}", case.disturbance,
                        case.rate_hz, duration, math.degrees(start.yaw_rad))
    summary = summarize(view, result, vehicle)  # type: ignore[arg-type]
    summary.update({"mission": mission.name or path.stem, "mission_file": str(path),
                    "plan_iterations": ref.iterations})
    if gains is not None:
        summary["gains"] = str(gains)
    summary.update(environment_summary(plant.name, vehicle, case.current, case.sensors,
                                       result, cfg.kinematics, case.plant_scale))
    summary.update(mission_metrics(mission, ref, result))
    summary.update(navigation_summary(result.columns, result.extra, result.navigation,
                                      case.nav_params))
    summary["mission_ok"] = bool(summary["ok"] and summary["all_reached"])
    return MissionRun(case, mission, vehicle, limits, ref, result, summary, planning_time)


def write_outputs(run: MissionRun, csv: Path | None, plots: Path | None) -> None:
    """CSV (the runner's columns; xd, yd are the mission reference) and the five figures
    (the path with waypoints, acceptance circles and reference)."""
    if csv is not None:
        csv.parent.mkdir(parents=True, exist_ok=True)
        write_csv(run.result, csv)
    if plots is not None:
        from experiments.plots import standard_figures
        name = run.summary["mission"]
        standard_figures([(run.case.scheme.upper(), {**run.result.columns, **run.result.extra})],
                         plots, f"mission_{name}_{run.case.scheme}",
                         f"mission {name}/{run.case.scheme}", run.vehicle.tau_u_max_N,
                         run.vehicle.tau_r_max_Nm, waypoints=waypoint_circles(run.mission))


def print_summary(s: dict[str, Any]) -> None:
    print(f"{s['scheme']} on mission {s['mission']} ({s['vehicle']}, gains "
          f"{s.get('gains', 'paper (section 5)')}, {s['rate_hz']:g} Hz, "
          f"{s['duration_s']:.1f} s): {s['message']}")
    for it in s["items"]:
        arr = "-" if it["arrival_s"] is None else f"{it['arrival_s']:.2f}"
        plan = "-" if it["planned_arrival_s"] is None else f"{it['planned_arrival_s']:.2f}"
        print(f"  item {it['seq']:3d} {it['kind']:8s} planned {plan:>8s} s  reached {arr:>8s} s"
              f"  closest {it['closest_m']:.3f} m (radius {it['acceptance_radius_m']:g})")
    for k in ("all_reached", "tracking_rms_after_10s_m", "tracking_max_after_10s_m",
              "tracking_max_m", "cross_track_rms_m", "cross_track_max_m", "mission_time_s",
              "mission_time_flown_s"):
        v = s.get(k)
        print(f"  {k:26s} {'-' if v is None else (v if isinstance(v, bool) else format(v, '.4g'))}")


def run_from_args(args: argparse.Namespace) -> dict[str, Any]:
    """The ``--mission`` branch of ``auv-experiment``: fly the mission the parsed options
    describe, write ``--csv`` / ``--plots`` if given, and return the summary that ``--json``
    prints (:func:`run_mission`). Raises ParameterError (bad input)."""
    if args.reproduce is not None:
        raise ParameterError("--mission and --reproduce exclude each other")
    case = MissionCase(mission=str(args.mission), scheme=args.scheme, vehicle=args.vehicle,
                       rate_hz=args.rate_hz, substeps=args.substeps,
                       duration_s=args.duration, disturbance=args.disturbance,
                       gains=args.gains, initial_yaw_deg=args.initial_yaw_deg,
                       on_law_failure=args.on_law_failure or "fallback",
                       plant=args.plant, current=current_from_args(args),
                       sensors=sensors_from_args(args),
                       current_compensation=(None if args.current_compensation is None
                                             else args.current_compensation == "on"),
                       plant_scale=plant_scale_from_args(args),
                       navigation=args.navigation, nav_params=nav_params_from_args(args))
    run = run_mission(case)
    write_outputs(run, args.csv, args.plots)
    return run.summary


def table(vehicles=("remus100-paper", "remus100-prestero"), missions=SHIPPED,
          schemes=TERMINAL_SCHEMES) -> str:
    """The mission x scheme table (markdown) for each vehicle."""
    lines = []
    for vehicle in vehicles:
        lines += [f"\n{vehicle}:\n",
                  "| mission | scheme | reached | law | tracking RMS / max after 10 s (m) | "
                  "cross-track RMS / max (m) | mission time planned / flown (s) |",
                  "|---|---|---|---|---|---|---|"]
        for name in missions:
            for scheme in schemes:
                run = run_mission(MissionCase(name, scheme=scheme, vehicle=vehicle))
                s = run.summary
                n_ok = sum(1 for it in s["items"] if it["reached"])
                flown = s["mission_time_flown_s"]
                lines.append(
                    f"| {name} | {scheme} | {n_ok}/{len(s['items'])} | "
                    f"{'ok' if s['ok'] else s['message']} | "
                    f"{s['tracking_rms_after_10s_m']:.2g} / {s['tracking_max_after_10s_m']:.2g} | "
                    f"{s['cross_track_rms_m']:.2f} / {s['cross_track_max_m']:.2f} | "
                    f"{s['mission_time_s']:.1f} / "
                    f"{'-' if flown is None else format(flown, '.1f')} |")
    return "\n".join(lines)


def _cell(v: float | None, spec: str) -> str:
    return "-" if v is None else format(v, spec)


ACTUATOR_TABLE_HEADER = (
    "| mission | scheme | reached | law (fallback s) | tracking RMS / max after 10 s (m) | "
    "cross-track straight RMS / max (m) | cross-track all legs RMS (m) | "
    "saturated surge / yaw (%) | rudder TV/s, RMS rate (deg/s) | mission time planned / "
    "flown (s) |\n|---|---|---|---|---|---|---|---|---|---|")


def actuator_row(name: str, scheme: str, s: dict[str, Any]) -> str:
    """One row of :func:`actuator_table` from a mission summary."""
    n_ok = sum(1 for it in s["items"] if it["reached"])
    law = "ok" if s["ok"] else f"{s['law_failure']} ({s['fallback_time_s']:.1f})"
    return (f"| {name} | {scheme} | {n_ok}/{len(s['items'])} | {law} | "
            f"{_cell(s['tracking_rms_after_10s_m'], '.2f')} / "
            f"{_cell(s['tracking_max_after_10s_m'], '.2f')} | "
            f"{_cell(s['cross_track_straight_rms_m'], '.3f')} / "
            f"{_cell(s['cross_track_straight_max_m'], '.2f')} | "
            f"{_cell(s['cross_track_rms_m'], '.2f')} | "
            f"{100 * s['saturation_share_tau_u']:.1f} / {100 * s['saturation_share_tau_r']:.1f} | "
            f"{_cell(s.get('rudder_activity_deg_s'), '.2f')}, "
            f"{_cell(s.get('rudder_rate_rms_deg_s'), '.2f')} | "
            f"{s['mission_time_s']:.1f} / {_cell(s['mission_time_flown_s'], '.1f')} |")


def actuator_table(vehicle: str, plant: str | None = None, gains: str | None = None,
                   current: CurrentParams | None = None, missions=SHIPPED,
                   schemes=TERMINAL_SCHEMES, guidance: str | None = None,
                   progress: Callable[[str], None] | None = None) -> str:
    """Markdown tables of ``missions`` x ``schemes`` on a truth model, one per condition:
    still water; with ``current``, that current with the current compensation off and on
    (the gains file's ``ki``, ``kv``). Columns: items reached, the law's failures, tracking,
    straight-leg and all-leg cross-track, share of control steps saturated per channel, rudder
    activity, mission time (definitions: :func:`mission_metrics`,
    :func:`experiments.case.environment_summary`). A mission the guidance refuses for the
    vehicle (e.g. a loiter tighter than its smallest turn) is a row saying why."""
    conditions: list[tuple[str, CurrentParams | None, bool | None]] = [
        ("still water", None, None)]
    if current is not None:
        where = (f"current {current.speed_m_s:g} m/s towards {current.direction_deg:g} deg")
        conditions.append((f"{where}, compensation off", current, False))
        conditions.append((f"{where}, compensation on", current, True))
    lines = []
    for title, cur, on in conditions:
        lines += [f"\n{vehicle} (plant {plant or vehicle}), {title}:\n", ACTUATOR_TABLE_HEADER]
        for name in missions:
            for scheme in schemes:
                if progress is not None:
                    progress(f"{title}: {name} {scheme}")
                try:
                    run = run_mission(MissionCase(name, scheme=scheme, vehicle=vehicle,
                                                  plant=plant, gains=gains, current=cur,
                                                  current_compensation=on, guidance=guidance))
                except GuidanceError as exc:      # refused before flying: say why
                    lines.append(f"| {name} | {scheme} | refused before flying: {exc} |"
                                 + " |" * 7)
                    continue
                lines.append(actuator_row(name, scheme, run.summary))
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m experiments.mission_run",
                                 description="The shipped missions x TSMC/FTSMC/NTSMC table.")
    ap.add_argument("--table", action="store_true", help="fly every shipped mission")
    ap.add_argument("--vehicle", action="append", default=None,
                    help="vehicle(s) (default: remus100-paper and remus100-prestero)")
    ap.add_argument("--plant", default=None, metavar="VEHICLE",
                    help="simulated vehicle (default: the --vehicle's name, truth first)")
    ap.add_argument("--gains", default=None, metavar="YAML", help="gains file")
    ap.add_argument("--guidance", default=None, metavar="YAML", help="guidance limits file")
    ap.add_argument("--current", type=float, nargs=2, default=None,
                    metavar=("SPEED_M_S", "DIRECTION_DEG"),
                    help="add the tables in this current, compensation off and on")
    ap.add_argument("--missions", default=",".join(SHIPPED), metavar="A,B",
                    help="comma-separated shipped missions (default: all)")
    ap.add_argument("--schemes", default=",".join(TERMINAL_SCHEMES), metavar="A,B",
                    help="comma-separated schemes (default: tsmc,ftsmc,ntsmc)")
    args = ap.parse_args(argv)
    if not args.table:
        ap.print_help()
        return 0
    t = time.perf_counter()
    vehicles = tuple(args.vehicle) if args.vehicle else ("remus100-paper", "remus100-prestero")
    try:
        realistic = (args.plant is not None or args.current is not None
                     or args.gains is not None or args.guidance is not None
                     or any(load_vehicle(v).actuators is not None for v in vehicles))
        missions = tuple(m for m in args.missions.split(",") if m)
        schemes = tuple(x for x in args.schemes.split(",") if x)
        if not realistic:
            print(table(vehicles, missions, schemes))
        else:
            current = None
            if args.current is not None:
                current = CurrentParams(speed_m_s=args.current[0],
                                        direction_deg=args.current[1])
            for v in vehicles:
                print(actuator_table(v, args.plant, args.gains, current, missions, schemes,
                                     args.guidance,
                                     lambda text: print(f"  {text}", file=sys.stderr)))
    except ParameterError as exc:
        print(f"mission_run: error: {exc}", file=sys.stderr)
        return 2
    print(f"\n({time.perf_counter() - t:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
