"""The standard manoeuvres (IMO MSC.137(76)) flown open-loop on any plant, and their figures.

Each manoeuvre starts from a straight approach at steady speed (shaft held) and is flown
with the plant's own wire commands (:class:`sim.plant.Plant`), sampled every
:data:`DT_S` (commands held over a sample, RK4 with :data:`SUBSTEPS` steps per sample):

- **speed steps**: the shaft command stepped through :data:`STEP_LEVELS` of its range (up,
  then down), each held until the speed is steady: the thrust/drag map, the top speed;
- **turning circle**: rudder to an angle, held until the heading has changed 540 deg:
  advance (along the approach course at 90 deg of heading change), transfer (across it at
  90 deg), tactical diameter (across it at 180 deg) and the steady radius ``U / |r|`` (over
  the last 180 deg);
- **zig-zag a/b**: rudder to +a; when the heading has changed +b from the approach, rudder
  to -a; at -b, rudder to +a; five reversals; first and second overshoot angles (how far
  the heading swings past +-b after the first and second reversal).

A force plant (eqs. (1)-(2), commands tau_u and tau_r) has no rudder or shaft: its speed
steps are surge-force steps over its force range and a rudder angle ``a`` stands for the
yaw moment ``(a / FORCE_RUDDER_DEG) M_full`` (``M_full``: the plant's ``tau_r_max_Nm``, or
:data:`FORCE_FULL_MOMENT_NM` without a limit; a 20/20 zig-zag is the full moment).

What a plant is (:class:`PlantInfo`) comes from the plant file only where flight data cannot
give it: the mass properties (the identification's gauge, see :mod:`experiments.identify.
fit`) and, for a force plant, its force limits and speed range. The rudder limit, the shaft
limit and whether the shaft reverses are measured (:func:`probe`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from autopilot.validation import ParameterError
from sim.force_plant import ForcePlant
from sim.plant import Plant
from sim.truth import ActuatorPlant

DT_S = 0.1
SUBSTEPS = 4
APPROACH_S = 10.0
TURN_HEADING_DEG = 540.0
ZIGZAG_REVERSALS = 5
STEP_LEVELS = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 0.8, 0.6, 0.4, 0.2)
"""Shaft (or surge force) commands of the speed steps, as fractions of the range."""
STEP_MIN_S, STEP_MAX_S = 20.0, 400.0
STEADY_REL = 1e-3
"""A speed step is steady when the speed changed less than this share over 10 s."""
TURN_MAX_S = 1500.0
ZIGZAG_MAX_S = 900.0
FORCE_RUDDER_DEG = 20.0
FORCE_FULL_MOMENT_NM = 2.0
"""The full yaw moment of a force plant without a limit (N m): about what a REMUS 100
rudder gives at cruise (Prestero's 3.3 N m, Fossen's 1.6 N m at 1.5 m/s)."""


@dataclass(frozen=True)
class MassProperties:
    """Rigid-body mass and yaw inertia and the total (rigid plus added) inertias of the
    three degrees of freedom, from the plant file (kg, kg m^2)."""

    m_kg: float
    Iz_kg_m2: float
    surge_kg: float
    sway_kg: float
    yaw_kg_m2: float


@dataclass(frozen=True)
class PlantInfo:
    """What the manoeuvres and the fit need to know of a plant.

    ``rudder_limit_deg``: the rudder's angle limit (force plants: :data:`FORCE_RUDDER_DEG`,
    the angle that stands for ``full_moment_Nm``); ``shaft_max_rpm``: the shaft limit
    (None: force plant); ``force_max_N``: the surge force of the 100 % speed step (force
    plants); ``declared_speeds``: a force plant file's speed range (None for truth models).
    """

    name: str
    interface: str
    path: Path | None
    sha256: str
    mass: MassProperties
    rudder_limit_deg: float
    full_moment_Nm: float | None = None
    shaft_max_rpm: float | None = None
    reverse: bool = False
    force_max_N: float | None = None
    force_limited: bool = False
    declared_speeds: tuple[float, float] | None = None

    @property
    def force(self) -> bool:
        return self.interface == "force"


def _sha256(path: Path | None) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest() if path is not None else ""


def mass_properties(plant: Plant) -> MassProperties:
    """The plant file's mass properties (see :class:`MassProperties`).

    Raises
    ------
    ParameterError
        A plant of a kind the identification does not know.
    """
    if isinstance(plant, ForcePlant):
        p = plant.vehicle
        return MassProperties(p.m_kg, p.Iz_kg_m2, 1.0 / p.M1, 1.0 / p.M2, 1.0 / p.M3)
    if isinstance(plant, ActuatorPlant):
        t = plant.truth
        if t.prestero is not None:
            h = t.prestero
            return MassProperties(h.m_kg, h.Iz_kg_m2, h.m_kg - h.X_udot_kg,
                                  h.m_kg - h.Y_vdot_kg, h.Iz_kg_m2 - h.N_rdot_kg_m2)
        f = t.fossen
        assert f is not None          # TruthVehicle checks the model's section
        return MassProperties(f.m_kg, f.Iz_kg_m2, f.m_kg + f.A11_kg, f.m_kg + f.A22_kg,
                              f.Iz_kg_m2 + f.A66_kg_m2)
    raise ParameterError(f"plant {plant.name}: the identification knows force plants and "
                         "the truth models with rudder and shaft")


@dataclass(frozen=True)
class Record:
    """One flown manoeuvre, one row per sample of :data:`DT_S`.

    ``c0, c1``: the wire commands held over each sample (shaft and rudder fractions, or
    tau_u N and tau_r N m); ``in0, in1``: what acted (actuator plants: the actual shaft
    speed in rev/s and rudder angle in rad, positive to starboard; force plants: the
    forces); ``execute``: the sample at which the manoeuvre proper began (the rudder put
    over, the first speed step).
    """

    name: str
    kind: str
    spec: dict[str, Any]
    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    psi: np.ndarray
    u: np.ndarray
    v: np.ndarray
    r: np.ndarray
    c0: np.ndarray
    c1: np.ndarray
    in0: np.ndarray
    in1: np.ndarray
    execute: int = 0
    events: tuple[int, ...] = ()
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def n(self) -> int:
        return len(self.t)

    def segment(self, i0: int, i1: int, name: str, kind: str, spec: dict[str, Any]) -> Record:
        """Samples ``i0 .. i1`` (inclusive) as a record of their own, time from 0."""
        sl = slice(i0, i1 + 1)
        return Record(name, kind, spec, self.t[sl] - self.t[i0], self.x[sl], self.y[sl],
                      self.psi[sl], self.u[sl], self.v[sl], self.r[sl], self.c0[sl],
                      self.c1[sl], self.in0[sl], self.in1[sl], 0)


Pilot = Callable[[float, tuple[float, ...]], tuple[float, float] | None]
"""``pilot(t, x6) -> (c0, c1)`` for the next sample, or None: the manoeuvre is over."""


def _columns(plant: Plant) -> tuple[int, int] | None:
    cols = plant.actuator_columns
    if plant.interface == "force":
        return None
    if "shaft_rpm" not in cols or "rudder_deg" not in cols:
        raise ParameterError(f"plant {plant.name}: actuators {cols}; the identification needs "
                             "a rudder (rudder_deg) and a shaft (shaft_rpm)")
    return cols.index("shaft_rpm"), cols.index("rudder_deg")


def fly(plant: Plant, x6: tuple[float, ...], pilot: Pilot, t_max_s: float, name: str,
        kind: str, spec: dict[str, Any]) -> Record:
    """Fly ``pilot`` on ``plant`` from the start state at ``x6`` for at most ``t_max_s``."""
    cols = _columns(plant)
    x = plant.start_state(x6)
    rows: list[tuple[float, ...]] = []
    t = 0.0
    n_max = int(round(t_max_s / DT_S))
    for k in range(n_max + 1):
        t = k * DT_S
        if cols is None:
            a0 = a1 = math.nan
        else:
            act = plant.actuators(x)
            a0, a1 = act[cols[0]] / 60.0, math.radians(act[cols[1]])
        cmd = pilot(t, tuple(x[:6])) if k < n_max else None
        c0, c1 = (math.nan, math.nan) if cmd is None else cmd
        rows.append((t, *x[:6], c0, c1, a0, a1))
        if cmd is None:
            break
        x = plant.step(t, x, c0, c1, DT_S, SUBSTEPS)
        if not all(math.isfinite(c) for c in x):
            raise ParameterError(f"{name}: the plant {plant.name}'s state became non-finite "
                                 f"at t = {t:.1f} s")
    a = np.array(rows)
    # the last row has no command of its own: it holds the one before
    for j in (7, 8):
        a[-1, j] = a[-2, j] if len(a) > 1 else 0.0
    if cols is None:
        a[:, 9], a[:, 10] = a[:, 7], a[:, 8]
    return Record(name, kind, spec, a[:, 0], a[:, 1], a[:, 2], a[:, 3], a[:, 4], a[:, 5],
                  a[:, 6], a[:, 7], a[:, 8], a[:, 9], a[:, 10])


# -- what the plant is ------------------------------------------------------------------

def probe(plant: Plant, path: Path | None) -> PlantInfo:
    """The plant's :class:`PlantInfo`: mass properties and (force plants) limits from its
    file; for actuator plants the rudder and shaft limits and the reverse shaft measured by
    short open-loop runs from rest (full rudder and shaft 30 s; shaft -0.5 for 5 s)."""
    mass = mass_properties(plant)
    sha = _sha256(path)
    if isinstance(plant, ForcePlant):
        p = plant.vehicle
        full = p.tau_r_max_Nm if p.tau_r_max_Nm is not None else FORCE_FULL_MOMENT_NM
        return PlantInfo(plant.name, "force", path, sha, mass, FORCE_RUDDER_DEG, full,
                         force_max_N=p.tau_u_max_N, force_limited=p.tau_u_max_N is not None,
                         declared_speeds=(p.speed_min_m_s, p.speed_max_m_s))
    full = fly(plant, (0.0,) * 6, lambda t, x: (1.0, 1.0) if t < 30.0 else None, 31.0,
               "probe", "probe", {})
    back = fly(plant, (0.0,) * 6, lambda t, x: (-0.5, 0.0) if t < 5.0 else None, 6.0,
               "probe", "probe", {})
    rudder = math.degrees(float(np.max(np.abs(full.in1))))
    rpm = float(np.max(full.in0)) * 60.0
    if not rudder > 0 or not rpm > 0:
        raise ParameterError(f"plant {plant.name}: full commands moved no rudder or shaft")
    return PlantInfo(plant.name, plant.interface, path, sha, mass, rudder,
                     shaft_max_rpm=rpm, reverse=bool(np.min(back.in0) < -1e-6))


# -- the manoeuvres -----------------------------------------------------------------------

@dataclass(frozen=True)
class SpeedMap:
    """Steady straight speeds (m/s) at the speed steps' commands (fractions of the range)."""

    levels: tuple[float, ...]
    speeds: tuple[float, ...]

    def speed_at(self, level: float) -> float:
        return float(np.interp(level, (0.0, *self.levels), (0.0, *self.speeds)))

    def command_for(self, speed_m_s: float) -> float:
        """The command (fraction) that holds ``speed_m_s``, interpolated between steps."""
        return float(np.interp(speed_m_s, (0.0, *self.speeds), (0.0, *self.levels)))

    @property
    def top_speed_m_s(self) -> float:
        return max(self.speeds)


