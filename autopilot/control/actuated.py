"""The actuated control step: law -> supervisor -> allocation -> wire commands.

One implementation, driven by the offline runner (:mod:`experiments.runner`) and by the
vehicle (:mod:`autopilot.vehicle.core`), so the two fly the same commands:

1. the law runs under its supervisor (:class:`autopilot.control.supervisor.LawSupervisor`:
   the law, the fallback law while its assumptions fail, or nothing after policy stop);
2. the demanded (tau_u, tau_r) become what the vehicle's interface takes
   (:mod:`autopilot.link.hil` describes the wire):

   - an actuator vehicle (``VehicleParams.actuators``): shaft speed and rudder fractions by
     :func:`autopilot.control.allocation.allocate` with the nominal actuator model at the
     surge speed through the water where the laws estimate the current (current
     compensation: ``u - uc`` with the estimate the law step used,
     :meth:`~autopilot.control.controller.Controller.water_surge_m_s`), else at the
     measured surge speed ``u`` (over ground): rudder moment and thrust depend on the
     water's speed past the hull, so in a current the ground speed puts the authority off by
     ``(u_r / u)^2``;
   - a force vehicle: the forces themselves, clipped to ``tau_u_max_N`` / ``tau_r_max_Nm``
     (None: unlimited), which is what its plant applies;

3. saturation is explicit: each channel reports :class:`Saturation`, and the law's integrals
   do not wind up (:meth:`autopilot.control.controller.Controller.limit_integral` after a
   step the law flew: conditional integration of eu~ and of the current estimate's body-x
   component on the surge channel, the estimate's body-y integration closed after a yaw
   saturation; the laws' yaw
   channel has no integral of its own; :meth:`~autopilot.control.controller.Controller.
   hold_integrals` after a step the fallback law flew). :class:`Command` says how much was
   demanded and how much was available: ``tau_*_av`` is what the commands give in the
   nominal actuator model, the demand itself when the channel is not saturated, the limit
   on the demand's side when it is.

Zero thrust: :meth:`ControlPath.idle` (STANDBY, disarmed, no plan) and the step after policy
stop command the shaft to 0 and the rudder to centre directly, not an allocation of
``tau_u = 0`` (which, moving forward, would be the propeller's zero-thrust speed, not a
stopped shaft). Nothing is ever NaN or inf: the laws and the allocation return zeros with a
status for non-finite input.
"""

from __future__ import annotations

from typing import NamedTuple

from autopilot.control.allocation import Saturation, allocate
from autopilot.control.controller import Controller
from autopilot.control.supervisor import LawSupervisor, Source, SupervisedStep
from autopilot.link.hil import INTERFACE_ACTUATORS, INTERFACE_FORCE
from autopilot.model.dynamics import State
from autopilot.model.vehicle import VehicleParams


class Command(NamedTuple):
    """One control step's wire commands and what they mean.

    c0, c1 : float
        HIL_ACTUATOR_CONTROLS channels 0 and 1 before normalisation: (tau_u N, tau_r N m) for
        a force vehicle, (shaft fraction, rudder fraction) in [-1, 1] for an actuator vehicle.
    tau_u_dem_N, tau_r_dem_Nm : float
        What the flying law demanded (0 when idle or stopped).
    tau_u_av_N, tau_r_av_Nm : float
        What the commands give (nominal actuator model or force limits).
    surge_saturation, yaw_saturation : Saturation
        Whether each channel's demand was beyond what was available, and on which side.
    step : SupervisedStep or None
        The supervised law step (None for :meth:`ControlPath.idle`).
    """

    c0: float
    c1: float
    tau_u_dem_N: float
    tau_u_av_N: float
    tau_r_dem_Nm: float
    tau_r_av_Nm: float
    surge_saturation: Saturation
    yaw_saturation: Saturation
    step: SupervisedStep | None


IDLE = Command(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, Saturation.NONE, Saturation.NONE, None)


def _clip(tau: float, limit: float | None) -> tuple[float, Saturation]:
    if limit is None:
        return tau, Saturation.NONE
    if tau > limit:
        return limit, Saturation.HIGH
    if tau < -limit:
        return -limit, Saturation.LOW
    return tau, Saturation.NONE


class ControlPath:
    """Law -> supervisor -> allocation -> wire commands for one nominal vehicle.

    Parameters
    ----------
    vehicle : VehicleParams
        The nominal vehicle: its ``actuators`` (or force limits) define the interface and
        the allocation.
    supervisor : LawSupervisor
        What flies when the law's assumptions fail (the caller keeps configuring and
        restarting it).
    """

    def __init__(self, vehicle: VehicleParams, supervisor: LawSupervisor) -> None:
        self.vehicle = vehicle
        self.supervisor = supervisor
        self._act = vehicle.actuators
        self.interface = INTERFACE_ACTUATORS if self._act is not None else INTERFACE_FORCE

    def idle(self) -> Command:
        """Zero thrust, rudder centred (force vehicles: zero forces)."""
        return IDLE

    def step(self, law: Controller, t: float, x: State) -> Command:
        """One control step at sim time ``t`` (s) on the measured state ``x``.

        The law (under the supervisor) demands (tau_u, tau_r); they are allocated at the
        surge speed through the water the law assumed (the measured ``x[3]`` without current
        compensation); the law's integrals are limited against this command's saturation
        (module text).
        """
        step = self.supervisor.step(law, t, x)
        if step.source is Source.STOPPED:
            return Command(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, Saturation.NONE, Saturation.NONE,
                           step)
        act = self._act
        if act is not None:
            a = allocate(act, step.tau_u, step.tau_r, law.water_surge_m_s(x))
            cmd = Command(a.shaft_cmd, a.rudder_cmd, a.tau_u_demand_N, a.tau_u_N,
                          a.tau_r_demand_Nm, a.tau_r_Nm, a.surge_saturation,
                          a.yaw_saturation, step)
        else:
            tu, su = _clip(step.tau_u, self.vehicle.tau_u_max_N)
            tr, sr = _clip(step.tau_r, self.vehicle.tau_r_max_Nm)
            cmd = Command(tu, tr, step.tau_u, tu, step.tau_r, tr, su, sr, step)
        if step.source is Source.LAW:
            law.limit_integral(cmd.surge_saturation, cmd.yaw_saturation)
        else:
            law.hold_integrals()
        return cmd


__all__ = ["IDLE", "Command", "ControlPath"]
