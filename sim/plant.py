"""What a simulated vehicle is to the sim server and the offline runner: :class:`Plant`.

Two kinds implement it, chosen by :func:`sim.plants.make_plant`:

- :class:`sim.force_plant.ForcePlant`, eqs. (1)-(2) with the paper's disturbances; its
  commands are the forces (tau_u in N, tau_r in N m) and its state the six rigid-body
  components;
- :class:`sim.truth.ActuatorPlant`, a REMUS 100 truth model with rudder and propeller in a
  current; its commands are the shaft speed and rudder angle as fractions of their limits,
  and its state adds the actual rudder angle and shaft speed.

Both step with the command held over the call (zero-order hold) by fixed-step RK4. The
``interface`` name is what the wire contract (:mod:`autopilot.link.hil`) pairs with the
autopilot's nominal vehicle.
"""

from __future__ import annotations

from typing import Any, ClassVar, Protocol

PlantState = Any
"""A plant's state: a tuple of floats, six rigid-body components then the actuator states
(each implementation narrows it to its own fixed-length tuple)."""


class Plant(Protocol):
    """A simulated vehicle: state ``x`` is a tuple whose first six components are
    ``(x_m, y_m, psi_rad, u_m_s, v_m_s, r_rad_s)`` (NED position, heading, body velocity,
    yaw rate); further components are the plant's actuator states.

    Attributes
    ----------
    interface : str
        'force' or 'actuators': what the two wire channels of HIL_ACTUATOR_CONTROLS mean.
    actuator_columns : tuple of str
        Names (with units) of what :meth:`actuators` returns, e.g. ('rudder_deg',
        'shaft_rpm'); empty for a plant without actuator states.
    """

    interface: ClassVar[str]
    actuator_columns: ClassVar[tuple[str, ...]]

    @property
    def name(self) -> str:
        """The vehicle's name (for logs and summaries)."""
        ...

    def start_state(self, x6: tuple[float, ...]) -> PlantState:
        """The full state at pose and velocities ``x6 = (x, y, psi, u, v, r)``, the
        actuators trimmed for straight flight at ``u`` (see each implementation)."""
        ...

    def step(self, t: float, x: PlantState, c0: float, c1: float, dt: float,
             substeps: int) -> PlantState:
        """The state at ``t + dt`` (s) from ``x`` at ``t`` with the wire commands ``c0``,
        ``c1`` held, by ``substeps`` RK4 steps."""
        ...

    def actuators(self, x: PlantState) -> tuple[float, ...]:
        """The actual actuator positions in state ``x``, named by :attr:`actuator_columns`."""
        ...


__all__ = ["Plant", "PlantState"]