def _force_scale(plant: Plant, info: PlantInfo) -> float:
    """The surge force of the 100 % step: the limit, or (unlimited force plant) the force
    that holds the file's top speed, from one straight run at 1 N (eq. (2) is linear in
    straight flight)."""
    if info.force_max_N is not None:
        return info.force_max_N
    assert info.declared_speeds is not None
    rec = fly(plant, (0.0,) * 6, lambda t, x: (1.0, 0.0) if t < 300.0 else None, 301.0,
              "probe", "probe", {})
    return info.declared_speeds[1] / float(rec.u[-1])


def speed_steps(plant: Plant, info: PlantInfo) -> tuple[Record, SpeedMap, float]:
    """The speed steps from rest: the record, the map of steady speeds and the surge force
    of the 100 % step (force plants; 1 for actuator plants)."""
    scale = _force_scale(plant, info) if info.force else 1.0
    state = {"k": 0, "t0": 0.0, "hist": [], "switch": [0]}
    steady: list[float] = []

    def pilot(t: float, x: tuple[float, ...]) -> tuple[float, float] | None:
        hist = state["hist"]
        hist.append(x[3])
        held = t - state["t0"]
        lag = int(round(10.0 / DT_S))
        if held >= STEP_MIN_S and len(hist) > lag:
            old = hist[-1 - lag]
            done = abs(x[3] - old) <= STEADY_REL * max(abs(x[3]), 0.1) or held >= STEP_MAX_S
            if done:
                steady.append(x[3])
                state["k"] += 1
                state["t0"] = t
                state["hist"] = [x[3]]
                state["switch"].append(int(round(t / DT_S)))
                if state["k"] >= len(STEP_LEVELS):
                    return None
        return STEP_LEVELS[state["k"]] * scale, 0.0

    rec = fly(plant, (0.0,) * 6, pilot, len(STEP_LEVELS) * STEP_MAX_S + 1.0, "speed steps",
              "speed-steps", {"levels": list(STEP_LEVELS)})
    n_up = STEP_LEVELS.index(max(STEP_LEVELS)) + 1
    smap = SpeedMap(STEP_LEVELS[:n_up], tuple(steady[:n_up]))
    rec = dataclasses.replace(rec, events=tuple(state["switch"]))
    return rec, smap, scale


