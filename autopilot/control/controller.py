"""Runtime wrapper of a law: a reference, the compiled law and its integral state.

This is the one object the offline experiment and the SITL autopilot both drive: call
:meth:`Controller.update` once per control period with the measured state. Anti-windup
(:mod:`autopilot.control.actuated` does this for every step): after a step the law flew,
:meth:`Controller.limit_integral` takes back eu~'s step if it deepened a surge saturation
(:func:`autopilot.control.allocation.conditional_integration`) and closes the current
estimate's integration along the body axis of each saturated channel for the next step;
after a step the fallback law flew, :meth:`Controller.hold_integrals` takes back the
estimate's step (the law's eu~ restarts anyway when it resumes).
"""

from __future__ import annotations

from math import cos, sin

from autopilot.control.allocation import Saturation, conditional_integration
from autopilot.control.gains import ControllerConfig
from autopilot.control.laws import LawOutput, make_law
from autopilot.control.reference import Reference, RefSample
from autopilot.model.dynamics import State
from autopilot.model.vehicle import VehicleParams
from autopilot.validation import ParameterError


class Controller:
    """A law sampled at ``rate_hz`` tracking ``reference``, holding the integral eu~ and,
    with current compensation (``cfg.kinematics.compensation``), the current estimate
    ``current`` (m/s, north and east) and its body-axis gates
    (:mod:`autopilot.control.laws`)."""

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
        self.current = (0.0, 0.0)
        self._current_before = self.current
        self.gate = (0.0, 1.0)                  # (surge saturation, yaw gate)
        self._law = make_law(cfg, vehicle)
        k = cfg.kinematics
        self._compensates = k.compensation and (k.ki > 0.0 or k.kv > 0.0)

    def reset(self, eu_int: float | None = None) -> None:
        """Restart the integral eu~ (at ``cfg.eu_int0`` unless given). The current estimate
        is kept: it is the water's, not the law's transient."""
        self.eu_int = self.cfg.eu_int0 if eu_int is None else eu_int
        self._eu_int_before = self.eu_int

    def update(self, t: float, state: State) -> tuple[LawOutput, RefSample]:
        """Run the law once at time ``t`` (s) and advance the integrals."""
        ref = self.reference.sample(t)
        self._eu_int_before = self.eu_int
        self._current_before = cur = self.current
        gate = self.gate
        out = self._law(ref, state, self.eu_int, self.dt, cur[0], cur[1], gate[0], gate[1])
        self.eu_int = out.eu_int_next
        self.current = (out.cx_next, out.cy_next)
        return out, ref

    def water_surge_m_s(self, state: State) -> float:
        """The surge speed through the water (m/s) the last :meth:`update` assumed:
        ``u - uc`` with the current estimate that step used, ``uc = cos(psi) cN + sin(psi)
        cE`` (:mod:`autopilot.control.laws`); ``u`` itself without current compensation.
        The allocation makes rudder moment and thrust at this speed."""
        if not self._compensates:
            return state[3]
        cx, cy = self._current_before
        psi = state[2]
        return state[3] - (cos(psi) * cx + sin(psi) * cy)

    def limit_integral(self, surge: Saturation, yaw: Saturation = Saturation.NONE) -> None:
        """Anti-windup after the last :meth:`update`, given the saturation of the command
        made from it (the allocation's flags): eu~'s step is taken back if it deepened the
        surge saturation (:func:`conditional_integration`); at the next step the current
        estimate integrates along the body x axis only where that does not deepen the surge
        saturation, and along the body y axis only if the yaw command did not saturate
        (:mod:`autopilot.control.laws`)."""
        self.eu_int = conditional_integration(self._eu_int_before, self.eu_int, surge)
        self.gate = (float(int(surge)), 0.0 if yaw else 1.0)

    def hold_integrals(self) -> None:
        """The last step did not fly the law (fallback): take back its step of the current
        estimate."""
        self.current = self._current_before
