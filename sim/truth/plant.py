"""The actuator-input truth plant: fixed-step RK4 of a REMUS 100 truth model.

It implements :class:`sim.plant.Plant` (``step(t, x, c0, c1, dt, substeps)``, commands held
over the call) with the 'actuators' interface: the wire commands of a real REMUS autopilot:

- ``shaft_cmd``: propeller shaft speed command as a fraction of its limit, in [-1, 1]
  (below 0 only if the vehicle file allows reverse; clipped otherwise);
- ``rudder_cmd``: rudder angle command as a fraction of its angle limit, in [-1, 1],
  signed so that a positive value gives a positive yaw moment (towards starboard) at
  forward speed, whatever the model's own sign convention (Prestero's N_uudr < 0, so there
  +1 means delta_r = -limit).

Commands outside [-1, 1] are clipped, a NaN command counts as 0. The state is
``(x, y, psi, u, v, r, delta, omega)`` (see ``sim.truth.hydro``); the rudder angle and shaft
speed are integrated with the rest (the rudder rate limit clips the derivative, so RK4 sees
a continuous right-hand side).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, ClassVar

from autopilot.jit import kernel, kernel_params, warm
from sim.truth.current import ConstantCurrent, Current
from sim.truth.hydro import (
    Derivative,
    derivative,
    derivative_kernel,
    fossen_derivative,
    make_derivative,
    prestero_derivative,
    rudder_yaw_moment_Nm,
)
from sim.truth.params import PropellerParams, RudderParams, TruthVehicle

TruthState = tuple[float, float, float, float, float, float, float, float]
RAD_S_PER_RPM = 2.0 * math.pi / 60.0


@dataclass(frozen=True)
class ActuatorPlant:
    """A truth vehicle in a current, stepped with rudder and shaft-speed commands.

    ``interface`` says what commands the plant takes ('actuators'); the force-input
    :class:`sim.force_plant.ForcePlant` says 'force', so a mismatched autopilot can be
    refused.
    """

    truth: TruthVehicle
    current: Current = field(default_factory=ConstantCurrent)
    interface: ClassVar[str] = "actuators"
    actuator_columns: ClassVar[tuple[str, ...]] = ("rudder_deg", "shaft_rpm")
    rudder_sign: float = field(init=False, repr=False)
    _f: Derivative = field(init=False, repr=False, compare=False)
    _model: int = field(init=False, repr=False, compare=False)
    _k: Any = field(init=False, repr=False, compare=False)
    _h_max: float = field(init=False, repr=False, compare=False)
    _rudder: RudderParams = field(init=False, repr=False, compare=False)
    _prop: PropellerParams = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_f", make_derivative(self.truth))
        model, k = derivative_kernel(self.truth)
        object.__setattr__(self, "_model", model)
        object.__setattr__(self, "_k", k)
        # TruthVehicle checks on construction that both actuators are there
        assert self.truth.rudder is not None and self.truth.propeller is not None
        object.__setattr__(self, "_rudder", self.truth.rudder)
        object.__setattr__(self, "_prop", self.truth.propeller)
        sign = 1.0 if rudder_yaw_moment_Nm(self.truth, 1.0, 1.0) > 0 else -1.0
        object.__setattr__(self, "rudder_sign", sign)
        # RK4 on the actuator lags is accurate and stable for h well below their time constant.
        t_min = min(self.truth.rudder.time_constant_s, self.truth.propeller.time_constant_s)
        object.__setattr__(self, "_h_max", 0.5 * t_min)

    def commands(self, shaft_cmd: float, rudder_cmd: float) -> tuple[float, float]:
        """Wire commands -> (rudder angle command, rad, model convention; shaft speed command,
        rad/s), clipped to the limits; NaN counts as 0."""
        if rudder_cmd > 1.0:
            rudder_cmd = 1.0
        elif rudder_cmd < -1.0:
            rudder_cmd = -1.0
        elif rudder_cmd != rudder_cmd:
            rudder_cmd = 0.0
        low = -1.0 if self._prop.reverse else 0.0
        if shaft_cmd > 1.0:
            shaft_cmd = 1.0
        elif shaft_cmd < low:
            shaft_cmd = low
        elif shaft_cmd != shaft_cmd:
            shaft_cmd = 0.0
        return (self.rudder_sign * rudder_cmd * self._rudder.limit_rad,
                shaft_cmd * self._prop.max_rad_s)

    def step(self, t: float, x: TruthState, shaft_cmd: float, rudder_cmd: float, dt: float,
             substeps: int) -> TruthState:
        """Advance the state from ``t`` to ``t + dt`` (s) by ``substeps`` RK4 steps.

        The commands are clipped, then held; the current is evaluated at every RK4 stage.

        Raises
        ------
        ValueError
            The RK4 step dt / substeps is not positive or exceeds half the fastest actuator
            time constant.
        """
        dlc, wc = self.commands(shaft_cmd, rudder_cmd)
        h = dt / substeps
        if not 0.0 < h <= self._h_max:
            raise ValueError(f"RK4 step {h:g} s: expected 0 < dt/substeps <= {self._h_max:g} s "
                             "(half the fastest actuator time constant)")
        cur = self.current
        if not cur.varying:
            vn, ve, an, ae = cur.at(t)
            return rk4_steps(self._model, self._k, x, vn, ve, an, ae, dlc, wc, h, substeps)
        return self._step_varying(t, x, dlc, wc, h, substeps)

    def _step_varying(self, t: float, x: TruthState, dlc: float, wc: float, h: float,
                      substeps: int) -> TruthState:
        """:func:`rk4_step` with the current evaluated at every stage's time."""
        h2 = 0.5 * h
        cur = self.current
        model, k = self._model, self._k
        for i in range(substeps):
            ti = t + i * h
            x = rk4_step(model, k, x, cur.at(ti), cur.at(ti + h2), cur.at(ti + h), dlc, wc, h)
        return x

    def initial_state(self, x6: tuple[float, ...] = (0.0,) * 6, shaft_rpm: float = 0.0,
                      rudder_deg: float = 0.0) -> TruthState:
        """A full state from the six rigid-body components and the actuator positions
        (``rudder_deg`` signed like the command, see :meth:`rudder_deg`)."""
        x0, y0, psi0, u0, v0, r0 = (float(c) for c in x6)
        delta = self.rudder_sign * math.radians(rudder_deg)
        return (x0, y0, psi0, u0, v0, r0, delta, shaft_rpm * RAD_S_PER_RPM)

    @property
    def name(self) -> str:
        """The truth model's name."""
        return self.truth.name

    def start_state(self, x6: tuple[float, ...]) -> TruthState:
        """The state at pose and velocities ``x6 = (x, y, psi, u, v, r)`` with the rudder
        centred and the shaft at the speed that holds ``u`` in straight flight through still
        water (its limit if ``u`` is beyond the top speed; 0 at rest or going astern), so a
        vehicle that starts at cruise speed does not first slow down while its propeller
        spins up."""
        u0 = float(x6[3])
        rpm = 0.0
        if u0 > 0.0:
            try:
                rpm = self.trim_shaft_rpm(u0)
            except ValueError:            # beyond the top speed: the shaft at its limit
                rpm = self._prop.max_rpm
        return self.initial_state(x6, shaft_rpm=rpm)

    def actuators(self, x: TruthState) -> tuple[float, float]:
        """(rudder angle in deg, signed like the command; shaft speed in rpm) in state ``x``,
        named by :attr:`actuator_columns`."""
        return (self.rudder_deg(x), self.shaft_rpm(x))

    def rudder_deg(self, x: TruthState) -> float:
        """Actual rudder angle (deg), signed like the command: positive turns to starboard."""
        return math.degrees(self.rudder_sign * x[6])

    def shaft_rpm(self, x: TruthState) -> float:
        """Actual propeller shaft speed (rpm)."""
        return x[7] / RAD_S_PER_RPM

    def surge_acceleration(self, speed_m_s: float, shaft_rpm: float) -> float:
        """u' (m/s^2) in straight flight through still water (v = r = 0, rudder centred)."""
        return self._f(0.0, speed_m_s, 0.0, 0.0, 0.0, shaft_rpm * RAD_S_PER_RPM,
                       0.0, 0.0, 0.0, 0.0, 0.0, 0.0)[3]

    def steady_speed_m_s(self, shaft_rpm: float) -> float:
        """Straight-line steady speed (m/s) in still water at a held shaft speed (>= 0 rpm):
        the root of thrust = drag, by bisection."""
        lo, hi = 0.0, 1.0
        while self.surge_acceleration(hi, shaft_rpm) > 0.0:
            hi *= 2.0
            if hi > 1e3:
                raise ValueError(f"no steady speed below 1000 m/s at {shaft_rpm:g} rpm")
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            if self.surge_acceleration(mid, shaft_rpm) > 0.0:
                lo = mid
            else:
                hi = mid
        return 0.5 * (lo + hi)

    def trim_shaft_rpm(self, speed_m_s: float) -> float:
        """Shaft speed (rpm) that holds ``speed_m_s`` (> 0) in straight flight, still water.

        Raises
        ------
        ValueError
            The speed is beyond what the shaft speed limit reaches.
        """
        top = self._prop.max_rpm
        if self.surge_acceleration(speed_m_s, top) < 0.0:
            raise ValueError(f"{speed_m_s:g} m/s is beyond the top speed "
                             f"({self.steady_speed_m_s(top):.3f} m/s at {top:g} rpm)")
        lo, hi = 0.0, top
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            if self.surge_acceleration(speed_m_s, mid) < 0.0:
                lo = mid
            else:
                hi = mid
        return 0.5 * (lo + hi)


