"""The force-input plant: fixed-step RK4 of eqs. (1)-(2) with eq. (61) disturbances and
plant-side saturation of the forces. The control is held constant over a call (zero-order
hold). It implements :class:`sim.plant.Plant` with the 'force' interface (tau_u in N, tau_r
in N m on the wire); the truth models with rudder and propeller are
:class:`sim.truth.ActuatorPlant`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

from autopilot.model.dynamics import State, state_derivative
from autopilot.model.vehicle import VehicleParams
from sim.disturbances import Disturbance, NoDisturbance


@dataclass(frozen=True)
class ForcePlant:
    """The simulated vehicle of eqs. (1)-(2): parameters, disturbance and force limits.

    ``vehicle.tau_u_max_N`` / ``tau_r_max_Nm`` (None = unlimited) clip the commands
    symmetrically before they act. The state is the six rigid-body components
    ``(x, y, psi, u, v, r)``; there are no actuator states.
    """

    vehicle: VehicleParams
    disturbance: Disturbance = field(default_factory=NoDisturbance)
    interface: ClassVar[str] = "force"
    actuator_columns: ClassVar[tuple[str, ...]] = ()

    @property
    def name(self) -> str:
        """The vehicle's name."""
        return self.vehicle.name

    def start_state(self, x6: tuple[float, ...]) -> State:
        """The state at pose and velocities ``x6 = (x, y, psi, u, v, r)``: ``x6`` itself."""
        x0, x1, x2, x3, x4, x5 = (float(c) for c in x6)
        return (x0, x1, x2, x3, x4, x5)

    def actuators(self, x: State) -> tuple[float, ...]:
        """No actuator states: the empty tuple (matches :attr:`actuator_columns`)."""
        return ()

    def saturate(self, tau_u: float, tau_r: float) -> tuple[float, float]:
        """Commanded (N, N m) -> applied controls, clipped to the vehicle's limits."""
        lu, lr = self.vehicle.tau_u_max_N, self.vehicle.tau_r_max_Nm
        if lu is not None:
            tau_u = lu if tau_u > lu else (-lu if tau_u < -lu else tau_u)
        if lr is not None:
            tau_r = lr if tau_r > lr else (-lr if tau_r < -lr else tau_r)
        return tau_u, tau_r

    def step(self, t: float, x: State, tau_u: float, tau_r: float, dt: float,
             substeps: int) -> State:
        """Advance the state from ``t`` to ``t + dt`` (s) by ``substeps`` RK4 steps.

        The commands are saturated, then held; the disturbance is evaluated at every RK4
        stage time.
        """
        tau_u, tau_r = self.saturate(tau_u, tau_r)
        p = self.vehicle
        dist = self.disturbance
        f = state_derivative
        h = dt / substeps
        h2 = 0.5 * h
        h6 = h / 6.0
        for i in range(substeps):
            ti = t + i * h
            d1, d2 = dist(ti)
            k1 = f(x, tau_u, tau_r, p, d1, d2)
            d1, d2 = dist(ti + h2)
            x0, x1, x2, x3, x4, x5 = x
            k2 = f((x0 + h2 * k1[0], x1 + h2 * k1[1], x2 + h2 * k1[2],
                    x3 + h2 * k1[3], x4 + h2 * k1[4], x5 + h2 * k1[5]), tau_u, tau_r, p, d1, d2)
            k3 = f((x0 + h2 * k2[0], x1 + h2 * k2[1], x2 + h2 * k2[2],
                    x3 + h2 * k2[3], x4 + h2 * k2[4], x5 + h2 * k2[5]), tau_u, tau_r, p, d1, d2)
            d1, d2 = dist(ti + h)
            k4 = f((x0 + h * k3[0], x1 + h * k3[1], x2 + h * k3[2],
                    x3 + h * k3[3], x4 + h * k3[4], x5 + h * k3[5]), tau_u, tau_r, p, d1, d2)
            x = (x0 + h6 * (k1[0] + 2.0 * (k2[0] + k3[0]) + k4[0]),
                 x1 + h6 * (k1[1] + 2.0 * (k2[1] + k3[1]) + k4[1]),
                 x2 + h6 * (k1[2] + 2.0 * (k2[2] + k3[2]) + k4[2]),
                 x3 + h6 * (k1[3] + 2.0 * (k2[3] + k3[3]) + k4[3]),
                 x4 + h6 * (k1[4] + 2.0 * (k2[4] + k3[4]) + k4[4]),
                 x5 + h6 * (k1[5] + 2.0 * (k2[5] + k3[5]) + k4[5]))
        return x