def step_segments(rec: Record, scale: float, force: bool) -> list[Record]:
    """Each speed step of the sweep as a record of its own (from the steady state before the
    step to the steady state after it)."""
    out = []
    ev = list(rec.events)
    prev = 0.0
    for j, (i0, i1) in enumerate(zip(ev[:-1], ev[1:], strict=True)):
        level = STEP_LEVELS[j]
        unit = f" ({level * scale:.3g} N)" if force else ""
        name = f"speed step {prev:g} -> {level:g}{unit}"
        out.append(rec.segment(i0, i1, name, "speed-step",
                               {"from": prev, "to": level, "command_scale": scale}))
        prev = level
    return out


def _approach(smap: SpeedMap, scale: float, speed: float) -> float:
    return smap.command_for(speed) * scale


def turn(plant: Plant, info: PlantInfo, smap: SpeedMap, scale: float, rudder_deg: float,
         speed_m_s: float) -> Record:
    """Turning circle to starboard with the rudder at ``rudder_deg`` from a straight
    approach at ``speed_m_s`` (shaft held at its trim)."""
    c0 = _approach(smap, scale, speed_m_s)
    c1 = _rudder_command(info, rudder_deg)
    state: dict[str, float | None] = {"psi0": None}

    def pilot(t: float, x: tuple[float, ...]) -> tuple[float, float] | None:
        if t < APPROACH_S:
            return c0, 0.0
        if state["psi0"] is None:
            state["psi0"] = x[2]
        if abs(x[2] - state["psi0"]) >= math.radians(TURN_HEADING_DEG):
            return None
        return c0, c1

    rec = fly(plant, (0.0, 0.0, 0.0, speed_m_s, 0.0, 0.0), pilot, TURN_MAX_S + APPROACH_S,
              f"turn {_angle(info, rudder_deg)} @ {speed_m_s:.3g} m/s", "turn",
              {"rudder_deg": rudder_deg, "speed_m_s": speed_m_s})
    return dataclasses.replace(rec, execute=int(round(APPROACH_S / DT_S)))


