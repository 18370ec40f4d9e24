"""The fitted nominal model: as a vehicle (:class:`VehicleParams`), as a plant, and simulated
against a record.

- :func:`build_vehicle`: the fitted products and the gauge (plant mass properties) to the
  fields of a nominal vehicle YAML (``a12_kg``, ``a13_kg``, ``a23_kg`` given explicitly);
- :class:`NominalPlant`: eq. (1)-(2) with the nominal actuator map and its first-order
  actuator lags as a :class:`sim.plant.Plant` (interface 'actuators'), so the manoeuvres of
  :mod:`experiments.identify.manoeuvres` fly on the fitted model exactly as on the truth
  (its IMO figures beside the truth's); a force model flies as :class:`sim.force_plant.
  ForcePlant`;
- :func:`replay`: the whole coupled model (:func:`autopilot.model.dynamics.state_derivative`)
  simulated with a record's inputs, and its errors against the record;
- :func:`steady_turn_radius_m`: the linear model's steady turn, ``0 = Yv v + a13 u r``,
  ``0 = Nr r + a12 u v + N``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from autopilot.model.actuators import ActuatorParams
from autopilot.model.dynamics import state_derivative
from autopilot.model.vehicle import VehicleParams
from experiments.identify.manoeuvres import DT_S, MassProperties, Record

NominalState = tuple[float, float, float, float, float, float, float, float]


@dataclass(frozen=True)
class NominalPlant:
    """The nominal vehicle (with actuators) as a plant: state ``(x, y, psi, u, v, r, delta,
    n)`` with the rudder angle (rad, the vehicle's own sign: the wire command is signed by
    ``N_delta`` as in :mod:`autopilot.control.allocation`) and the shaft speed (rev/s)
    lagging their commands (first order; no lag when the time constant is 0). Still water;
    RK4 with the commands held."""

    vehicle: VehicleParams
    interface: ClassVar[str] = "actuators"
    actuator_columns: ClassVar[tuple[str, ...]] = ("rudder_deg", "shaft_rpm")
    _act: ActuatorParams = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.vehicle.actuators is None:
            raise ValueError(f"{self.vehicle.name}: a nominal without actuators is a force "
                             "plant (sim.force_plant.ForcePlant)")
        object.__setattr__(self, "_act", self.vehicle.actuators)

    @property
    def name(self) -> str:
        return self.vehicle.name

    def _trim_rps(self, u: float) -> float:
        act = self._act
        lo, hi = 0.0, act.shaft_speed_max_rps
        for _ in range(100):        # thrust balances -Xu u on the rising branch
            mid = 0.5 * (lo + hi)
            if act.thrust_N(mid, u) + self.vehicle.Xu_kg_s * u < 0.0:
                lo = mid
            else:
                hi = mid
        return 0.5 * (lo + hi)

    def start_state(self, x6: tuple[float, ...]) -> NominalState:
        """``x6`` with the rudder centred and the shaft at the model's straight trim."""
        x0, x1, x2, x3, x4, x5 = (float(c) for c in x6)
        return (x0, x1, x2, x3, x4, x5, 0.0, self._trim_rps(x3) if x3 > 0 else 0.0)

    def actuators(self, x: NominalState) -> tuple[float, float]:
        """(rudder angle deg, positive to starboard; shaft speed rpm)."""
        sign = 1.0 if self._act.rudder_N_delta_kg_rad > 0 else -1.0
        return (math.degrees(sign * x[6]), x[7] * 60.0)

    def _f(self, x: NominalState, dc: float, nc: float) -> NominalState:
        act, p = self._act, self.vehicle
        u = x[3]
        tau_u = act.thrust_N(x[7], u)
        tau_r = act.rudder_moment_Nm(x[6], u)
        d = state_derivative((x[0], x[1], x[2], x[3], x[4], x[5]), tau_u, tau_r, p)
        tr, ts = act.rudder_time_constant_s, act.shaft_time_constant_s
        return (*d, (dc - x[6]) / tr if tr > 0 else 0.0, (nc - x[7]) / ts if ts > 0 else 0.0)

    def step(self, t: float, x: NominalState, c0: float, c1: float, dt: float,
             substeps: int) -> NominalState:
        act = self._act
        low = -1.0 if act.reverse_allowed else 0.0
        nc = min(max(c0, low), 1.0) * act.shaft_speed_max_rps
        sign = 1.0 if act.rudder_N_delta_kg_rad > 0 else -1.0
        dc = sign * min(max(c1, -1.0), 1.0) * act.rudder_max_rad
        if act.rudder_time_constant_s == 0:
            x = (*x[:6], dc, x[7])
        if act.shaft_time_constant_s == 0:
            x = (*x[:7], nc)
        h = dt / substeps
        for _ in range(substeps):
            k1 = self._f(x, dc, nc)
            k2 = self._f(tuple(a + 0.5 * h * b for a, b in zip(x, k1, strict=True)), dc, nc)
            k3 = self._f(tuple(a + 0.5 * h * b for a, b in zip(x, k2, strict=True)), dc, nc)
            k4 = self._f(tuple(a + h * b for a, b in zip(x, k3, strict=True)), dc, nc)
            x = tuple(a + h / 6.0 * (b + 2.0 * (c + d) + e)
                      for a, b, c, d, e in zip(x, k1, k2, k3, k4, strict=True))
        return x


