"""Runtime wrapper of a law: a reference, the compiled law and its integral state.

This is the one object the offline experiment and the SITL autopilot both drive: call
:meth:`Controller.update` once per control period with the measured state. When the
command made from the step saturated an actuator, :meth:`Controller.limit_integral` takes
back the integral's step if it deepened the saturation (anti-windup,
:func:`autopilot.control.allocation.conditional_integration`);
:mod:`autopilot.control.actuated` does this for every step the law flies.
"""

from __future__ import annotations

from autopilot.control.allocation import Saturation, conditional_integration
from autopilot.control.gains import ControllerConfig
from autopilot.control.laws import LawOutput, make_law
from autopilot.control.reference import Reference, RefSample
from autopilot.model.dynamics import State
from autopilot.model.vehicle import VehicleParams
from autopilot.validation import ParameterError


class Controller:
    """A law sampled at ``rate_hz`` tracking ``reference``, holding the integral eu~."""

    def __init__(self, cfg: ControllerConfig, vehicle: VehicleParams, reference: Reference,
                 rate_hz: float) -> None:
        if not rate_hz > 0:
            raise ParameterError(f"rate_hz: expected a value > 0, got {rate_hz!r}")
        self.cfg = cfg
        self.vehicle = vehicle
        self.reference = reference
        self.dt = 1.0 / rate_hz
        self.eu_int = cfg.eu_int0
        self._eu_int_before = self.eu_int
        self._law = make_law(cfg, vehicle)

    def reset(self, eu_int: float | None = None) -> None:
        """Restart the integral (at ``cfg.eu_int0`` unless given)."""
        self.eu_int = self.cfg.eu_int0 if eu_int is None else eu_int
        self._eu_int_before = self.eu_int

    def update(self, t: float, state: State) -> tuple[LawOutput, RefSample]:
        """Run the law once at time ``t`` (s) and advance the integral."""
        ref = self.reference.sample(t)
        self._eu_int_before = self.eu_int
        out = self._law(ref, state, self.eu_int, self.dt)
        self.eu_int = out.eu_int_next
        return out, ref

    def limit_integral(self, surge: Saturation) -> None:
        """Anti-windup after the last :meth:`update`: its step of eu~ is taken back if it
        deepened a saturation of the surge command (``surge``, from the allocation of that
        step's command); see :func:`conditional_integration`."""
        self.eu_int = conditional_integration(self._eu_int_before, self.eu_int, surge)
