"""One identification: fly the manoeuvres on a plant, fit the nominal, derive its limits.

The steps (:func:`identify`):

1. the plant (:func:`sim.plants.make_plant`: a truth model or a force vehicle, name or YAML
   path) and what it is (:func:`experiments.identify.manoeuvres.probe`);
2. the speed steps; from them the speed range and the fit speed:
   ``speed_min`` = the steady speed of the lowest step (10 % of the shaft range: below it the
   records hold no data), ``speed_max`` = the steady speed at 85 % of the shaft limit (above
   any planned speed the propeller keeps ``1/0.85^2 - 1 = 38 %`` of thrust over the drag for
   the laws' corrections; a force plant with a surge-force limit: at 72 % of it, the same
   margin; without one: the plant file's range); the fit speed (``--speed``) defaults to
   the guidance's cruise, 1.5 m/s clipped into ``[speed_min, speed_max - 0.05]`` (the
   planner keeps 0.05 m/s from the ends);
3. the turning circles (rudder at its limit, 2/3 and 1/3 of it at the fit speed; at its
   limit at half the fit speed and at ``speed_max``) and the zig-zags (10/10 and 20/20, the
   rudder clipped to its limit); a manoeuvre the plant cannot fly is refused first;
4. the fit (:mod:`experiments.identify.fit`): sway and yaw on the full-rudder turning
   circle at the fit speed, surge on it and the speed steps within 0.6 .. 1.4 times the fit
   speed; everything else validates;
5. the smallest turn radius: the truth's steady radius at 2/3 of the rudder at the fit speed,
   divided by 0.85: the planner's minimum-jerk spline rounds its pinned arcs down to about
   0.85 of the floor (``autopilot/model/vehicles/remus100-prestero-2001.yaml``), so the
   reference's tightest turn still leaves a third of the rudder to the laws;
6. the fitted model flies the same manoeuvres (its IMO figures) and replays every record
   (its errors).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

from autopilot.model.actuators import ActuatorParams
from autopilot.model.vehicle import VehicleParams, vehicle_names
from autopilot.validation import ParameterError, shipped_path
from experiments.identify import fit as F
from experiments.identify import manoeuvres as M
from experiments.identify.nominal import (
    NominalPlant,
    Replay,
    build_vehicle,
    replay,
    steady_turn_radius_m,
)
from sim.force_plant import ForcePlant
from sim.plant import Plant
from sim.plants import make_plant
from sim.truth import truth_names

SPEED_MAX_SHAFT = 0.85
SPEED_MAX_FORCE = SPEED_MAX_SHAFT ** 2
CRUISE_M_S = 1.5
PLAN_MARGIN_M_S = 0.05
SURGE_BAND = (0.6, 1.4)
TURN_RESERVE = 2.0 / 3.0
SPLINE_ROUNDING = 0.85


@dataclass(frozen=True)
class Settings:
    """What to identify: the plant (name or YAML path), the fit speed (None: the cruise of
    step 2), the zig-zags (rudder deg, heading deg; None: 10/10 and 20/20), extra turning
    circles (rudder deg, speed m/s), the written vehicle's name and gains file."""

    plant: str
    speed_m_s: float | None = None
    zigzags: tuple[tuple[float, float], ...] | None = None
    turns: tuple[tuple[float, float], ...] = ()
    name: str | None = None
    gains: str | None = None


@dataclass
class Identification:
    """Everything one identification produced (records, fits, the vehicle, the replays and
    the IMO figures of truth and model, in the records' order)."""

    settings: Settings
    info: M.PlantInfo
    speed_map: M.SpeedMap
    step_scale: float
    speeds: tuple[float, float, float]
    sweep: M.Record
    records: list[M.Record]
    in_surge_fit: list[bool]
    in_sway_yaw_fit: list[bool]
    surge: F.ChannelFit
    sway_yaw: F.ChannelFit
    vehicle: VehicleParams
    replays: list[Replay]
    truth_figures: list[dict]
    model_figures: list[dict]
    model_records: list[M.Record | None]
    model_speed_map: M.SpeedMap
    assumed: dict[str, str]
    turn_radius: dict[str, float]
    timing_s: dict[str, float] = field(default_factory=dict)

    @property
    def products(self) -> dict[str, float]:
        out = dict(zip(self.surge.names, map(float, self.surge.theta), strict=True))
        out.update(zip(self.sway_yaw.names, map(float, self.sway_yaw.theta), strict=True))
        return out


def plant_file(name: str) -> Path | None:
    """The plant's YAML file (a path as given, else the shipped truth or force vehicle)."""
    if Path(name).is_file():
        return Path(name)
    if name in truth_names():
        return shipped_path(name, "sim", "vehicles", "truth vehicle")
    if name in vehicle_names():
        return shipped_path(name, "autopilot.model", "vehicles", "vehicle")
    return None