def zigzag(plant: Plant, info: PlantInfo, smap: SpeedMap, scale: float, rudder_deg: float,
           heading_deg: float, speed_m_s: float) -> Record:
    """Zig-zag ``rudder_deg / heading_deg`` to starboard first, five reversals, then until
    the heading has turned back after the last one."""
    c0 = _approach(smap, scale, speed_m_s)
    c1 = _rudder_command(info, rudder_deg)
    b = math.radians(heading_deg)
    st: dict[str, Any] = {"psi0": None, "sign": 1.0, "rev": [], "end": None}

    def pilot(t: float, x: tuple[float, ...]) -> tuple[float, float] | None:
        if t < APPROACH_S:
            return c0, 0.0
        if st["psi0"] is None:
            st["psi0"] = x[2]
        d = x[2] - st["psi0"]
        k = int(round(t / DT_S))
        if abs(d) > b + math.pi:          # the rudder did not check the swing
            st["unchecked"] = True
            return None
        if len(st["rev"]) < ZIGZAG_REVERSALS:
            if st["sign"] * d >= b:
                st["sign"] = -st["sign"]
                st["rev"].append(k)
        elif st["end"] is None and st["sign"] * x[5] > 0:   # turned back after the last
            st["end"] = t + 5.0
        if st["end"] is not None and t >= st["end"]:
            return None
        return c0, st["sign"] * c1

    rec = fly(plant, (0.0, 0.0, 0.0, speed_m_s, 0.0, 0.0), pilot, ZIGZAG_MAX_S + APPROACH_S,
              f"zigzag {rudder_deg:g}/{heading_deg:g} @ {speed_m_s:.3g} m/s", "zigzag",
              {"rudder_deg": rudder_deg, "heading_deg": heading_deg, "speed_m_s": speed_m_s})
    meta = {"completed": not st.get("unchecked") and len(st["rev"]) >= ZIGZAG_REVERSALS}
    if st.get("unchecked"):
        meta["note"] = (f"the heading swung past {heading_deg + 180:g} deg after "
                        f"{len(st['rev'])} reversal(s): the rudder does not check the swing "
                        "(a directionally unstable plant)")
    return dataclasses.replace(rec, execute=int(round(APPROACH_S / DT_S)),
                               events=tuple(st["rev"]), meta=meta)


def _angle(info: PlantInfo, rudder_deg: float) -> str:
    if info.force:
        assert info.full_moment_Nm is not None
        return f"{rudder_deg / FORCE_RUDDER_DEG * info.full_moment_Nm:.3g} N m"
    return f"{rudder_deg:.3g} deg"


