"""The vehicle: state intake, modes and arming, the control step and failsafes.

:class:`AutopilotCore` is sans-IO: the process shell (:mod:`autopilot.vehicle.cli`) feeds it every
decoded MAVLink message with :meth:`handle` and calls :meth:`tick` with the wall clock;
it sends through the ``send`` callback. Its clock is sim time, read from the sim's state
messages: one control step per state (LOCAL_POSITION_NED + ATTITUDE with the same
time_boot_ms), answered with HIL_ACTUATOR_CONTROLS, which is what lockstep needs.

It delegates the rest, each to one part:
- what flies when the law's assumptions fail: :mod:`autopilot.control.supervisor`;
- the commands (MAV_CMD number -> handler): :mod:`autopilot.vehicle.commands`;
- the mission, its protocol and the plans: :mod:`autopilot.vehicle.mission_service`;
- where plans are made (beside the loop): :mod:`autopilot.vehicle.planning`;
- which telemetry is due (sim time, default 10 Hz; HEARTBEAT at 1 Hz of wall time so
  link supervision works whatever the sim's speed): :mod:`autopilot.vehicle.telemetry`
  (the core builds the messages: it holds the state);
- the MAVLink parameter table: :mod:`autopilot.vehicle.parameters`;
- storing parameters and mission: :mod:`autopilot.vehicle.persistence` (through ``store``).

Plans beside the loop, and lockstep
-----------------------------------
A command that needs a plan (mission start, set current, LOITER, GUIDED, a guidance
parameter while a plan flies) asks for it; the plan is made from the state of the next
control step, at that step's sim time (as the offline runner plans at t_k from x_k), on
the planner (:mod:`autopilot.vehicle.planning`: a worker thread in the process). Until it
is ready the current reference keeps flying; a plan that fails or is refused leaves the
current one in force (and its mode: never STANDBY mid-mission) and a STATUSTEXT says why.

The step a plan is made for is *held*: its HIL_ACTUATOR_CONTROLS is sent when the plan is
ready, computed with the new plan, exactly as if planning took no time. In lockstep the
sim waits for that answer, so the run is the same whatever the planning takes (within the
sim's command timeout, 1 s by default; the planner's budget keeps plans well under it).
In real time (or at a speed-up) the sim does not wait: its next state comes first, and
the held step is dropped unanswered (the sim keeps the previous command for one step);
from then on the current reference flies until the plan is installed at the first step
after it is ready (a reference in sim time from the step it was asked for). No
lockstep detection is needed: a sim that waits is lockstep. While a step is held the
state-age failsafe does not count (the vehicle, not the sim, is late).

Sim time going backwards (a sim restart) restarts every sim-time timer: the telemetry
schedule, the law's hold between control instants, the supervisor's recovery timer, the
mission progress (the mode is planned again from the new state) and the plans asked for.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import partial
from typing import Any, Protocol

from pymavlink.dialects.v20 import common as mav

from autopilot.control.actuated import ControlPath
from autopilot.control.controller import Controller
from autopilot.control.reference import Reference
from autopilot.control.supervisor import (
    FallbackEntered,
    LawResumed,
    LawSupervisor,
    SupervisorEvent,
    SupervisorSettings,
)
from autopilot.geo import ned_to_latlon
from autopilot.link import hil, ids, statustext
from autopilot.mission.model import GeoOrigin
from autopilot.model.dynamics import State
from autopilot.model.vehicle import VehicleParams
from autopilot.vehicle import commands
from autopilot.vehicle.mission_service import MissionService, VehicleHooks
from autopilot.vehicle.modes import Mode
from autopilot.vehicle.navigation import Navigation
from autopilot.vehicle.parameters import ParamTable, build_specs
from autopilot.vehicle.planning import InlinePlanner, PlanJob, Planner, PlanOutcome
from autopilot.vehicle.settings import AutopilotSettings
from autopilot.vehicle.telemetry import TelemetrySchedule

Send = Callable[[object], None]
HilSender = Callable[[int, Sequence[float], int, int], None]
"""Sends one HIL_ACTUATOR_CONTROLS: (time_usec, controls, mode, flags)."""

CAPABILITIES = (mav.MAV_PROTOCOL_CAPABILITY_MISSION_INT | mav.MAV_PROTOCOL_CAPABILITY_MAVLINK2
                | mav.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT | mav.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
                | mav.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
                | mav.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT)


FLOAT32_MAX = 3.4028234663852886e38
PARAM_LIST_INTERVAL_S = 1.0


def _f(x: float) -> float:
    """Never put NaN or inf on the wire, nor a value a float32 field cannot hold (clipped
    to +-FLOAT32_MAX: packing it would raise)."""
    if not math.isfinite(x):
        return 0.0
    return min(max(x, -FLOAT32_MAX), FLOAT32_MAX)


@dataclass
class StepOutput:
    """What the last control step did (for telemetry and tests)."""

    t: float = 0.0
    tau_u: float = 0.0          # demanded by the flying law (N, N m)
    tau_r: float = 0.0
    tau_u_av: float = 0.0       # available: what the commands give (actuated.Command)
    tau_r_av: float = 0.0
    c0: float = 0.0             # wire channels 0, 1 (autopilot.link.hil)
    c1: float = 0.0
    s1: float = 0.0
    s2: float = 0.0
    xd: float = 0.0
    yd: float = 0.0
    vxd: float = 0.0
    vyd: float = 0.0
    axd: float = 0.0
    ayd: float = 0.0


class Store(Protocol):
    """Where parameters and the mission are kept (:mod:`autopilot.vehicle.persistence`)."""

    def save_params(self, values: dict[str, float]) -> None: ...

    def save_mission(self, items: tuple) -> None: ...


@dataclass
class _ParamChange:
    """A PARAM_SET of a guidance parameter waiting for the re-plan that checks it."""

    name: str
    value: float


@dataclass
class _PlanAsk:
    """A plan asked for: what ``mode`` flies (AUTO from ``first_item``, GUIDED to
    ``target``, LOITER about ``centre``), with ``limits`` (None: the settings'), or the
    re-plan of a guidance parameter change (``param``). ``t`` is the sim time of the step
    it is made for (None until submitted); ``epoch`` the mode plan it follows."""

    mode: Mode
    first_item: int | None = None
    target: tuple[float, float] | None = None
    centre: tuple[float, float] | None = None
    limits: Any = None
    param: _ParamChange | None = None
    epoch: int = 0
    t: float | None = None
    job: PlanJob | None = field(default=None, repr=False)
    dropped: bool = False           # superseded or cancelled: its answer is not awaited


class AutopilotCore:
    """The vehicle (system 1, component 1, MAV_TYPE_SUBMARINE), without sockets.

    Parameters
    ----------
    settings : AutopilotSettings
        Gains, rates, failsafes; changed at run time through PARAM_SET.
    vehicle : VehicleParams
        Nominal model used by the laws.
    send : callable
        Called with each outgoing pymavlink message object.
    missions : MissionService, optional
        The mission service (:mod:`autopilot.vehicle.mission_service`): the mission, the
        mission protocol, and the plans of AUTO, LOITER and GUIDED; the core attaches it.
        None limits the vehicle to analytic references.
    analytic : Reference, optional
        With ``--reference line|circle``: AUTO flies this reference instead of a mission.
    autostart : bool
        Arm and enter AUTO at the first state received.
    log : callable, optional
        Called with each event line (the STATUSTEXTs and their details).
    send_hil : callable, optional
        Sends HIL_ACTUATOR_CONTROLS, the lockstep fast path (the process shell gives a
        direct encoder; the message is the same). Default: encode with pymavlink, ``send``.
    planner : Planner, optional
        Where plans are made (:mod:`autopilot.vehicle.planning`); default
        :class:`InlinePlanner` (at once, answered at the next state or tick).
    store : Store, optional
        Keeps the parameters set at run time and the accepted mission (``--state-dir``).
    """

    def __init__(self, settings: AutopilotSettings, vehicle: VehicleParams, send: Send,
                 missions: MissionService | None = None, analytic: Reference | None = None,
                 autostart: bool = False, log: Callable[[str], None] | None = None,
                 send_hil: HilSender | None = None, planner: Planner | None = None,
                 store: Store | None = None) -> None:
        self.settings = settings
        self.vehicle = vehicle
        self.send = send
        self._send_hil: HilSender = send_hil if send_hil is not None else self._encode_hil
        self.missions = missions
        self.analytic = analytic
        self.autostart = autostart
        self.log = log or (lambda text: None)
        self.planner: Planner = planner if planner is not None else InlinePlanner()
        self.store = store
        self.mav = mav.MAVLink(None, srcSystem=ids.VEHICLE_SYSID, srcComponent=ids.VEHICLE_COMPID)
        guidance_params = missions.param_fields() if missions is not None else {}
        self.params = ParamTable(build_specs(settings, guidance_params))
        # The command line's values: what is stored is what differs from them.
        self._param_base = {sp.name: self.params.get(settings, sp.name)
                            for sp in self.params.specs}
        self.mode = Mode.STANDBY
        self.armed = False
        self.nav: Navigation | None = None
        self._nav_mode: Mode | None = None     # the mode the current nav flies
        # The same runtime wrapper the offline runner drives: law, reference, eu~.
        self.controller: Controller | None = None
        self.last_law_t: float | None = None
        # What flies when the law's assumptions fail: the fallback law, then the law again.
        self.supervisor = LawSupervisor(self._supervisor_settings(settings), vehicle)
        # law -> supervisor -> allocation -> wire commands, as offline
        self.control_path = ControlPath(vehicle, self.supervisor)
        self.interface = hil.interface_of(vehicle)
        self.sim_interface: str | None = None     # announced in the sim's HEARTBEAT
        self.sim_heard = False                    # (None once heard: an unknown code)
        self.out = StepOutput()
        # state
        self.t: float | None = None
        self.x: State | None = None
        self._lp = None
        self.last_state_wall: float | None = None
        self.state_failsafe = False
        self._last_cmd = (0.0, 0.0)
        self._last_cmd_t: float | None = None
        # plans (see the module text)
        self._want: _PlanAsk | None = None        # mode plan to make at the next state
        self._param_ask: _PlanAsk | None = None   # guidance parameter waiting for its re-plan
        self._asked: list[_PlanAsk] = []          # submitted, not answered
        self._epoch = 0                           # number of the latest mode plan asked for
        self._held: tuple[float, State] | None = None
        self._guided_target: tuple[float, float] | None = None
        self.handler_errors = 0                   # exceptions caught by the shell or here
        self._param_list_wall = -math.inf         # wall time of the last full list sent
        # ground stations
        self.gcs_last_wall: float | None = None
        self.gcs_failsafe_active = False
        self.telemetry = TelemetrySchedule(settings.telem_rate_hz)
        self.last_status = ""
        self.text_ids = statustext.TextIds()   # shared with the mission server
        if missions is not None:
            missions.attach(send, VehicleHooks(
                activate_auto=self._mission_changed, standby_after_clear=self._mission_cleared,
                statustext=self.statustext, state=lambda: self.x, origin=self._origin,
                mission_replaced=self._mission_replaced,
                plan_failed=lambda exc: self.handler_failed("trial plan", exc)),
                self.text_ids, settings.max_mission_items, planner=self.planner)

    # ------------------------------------------------------------------ helpers
    def statustext(self, text: str, severity: int = mav.MAV_SEVERITY_INFO) -> None:
        """Send STATUSTEXT (chunked as the spec says, see :mod:`autopilot.link.statustext`)
        and log it."""
        self.last_status = text
        self.log(text)
        for msg in statustext.encode(text, severity, self.text_ids):
            self.send(msg)

    @property
    def sim_ms(self) -> int:
        return int(round((self.t or 0.0) * 1000.0)) & 0xFFFFFFFF

    def _for_me(self, msg) -> bool:
        ts = getattr(msg, "target_system", 0)
        tc = getattr(msg, "target_component", 0)
        return ts in (0, ids.VEHICLE_SYSID) and tc in (0, ids.VEHICLE_COMPID)

    def handler_failed(self, where: str, exc: BaseException) -> None:
        """An exception escaped the handling of one input (``where``): count it (the
        ``hdl_err`` NAMED_VALUE_FLOAT) and say so; the vehicle keeps flying."""
        self.handler_errors += 1
        self.statustext(f"internal error in {where}: {type(exc).__name__}: {exc}"[:200],
                        mav.MAV_SEVERITY_ERROR)

    def recover_state(self, time_boot_ms: int) -> None:
        """After :meth:`on_state` raised for the state at ``time_boot_ms``: answer it with
        the last command, if it is unanswered and not held, so the sim's lockstep goes on."""
        t = time_boot_ms / 1000.0
        if self._held is None and self._last_cmd_t != t:
            self.send_command(t, *self._last_cmd)

    # ------------------------------------------------------------------ inputs
    def handle(self, msg, wall: float) -> None:
        """Process one decoded message from the network."""
        mtype = msg.get_type()
        src = msg.get_srcSystem()
        if src == ids.SIM_SYSID:
            if mtype == "HEARTBEAT":
                self._on_sim_heartbeat(msg)
            elif mtype == "LOCAL_POSITION_NED":
                self._lp = msg
            elif mtype == "ATTITUDE" and self._lp is not None \
                    and self._lp.time_boot_ms == msg.time_boot_ms:
                lp = self._lp
                self._lp = None
                self.on_state(lp.time_boot_ms, lp.x, lp.y, lp.vx, lp.vy, msg.yaw,
                              msg.yawspeed, wall)
            return
        if src == ids.VEHICLE_SYSID:
            return  # our own traffic relayed back, or another vehicle with our id
        if mtype == "HEARTBEAT":
            if msg.type == mav.MAV_TYPE_GCS:
                self.gcs_last_wall = wall
                if self.gcs_failsafe_active:
                    self.gcs_failsafe_active = False
                    self.statustext("GCS link recovered")
            return
        handler = getattr(self, f"_on_{mtype.lower()}", None)
        if handler is not None and self._for_me(msg):
            handler(msg, wall)
        elif self.missions is not None and mtype.startswith("MISSION_"):
            self.missions.handle(msg, wall)
        self._collect_plans(wall)

    def tick(self, wall: float) -> None:
        """Wall-clock duties: finished plans, heartbeat, failsafes, protocol timeouts."""
        self._collect_plans(wall)
        if self.telemetry.heartbeat_due(wall):
            self.send_heartbeat()
        if (self.last_state_wall is not None and not self.state_failsafe
                and self._held is None
                and wall - self.last_state_wall > self.settings.state_timeout_s):
            self.state_failsafe = True
            self.statustext(f"failsafe: no vehicle state for {self.settings.state_timeout_s:g} s,"
                            " actuators zeroed", mav.MAV_SEVERITY_CRITICAL)
            self.send_command(self.t or 0.0, 0.0, 0.0)
        if (self.settings.gcs_failsafe != "none" and self.gcs_last_wall is not None
                and not self.gcs_failsafe_active
                and wall - self.gcs_last_wall > self.settings.gcs_timeout_s):
            self.gcs_failsafe_active = True
            action = self.settings.gcs_failsafe
            self.statustext(f"failsafe: GCS heartbeat lost for {self.settings.gcs_timeout_s:g} s,"
                            f" {action}", mav.MAV_SEVERITY_CRITICAL)
            if action == "loiter" and self.armed and self.mode is not Mode.STANDBY:
                self.set_mode(Mode.LOITER)
            elif action == "standby":
                self.set_mode(Mode.STANDBY)
        if self.missions is not None:
            self.missions.tick(wall)

    # ------------------------------------------------------------------ state & control
    def on_state(self, time_boot_ms: int, px: float, py: float, vx: float, vy: float,
                 yaw: float, yawspeed: float, wall: float) -> None:
        """One vehicle state from the sim (LOCAL_POSITION_NED + ATTITUDE): run a step.

        Body velocities come from the NED velocity rotated by the yaw:
        u = vx cos(psi) + vy sin(psi), v = -vx sin(psi) + vy cos(psi).
        """
        if not math.isfinite(px + py + vx + vy + yaw + yawspeed):
            self.statustext("rejected non-finite vehicle state", mav.MAV_SEVERITY_WARNING)
            return
        t = time_boot_ms / 1000.0
        psi = yaw
        c, s = math.cos(psi), math.sin(psi)
        x = (px, py, psi, vx * c + vy * s, -vx * s + vy * c, yawspeed)
        self.last_state_wall = wall
        if self._held is not None:
            if t == self._held[0]:
                return          # the held state again (a re-send): its plan is not ready
            self._held = None   # the sim went on without our answer: it does not wait
        if self.state_failsafe:
            self.state_failsafe = False
            self.statustext("vehicle state recovered", mav.MAV_SEVERITY_NOTICE)
            # Re-plan only if sim time went on without us (real time: the vehicle drifted
            # under zero thrust). A wall-clock stall of a lockstep run (sim time stood
            # still, the next state is one step on) keeps the reference, so the run stays
            # the same run.
            gap = t - self.t if self.t is not None else math.inf
            if self.armed and self.mode is not Mode.STANDBY \
                    and not 0.0 <= gap <= self.settings.state_timeout_s:
                self._activate(self.mode)
        if self._last_cmd_t is not None and t == self._last_cmd_t:
            # The same state again (lockstep hold): answer with the same command.
            self.send_command(t, *self._last_cmd)
            return
        if self.t is not None and t < self.t:
            self._restart_clock()
        self.t, self.x = t, x
        if self.autostart and self._interface_refusal() is None:
            # (an actuator vehicle waits for the sim's announced interface)
            self.autostart = False
            self.arm(True)
            self.set_mode(Mode.AUTO)
        self._submit_asks(t, x)
        self._collect_plans(wall)
        if self._awaits(t):
            self._held = (t, x)     # answered when the plan is ready (module text)
            return
        self._step(t, x)

    def _step(self, t: float, x: State) -> None:
        """The control step of the state at sim time ``t``: law, command, telemetry."""
        c0, c1 = self._control(t, x)
        self.send_command(t, c0, c1)
        self._telemetry(t)

    def _restart_clock(self) -> None:
        """Sim time went backwards (the sim restarted): restart every sim-time timer and
        plan the mode again from the new state."""
        self.statustext("sim time went backwards: restarting", mav.MAV_SEVERITY_WARNING)
        self.telemetry.restart()
        self.supervisor.restart()
        self.last_law_t = None
        self._last_cmd_t = None
        self._drop_nav()
        if self.armed and self.mode is not Mode.STANDBY:
            self._activate(self.mode)

    def send_command(self, t: float, c0: float, c1: float) -> None:
        """HIL_ACTUATOR_CONTROLS answering the state at sim time ``t``: channels 0 and 1
        in the vehicle's interface (:mod:`autopilot.link.hil`: forces (N, N m), or shaft
        and rudder fractions); (0, 0) is zero thrust, rudder centred, for both."""
        self._last_cmd, self._last_cmd_t = (c0, c1), t
        self._send_hil(hil.sim_time_usec(t), hil.encode_command(self.interface, c0, c1),
                       self._base_mode(), hil.FLAG_LOCKSTEP)

    def _encode_hil(self, time_usec: int, controls: Sequence[float], mode: int,
                    flags: int) -> None:
        self.send(self.mav.hil_actuator_controls_encode(time_usec, list(controls), mode, flags))

    def _control(self, t: float, x: State) -> tuple[float, float]:
        """The wire channels 0, 1 of this state's command (:meth:`send_command`)."""
        out = self.out
        ctl = self.controller
        if not self.armed or self.mode is Mode.STANDBY or self.nav is None or ctl is None:
            out.tau_u = out.tau_r = out.tau_u_av = out.tau_r_av = out.c0 = out.c1 = 0.0
            return 0.0, 0.0                  # zero thrust, rudder centred
        if self.last_law_t is not None and t - self.last_law_t < ctl.dt - 1e-6:
            return out.c0, out.c1            # hold between control instants
        self.last_law_t = t
        cmd = self.control_path.step(ctl, t, x)
        step = cmd.step
        assert step is not None
        res, ref = step.law, step.ref
        out.t, out.xd, out.yd, out.vxd, out.vyd = t, ref.xd, ref.yd, ref.xd1, ref.yd1
        out.axd, out.ayd = ref.xd2, ref.yd2
        out.s1, out.s2 = res.s1, res.s2
        out.tau_u, out.tau_r = cmd.tau_u_dem_N, cmd.tau_r_dem_Nm
        out.tau_u_av, out.tau_r_av = cmd.tau_u_av_N, cmd.tau_r_av_Nm
        out.c0, out.c1 = cmd.c0, cmd.c1
        if step.event is not None:
            self._law_event(step.event)
        if self._nav_mode is self.mode:     # not while another mode's plan is made
            for seq in self.nav.progress(t, x[0], x[1]):
                self._item_reached(seq)
        return out.c0, out.c1

    def _on_sim_heartbeat(self, msg) -> None:
        """The sim announces its vehicle's actuator interface (:mod:`autopilot.link.hil`);
        a mismatch found while armed disarms (its commands are refused by the sim)."""
        try:
            announced = hil.interface_from_custom_mode(int(msg.custom_mode))
        except (TypeError, ValueError):
            announced = None
        if self.sim_heard and announced == self.sim_interface:
            return
        self.sim_heard, self.sim_interface = True, announced
        err = hil.pairing_error(self.interface, announced)
        if err is not None:
            self.statustext(err[:200], mav.MAV_SEVERITY_CRITICAL)
            if self.armed:
                self.arm(False)

    def _interface_refusal(self) -> str | None:
        """Why arming is refused for the sim's interface, or None. A force vehicle may arm
        before the sim's first HEARTBEAT (the contract of sims older than the marker)."""
        if not self.sim_heard and self.interface == hil.INTERFACE_FORCE:
            return None
        if not self.sim_heard:
            return ("arming refused: waiting for the sim's HEARTBEAT (its actuator "
                    "interface); this vehicle takes actuator commands")
        err = hil.pairing_error(self.interface, self.sim_interface)
        return None if err is None else f"arming refused: {err}"

    def _law_event(self, event: SupervisorEvent) -> None:
        """Tell the ground station what the supervisor did."""
        scheme = self.settings.scheme
        if isinstance(event, FallbackEntered):
            self.statustext(f"{scheme} at t={event.t_s:.2f}s: {event.status.name}, "
                            f"fallback law", mav.MAV_SEVERITY_WARNING)
            self.log(f"  reason: {event.reason}")
        elif isinstance(event, LawResumed):
            self.statustext(f"{scheme}: assumptions hold again, law resumed",
                            mav.MAV_SEVERITY_NOTICE)

    @staticmethod
    def _supervisor_settings(settings: AutopilotSettings) -> SupervisorSettings:
        # The vehicle never stops flying: policy fallback.
        return SupervisorSettings("fallback", settings.recover_s, settings.fallback)

    def _item_reached(self, seq: int) -> None:
        if self.missions is not None:
            self.missions.item_reached(seq)
        self.send(self.mav.mission_item_reached_encode(seq))
        self.statustext(f"waypoint {seq} reached")
        if self.nav is not None and self.missions is not None:
            self.missions.executor_at(self.nav.current_seq)
        self._sync_executor()
        self.send_mission_current()
        if self.nav is not None and self.nav.finished:
            self.statustext("mission complete, loitering at its end")

    def _sync_executor(self) -> None:
        if self.missions is not None:
            finished = self.nav is not None and self.nav.finished and self.mode is Mode.AUTO
            active = self.armed and self.mode is Mode.AUTO and self.nav is not None
            self.missions.executor_moved(finished, active)

    # ------------------------------------------------------------------ mission service hooks
    def _mission_changed(self, first_item: int) -> None:
        """The mission or its current item changed: flying AUTO, plan again from it."""
        if self.armed and self.mode is Mode.AUTO:
            self._activate(Mode.AUTO, first_item=first_item)

    def _mission_cleared(self) -> None:
        """The mission was cleared: flying it in AUTO, stop (STANDBY) and say so."""
        if self.mode is Mode.AUTO and self.analytic is None:
            self.statustext("mission cleared while in AUTO: STANDBY", mav.MAV_SEVERITY_WARNING)
            self.set_mode(Mode.STANDBY)

    def _mission_replaced(self, items: tuple) -> None:
        if self.store is not None:
            self.store.save_mission(items)

    def _origin(self) -> GeoOrigin:
        return GeoOrigin(self.settings.origin_lat_deg, self.settings.origin_lon_deg)

    def _has_mission(self) -> bool:
        return self.missions is not None and self.missions.has_mission

    # ------------------------------------------------------------------ modes
    def arm(self, on: bool) -> int:
        """Arm or disarm; returns a MAV_RESULT."""
        if on == self.armed:
            return mav.MAV_RESULT_ACCEPTED
        if on and (self.x is None or self.state_failsafe):
            self.statustext("arming refused: no vehicle state", mav.MAV_SEVERITY_WARNING)
            return mav.MAV_RESULT_TEMPORARILY_REJECTED
        refusal = self._interface_refusal() if on else None
        if refusal is not None:
            self.statustext(refusal[:200], mav.MAV_SEVERITY_WARNING)
            return mav.MAV_RESULT_DENIED if self.sim_heard \
                else mav.MAV_RESULT_TEMPORARILY_REJECTED
        self.armed = on
        self.statustext("armed" if on else "disarmed")
        if on and self.mode is not Mode.STANDBY:
            self._activate(self.mode)
        if not on:
            self.mode = Mode.STANDBY
            self._drop_nav()
        self.send_heartbeat()
        self._sync_executor()
        return mav.MAV_RESULT_ACCEPTED

    def set_mode(self, mode: Mode) -> int:
        """Switch mode; returns a MAV_RESULT. The mode's plan is made beside the loop; if
        it fails, the mode that flies goes on (a STATUSTEXT says why)."""
        if mode is Mode.AUTO and self.analytic is None and not self._has_mission():
            self.statustext("AUTO refused: no mission", mav.MAV_SEVERITY_WARNING)
            return mav.MAV_RESULT_DENIED
        if mode in (Mode.LOITER, Mode.GUIDED) and self.missions is None:
            return mav.MAV_RESULT_UNSUPPORTED
        if mode in (Mode.LOITER, Mode.GUIDED) and self.x is None:
            return mav.MAV_RESULT_TEMPORARILY_REJECTED
        changed = mode is not self.mode
        self.mode = mode
        if changed and mode is Mode.GUIDED:
            self._guided_target = None       # GUIDED by mode change: hold where it is
        if self.armed and mode is not Mode.STANDBY:
            if changed or (self.nav is None and self._want is None):
                self._activate(mode)
        elif mode is Mode.STANDBY:
            self._drop_nav()
        if changed:
            self.statustext(f"mode {mode.name}")
            self.send_heartbeat()
            self._sync_executor()
        return mav.MAV_RESULT_ACCEPTED

    # ------------------------------------------------------------------ plans
    def _activate(self, mode: Mode, first_item: int | None = None,
                  target: tuple[float, float] | None = None) -> None:
        """Ask for the plan of ``mode``, made from the state of the next control step.

        A command arrives between states; planning from the last state would start the
        reference one step in the past (the offline runner plans at t_k from x_k and runs
        the law at t_k). Until the plan is installed the previous one, if any, keeps
        flying. While a step is held, the plan is made from the held state at once.
        """
        self._epoch += 1
        for ask in self._asked:
            if ask.param is None:
                ask.dropped = True          # superseded: its answer is not awaited
                if ask.job is not None:
                    ask.job.cancel()
        self._want = _PlanAsk(mode, first_item, target, epoch=self._epoch)
        if self._held is not None:
            self._submit_asks(*self._held)

    def _plan_active(self) -> bool:
        """Whether a plan of the mission service flies (or is being made): what a guidance
        parameter must keep feasible."""
        return (self.missions is not None and self.armed and self.mode is not Mode.STANDBY
                and not (self.mode is Mode.AUTO and self.analytic is not None))

    def _submit_asks(self, t: float, x: State) -> None:
        """Submit the plans asked for, from state ``x`` at sim time ``t``."""
        want, self._want = self._want, None
        if want is not None and self.armed and want.mode is self.mode:
            self._submit(want, t, x)
        ask = self._param_ask
        if ask is not None and ask.t is None:
            if self._plan_active():
                ask.mode, ask.epoch = self.mode, self._epoch
                if self.mode is Mode.LOITER and self._nav_mode is Mode.LOITER:
                    # the same circle's centre, whatever the new radius
                    ask.centre = getattr(self.nav, "fixed_target", None)
                self._submit(ask, t, x)
            else:                           # nothing flies any more: nothing to check
                self._param_ask = None
                self._param_done(ask, PlanOutcome(cancelled=True))

    def _submit(self, ask: _PlanAsk, t: float, x: State) -> None:
        ask.t = t
        try:
            work = self._plan_work(ask, t, x)
        except ValueError as exc:
            self._plan_answer(ask, PlanOutcome(error=exc))
            return
        ask.job = PlanJob(work, lambda outcome: self._plan_answer(ask, outcome),
                          ask.mode.name)
        self._asked.append(ask)
        if not self.planner.submit(ask.job):
            self._asked.remove(ask)
            self._plan_answer(ask, PlanOutcome(error=RuntimeError("planner busy")))

    def _plan_work(self, ask: _PlanAsk, t: float, x: State) -> Callable[[], Navigation]:
        """The function that makes the plan of ``ask`` (its inputs taken now)."""
        mode = ask.mode
        if mode is Mode.AUTO and self.analytic is not None:
            return partial(Navigation, self.analytic, t0=t, label="analytic")
        if self.missions is None:
            raise ValueError("no mission service")
        limits = ask.limits
        if mode is Mode.AUTO:
            return self.missions.plan_job("auto", t, x, first_item=ask.first_item,
                                          limits=limits)
        if mode is Mode.LOITER:
            return self.missions.plan_job("loiter", t, x, centre=ask.centre, limits=limits)
        if mode is Mode.GUIDED:
            # The last GUIDED target survives a re-plan (state failsafe recovery).
            target = ask.target or self._guided_target or (x[0], x[1])
            self._guided_target = target
            return self.missions.plan_job("goto", t, x, target=target, limits=limits)
        raise ValueError(f"{mode.name} flies no plan")

    def _awaits(self, t: float) -> bool:
        """Whether a plan made for the step at sim time ``t`` is still being made."""
        return any(ask.t == t and not ask.dropped for ask in self._asked)

    def _collect_plans(self, wall: float) -> None:
        """Take the finished plans; answer a held step whose plans are all in."""
        self.planner.poll()
        if self._held is not None and not self._awaits(self._held[0]):
            t, x = self._held
            self._held = None
            self.last_state_wall = wall     # the sim waited for us: its state is current
            self._step(t, x)

    def _plan_answer(self, ask: _PlanAsk, outcome: PlanOutcome) -> None:
        """A plan is finished (on the loop's thread): install it, or say why not."""
        if ask in self._asked:
            self._asked.remove(ask)
        if ask.param is not None:
            self._param_done(ask, outcome)
            return
        if ask.dropped or outcome.cancelled:
            return
        if outcome.error is not None:
            self._plan_failed(ask.mode, outcome.error)
        elif self.armed and self.mode is ask.mode:
            self._install(ask.mode, outcome.value)

    def _plan_failed(self, mode: Mode, exc: BaseException) -> None:
        """A plan failed: the one that flies goes on, in its mode."""
        if not isinstance(exc, ValueError):     # GuidanceError, MissionError are ValueErrors
            self.handler_failed(f"{mode.name} plan", exc)
        self.statustext(f"{mode.name}: cannot plan: {exc}"[:200], mav.MAV_SEVERITY_ERROR)
        flying = self._nav_mode if self.nav is not None and self._nav_mode else Mode.STANDBY
        if self.mode is not flying and self.mode is mode:
            self.mode = flying
            self.statustext(f"mode {flying.name} goes on", mav.MAV_SEVERITY_WARNING)
            self.send_heartbeat()
            self._sync_executor()

    def _install(self, mode: Mode, nav: Navigation) -> None:
        """Fly ``nav`` in ``mode`` from the next control step: new law state."""
        self.nav = nav
        self._nav_mode = mode
        self.controller = Controller(self.settings.law, self.vehicle, nav, self.settings.rate_hz)
        self.last_law_t = None
        self.supervisor.restart()
        if mode is Mode.AUTO and self.missions is not None:
            self.missions.executor_at(nav.current_seq)
        self._sync_executor()

    def _drop_nav(self) -> None:
        """Stop flying: no plan, none asked for; a held step is answered with zeros."""
        self.nav = None
        self._nav_mode = None
        self.controller = None
        self._want = None
        self._epoch += 1
        for ask in self._asked:
            if ask.param is None:
                ask.dropped = True
                if ask.job is not None:
                    ask.job.cancel()
        if self._held is not None:
            t, x = self._held
            self._held = None
            self._step(t, x)

    # ------------------------------------------------------------------ commands
    def _ack(self, msg, command: int, result: int) -> None:
        self.send(self.mav.command_ack_encode(command, result, 0, 0, msg.get_srcSystem(),
                                              msg.get_srcComponent()))

    def _on_command_long(self, msg, wall: float) -> None:
        p = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7)
        self._ack(msg, msg.command, commands.execute(self, msg.command, p, frame=None))
        self._flush_after_ack()

    def _on_command_int(self, msg, wall: float) -> None:
        p = (msg.param1, msg.param2, msg.param3, msg.param4, float(msg.x), float(msg.y), msg.z)
        self._ack(msg, msg.command, commands.execute(self, msg.command, p, frame=msg.frame))
        self._flush_after_ack()

    def _flush_after_ack(self) -> None:
        # A requested message follows its COMMAND_ACK, as the command protocol expects.
        for msgid in self.telemetry.take_requested():
            self._emit(msgid)

    def start_mission(self, first_item: int | None) -> int:
        """MISSION_START: enter AUTO from ``first_item`` (None: the current item); returns
        the MAV_RESULT. Needs a mission (or the analytic reference) and an armed vehicle."""
        if self.analytic is None and not self._has_mission():
            return mav.MAV_RESULT_DENIED
        if first_item is not None and self.analytic is None:
            assert self.missions is not None        # _has_mission()
            if not self.missions.start_from(first_item):
                return mav.MAV_RESULT_DENIED
        if not self.armed:
            return mav.MAV_RESULT_DENIED
        self.mode = Mode.AUTO
        self._activate(Mode.AUTO, first_item=first_item)
        self.statustext("mission started")
        self.send_heartbeat()
        return mav.MAV_RESULT_ACCEPTED

    def set_mission_current(self, seq: float, reset: float) -> int:
        """DO_SET_MISSION_CURRENT (param1 ``seq``, param2 ``reset``): the mission server's
        answer, or MAV_RESULT_UNSUPPORTED without a mission service."""
        if self.missions is None:
            return mav.MAV_RESULT_UNSUPPORTED
        return self.missions.do_set_mission_current(seq, reset)

    @property
    def can_navigate(self) -> bool:
        """Whether LOITER, GUIDED and go-to can be planned (a mission service is there)."""
        return self.missions is not None

    def goto(self, north: float, east: float, what: str = "target") -> int:
        """Enter GUIDED towards (north, east) in metres; a target beyond the range limit is
        MAV_RESULT_DENIED, with a STATUSTEXT naming ``what``."""
        if self.missions is None:
            return mav.MAV_RESULT_UNSUPPORTED
        if self.x is None:
            return mav.MAV_RESULT_TEMPORARILY_REJECTED
        try:
            north, east = self.missions.check_target(north, east, what)
        except ValueError as exc:       # GuidanceError
            self.statustext(f"GUIDED refused: {exc}"[:200], mav.MAV_SEVERITY_WARNING)
            return mav.MAV_RESULT_DENIED
        changed = self.mode is not Mode.GUIDED
        self.mode = Mode.GUIDED
        self._guided_target = (north, east)
        if self.armed:
            self._activate(Mode.GUIDED, target=(north, east))
        self.statustext(f"GUIDED to N {north:.1f} m, E {east:.1f} m")
        if changed:
            self.send_heartbeat()
        return mav.MAV_RESULT_ACCEPTED

    def _on_set_position_target_local_ned(self, msg, wall: float) -> None:
        if msg.coordinate_frame != mav.MAV_FRAME_LOCAL_NED:
            return
        if msg.type_mask & 0b11 or not (math.isfinite(msg.x) and math.isfinite(msg.y)):
            return  # position not given
        self.goto(msg.x, msg.y, "SET_POSITION_TARGET_LOCAL_NED x, y")

    def _on_set_mode(self, msg, wall: float) -> None:
        if msg.target_system not in (0, ids.VEHICLE_SYSID):
            return
        mode = Mode.from_custom(msg.custom_mode)
        if mode is not None and msg.base_mode & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            self.set_mode(mode)

    # ------------------------------------------------------------------ telemetry
    def _telemetry(self, t: float) -> None:
        for msgid in self.telemetry.due(t):
            self._emit(msgid)

    def _base_mode(self) -> int:
        base = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if self.armed:
            base |= mav.MAV_MODE_FLAG_SAFETY_ARMED
        if self.mode is Mode.AUTO:
            base |= mav.MAV_MODE_FLAG_AUTO_ENABLED
        if self.mode is Mode.GUIDED:
            base |= mav.MAV_MODE_FLAG_GUIDED_ENABLED
        return base

    def send_heartbeat(self) -> None:
        if self.state_failsafe or self.gcs_failsafe_active:
            status = mav.MAV_STATE_CRITICAL
        elif self.armed:
            status = mav.MAV_STATE_ACTIVE
        else:
            status = mav.MAV_STATE_STANDBY
        self.send(self.mav.heartbeat_encode(mav.MAV_TYPE_SUBMARINE, mav.MAV_AUTOPILOT_GENERIC,
                                            self._base_mode(), int(self.mode), status))

    def send_mission_current(self) -> None:
        """MISSION_CURRENT: the mission service's, or "no mission" without one."""
        if self.missions is not None:
            self.send(self.missions.mission_current_msg())
            return
        self.send(self.mav.mission_current_encode(0, 0xFFFF, mav.MISSION_STATE_NO_MISSION,
                                                  1 if self.mode is Mode.AUTO else 0))

    def _emit(self, msgid: int) -> None:
        m = self.mav
        ms = self.sim_ms
        x = self.x
        o = self.out
        s = self.settings
        if msgid == mav.MAVLINK_MSG_ID_HEARTBEAT:
            self.send_heartbeat()
        elif msgid == mav.MAVLINK_MSG_ID_SYS_STATUS:
            sensors = (mav.MAV_SYS_STATUS_SENSOR_3D_GYRO | mav.MAV_SYS_STATUS_SENSOR_GPS
                       | mav.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS | mav.MAV_SYS_STATUS_PREARM_CHECK)
            health = 0 if self.state_failsafe else sensors
            if self.x is None or self._interface_refusal() is not None:
                health &= ~mav.MAV_SYS_STATUS_PREARM_CHECK      # arming would be refused
            self.send(m.sys_status_encode(sensors, sensors, health, 0, 0xFFFF, -1, -1,
                                          0, 0, 0, 0, 0, 0))
        elif msgid == mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            self.send(m.autopilot_version_encode(CAPABILITIES, 0x00010000, 0, 0, 0,
                                                 b"\0" * 8, b"\0" * 8, b"\0" * 8, 0, 0, 0))
        elif msgid == mav.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN:
            self.send(m.gps_global_origin_encode(int(round(s.origin_lat_deg * 1e7)),
                                                 int(round(s.origin_lon_deg * 1e7)), 0,
                                                 int(round((self.t or 0.0) * 1e6))))
        elif msgid == mav.MAVLINK_MSG_ID_HOME_POSITION:
            self.send(m.home_position_encode(int(round(s.origin_lat_deg * 1e7)),
                                             int(round(s.origin_lon_deg * 1e7)), 0,
                                             0.0, 0.0, 0.0, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0,
                                             int(round((self.t or 0.0) * 1e6))))
        elif msgid == mav.MAVLINK_MSG_ID_MISSION_CURRENT:
            self.send_mission_current()
        elif x is None:
            return
        elif msgid == mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED:
            c, sn = math.cos(x[2]), math.sin(x[2])
            self.send(m.local_position_ned_encode(ms, _f(x[0]), _f(x[1]), 0.0,
                                                  _f(x[3] * c - x[4] * sn),
                                                  _f(x[3] * sn + x[4] * c), 0.0))
        elif msgid == mav.MAVLINK_MSG_ID_ATTITUDE:
            self.send(m.attitude_encode(ms, 0.0, 0.0, _f(x[2]), 0.0, 0.0, _f(x[5])))
        elif msgid == mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT:
            lat, lon = ned_to_latlon(x[0], x[1], s.origin_lat_deg, s.origin_lon_deg)
            c, sn = math.cos(x[2]), math.sin(x[2])
            vx, vy = x[3] * c - x[4] * sn, x[3] * sn + x[4] * c
            hdg = int(round(math.degrees(x[2]) % 360.0 * 100)) % 36000
            self.send(m.global_position_int_encode(ms, int(round(lat * 1e7)),
                                                   int(round(lon * 1e7)), 0, 0,
                                                   int(round(_f(vx) * 100)),
                                                   int(round(_f(vy) * 100)), 0, hdg))
        elif msgid == mav.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED:
            if self.nav is None:
                return
            mask = (mav.POSITION_TARGET_TYPEMASK_Z_IGNORE | mav.POSITION_TARGET_TYPEMASK_VZ_IGNORE
                    | mav.POSITION_TARGET_TYPEMASK_AZ_IGNORE
                    | mav.POSITION_TARGET_TYPEMASK_YAW_IGNORE
                    | mav.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE)
            self.send(m.position_target_local_ned_encode(
                ms, mav.MAV_FRAME_LOCAL_NED, mask, _f(o.xd), _f(o.yd), 0.0, _f(o.vxd), _f(o.vyd),
                0.0, _f(o.axd), _f(o.ayd), 0.0, 0.0, 0.0))
        elif msgid == mav.MAVLINK_MSG_ID_NAV_CONTROLLER_OUTPUT:
            if self.nav is None or self.t is None:
                return
            tx, ty = self.nav.target(self.t)
            dist = math.hypot(tx - x[0], ty - x[1])
            bearing = int(round(self.nav.bearing_deg(self.t, x[0], x[1]))) % 360
            nav_bearing = int(round(math.degrees(math.atan2(o.vyd, o.vxd)))) \
                if math.hypot(o.vxd, o.vyd) > 1e-6 else bearing
            self.send(m.nav_controller_output_encode(
                0.0, 0.0, nav_bearing, bearing, min(int(dist), 65535), 0.0, 0.0,
                _f(self.nav.cross_track(self.t, x[0], x[1]))))
        elif msgid == mav.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT:
            for name, value in ((b"s1", o.s1), (b"s2", o.s2), (b"tau_u", o.tau_u),
                                (b"tau_r", o.tau_r), (b"tau_u_dem", o.tau_u),
                                (b"tau_u_av", o.tau_u_av), (b"tau_r_dem", o.tau_r),
                                (b"tau_r_av", o.tau_r_av),
                                (b"hdl_err", float(self.handler_errors))):
                self.send(m.named_value_float_encode(ms, name, _f(value)))

    # ------------------------------------------------------------------ parameters
    def _param_value(self, name: str) -> object:
        return self.mav.param_value_encode(name.encode(), self.params.get(self.settings, name),
                                           mav.MAV_PARAM_TYPE_REAL32, len(self.params),
                                           self.params.index[name])

    def _on_param_request_list(self, msg, wall: float) -> None:
        """The whole table, at most once per PARAM_LIST_INTERVAL_S of wall time: requests
        inside that window are answered by the list just sent (it goes to every peer), so
        a flood of requests costs one list, not one each."""
        if 0.0 <= wall - self._param_list_wall < PARAM_LIST_INTERVAL_S:
            return
        self._param_list_wall = wall
        for spec in self.params.specs:
            self.send(self._param_value(spec.name))

    def _on_param_request_read(self, msg, wall: float) -> None:
        name = msg.param_id if isinstance(msg.param_id, str) else msg.param_id.decode()
        name = name.rstrip("\0")
        if msg.param_index >= 0:
            if msg.param_index < len(self.params):
                self.send(self._param_value(self.params.specs[msg.param_index].name))
        elif name in self.params.by_name:
            self.send(self._param_value(name))

    def _on_param_set(self, msg, wall: float) -> None:
        """PARAM_SET: a value outside the parameter's range, or one that makes the plan
        that flies infeasible, is refused (PARAM_VALUE with the old value + STATUSTEXT).
        A guidance parameter while a plan flies is checked by planning again with it (from
        the next state, beside the loop): answered when that plan is made, and installed."""
        name = msg.param_id if isinstance(msg.param_id, str) else msg.param_id.decode()
        name = name.rstrip("\0")
        if name not in self.params.by_name:
            self.statustext(f"unknown parameter {name}", mav.MAV_SEVERITY_WARNING)
            return
        value = float(msg.param_value)
        new, err = self.params.set(self.settings, name, value)
        waiting = self._param_ask.param if self._param_ask is not None else None
        if err is None and waiting is not None:
            if (waiting.name, waiting.value) == (name, value):
                return                      # a retry: answered when its check is done
            if new.guidance != self.settings.guidance:
                err = f"{name}: busy checking {waiting.name} against the plan; set it again"
        if err is not None:
            self.statustext(f"refused {err}"[:200], mav.MAV_SEVERITY_WARNING)
        elif new.guidance != self.settings.guidance and self._plan_active():
            self._param_ask = _PlanAsk(self.mode, limits=new.guidance,
                                       param=_ParamChange(name, value))
            if self._held is not None:
                self._submit_asks(*self._held)
            return
        else:
            self._commit_settings(new)
        self.send(self._param_value(name))

    def _param_done(self, ask: _PlanAsk, outcome: PlanOutcome) -> None:
        """The re-plan checking a guidance parameter is finished: set it or refuse it."""
        if self._param_ask is ask:
            self._param_ask = None
        change = ask.param
        assert change is not None
        new, err = self.params.set(self.settings, change.name, change.value)
        if err is None and outcome.error is not None:
            if not isinstance(outcome.error, ValueError):
                self.handler_failed(f"{change.name} re-plan", outcome.error)
            err = (f"{change.name} {change.value:g}: the {ask.mode.name} plan cannot be "
                   f"flown with it: {outcome.error}")
        if err is not None:
            self.statustext(f"refused {err}"[:200], mav.MAV_SEVERITY_WARNING)
        else:
            self._commit_settings(new)
            if outcome.ok and ask.epoch == self._epoch and self.armed \
                    and self.mode is ask.mode:
                self._install(ask.mode, outcome.value)
        self.send(self._param_value(change.name))

    def _commit_settings(self, new: AutopilotSettings) -> None:
        self.apply_settings(new)
        if self.store is not None:
            self.store.save_params(self.changed_params())

    def changed_params(self) -> dict[str, float]:
        """The parameters whose values differ from the command line's (what is stored)."""
        return {sp.name: v for sp in self.params.specs
                if (v := self.params.get(self.settings, sp.name)) != self._param_base[sp.name]}

    def restore_params(self, values: dict[str, float]) -> list[str]:
        """Set stored parameter values (at start, before any state), all or none: returns
        why each one that could not be set was refused (unknown, out of range, invalid
        together with the others), and changes nothing then. Values are applied in table
        order, again while that sets more of them (one may be valid only after another,
        e.g. a speed range and the cruise speed)."""
        todo = dict(values)
        problems: dict[str, str] = {}
        settings = self.settings
        progress = True
        while todo and progress:
            progress = False
            for spec in self.params.specs:
                if spec.name not in todo:
                    continue
                new, err = self.params.set(settings, spec.name, float(todo[spec.name]))
                if err is None:
                    settings = new
                    del todo[spec.name]
                    problems.pop(spec.name, None)
                    progress = True
                else:
                    problems[spec.name] = err
        for name in todo:
            if name not in self.params.by_name:
                problems[name] = f"{name}: no such parameter"
        if todo:
            return [problems[name] for name in todo]
        self.apply_settings(settings)
        return []

    def apply_settings(self, new: AutopilotSettings) -> None:
        """Take new settings at once: recompile the law, keep the integral and the plan."""
        old = self.settings
        self.settings = new
        if self.controller is not None and self.nav is not None:
            eu_int, current = self.controller.eu_int, self.controller.current
            self.controller = Controller(new.law, self.vehicle, self.nav, new.rate_hz)
            if new.scheme == old.scheme:
                self.controller.eu_int = eu_int     # same law, new gains: keep its state
            if new.law.kinematics.compensation:
                self.controller.current = current   # and the current estimate, if any
        if new.scheme != old.scheme:
            self.statustext(f"law {new.scheme}")
        self.telemetry.set_rate(new.telem_rate_hz)
        self.supervisor.configure(self._supervisor_settings(new))
        if self.missions is not None and new.guidance is not old.guidance:
            self.missions.set_limits(new.guidance)