def speed_range(info: M.PlantInfo, smap: M.SpeedMap) -> tuple[float, float]:
    """(speed_min, speed_max) of step 2 (module text), m/s, to 3 decimals inwards."""
    if info.force and not info.force_limited:
        assert info.declared_speeds is not None
        return info.declared_speeds
    lo = smap.speeds[0]
    hi = smap.speed_at(SPEED_MAX_FORCE if info.force else SPEED_MAX_SHAFT)
    return math.ceil(lo * 1000) / 1000, math.floor(hi * 1000) / 1000


def _fit_speed(settings: Settings, info: M.PlantInfo, lo: float, hi: float) -> float:
    if settings.speed_m_s is None:
        return min(max(CRUISE_M_S, lo), hi - PLAN_MARGIN_M_S)
    u0 = settings.speed_m_s
    if not (math.isfinite(u0) and lo <= u0 <= hi):
        raise ParameterError(f"--speed {u0:g} m/s: outside the plant {info.name}'s speed "
                             f"range {lo:g} .. {hi:g} m/s (lowest speed step .. 85 % of the "
                             "shaft limit)")
    return u0


def manoeuvre_plan(settings: Settings, info: M.PlantInfo, smap: M.SpeedMap,
                   speeds: tuple[float, float, float]) -> list[tuple[str, tuple]]:
    """The turning circles and zig-zags to fly: ("turn", (rudder_deg, speed)) and
    ("zigzag", (rudder_deg, heading_deg, speed)); each checked with
    :func:`experiments.identify.manoeuvres.check_flyable`."""
    lo, u0, hi = speeds
    lim = info.rudder_limit_deg
    plan: list[tuple[str, tuple]] = [("turn", (lim * f, u0)) for f in (1.0, TURN_RESERVE,
                                                                       1.0 / 3.0)]
    for u in (0.5 * u0, hi):
        if u >= lo and abs(u - u0) > 0.05 * u0:
            plan.append(("turn", (lim, u)))
    plan += [("turn", t) for t in settings.turns]
    zz = settings.zigzags if settings.zigzags is not None else \
        ((min(10.0, lim), 10.0), (min(20.0, lim), 20.0))
    plan += [("zigzag", (a, b, u0)) for a, b in zz]
    for kind, spec in plan:
        what = (f"turn {spec[0]:g} deg @ {spec[1]:g} m/s" if kind == "turn"
                else f"zigzag {spec[0]:g}/{spec[1]:g} @ {spec[2]:g} m/s")
        M.check_flyable(info, smap, what, spec[0], spec[-1])
        if kind == "zigzag" and not 0.0 < spec[1] <= 90.0:
            raise ParameterError(f"{what}: heading change {spec[1]:g} deg outside 0 .. 90 deg")
    return plan


def _fly_plan(plant: Plant, info: M.PlantInfo, smap: M.SpeedMap, scale: float,
              plan: list[tuple[str, tuple]]) -> list[M.Record]:
    out = []
    for kind, spec in plan:
        if kind == "turn":
            out.append(M.turn(plant, info, smap, scale, spec[0], spec[1]))
        else:
            out.append(M.zigzag(plant, info, smap, scale, spec[0], spec[1], spec[2]))
    return out


