"""The vehicle: a coordinator of its parts, without sockets.

:class:`AutopilotCore` is sans-IO: the process shell (:mod:`autopilot.vehicle.cli`) feeds it
every decoded MAVLink message with :meth:`~AutopilotCore.handle` and calls
:meth:`~AutopilotCore.tick` with the wall clock; it sends through the ``send`` callback.
Its clock is sim time, read from the sim's state messages: one control step per state
(LOCAL_POSITION_NED + ATTITUDE with the same time_boot_ms), answered with
HIL_ACTUATOR_CONTROLS, which is what lockstep needs.

The core itself keeps the modes and arming (STANDBY, AUTO, GUIDED, LOITER), runs the
control step of each state, installs the flight plans that are made, and wires the parts,
each of which does one job and is tested alone: message routing
(:mod:`~autopilot.vehicle.dispatch`), failsafes (:mod:`~autopilot.vehicle.failsafes`), the
actuator interface check (:mod:`~autopilot.vehicle.sim_interface`), the plans asked for and
the step held for them (:mod:`~autopilot.vehicle.plan_requests`, made by
:mod:`~autopilot.vehicle.planning`: a worker process in ``auv-autopilot``), the law over the
flight plan (:mod:`~autopilot.vehicle.control_step`), commands
(:mod:`~autopilot.vehicle.command_messages`, :mod:`~autopilot.vehicle.commands`), the
mission (:mod:`~autopilot.vehicle.mission_service`), parameters
(:mod:`~autopilot.vehicle.param_protocol`, :mod:`~autopilot.vehicle.parameters`), telemetry
(:mod:`~autopilot.vehicle.telemetry`: what is due; :mod:`~autopilot.vehicle.
telemetry_messages`: what each says), and storage (:mod:`~autopilot.vehicle.persistence`).

A step whose plan is being made is held and answered when the plan is in, so lockstep runs
are the same whatever planning takes; in real time the sim does not wait and the held step
goes unanswered (:mod:`~autopilot.vehicle.plan_requests`). While a step is held the
state-age failsafe does not count (the vehicle, not the sim, is late). Sim time going
backwards (a sim restart) restarts every sim-time timer: the telemetry schedule, the law's
hold between control instants, the supervisor's recovery timer, the mission progress (the
mode is planned again from the new state) and the plans asked for.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

from pymavlink.dialects.v20 import common as mav

from autopilot.control.reference import Reference
from autopilot.control.supervisor import SupervisorEvent
from autopilot.link import hil, ids, statustext
from autopilot.mission.model import GeoOrigin
from autopilot.model.dynamics import State
from autopilot.model.vehicle import VehicleParams
from autopilot.vehicle.command_messages import CommandMessages
from autopilot.vehicle.control_step import ControlStep, event_text
from autopilot.vehicle.dispatch import Dispatcher
from autopilot.vehicle.failsafes import Failsafes
from autopilot.vehicle.flight import FlightPlan
from autopilot.vehicle.mission_service import MissionService, VehicleHooks
from autopilot.vehicle.modes import Mode
from autopilot.vehicle.navigation_step import NavigationStep
from autopilot.vehicle.param_protocol import ParamProtocol
from autopilot.vehicle.parameters import ParamTable, build_specs
from autopilot.vehicle.persistence import Store
from autopilot.vehicle.plan_requests import ParamChange, PlanAsk, PlanRequests
from autopilot.vehicle.planning import InlinePlanner, Planner, PlanOutcome
from autopilot.vehicle.settings import AutopilotSettings
from autopilot.vehicle.sim_interface import SimInterface
from autopilot.vehicle.telemetry import TelemetrySchedule
from autopilot.vehicle.telemetry_messages import (
    TelemetryMessages,
    base_mode,
    heartbeat,
    no_mission_current,
)

Send = Callable[[object], None]
HilSender = Callable[[int, Sequence[float], int, int], None]
"""Sends one HIL_ACTUATOR_CONTROLS: (time_usec, controls, mode, flags)."""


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
        self.mode = Mode.STANDBY
        self.armed = False
        # law -> supervisor -> allocation -> wire commands over the flight plan, as offline
        self.steps = ControlStep(settings, vehicle)
        self.sim = SimInterface(hil.interface_of(vehicle))
        self.interface = self.sim.own
        self.t: float | None = None
        self.x: State | None = None
        self.failsafes = Failsafes()
        self.navigation = NavigationStep(self, settings.nav_mode, settings.navigation)
        self._last_cmd = (0.0, 0.0)
        self._last_cmd_t: float | None = None
        self.plans = PlanRequests(self, self.planner, missions, analytic)
        self.handler_errors = 0                   # exceptions caught by the shell or here
        self.telemetry = TelemetrySchedule(settings.telem_rate_hz)
        self.telemetry_messages = TelemetryMessages(self.mav)
        self.last_status = ""
        self.text_ids = statustext.TextIds()   # shared with the mission server
        guidance_params = missions.param_fields() if missions is not None else {}
        self.params = ParamTable(build_specs(settings, guidance_params))
        self.param_protocol = ParamProtocol(self.params, self, self.mav, send,
                                            lambda: self.plans.pending_param)
        pp = self.param_protocol
        handlers = CommandMessages(self, self.mav, send, self._flush_requested).handlers()
        handlers.update(PARAM_REQUEST_LIST=pp.on_request_list,
                        PARAM_REQUEST_READ=pp.on_request_read, PARAM_SET=pp.on_set)
        self.dispatcher = Dispatcher(self.on_state, self._on_sim_heartbeat,
                                     self._on_gcs_heartbeat, handlers,
                                     missions.handle if missions is not None else None,
                                     self.navigation.on_sensor)
        if missions is not None:
            missions.attach(send, VehicleHooks(
                activate_auto=self._mission_changed, standby_after_clear=self._mission_cleared,
                statustext=self.statustext, state=lambda: self.x,
                origin=lambda: GeoOrigin(self.settings.origin_lat_deg,
                                         self.settings.origin_lon_deg),
                mission_replaced=self._mission_replaced,
                plan_failed=lambda exc: self.handler_failed("trial plan", exc)),
                self.text_ids, settings.max_mission_items, planner=self.planner)

    # ------------------------------------------------------------------ helpers
    state_failsafe = property(lambda self: self.failsafes.state_active,
                              doc="Whether the state failsafe holds (no state for FS_STATE_TMO).")
    flight = property(lambda self: self.steps.flight,
                      doc="The flight plan that flies (None: nothing flies).")
    out = property(lambda self: self.steps.out, doc="What the last control step did.")

    def statustext(self, text: str, severity: int = mav.MAV_SEVERITY_INFO) -> None:
        """Send STATUSTEXT (chunked as the spec says, see :mod:`autopilot.link.statustext`)
        and log it."""
        self.last_status = text
        self.log(text)
        for msg in statustext.encode(text, severity, self.text_ids):
            self.send(msg)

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
        if self.plans.held is None and self._last_cmd_t != t:
            self.send_command(t, *self._last_cmd)

    def prearm_ok(self) -> bool:
        """Whether arming would be accepted now as far as state and sim go (SYS_STATUS)."""
        return self.x is not None and self.sim.arming_refusal() is None

    # ------------------------------------------------------------------ inputs
    def handle(self, msg, wall: float) -> None:
        """Process one decoded message from the network (routed by
        :class:`autopilot.vehicle.dispatch.Dispatcher`)."""
        if self.dispatcher.dispatch(msg, wall):
            self.plans.collect(wall)

    def tick(self, wall: float) -> None:
        """Wall-clock duties: finished plans, heartbeat, failsafes, protocol timeouts."""
        self.plans.collect(wall)
        if self.telemetry.heartbeat_due(wall):
            self.send_heartbeat()
        s = self.settings
        tripped = self.failsafes.tick(wall, s, holding=self.plans.held is not None)
        if tripped.state:
            self.statustext(f"failsafe: no vehicle state for {s.state_timeout_s:g} s,"
                            " actuators zeroed", mav.MAV_SEVERITY_CRITICAL)
            self.send_command(self.t or 0.0, 0.0, 0.0)
        action = tripped.gcs_action
        if action is not None:
            self.statustext(f"failsafe: GCS heartbeat lost for {s.gcs_timeout_s:g} s,"
                            f" {action}", mav.MAV_SEVERITY_CRITICAL)
            if action == "loiter" and self.armed and self.mode is not Mode.STANDBY:
                self.set_mode(Mode.LOITER)
            elif action == "standby":
                self.set_mode(Mode.STANDBY)
        if self.missions is not None:
            self.missions.tick(wall)

    def _on_gcs_heartbeat(self, wall: float) -> None:
        if self.failsafes.gcs_seen(wall):
            self.statustext("GCS link recovered")

    def _on_sim_heartbeat(self, msg) -> None:
        """The sim announces its vehicle's actuator interface (:mod:`autopilot.vehicle.
        sim_interface`); a mismatch found while armed disarms."""
        err = self.sim.on_heartbeat(msg.custom_mode)
        if err is not None:
            self.statustext(err[:200], mav.MAV_SEVERITY_CRITICAL)
            if self.armed:
                self.arm(False)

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
        plans = self.plans
        self.failsafes.state_seen(wall)
        if plans.held is not None:
            if t == plans.held[0]:
                return          # the held state again (a re-send): its plan is not ready
            plans.release()     # the sim went on without our answer: it does not wait
        if self.failsafes.end_state_failsafe():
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
        x = self.navigation.on_state(t, x)     # what the laws fly on (ekf: the estimate)
        self.t, self.x = t, x
        if self.autostart and self.sim.arming_refusal() is None:
            # (an actuator vehicle waits for the sim's announced interface)
            self.autostart = False
            self.arm(True)
            self.set_mode(Mode.AUTO)
        plans.submit(t, x)
        plans.collect(wall)
        if plans.awaits(t):
            plans.hold(t, x)    # answered when the plan is ready (module text)
            return
        self._step(t, x)

    def _step(self, t: float, x: State) -> None:
        """The control step of the state at sim time ``t``: law, command, telemetry."""
        c0, c1 = self.control(t, x)
        self.send_command(t, c0, c1)
        for msgid in self.telemetry.due(t):
            self._emit(msgid)

    def answer_held(self, t: float, x: State, wall: float) -> None:
        """The plans of the held step are in: the sim waited for us, its state is current;
        run that step now."""
        self.failsafes.state_seen(wall)
        self._step(t, x)

    def _restart_clock(self) -> None:
        """Sim time went backwards (the sim restarted): restart every sim-time timer and
        plan the mode again from the new state."""
        self.statustext("sim time went backwards: restarting", mav.MAV_SEVERITY_WARNING)
        self.telemetry.restart()
        self.steps.restart()
        self._last_cmd_t = None
        self._drop_flight()
        if self.armed and self.mode is not Mode.STANDBY:
            self._activate(self.mode)

    def send_command(self, t: float, c0: float, c1: float) -> None:
        """HIL_ACTUATOR_CONTROLS answering the state at sim time ``t``: channels 0 and 1
        in the vehicle's interface (:mod:`autopilot.link.hil`: forces (N, N m), or shaft
        and rudder fractions); (0, 0) is zero thrust, rudder centred, for both."""
        self._last_cmd, self._last_cmd_t = (c0, c1), t
        self._send_hil(hil.sim_time_usec(t), hil.encode_command(self.interface, c0, c1),
                       base_mode(self.armed, self.mode), hil.FLAG_LOCKSTEP)

    def _encode_hil(self, time_usec: int, controls: Sequence[float], mode: int,
                    flags: int) -> None:
        self.send(self.mav.hil_actuator_controls_encode(time_usec, list(controls), mode, flags))

    def control(self, t: float, x: State) -> tuple[float, float]:
        """The wire channels 0, 1 of the command for state ``x`` at sim time ``t``
        (:class:`autopilot.vehicle.control_step.ControlStep`); says what the supervisor
        did and which mission items are reached."""
        res = self.steps.command(t, x, self.armed and self.mode is not Mode.STANDBY, self.mode)
        if res.event is not None:
            self._law_event(res.event)
        for seq in res.reached:
            self._item_reached(seq)
        return res.c0, res.c1

    def _law_event(self, event: SupervisorEvent) -> None:
        """Tell the ground station what the supervisor did."""
        said = event_text(self.settings.scheme, event)
        if said is not None:
            self.statustext(said[0], said[1])
            if said[2]:
                self.log(said[2])

    def _item_reached(self, seq: int) -> None:
        assert self.missions is not None and self.flight is not None   # a mission flies
        self.missions.vehicle_reached(seq, self.flight, self._sync_executor)

    def _sync_executor(self) -> None:
        if self.missions is not None:
            finished = (self.flight is not None and self.flight.finished
                        and self.mode is Mode.AUTO)
            active = self.armed and self.mode is Mode.AUTO and self.flight is not None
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
        refusal = self.sim.arming_refusal() if on else None
        if refusal is not None:
            self.statustext(refusal[:200], mav.MAV_SEVERITY_WARNING)
            return mav.MAV_RESULT_DENIED if self.sim.heard \
                else mav.MAV_RESULT_TEMPORARILY_REJECTED
        self.armed = on
        self.statustext("armed" if on else "disarmed")
        if on and self.mode is not Mode.STANDBY:
            self._activate(self.mode)
        if not on:
            self.mode = Mode.STANDBY
            self._drop_flight()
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
            self.plans.guided_target = None       # GUIDED by mode change: hold where it is
        if self.armed and mode is not Mode.STANDBY:
            if changed or (self.flight is None and self.plans.want is None):
                self._activate(mode)
        elif mode is Mode.STANDBY:
            self._drop_flight()
        if changed:
            self.statustext(f"mode {mode.name}")
            self.send_heartbeat()
            self._sync_executor()
        return mav.MAV_RESULT_ACCEPTED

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
        self.plans.guided_target = (north, east)
        if self.armed:
            self._activate(Mode.GUIDED, target=(north, east))
        self.statustext(f"GUIDED to N {north:.1f} m, E {east:.1f} m")
        if changed:
            self.send_heartbeat()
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
        self.plans.ask_mode(mode, first_item, target)

    def plan_active(self) -> bool:
        """Whether a plan of the mission service flies (or is being made): what a guidance
        parameter must keep feasible."""
        return (self.missions is not None and self.armed and self.mode is not Mode.STANDBY
                and not (self.mode is Mode.AUTO and self.analytic is not None))

    def loiter_centre(self) -> tuple[float, float] | None:
        """The centre of the LOITER circle flying now (None if LOITER does not fly)."""
        if self.steps.flight_mode is not Mode.LOITER:
            return None
        return getattr(self.flight, "fixed_target", None)

    def mode_planned(self, ask: PlanAsk, outcome: PlanOutcome) -> None:
        """A mode plan is finished: install it if its mode still flies, or say why not."""
        if outcome.error is not None:
            self._plan_failed(ask.mode, outcome.error)
        elif self.armed and self.mode is ask.mode:
            self._install(ask.mode, outcome.value)

    def param_planned(self, ask: PlanAsk, outcome: PlanOutcome) -> None:
        """The re-plan checking a guidance parameter is finished: the parameter protocol
        sets or refuses it; the plan made with it flies if it still may."""
        change = ask.param
        assert change is not None

        def install() -> None:
            if outcome.ok and ask.epoch == self.plans.epoch and self.armed \
                    and self.mode is ask.mode:
                self._install(ask.mode, outcome.value)
        self.param_protocol.replanned(change, ask.mode.name, outcome, install)

    def _plan_failed(self, mode: Mode, exc: BaseException) -> None:
        """A plan failed: the one that flies goes on, in its mode."""
        if not isinstance(exc, ValueError):     # GuidanceError, MissionError are ValueErrors
            self.handler_failed(f"{mode.name} plan", exc)
        self.statustext(f"{mode.name}: cannot plan: {exc}"[:200], mav.MAV_SEVERITY_ERROR)
        flying = self.steps.flight_mode if self.flight is not None \
            and self.steps.flight_mode else Mode.STANDBY
        if self.mode is not flying and self.mode is mode:
            self.mode = flying
            self.statustext(f"mode {flying.name} goes on", mav.MAV_SEVERITY_WARNING)
            self.send_heartbeat()
            self._sync_executor()

    def _install(self, mode: Mode, flight: FlightPlan) -> None:
        """Fly ``flight`` in ``mode`` from the next control step: new law state."""
        self.steps.install(mode, flight, self.settings)
        if mode is Mode.AUTO and self.missions is not None:
            self.missions.executor_at(flight.current_seq)
        self._sync_executor()

    def _drop_flight(self) -> None:
        """Stop flying: no plan, none asked for; a held step is answered with zeros."""
        self.steps.drop()
        self.plans.drop()
        held = self.plans.release()
        if held is not None:
            self._step(*held)

    # ------------------------------------------------------------------ telemetry
    def send_heartbeat(self) -> None:
        self.send(heartbeat(self.mav, self.armed, self.mode,
                            self.state_failsafe or self.failsafes.gcs_active))

    def send_mission_current(self) -> None:
        """MISSION_CURRENT: the mission service's, or "no mission" without one."""
        self.send(self.missions.mission_current_msg() if self.missions is not None
                  else no_mission_current(self.mav, self.mode))

    def _flush_requested(self) -> None:
        """Send the messages MAV_CMD_REQUEST_MESSAGE asked for (after its COMMAND_ACK)."""
        for msgid in self.telemetry.take_requested():
            self._emit(msgid)

    def _emit(self, msgid: int) -> None:
        if msgid == mav.MAVLINK_MSG_ID_HEARTBEAT:
            self.send_heartbeat()
        elif msgid == mav.MAVLINK_MSG_ID_MISSION_CURRENT:
            self.send_mission_current()
        else:
            for msg in self.telemetry_messages.encode(msgid, self):
                self.send(msg)

    # ------------------------------------------------------------------ parameters
    def ask_replan(self, new: AutopilotSettings, change: ParamChange) -> bool:
        """Check a guidance parameter by planning again with ``new``'s limits (False: no
        plan flies, nothing to check)."""
        if not self.plan_active():
            return False
        self.plans.ask_param(self.mode, new.guidance, change)
        return True

    def commit_settings(self, new: AutopilotSettings) -> None:
        """Fly ``new`` from now on and store the parameters that differ from the command
        line's."""
        self.apply_settings(new)
        if self.store is not None:
            self.store.save_params(self.param_protocol.changed())

    def apply_settings(self, new: AutopilotSettings) -> None:
        """Take new settings at once: recompile the law, keep the integral and the plan."""
        old = self.settings
        self.settings = new
        self.steps.reconfigure(old, new)
        if new.scheme != old.scheme:
            self.statustext(f"law {new.scheme}")
        self.telemetry.set_rate(new.telem_rate_hz)
        self.navigation.configure(new.navigation)
        if self.missions is not None and new.guidance is not old.guidance:
            self.missions.set_limits(new.guidance)