def _rudder_command(info: PlantInfo, rudder_deg: float) -> float:
    frac = rudder_deg / info.rudder_limit_deg
    if info.force:
        assert info.full_moment_Nm is not None
        return frac * info.full_moment_Nm
    return frac


def check_flyable(info: PlantInfo, smap: SpeedMap, what: str, rudder_deg: float,
                  speed_m_s: float) -> None:
    """Refuse a manoeuvre the plant cannot fly, naming it: a rudder beyond the plant's
    limit, an approach speed beyond its top speed or below its lowest speed step."""
    limit = info.rudder_limit_deg
    if not 0.0 < rudder_deg <= limit * (1.0 + 1e-9):
        word = "equivalent rudder (yaw moment) of" if info.force else "rudder"
        raise ParameterError(f"{what}: {word} {rudder_deg:g} deg is beyond the plant "
                             f"{info.name}'s limit {limit:.4g} deg")
    lo, hi = smap.speeds[0], smap.top_speed_m_s
    if not lo * (1.0 - STEADY_REL) <= speed_m_s <= hi * (1.0 + STEADY_REL):
        top = "the largest surge force step" if info.force else "full shaft"
        raise ParameterError(f"{what}: approach speed {speed_m_s:g} m/s is outside what the "
                             f"plant {info.name} holds straight ({lo:.3g} m/s at its lowest "
                             f"speed step .. {hi:.3g} m/s at {top})")


# -- IMO figures --------------------------------------------------------------------------

def _at_heading(rec: Record, change: float) -> int | None:
    d = np.abs(rec.psi - rec.psi[rec.execute])
    idx = np.nonzero(d >= change)[0]
    return int(idx[0]) if idx.size else None


def turn_figures(rec: Record) -> dict[str, float | None]:
    """IMO turning-circle figures (m): advance and transfer at 90 deg of heading change,
    tactical diameter at 180 deg, steady radius ``U/|r|`` over the last 180 deg (None
    where the heading did not change that far)."""
    e = rec.execute
    psi0 = rec.psi[e]
    dx, dy = rec.x - rec.x[e], rec.y - rec.y[e]
    along = dx * math.cos(psi0) + dy * math.sin(psi0)
    across = -dx * math.sin(psi0) + dy * math.cos(psi0)
    out: dict[str, float | None] = {"advance_m": None, "transfer_m": None,
                                    "tactical_diameter_m": None, "steady_radius_m": None}
    i90, i180 = _at_heading(rec, math.pi / 2), _at_heading(rec, math.pi)
    if i90 is not None:
        out["advance_m"] = float(along[i90])
        out["transfer_m"] = float(abs(across[i90]))
    if i180 is not None:
        out["tactical_diameter_m"] = float(abs(across[i180]))
    i360 = _at_heading(rec, 2 * math.pi)
    if i360 is not None and rec.n - i360 > 5:
        sl = slice(i360, None)
        speed = np.hypot(rec.u[sl], rec.v[sl])
        out["steady_radius_m"] = float(np.mean(speed) / np.mean(np.abs(rec.r[sl])))
    return out


def zigzag_figures(rec: Record) -> dict[str, float | None]:
    """First and second overshoot angles (deg) of a zig-zag (None if not reached)."""
    b = math.radians(rec.spec["heading_deg"])
    d = rec.psi - rec.psi[rec.execute]
    ev = list(rec.events)
    out: dict[str, float | None] = {"overshoot1_deg": None, "overshoot2_deg": None}
    if len(ev) >= 2:
        out["overshoot1_deg"] = math.degrees(float(np.max(d[ev[0]:ev[1] + 1])) - b)
    if len(ev) >= 3:
        out["overshoot2_deg"] = math.degrees(-float(np.min(d[ev[1]:ev[2] + 1])) - b)
    return out


def figures(rec: Record) -> dict[str, float | None]:
    """The IMO figures of a record (empty for a speed step)."""
    if rec.kind == "turn":
        return turn_figures(rec)
    if rec.kind == "zigzag":
        return zigzag_figures(rec)
    return {}


__all__ = [
    "DT_S",
    "FORCE_FULL_MOMENT_NM",
    "FORCE_RUDDER_DEG",
    "STEP_LEVELS",
    "MassProperties",
    "PlantInfo",
    "Record",
    "SpeedMap",
    "check_flyable",
    "figures",
    "fly",
    "mass_properties",
    "probe",
    "speed_steps",
    "step_segments",
    "turn",
    "turn_figures",
    "zigzag",
    "zigzag_figures",
]
