"""The vehicle's parts, each without the core: dispatch, failsafes, the interface check,
plan requests, the parameter protocol, telemetry messages, the control step.

The core's own tests (test_autopilot_*.py) drive them together; here each part is held
to its own contract with hand-made inputs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import pytest
from pymavlink.dialects.v20 import common as mav

from autopilot.guidance.analytic import paper_reference
from autopilot.link import hil, ids
from autopilot.model import load_vehicle
from autopilot.navigation import NavParams
from autopilot.vehicle.control_step import ControlStep, event_text
from autopilot.vehicle.dispatch import Dispatcher, for_vehicle
from autopilot.vehicle.failsafes import Failsafes
from autopilot.vehicle.flight import FlightPlan
from autopilot.vehicle.mission_service import MissionService
from autopilot.vehicle.modes import Mode
from autopilot.vehicle.navigation_step import NavigationStep
from autopilot.vehicle.param_protocol import PARAM_LIST_INTERVAL_S, ParamProtocol
from autopilot.vehicle.parameters import ParamTable, build_specs
from autopilot.vehicle.plan_requests import ParamChange, PlanRequests
from autopilot.vehicle.planning import InlinePlanner, PlanOutcome
from autopilot.vehicle.settings import AutopilotSettings
from autopilot.vehicle.sim_interface import SimInterface
from autopilot.vehicle.telemetry_messages import (
    FLOAT32_MAX,
    StepOutput,
    TelemetryMessages,
    base_mode,
    heartbeat,
    wire_float,
)
from tests.lossy_relay import wire

V = load_vehicle("remus100-paper")
GCS = mav.MAVLink(None, ids.GCS_SYSID, ids.GCS_COMPID)
SIM = mav.MAVLink(None, ids.SIM_SYSID, ids.SIM_COMPID)
VEH = mav.MAVLink(None, ids.VEHICLE_SYSID, ids.VEHICLE_COMPID)


# ------------------------------------------------------------------------------ dispatch
class Routes:
    def __init__(self, missions: bool = True) -> None:
        self.log: list[tuple] = []
        handlers = {"PARAM_SET": lambda m, w: self.log.append(("param_set", m.param_id, w))}
        self.d = Dispatcher(lambda *a: self.log.append(("state", *a)),
                            lambda m: self.log.append(("sim_hb", m.custom_mode)),
                            lambda w: self.log.append(("gcs_hb", w)), handlers,
                            (lambda m, w: self.log.append(("mission", m.get_type())))
                            if missions else None)

    def send(self, msg, sender_ids, wall: float = 1.0) -> bool:
        return self.d.dispatch(wire(msg, *sender_ids), wall)


SIM_IDS = (ids.SIM_SYSID, ids.SIM_COMPID)
GCS_IDS = (ids.GCS_SYSID, ids.GCS_COMPID)
VEH_IDS = (ids.VEHICLE_SYSID, ids.VEHICLE_COMPID)


def test_dispatch_pairs_the_sims_position_and_attitude_of_the_same_instant():
    r = Routes()
    assert not r.send(SIM.local_position_ned_encode(10, 1.0, 2.0, 0, 0.5, -0.5, 0), SIM_IDS)
    assert not r.send(SIM.attitude_encode(15, 0, 0, 0.3, 0, 0, 0.1), SIM_IDS)   # other time
    assert r.log == []
    r.send(SIM.local_position_ned_encode(20, 1.0, 2.0, 0, 0.5, -0.5, 0), SIM_IDS)
    r.send(SIM.attitude_encode(20, 0, 0, 0.25, 0, 0, 0.125), SIM_IDS, wall=7.0)
    assert r.log == [("state", 20, 1.0, 2.0, 0.5, -0.5, 0.25, 0.125, 7.0)]
    r.send(SIM.attitude_encode(20, 0, 0, 0.25, 0, 0, 0.125), SIM_IDS)   # no position: none
    assert len(r.log) == 1


def test_dispatch_routes_by_sender_and_target():
    r = Routes()
    r.send(SIM.heartbeat_encode(mav.MAV_TYPE_ONBOARD_CONTROLLER, 8, 0, 42, 0), SIM_IDS)
    assert r.log[-1] == ("sim_hb", 42)
    # our own id relayed back: ignored, even a PARAM_SET addressed to us
    assert not r.send(VEH.param_set_encode(1, 1, b"X", 1.0, 9), VEH_IDS)
    assert r.log == [("sim_hb", 42)]
    assert not r.send(GCS.heartbeat_encode(mav.MAV_TYPE_GCS, 8, 0, 0, 0), GCS_IDS, wall=3.0)
    assert r.log[-1] == ("gcs_hb", 3.0)
    r.send(GCS.heartbeat_encode(mav.MAV_TYPE_SUBMARINE, 8, 0, 0, 0), GCS_IDS)  # not a GCS
    assert len(r.log) == 2
    assert r.send(GCS.param_set_encode(1, 1, b"A", 1.0, 9), GCS_IDS, wall=4.0)
    assert r.log[-1] == ("param_set", "A", 4.0)
    assert r.send(GCS.param_set_encode(2, 1, b"B", 1.0, 9), GCS_IDS)       # other system
    assert r.send(GCS.param_set_encode(1, 7, b"C", 1.0, 9), GCS_IDS)       # other component
    assert r.send(GCS.param_set_encode(0, 0, b"D", 1.0, 9), GCS_IDS)       # broadcast
    assert [e[1] for e in r.log if e[0] == "param_set"] == ["A", "D"]
    assert r.send(GCS.mission_count_encode(1, 1, 3, 0), GCS_IDS)
    assert r.log[-1] == ("mission", "MISSION_COUNT")
    assert r.send(GCS.system_time_encode(1, 2), GCS_IDS)                   # no handler
    assert r.log[-1] == ("mission", "MISSION_COUNT")


def test_dispatch_without_a_mission_service_drops_mission_messages():
    r = Routes(missions=False)
    assert r.send(GCS.mission_count_encode(1, 1, 3, 0), GCS_IDS)
    assert r.log == []


def test_for_vehicle_reads_only_the_target_fields_there_are():
    assert for_vehicle(wire(GCS.system_time_encode(1, 2), *GCS_IDS))
    assert not for_vehicle(wire(GCS.command_long_encode(3, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0),
                                *GCS_IDS))


# ------------------------------------------------------------------------------ failsafes
def test_state_failsafe_trips_after_the_timeout_and_not_while_a_step_is_held():
    s = AutopilotSettings(state_timeout_s=0.5)
    f = Failsafes()
    assert not f.tick(100.0, s, holding=False).state      # no state yet: nothing to age
    f.state_seen(10.0)
    assert not f.tick(10.5, s, holding=False).state       # exactly the timeout: not yet
    assert not f.tick(11.0, s, holding=True).state        # held for a plan: we are late
    assert f.tick(10.51, s, holding=False).state
    assert f.state_active and not f.tick(20.0, s, holding=False).state   # trips once
    f.state_seen(20.0)
    assert f.state_active                                 # seen, not yet taken
    assert f.end_state_failsafe() and not f.state_active
    assert not f.end_state_failsafe()


@pytest.mark.parametrize("action", ["loiter", "standby"])
def test_gcs_failsafe_needs_a_heartbeat_first_and_recovers(action):
    s = AutopilotSettings(gcs_failsafe=action, gcs_timeout_s=5.0)
    f = Failsafes()
    assert f.tick(1e6, s, holding=False).gcs_action is None    # never heard a GCS
    assert not f.gcs_seen(0.0)
    assert f.tick(5.0, s, holding=False).gcs_action is None
    assert f.tick(5.01, s, holding=True).gcs_action == action  # holding is no excuse
    assert f.tick(9.0, s, holding=False).gcs_action is None    # once
    assert f.gcs_seen(9.5) and not f.gcs_active


def test_gcs_failsafe_none_never_trips():
    f = Failsafes()
    f.gcs_seen(0.0)
    assert f.tick(1e9, AutopilotSettings(), holding=False).gcs_action is None


# ------------------------------------------------------------------------------ interface
def test_interface_check_force_vehicle_may_arm_before_the_sims_heartbeat():
    si = SimInterface(hil.INTERFACE_FORCE)
    assert si.arming_refusal() is None
    assert si.on_heartbeat(hil.sim_custom_mode(hil.INTERFACE_FORCE)) is None
    err = si.on_heartbeat(hil.sim_custom_mode(hil.INTERFACE_ACTUATORS))
    assert err is not None and "mismatch" in err
    assert si.on_heartbeat(hil.sim_custom_mode(hil.INTERFACE_ACTUATORS)) is None  # said once
    assert si.arming_refusal().startswith("arming refused: ")


def test_interface_check_actuator_vehicle_waits_and_refuses_garbage():
    si = SimInterface(hil.INTERFACE_ACTUATORS)
    assert "waiting for the sim's HEARTBEAT" in si.arming_refusal()
    assert si.on_heartbeat("not a number") is not None      # heard, but unknown
    assert si.heard and si.announced is None and si.arming_refusal() is not None
    assert si.on_heartbeat(hil.sim_custom_mode(hil.INTERFACE_ACTUATORS)) is None
    assert si.arming_refusal() is None


# ------------------------------------------------------------------------------ plan requests
@dataclass
class Host:
    mode: Mode = Mode.AUTO
    armed: bool = True
    active: bool = True
    answers: list = field(default_factory=list)

    def plan_active(self) -> bool:
        return self.active

    def loiter_centre(self):
        return (5.0, 6.0)

    def mode_planned(self, ask, outcome):
        self.answers.append(("mode", ask.mode, ask.first_item, outcome.value))

    def param_planned(self, ask, outcome):
        self.answers.append(("param", ask.param, outcome.cancelled, ask.centre))

    def answer_held(self, t, x, wall):
        self.answers.append(("held", t, wall))


REF = paper_reference("line")
X0 = (0.0,) * 6


def test_a_mode_plan_is_made_from_the_next_state_and_supersedes_earlier_ones():
    host = Host()
    pr = PlanRequests(host, InlinePlanner(), analytic=REF)
    pr.ask_mode(Mode.AUTO, first_item=1)
    pr.ask_mode(Mode.AUTO, first_item=2)        # supersedes: only the last is wanted
    assert pr.epoch == 2 and host.answers == []
    pr.submit(3.0, X0)
    assert pr.awaits(3.0) and not pr.awaits(3.005)
    pr.collect(10.0)
    assert [a[:3] for a in host.answers] == [("mode", Mode.AUTO, 2)]
    plan = host.answers[0][3]
    assert isinstance(plan, FlightPlan) and plan.t0 == 3.0 and plan.label == "analytic"
    assert not pr.awaits(3.0)


def test_a_superseded_plan_in_flight_is_dropped_unread():
    host = Host()
    pr = PlanRequests(host, InlinePlanner(), analytic=REF)
    pr.ask_mode(Mode.AUTO)
    pr.submit(1.0, X0)                 # made at once by the inline planner, not yet taken
    pr.ask_mode(Mode.AUTO, first_item=4)
    pr.submit(1.005, X0)
    pr.collect(0.0)
    assert [a[:3] for a in host.answers] == [("mode", Mode.AUTO, 4)]


def test_a_mode_plan_for_another_mode_or_disarmed_is_not_made():
    host = Host(mode=Mode.LOITER)
    pr = PlanRequests(host, InlinePlanner(), analytic=REF)
    pr.ask_mode(Mode.AUTO)
    pr.submit(1.0, X0)
    pr.collect(0.0)
    assert host.answers == [] and pr.want is None


def test_the_held_step_is_answered_when_its_plans_are_in():
    host = Host()
    pr = PlanRequests(host, InlinePlanner(), analytic=REF)
    pr.ask_mode(Mode.AUTO)
    pr.submit(2.0, X0)
    pr.hold(2.0, X0)
    pr.collect(5.0)
    assert host.answers[-1] == ("held", 2.0, 5.0) and pr.held is None


def test_without_a_mission_service_guided_cannot_be_planned():
    host = Host(mode=Mode.GUIDED)
    pr = PlanRequests(host, InlinePlanner())
    pr.ask_mode(Mode.GUIDED, target=(1.0, 2.0))
    pr.submit(0.0, X0)
    assert host.answers[0][0] == "mode"        # answered at once with the error
    assert pr.asked == []


def test_a_parameter_replan_is_cancelled_when_nothing_flies_and_keeps_the_circle():
    host = Host(mode=Mode.LOITER, active=False)
    pr = PlanRequests(host, InlinePlanner())
    pr.ask_param(Mode.LOITER, limits=None, change=ParamChange("LOIT_RADIUS_M", 30.0))
    assert pr.pending_param == ParamChange("LOIT_RADIUS_M", 30.0)
    pr.submit(0.0, X0)
    assert host.answers == [("param", ParamChange("LOIT_RADIUS_M", 30.0), True, None)]
    assert pr.pending_param is None


def test_a_mode_plan_does_not_supersede_a_parameter_replan():
    host = Host(mode=Mode.AUTO)
    pr = PlanRequests(host, InlinePlanner(), analytic=REF)
    pr.ask_param(Mode.AUTO, limits=None, change=ParamChange("GUID_SPEED", 1.0))
    pr.submit(0.0, X0)
    pr.ask_mode(Mode.AUTO)                      # cancels mode plans only
    pr.collect(0.0)
    assert [a[0] for a in host.answers] == ["param"]
    assert host.answers[0][2] is False         # made, not cancelled


# ------------------------------------------------------------------------------ parameters
class ParamHost:
    def __init__(self, replan: bool = False) -> None:
        self.settings = AutopilotSettings(guidance=MissionService.default(V).limits)
        self.texts: list[str] = []
        self.replan = replan
        self.asked: list[ParamChange] = []

    def commit_settings(self, new):
        self.settings = new

    def statustext(self, text, severity=mav.MAV_SEVERITY_INFO):
        self.texts.append(text)

    def ask_replan(self, new, change):
        self.asked.append(change)
        return self.replan

    def handler_failed(self, where, exc):
        self.texts.append(f"failed {where}")


def protocol(host, pending=None):
    sent: list = []
    table = ParamTable(build_specs(host.settings, MissionService.param_fields()))
    return ParamProtocol(table, host, VEH, sent.append, lambda: pending), sent


def set_msg(name: bytes, value: float):
    return wire(GCS.param_set_encode(1, 1, name, value, mav.MAV_PARAM_TYPE_REAL32), *GCS_IDS)


def test_param_list_at_most_once_per_interval():
    host = ParamHost()
    pp, sent = protocol(host)
    n = len(pp.table)
    pp.on_request_list(None, 10.0)
    pp.on_request_list(None, 10.0 + PARAM_LIST_INTERVAL_S - 1e-3)
    assert len(sent) == n
    assert [m.param_index for m in sent] == list(range(n))
    pp.on_request_list(None, 10.0 + PARAM_LIST_INTERVAL_S)
    assert len(sent) == 2 * n


def test_param_read_by_index_and_name_and_silence_for_unknown():
    pp, sent = protocol(ParamHost())
    read = GCS.param_request_read_encode
    pp.on_request_read(wire(read(1, 1, b"", 0), *GCS_IDS), 0.0)
    pp.on_request_read(wire(read(1, 1, b"TSMC_W1", -1), *GCS_IDS), 0.0)
    pp.on_request_read(wire(read(1, 1, b"NOPE", -1), *GCS_IDS), 0.0)
    pp.on_request_read(wire(read(1, 1, b"", len(pp.table)), *GCS_IDS), 0.0)
    assert [m.param_id for m in sent] == [pp.table.specs[0].name, "TSMC_W1"]


def test_param_set_in_range_is_committed_and_echoed():
    host = ParamHost()
    pp, sent = protocol(host)
    pp.on_set(set_msg(b"TSMC_W1", 0.75), 0.0)
    assert host.settings.laws["tsmc"].gains.W1 == pytest.approx(0.75)
    assert sent[-1].param_id == "TSMC_W1" and sent[-1].param_value == pytest.approx(0.75)
    assert pp.changed() == {"TSMC_W1": pytest.approx(0.75)}


def test_param_set_out_of_range_is_refused_with_the_old_value():
    host = ParamHost()
    pp, sent = protocol(host)
    old = host.settings.laws["tsmc"].gains.W1
    pp.on_set(set_msg(b"TSMC_W1", 1e9), 0.0)
    assert host.settings.laws["tsmc"].gains.W1 == old
    assert sent[-1].param_value == pytest.approx(old)
    assert host.texts and host.texts[-1].startswith("refused TSMC_W1")
    pp.on_set(set_msg(b"NO_SUCH", 1.0), 0.0)
    assert host.texts[-1] == "unknown parameter NO_SUCH" and len(sent) == 1


def test_a_guidance_parameter_waits_for_its_replan_and_retries_are_not_answered_twice():
    host = ParamHost(replan=True)
    pp, sent = protocol(host)
    name = next(sp.name for sp in pp.table.specs if sp.name.startswith("LOIT"))
    value = pp.table.get(host.settings, name) + 5.0
    pp.on_set(set_msg(name.encode(), value), 0.0)
    assert sent == [] and host.asked == [ParamChange(name, value)]
    pending = host.asked[0]
    pp2, sent2 = protocol(host, pending=pending)
    pp2.on_set(set_msg(name.encode(), value), 0.0)      # the retry
    assert sent2 == []
    installed = []
    pp2.replanned(pending, "LOITER", PlanOutcome(value="plan"), lambda: installed.append(1))
    assert installed == [1] and sent2[-1].param_value == pytest.approx(value)
    # a re-plan that failed refuses it, nothing installed
    host2 = ParamHost()
    pp3, sent3 = protocol(host2)
    pp3.replanned(pending, "LOITER", PlanOutcome(error=ValueError("too tight")),
                  lambda: installed.append(2))
    assert installed == [1]
    assert "cannot be flown with it: too tight" in host2.texts[-1]
    assert sent3[-1].param_value == pytest.approx(value - 5.0)


def test_restored_is_all_or_nothing():
    host = ParamHost()
    pp, _ = protocol(host)
    settings, problems = pp.restored({"TSMC_W1": 0.6, "NOPE": 1.0})
    assert settings is None and problems == ["NOPE: no such parameter"]
    settings, problems = pp.restored({"TSMC_W1": 0.6})
    assert problems == [] and settings.laws["tsmc"].gains.W1 == pytest.approx(0.6)


# ------------------------------------------------------------------------------ telemetry
@dataclass
class Source:
    t: float | None = 1.234
    x: tuple | None = (1.0, 2.0, math.pi / 2, 1.5, 0.5, 0.1)
    out: StepOutput = field(default_factory=StepOutput)
    flight: FlightPlan | None = None
    settings: AutopilotSettings = field(default_factory=AutopilotSettings)
    handler_errors: int = 0
    state_failsafe: bool = False
    ok: bool = True
    navigation: NavigationStep = field(
        default_factory=lambda: NavigationStep(None, "direct", NavParams()))  # type: ignore[arg-type]

    def prearm_ok(self) -> bool:
        return self.ok


def test_local_position_is_the_body_velocity_rotated_by_the_heading():
    tm = TelemetryMessages(VEH)
    (lp,) = tm.encode(mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED, Source())
    assert lp.time_boot_ms == 1234 and (lp.x, lp.y) == (1.0, 2.0)
    # psi = 90 deg: surge points east, sway (starboard) points south
    assert lp.vx == pytest.approx(-0.5, abs=1e-12) and lp.vy == pytest.approx(1.5)
    (att,) = tm.encode(mav.MAVLINK_MSG_ID_ATTITUDE, Source())
    assert att.yaw == pytest.approx(math.pi / 2) and att.yawspeed == pytest.approx(0.1)


def test_messages_that_need_a_state_or_a_plan_wait_for_them():
    tm = TelemetryMessages(VEH)
    for msgid in (mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED, mav.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT):
        assert tm.encode(msgid, Source(x=None)) == []
    assert tm.encode(mav.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED, Source()) == []
    assert tm.encode(mav.MAVLINK_MSG_ID_NAV_CONTROLLER_OUTPUT, Source()) == []
    assert len(tm.encode(mav.MAVLINK_MSG_ID_SYS_STATUS, Source(x=None))) == 1
    assert tm.encode(mav.MAVLINK_MSG_ID_HEARTBEAT, Source()) == []    # the core's


def test_sys_status_health_follows_failsafe_and_prearm():
    tm = TelemetryMessages(VEH)
    (ok,) = tm.encode(mav.MAVLINK_MSG_ID_SYS_STATUS, Source())
    (refused,) = tm.encode(mav.MAVLINK_MSG_ID_SYS_STATUS, Source(ok=False))
    (failsafe,) = tm.encode(mav.MAVLINK_MSG_ID_SYS_STATUS, Source(state_failsafe=True))
    prearm = mav.MAV_SYS_STATUS_PREARM_CHECK
    assert ok.onboard_control_sensors_health & prearm
    assert refused.onboard_control_sensors_health == ok.onboard_control_sensors_health & ~prearm
    assert failsafe.onboard_control_sensors_health == 0


def test_nothing_non_finite_or_too_large_reaches_a_float32_field():
    assert wire_float(math.nan) == 0.0 and wire_float(-math.inf) == 0.0
    assert wire_float(1e300) == FLOAT32_MAX and wire_float(-1e300) == -FLOAT32_MAX
    out = StepOutput(s1=math.nan, tau_u=1e300)
    msgs = TelemetryMessages(VEH).encode(mav.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT,
                                         Source(out=out, handler_errors=3))
    values = {m.name: m.value for m in msgs}
    assert values["s1"] == 0.0 and values["tau_u"] == FLOAT32_MAX and values["hdl_err"] == 3
    for m in msgs:
        m.pack(VEH)                      # packs: every value fits a float32


def test_heartbeat_mode_flags_and_status():
    hb = heartbeat(VEH, True, Mode.AUTO, critical=False)
    assert hb.type == mav.MAV_TYPE_SUBMARINE and hb.custom_mode == int(Mode.AUTO)
    assert hb.base_mode == base_mode(True, Mode.AUTO)
    assert hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED
    assert hb.base_mode & mav.MAV_MODE_FLAG_AUTO_ENABLED
    assert not base_mode(False, Mode.GUIDED) & mav.MAV_MODE_FLAG_SAFETY_ARMED
    assert base_mode(False, Mode.GUIDED) & mav.MAV_MODE_FLAG_GUIDED_ENABLED
    assert hb.system_status == mav.MAV_STATE_ACTIVE
    assert heartbeat(VEH, True, Mode.AUTO, critical=True).system_status == mav.MAV_STATE_CRITICAL
    assert heartbeat(VEH, False, Mode.STANDBY, False).system_status == mav.MAV_STATE_STANDBY


# ------------------------------------------------------------------------------ control step
def test_control_step_is_zero_without_a_plan_and_holds_between_instants():
    settings = AutopilotSettings()
    cs = ControlStep(settings, V)
    x = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert cs.command(0.0, x, True, Mode.AUTO).c0 == 0.0
    cs.install(Mode.AUTO, FlightPlan(REF, t0=0.0), settings)
    first = cs.command(0.0, x, True, Mode.AUTO)
    assert first.c0 != 0.0 and first.reached == ()
    held = cs.command(0.001, x, True, Mode.AUTO)     # before the next control instant
    assert (held.c0, held.c1) == (first.c0, first.c1)
    assert cs.out.t == 0.0
    cs.command(1.0 / settings.rate_hz, x, True, Mode.AUTO)
    assert cs.out.t == pytest.approx(1.0 / settings.rate_hz)
    stopped = cs.command(0.01, x, False, Mode.AUTO)   # disarmed / STANDBY: zero
    assert (stopped.c0, stopped.c1) == (0.0, 0.0) and cs.out.tau_u == 0.0


def test_event_text_of_the_supervisor_events():
    from autopilot.control.laws import LawStatus
    from autopilot.control.supervisor import FallbackEntered, LawResumed, LawStopped
    text, sev, detail = event_text("tsmc", FallbackEntered(1.5, LawStatus.UD_NONPOSITIVE,
                                                           "ud <= 0"))
    assert text == "tsmc at t=1.50s: UD_NONPOSITIVE, fallback law"
    assert sev == mav.MAV_SEVERITY_WARNING and detail == "  reason: ud <= 0"
    assert event_text("ftsmc", LawResumed(3.0, 1.5))[0] == \
        "ftsmc: assumptions hold again, law resumed"
    assert event_text("smc", LawStopped(1.0, LawStatus.UD_NONPOSITIVE, "x")) is None