@kernel
def rk4_step(model, k, x, cur0, cur_mid, cur1, dlc, wc, h):
    """One classical RK4 step of length ``h`` (s) of the truth derivative
    (:func:`sim.truth.hydro.derivative`) of model ``model`` with coefficients ``k``
    (:func:`sim.truth.hydro.derivative_kernel`) from the state ``x`` (8 floats), the actuator
    commands ``dlc`` (rad) and ``wc`` (rad/s) held. ``cur0``, ``cur_mid``, ``cur1``: the current's
    earth-fixed velocity (m/s) and acceleration (m/s^2), ``(vn, ve, an, ae)``, at the step's
    start, middle (RK4's second and third stages) and end."""
    f = derivative
    h2 = 0.5 * h
    h6 = h / 6.0
    px, py, psi, u, v, r, dl, w = x
    vn, ve, an, ae = cur0
    a0, a1, a2, a3, a4, a5, a6, a7 = f(model, k, psi, u, v, r, dl, w, vn, ve, an, ae, dlc, wc)
    vn, ve, an, ae = cur_mid
    b0, b1, b2, b3, b4, b5, b6, b7 = f(
        model, k, psi + h2 * a2, u + h2 * a3, v + h2 * a4, r + h2 * a5, dl + h2 * a6,
        w + h2 * a7, vn, ve, an, ae, dlc, wc)
    c0, c1, c2, c3, c4, c5, c6, c7 = f(
        model, k, psi + h2 * b2, u + h2 * b3, v + h2 * b4, r + h2 * b5, dl + h2 * b6,
        w + h2 * b7, vn, ve, an, ae, dlc, wc)
    vn, ve, an, ae = cur1
    d0, d1, d2, d3, d4, d5, d6, d7 = f(
        model, k, psi + h * c2, u + h * c3, v + h * c4, r + h * c5, dl + h * c6,
        w + h * c7, vn, ve, an, ae, dlc, wc)
    return (px + h6 * (a0 + 2.0 * (b0 + c0) + d0),
            py + h6 * (a1 + 2.0 * (b1 + c1) + d1),
            psi + h6 * (a2 + 2.0 * (b2 + c2) + d2),
            u + h6 * (a3 + 2.0 * (b3 + c3) + d3),
            v + h6 * (a4 + 2.0 * (b4 + c4) + d4),
            r + h6 * (a5 + 2.0 * (b5 + c5) + d5),
            dl + h6 * (a6 + 2.0 * (b6 + c6) + d6),
            w + h6 * (a7 + 2.0 * (b7 + c7) + d7))


@kernel
def rk4_steps(model, k, x, vn, ve, an, ae, dlc, wc, h, substeps):
    """``substeps`` steps of :func:`rk4_step` in a current of constant earth-fixed velocity
    ``(vn, ve)`` (m/s) and acceleration ``(an, ae)`` (m/s^2)."""
    c = (vn, ve, an, ae)
    for _ in range(substeps):
        x = rk4_step(model, k, x, c, c, c, dlc, wc, h)
    return x


# the types the loop passes (coefficients all 1; both models: one compiled function)
warm(rk4_steps, 0, kernel_params((1.0,) * 23), (0.0,) * 8, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
     0.00125, 4)
# and the derivatives alone (make_derivative's closure: trim and steady speed at start-up)
warm(prestero_derivative, kernel_params((1.0,) * 23), *(0.0,) * 12)
warm(fossen_derivative, kernel_params((1.0,) * 23), *(0.0,) * 12)

__all__ = ["ActuatorPlant", "RAD_S_PER_RPM", "TruthState", "rk4_step", "rk4_steps"]