def build_vehicle(name: str, products: dict[str, float], gauge: MassProperties, force: bool,
                  actuators: ActuatorParams | None, speeds: tuple[float, float, float],
                  turn_radius_min_m: float, **extra) -> VehicleParams:
    """The nominal vehicle of the fitted ``products`` (names of :mod:`experiments.identify.
    fit`) in the gauge of ``gauge``: ``m - Xudot = 1/M1`` (the fitted M1 of a force plant,
    else the plant's surge inertia), ``m - Yvdot = 1/M2`` (always the plant's: M2 is never
    determined), ``Iz - Nrdot = 1/M3`` as M1; each term ``= product / M``. ``speeds`` =
    (speed_min, cruise, speed_max) m/s."""
    m1 = products["M1"] if force else 1.0 / gauge.surge_kg
    m3 = products["M3"] if force else 1.0 / gauge.yaw_kg_m2
    m2 = 1.0 / gauge.sway_kg
    lo, cruise, hi = speeds
    return VehicleParams(
        name=name, m_kg=gauge.m_kg, Iz_kg_m2=gauge.Iz_kg_m2,
        Xu_kg_s=products["M1 Xu"] / m1, Yv_kg_s=products["M2 Yv"] / m2,
        Nr_kg_m2_s=products["M3 Nr"] / m3,
        Xudot_kg=gauge.m_kg - 1.0 / m1, Yvdot_kg=gauge.m_kg - 1.0 / m2,
        Nrdot_kg_m2=gauge.Iz_kg_m2 - 1.0 / m3,
        a12_kg=products["M3 a12"] / m3, a13_kg=products["M2 a13"] / m2,
        a23_kg=products["M1 a23"] / m1,
        speed_min_m_s=lo, speed_max_m_s=hi, cruise_speed_m_s=cruise,
        turn_radius_min_m=turn_radius_min_m, actuators=actuators, **extra)


def steady_turn_radius_m(p: VehicleParams, u_m_s: float, moment_Nm: float) -> float:
    """Steady turn radius ``u / r`` (m) of the linear model at surge speed ``u_m_s`` with the
    yaw moment ``moment_Nm`` held (``0 = Yv v + a13 u r``, ``0 = Nr r + a12 u v + N``);
    negative when the steady state turns the other way (directionally unstable model)."""
    a = np.array([[p.Yv_kg_s, p.a13 * u_m_s], [p.a12 * u_m_s, p.Nr_kg_m2_s]])
    _, r = np.linalg.solve(a, [0.0, -moment_Nm])
    return float(u_m_s / r)


@dataclass(frozen=True)
class Replay:
    """The coupled model simulated with a record's inputs: its states, and the RMS and
    largest errors against the record (m/s, m/s, deg/s, deg, m)."""

    name: str
    t: np.ndarray
    states: np.ndarray              # (n, 6): x, y, psi, u, v, r
    rms: dict[str, float]
    max: dict[str, float]


def replay(p: VehicleParams, rec: Record) -> Replay:
    """Simulate the whole nominal (eqs. (1)-(2), nominal actuator map) from the record's
    first state with its inputs (actual actuators, linear between samples; a force plant's
    held commands), RK4 at the sample step."""
    act = p.actuators
    n = rec.n
    out = np.empty((n, 6))
    x = (rec.x[0], rec.y[0], rec.psi[0], rec.u[0], rec.v[0], rec.r[0])
    out[0] = x
    h = DT_S

    def f(s, a0, a1):
        if act is None:
            return state_derivative(s, a0, a1, p)
        return state_derivative(s, act.thrust_N(a0, s[3]), act.rudder_moment_Nm(a1, s[3]), p)

    for i in range(n - 1):
        if act is None:
            s0 = m0 = e0 = rec.c0[i]
            s1 = m1 = e1 = rec.c1[i]
        else:
            s0, e0, s1, e1 = rec.in0[i], rec.in0[i + 1], rec.in1[i], rec.in1[i + 1]
            m0, m1 = 0.5 * (s0 + e0), 0.5 * (s1 + e1)
        k1 = f(x, s0, s1)
        k2 = f(tuple(a + 0.5 * h * b for a, b in zip(x, k1, strict=True)), m0, m1)
        k3 = f(tuple(a + 0.5 * h * b for a, b in zip(x, k2, strict=True)), m0, m1)
        k4 = f(tuple(a + h * b for a, b in zip(x, k3, strict=True)), e0, e1)
        x = tuple(a + h / 6.0 * (b + 2.0 * (c + d) + e)
                  for a, b, c, d, e in zip(x, k1, k2, k3, k4, strict=True))
        if not all(math.isfinite(c) for c in x):
            out[i + 1:] = np.nan
            break
        out[i + 1] = x
    err = {"u_m_s": out[:, 3] - rec.u, "v_m_s": out[:, 4] - rec.v,
           "r_deg_s": np.degrees(out[:, 5] - rec.r), "psi_deg": np.degrees(out[:, 2] - rec.psi),
           "pos_m": np.hypot(out[:, 0] - rec.x, out[:, 1] - rec.y)}
    rms = {k: float(np.sqrt(np.mean(e * e))) for k, e in err.items()}
    mx = {k: float(np.max(np.abs(e))) for k, e in err.items()}
    return Replay(rec.name, rec.t, out, rms, mx)


__all__ = ["NominalPlant", "Replay", "build_vehicle", "replay", "steady_turn_radius_m"]