def identify(settings: Settings) -> Identification:
    """Run steps 1-6 of the module text.

    Raises
    ------
    ParameterError
        Unknown plant, a speed outside the plant's range, a manoeuvre it cannot fly (each
        named in the message).
    """
    timing: dict[str, float] = {}
    t0 = time.perf_counter()
    path = plant_file(settings.plant)
    plant = make_plant(settings.plant)
    info = M.probe(plant, path)
    sweep, smap, scale = M.speed_steps(plant, info)
    lo, hi = speed_range(info, smap)
    u0 = _fit_speed(settings, info, lo, hi)
    speeds = (lo, u0, hi)
    plan = manoeuvre_plan(settings, info, smap, speeds)
    records = M.step_segments(sweep, scale, info.force) + _fly_plan(plant, info, smap, scale,
                                                                     plan)
    timing["fly_s"] = time.perf_counter() - t0

    lim = info.rudder_limit_deg
    full = [r.kind == "turn" and abs(r.spec["rudder_deg"] - lim) < 1e-9
            and abs(r.spec["speed_m_s"] - u0) < 1e-9 for r in records]
    band = [r.kind == "speed-step" and all(
        SURGE_BAND[0] * u0 <= smap.speed_at(r.spec[k]) <= SURGE_BAND[1] * u0
        for k in ("from", "to")) for r in records]
    in_surge = [a or b for a, b in zip(full, band, strict=True)]
    t1 = time.perf_counter()
    surge = F.fit_channel(records, [1.0 if f else 0.0 for f in in_surge], info.force,
                          "surge", info.mass)
    sway_yaw = F.fit_channel(records, [1.0 if f else 0.0 for f in full], info.force,
                             "sway-yaw", info.mass)
    timing["fit_s"] = time.perf_counter() - t1
    products = dict(zip(surge.names, surge.theta, strict=True))
    products.update(zip(sway_yaw.names, sway_yaw.theta, strict=True))

    actuators = None
    if not info.force:
        assert info.shaft_max_rpm is not None
        turns = [r for r in records if r.kind in ("turn", "zigzag")]
        steps = [sweep]
        m1, m3 = 1.0 / info.mass.surge_kg, 1.0 / info.mass.yaw_kg_m2
        actuators = ActuatorParams(
            rudder_max_deg=round(lim, 4), rudder_N_delta_kg_rad=products["M3 Nd"] / m3,
            shaft_speed_max_rpm=round(info.shaft_max_rpm, 3),
            thrust_Kn_N_s2=products["M1 Kn"] / m1, thrust_Ku_N_s2_m=products["M1 Ku"] / m1,
            reverse_allowed=info.reverse,
            rudder_time_constant_s=F.first_order_lag(turns, math.radians(lim), "rudder"),
            shaft_time_constant_s=F.first_order_lag(steps, info.shaft_max_rpm / 60.0,
                                                    "shaft"))
    reserve = next(r for r in records if r.kind == "turn"
                   and abs(r.spec["rudder_deg"] - TURN_RESERVE * lim) < 1e-9
                   and abs(r.spec["speed_m_s"] - u0) < 1e-9)
    r_reserve = M.turn_figures(reserve)["steady_radius_m"]
    if r_reserve is None:
        raise ParameterError(f"{reserve.name}: the plant {info.name} did not settle in a turn")
    r_min = math.ceil(r_reserve / SPLINE_ROUNDING * 10.0) / 10.0
    name = settings.name or f"{info.name}-identified"
    vehicle = build_vehicle(
        name, {k: float(v) for k, v in products.items()}, info.mass, info.force, actuators,
        speeds, r_min, description=f"nominal of {info.name} identified by auv-identify "
        f"about {u0:g} m/s", source=f"auv-identify {settings.plant}", gains=settings.gains)
    assumed = _assumed(info)

    t2 = time.perf_counter()
    replays = [replay(vehicle, r) for r in records]
    model_plant: Plant = NominalPlant(vehicle) if not info.force else ForcePlant(vehicle)
    m_sweep, m_map, m_scale = M.speed_steps(model_plant, info)
    m_recs: list[M.Record | None] = [None] * (len(records) - len(plan))
    m_recs += _fly_plan(model_plant, info, m_map, m_scale, plan)
    timing["validate_s"] = time.perf_counter() - t2
    timing["total_s"] = time.perf_counter() - t0
    full_moment = _full_moment(info, vehicle, u0)
    return Identification(
        settings, info, smap, scale, speeds, sweep, records, in_surge, full, surge, sway_yaw,
        vehicle, replays, [M.figures(r) for r in records],
        [M.figures(r) if r is not None else {} for r in m_recs], m_recs, m_map, assumed,
        {"reserve_rudder_deg": TURN_RESERVE * lim, "reserve_radius_m": r_reserve,
         "turn_radius_min_m": r_min,
         "model_full_rudder_m": steady_turn_radius_m(vehicle, u0, full_moment)},
        timing)


def _full_moment(info: M.PlantInfo, p: VehicleParams, u0: float) -> float:
    if p.actuators is None:
        assert info.full_moment_Nm is not None
        return info.full_moment_Nm
    return p.actuators.rudder_moment_Nm(p.actuators.rudder_max_rad, u0) * (
        1.0 if p.actuators.rudder_N_delta_kg_rad > 0 else -1.0)


def _assumed(info: M.PlantInfo) -> dict[str, str]:
    g = info.mass
    out = {"M2": (f"1/{g.sway_kg:.6g} kg: the plant file's sway inertia (m - Y_vdot). The "
                  "sway equation has no input, so the records fix only M2 Yv and M2 a13; "
                  "the laws use only those products, so M2's value changes no command."),
           "m_kg, Iz_kg_m2": "the plant file's (weighed, not identified); with a12, a13, a23 "
                             "given, only the inertias 1/M1, 1/M2, 1/M3 enter the laws."}
    if not info.force:
        out["M1, M3"] = (f"1/{g.surge_kg:.6g} kg and 1/{g.yaw_kg_m2:.6g} kg m^2: the plant "
                         "file's surge and yaw inertias. With a propeller and a rudder as "
                         "inputs the records fix M1 times each surge term and M3 times each "
                         "yaw term (thrust map and rudder moment included), not the inertias "
                         "themselves; the gauge changes no command.")
        out["thrust map"] = ("thrust_deduction 0, wake_fraction 0: the records fix (1 - t) Kn "
                             "and (1 - t)(1 - w) Ku only, written as Kn and Ku.")
    return out


__all__ = ["Identification", "Settings", "identify", "manoeuvre_plan", "plant_file",
           "speed_range"]
