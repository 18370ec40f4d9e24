"""The vehicle's control step: the law flying the installed flight plan.

One :class:`ControlStep` holds what flies (the :class:`autopilot.vehicle.flight.FlightPlan`
and the mode it was planned for), the law's runtime state (:class:`autopilot.control.
controller.Controller`: reference, eu~, current estimate) and the path from law to wire
(:class:`autopilot.control.actuated.ControlPath`: law, supervisor, allocation), the same
path the offline runner drives. :meth:`ControlStep.command` gives the wire channels of
one state's command; between control instants (states closer than the control period)
the last command is held. Nothing flies in STANDBY, disarmed, or without a plan: zero
thrust, rudder centred.
"""

from __future__ import annotations

from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mav

from autopilot.control.actuated import ControlPath
from autopilot.control.controller import Controller
from autopilot.control.supervisor import (
    FallbackEntered,
    LawResumed,
    LawSupervisor,
    SupervisorEvent,
    SupervisorSettings,
)
from autopilot.model.dynamics import State
from autopilot.model.vehicle import VehicleParams
from autopilot.vehicle.flight import FlightPlan
from autopilot.vehicle.modes import Mode
from autopilot.vehicle.settings import AutopilotSettings
from autopilot.vehicle.telemetry_messages import StepOutput


def supervisor_settings(settings: AutopilotSettings) -> SupervisorSettings:
    """The supervisor's settings: the vehicle never stops flying (policy fallback)."""
    return SupervisorSettings("fallback", settings.recover_s, settings.fallback)


def event_text(scheme: str, event: SupervisorEvent) -> tuple[str, int, str] | None:
    """What the ground station is told of a supervisor event of the law ``scheme``:
    (STATUSTEXT, its severity, a detail line for the log or ""), None for a stop (the
    vehicle's policy is fallback, it never stops)."""
    if isinstance(event, FallbackEntered):
        return (f"{scheme} at t={event.t_s:.2f}s: {event.status.name}, fallback law",
                mav.MAV_SEVERITY_WARNING, f"  reason: {event.reason}")
    if isinstance(event, LawResumed):
        return (f"{scheme}: assumptions hold again, law resumed", mav.MAV_SEVERITY_NOTICE, "")
    return None


@dataclass(frozen=True)
class StepResult:
    """One command: wire channels ``c0``, ``c1`` (:mod:`autopilot.link.hil`), what the
    supervisor did at this step (None: nothing), and the mission items reached."""

    c0: float
    c1: float
    event: SupervisorEvent | None = None
    reached: tuple[int, ...] = ()


class ControlStep:
    """The law over the flight plan of ``vehicle`` (its nominal model) with ``settings``."""

    def __init__(self, settings: AutopilotSettings, vehicle: VehicleParams) -> None:
        self.vehicle = vehicle
        self.flight: FlightPlan | None = None
        self.flight_mode: Mode | None = None      # the mode the flight plan was made for
        self.controller: Controller | None = None
        self.last_law_t: float | None = None
        # What flies when the law's assumptions fail: the fallback law, then the law again.
        self.supervisor = LawSupervisor(supervisor_settings(settings), vehicle)
        self.path = ControlPath(vehicle, self.supervisor)
        self.out = StepOutput()

    def install(self, mode: Mode, flight: FlightPlan, settings: AutopilotSettings) -> None:
        """Fly ``flight`` (planned for ``mode``) from the next control step: new law state."""
        self.flight = flight
        self.flight_mode = mode
        self.controller = Controller(settings.law, self.vehicle, flight, settings.rate_hz)
        self.last_law_t = None
        self.supervisor.restart()

    def drop(self) -> None:
        """Nothing flies any more."""
        self.flight = None
        self.flight_mode = None
        self.controller = None

    def restart(self) -> None:
        """Sim time went backwards: the hold between control instants and the supervisor's
        recovery timer start again."""
        self.supervisor.restart()
        self.last_law_t = None

    def command(self, t: float, x: State, flying: bool, mode: Mode) -> StepResult:
        """The command for state ``x`` at sim time ``t`` (s); ``flying``: armed and not
        in STANDBY; ``mode``: the mode in force (items are reached only while the plan of
        that mode flies, not while another mode's plan is being made)."""
        out = self.out
        ctl = self.controller
        if not flying or self.flight is None or ctl is None:
            out.tau_u = out.tau_r = out.tau_u_av = out.tau_r_av = out.c0 = out.c1 = 0.0
            return StepResult(0.0, 0.0)
        if self.last_law_t is not None and t - self.last_law_t < ctl.dt - 1e-6:
            return StepResult(out.c0, out.c1)
        self.last_law_t = t
        cmd = self.path.step(ctl, t, x)
        step = cmd.step
        assert step is not None
        res, ref = step.law, step.ref
        out.t, out.xd, out.yd, out.vxd, out.vyd = t, ref.xd, ref.yd, ref.xd1, ref.yd1
        out.axd, out.ayd = ref.xd2, ref.yd2
        out.s1, out.s2 = res.s1, res.s2
        out.tau_u, out.tau_r = cmd.tau_u_dem_N, cmd.tau_r_dem_Nm
        out.tau_u_av, out.tau_r_av = cmd.tau_u_av_N, cmd.tau_r_av_Nm
        out.c0, out.c1 = cmd.c0, cmd.c1
        reached = tuple(self.flight.progress(t, x[0], x[1])) \
            if self.flight_mode is mode else ()
        return StepResult(out.c0, out.c1, step.event, reached)

    def reconfigure(self, old: AutopilotSettings, new: AutopilotSettings) -> None:
        """New settings at once: recompile the law over the same plan, keeping its
        integral (same scheme) and current estimate (compensation on)."""
        if self.controller is not None and self.flight is not None:
            eu_int, current = self.controller.eu_int, self.controller.current
            self.controller = Controller(new.law, self.vehicle, self.flight, new.rate_hz)
            if new.scheme == old.scheme:
                self.controller.eu_int = eu_int     # same law, new gains: keep its state
            if new.law.kinematics.compensation:
                self.controller.current = current   # and the current estimate, if any
        self.supervisor.configure(supervisor_settings(new))


__all__ = ["ControlStep", "StepResult", "event_text", "supervisor_settings"]
