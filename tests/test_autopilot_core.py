"""The autopilot core without sockets: commands, modes, parameters, telemetry, failsafes.

Messages are built the way they arrive (packed by a sender with its ids and parsed back,
tests.lossy_relay.wire); time is driven explicitly.
"""

import math

import pytest
from pymavlink.dialects.v20 import common as mav

from autopilot.guidance.analytic import paper_reference
from autopilot.link import ids
from autopilot.model import load_vehicle
from autopilot.vehicle.core import AutopilotCore
from autopilot.vehicle.modes import Mode
from autopilot.vehicle.settings import AutopilotSettings
from tests.lossy_relay import wire

GCS = mav.MAVLink(None, ids.GCS_SYSID, ids.GCS_COMPID)
V = load_vehicle("remus100-paper")


class Harness:
    def __init__(self, analytic=True, **settings):
        self.sent = []
        self.core = AutopilotCore(AutopilotSettings(**settings), V, self.sent.append,
                                  analytic=paper_reference("line") if analytic else None)
        self.wall = 0.0
        self.t_ms = 0

    def gcs(self, msg):
        self.core.handle(wire(msg, ids.GCS_SYSID, ids.GCS_COMPID), self.wall)

    def cmd(self, command, *p):
        p = list(p) + [0.0] * (7 - len(p))
        before = len(self.sent)
        self.gcs(GCS.command_long_encode(1, 1, command, 0, *p))
        acks = [m for m in self.sent[before:] if m.get_type() == "COMMAND_ACK"]
        assert len(acks) == 1 and acks[0].command == command
        assert (acks[0].target_system, acks[0].target_component) == (255, 190)
        return acks[0].result

    def state(self, x=0.0, y=0.0, yaw=0.0, vx=0.0, vy=0.0, r=0.0, dt_ms=5):
        self.core.on_state(self.t_ms, x, y, vx, vy, yaw, r, self.wall)
        self.t_ms += dt_ms
        self.wall += dt_ms / 1000.0

    def of_type(self, mtype):
        return [m for m in self.sent if m.get_type() == mtype]

    def texts(self):
        return [m.text for m in self.of_type("STATUSTEXT")]


def test_arm_needs_state_and_is_acked():
    h = Harness()
    assert h.cmd(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mav.MAV_RESULT_TEMPORARILY_REJECTED
    h.state()
    assert h.cmd(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mav.MAV_RESULT_ACCEPTED
    hb = h.of_type("HEARTBEAT")[-1]
    assert hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED
    assert hb.type == mav.MAV_TYPE_SUBMARINE and hb.custom_mode == Mode.STANDBY
    assert h.cmd(mav.MAV_CMD_COMPONENT_ARM_DISARM, 0) == mav.MAV_RESULT_ACCEPTED
    assert not h.core.armed


def test_unknown_command_unsupported_and_modes():
    h = Harness(analytic=False)
    h.state()
    assert h.cmd(mav.MAV_CMD_NAV_LAND) == mav.MAV_RESULT_UNSUPPORTED
    assert h.cmd(mav.MAV_CMD_DO_FLIGHTTERMINATION, 1) == mav.MAV_RESULT_UNSUPPORTED
    # AUTO without a mission is refused; an unknown custom mode too.
    custom = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert h.cmd(mav.MAV_CMD_DO_SET_MODE, custom, Mode.AUTO) == mav.MAV_RESULT_DENIED
    assert h.cmd(mav.MAV_CMD_DO_SET_MODE, custom, 42) == mav.MAV_RESULT_DENIED
    assert h.cmd(mav.MAV_CMD_MISSION_START) == mav.MAV_RESULT_DENIED


def test_do_set_mode_with_a_sub_mode_is_read_as_px4s_pair():
    """MAVSDK's start_mission for a generic autopilot sends PX4's (main 4 AUTO, sub 4
    MISSION); taking param2 alone would put this vehicle in GUIDED (4). The pair is AUTO;
    a pair that names none of this vehicle's modes (4, 5: RTL) is refused and said, the
    mode unchanged; NaN (MAVSDK's unused) or 0 as param3 is no sub mode."""
    h = Harness()
    h.state()
    assert h.cmd(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mav.MAV_RESULT_ACCEPTED
    armed_custom = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mav.MAV_MODE_FLAG_SAFETY_ARMED
    before = len(h.sent)
    assert h.cmd(mav.MAV_CMD_DO_SET_MODE, armed_custom, 4, 5) == mav.MAV_RESULT_DENIED
    assert h.core.mode is Mode.STANDBY
    texts = [m.text for m in h.sent[before:] if m.get_type() == "STATUSTEXT"]
    assert "PX4 mode (4, 5) is not one of this vehicle's" in "".join(texts), texts
    assert h.cmd(mav.MAV_CMD_DO_SET_MODE, armed_custom, 4, 4) == mav.MAV_RESULT_ACCEPTED
    assert h.core.mode is Mode.AUTO
    assert h.cmd(mav.MAV_CMD_DO_SET_MODE, armed_custom, Mode.STANDBY, math.nan) \
        == mav.MAV_RESULT_ACCEPTED
    assert h.core.mode is Mode.STANDBY
    assert h.cmd(mav.MAV_CMD_DO_SET_MODE, armed_custom, Mode.AUTO, 0) \
        == mav.MAV_RESULT_ACCEPTED
    assert h.core.mode is Mode.AUTO


def test_analytic_auto_flies_and_streams():
    h = Harness()
    h.state()
    assert h.cmd(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mav.MAV_RESULT_ACCEPTED
    custom = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert h.cmd(mav.MAV_CMD_DO_SET_MODE, custom, Mode.AUTO) == mav.MAV_RESULT_ACCEPTED
    for _ in range(400):   # 2 s of sim time at rest: the law pushes forward
        h.state()
    hil = h.of_type("HIL_ACTUATOR_CONTROLS")
    assert len(hil) == 401 and hil[-1].controls[0] > 0
    assert hil[-1].time_usec == (h.t_ms - 5) * 1000
    # Telemetry at 10 Hz of sim time: 2 s -> about 20 of each stream.
    assert 19 <= len(h.of_type("ATTITUDE")) <= 22
    names = {m.name for m in h.of_type("NAMED_VALUE_FLOAT")}
    assert {"s1", "s2", "tau_u", "tau_r"} <= names
    target = h.of_type("POSITION_TARGET_LOCAL_NED")[-1]
    assert target.x == pytest.approx(1.0 + 0.5 * (target.time_boot_ms / 1000), abs=0.01)


def test_message_interval_changes_rate_and_request_message():
    h = Harness()
    h.state()
    assert h.cmd(mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_ATTITUDE,
                 50_000) == mav.MAV_RESULT_ACCEPTED
    assert h.cmd(mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_SYS_STATUS,
                 -1) == mav.MAV_RESULT_ACCEPTED
    start = len(h.sent)
    for _ in range(200):        # 1 s
        h.state()
    window = h.sent[start:]
    assert 19 <= sum(m.get_type() == "ATTITUDE" for m in window) <= 21
    assert not any(m.get_type() == "SYS_STATUS" for m in window)
    assert h.cmd(mav.MAV_CMD_SET_MESSAGE_INTERVAL, 9999, 1000) == mav.MAV_RESULT_UNSUPPORTED
    before = len(h.sent)
    assert h.cmd(mav.MAV_CMD_REQUEST_MESSAGE,
                 mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION) == mav.MAV_RESULT_ACCEPTED
    types = [m.get_type() for m in h.sent[before:]]
    assert types.index("COMMAND_ACK") < types.index("AUTOPILOT_VERSION")
    av = h.of_type("AUTOPILOT_VERSION")[-1]
    assert av.capabilities & mav.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    # the deprecated request older ground stations still send: the same answer
    before = len(h.sent)
    assert h.cmd(mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1) == mav.MAV_RESULT_ACCEPTED
    types = [m.get_type() for m in h.sent[before:]]
    assert types.index("COMMAND_ACK") < types.index("AUTOPILOT_VERSION")


def test_params_list_set_and_refuse():
    h = Harness()
    h.gcs(GCS.param_request_list_encode(1, 1))
    values = h.of_type("PARAM_VALUE")
    assert len(values) == values[0].param_count == len(h.core.params)
    assert {v.param_index for v in values} == set(range(len(values)))
    h.sent.clear()
    h.gcs(GCS.param_set_encode(1, 1, b"TSMC_W1", 0.8, mav.MAV_PARAM_TYPE_REAL32))
    (pv,) = h.of_type("PARAM_VALUE")
    assert pv.param_id == "TSMC_W1" and pv.param_value == pytest.approx(0.8)
    assert h.core.settings.laws["tsmc"].gains.W1 == pytest.approx(0.8)
    for name, bad in ((b"TSMC_PHI", 0.0), (b"TSMC_P1", 4.0), (b"TSMC_Q1", 7.0),
                      (b"KIN_KX", -1.0), (b"TSMC_W2", float("nan"))):
        h.sent.clear()
        before = h.core.params.get(h.core.settings, name.decode())
        h.gcs(GCS.param_set_encode(1, 1, name, bad, mav.MAV_PARAM_TYPE_REAL32))
        (pv,) = h.of_type("PARAM_VALUE")
        assert pv.param_value == pytest.approx(before), name   # unchanged value echoed
        assert any("refused" in t for t in h.texts())
    h.sent.clear()
    h.gcs(GCS.param_request_read_encode(1, 1, b"NTSMC_C2", -1))
    assert h.of_type("PARAM_VALUE")[0].param_value == pytest.approx(0.3)


def test_a_flood_of_param_list_requests_costs_one_list_per_second():
    """Fuzz finding: one datagram of 4,679 PARAM_REQUEST_LISTs made 330,000 PARAM_VALUEs.
    Requests within PARAM_LIST_INTERVAL_S of a list are answered by it."""
    from autopilot.vehicle.param_protocol import PARAM_LIST_INTERVAL_S
    h = Harness()
    n = len(h.core.params)
    for _ in range(1000):
        h.gcs(GCS.param_request_list_encode(1, 1))
    assert len(h.of_type("PARAM_VALUE")) == n
    h.wall += PARAM_LIST_INTERVAL_S        # a second later a request gets the list again
    h.gcs(GCS.param_request_list_encode(1, 1))
    assert len(h.of_type("PARAM_VALUE")) == 2 * n
    h.gcs(GCS.param_request_read_encode(1, 1, b"NTSMC_C2", -1))   # reads are not limited
    assert len(h.of_type("PARAM_VALUE")) == 2 * n + 1


def test_telemetry_values_beyond_float32_are_clipped_not_raised():
    from autopilot.vehicle.telemetry_messages import FLOAT32_MAX
    from autopilot.vehicle.telemetry_messages import wire_float as _f
    assert _f(1e300) == FLOAT32_MAX and _f(-1e300) == -FLOAT32_MAX
    assert _f(float("nan")) == 0.0 and _f(float("inf")) == 0.0 and _f(1.5) == 1.5
    GCS.named_value_float_encode(0, b"x", _f(1e300)).pack(GCS)     # packs


def test_param_takes_effect_at_once():
    runs = []
    for w1 in (None, 1.0):
        h = Harness()
        h.state()
        h.cmd(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        h.cmd(mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, Mode.AUTO)
        h.state()
        if w1 is not None:
            h.gcs(GCS.param_set_encode(1, 1, b"TSMC_W1", w1, mav.MAV_PARAM_TYPE_REAL32))
        h.state()
        runs.append(h.core.steps.out.tau_u)
    # tau_u = ... - W1 sat(S1) / M1 with sat(S1) = -1 while reaching: W1 0.5 -> 1.0 adds
    # 0.5 / M1 at the very next control step.
    assert runs[1] - runs[0] == pytest.approx(0.5 / V.M1, rel=1e-6)


def test_sys_status_prearm_bit_says_whether_arming_would_be_taken():
    """MAV_SYS_STATUS_PREARM_CHECK healthy exactly when COMPONENT_ARM_DISARM would be
    accepted (MAVSDK's health.is_armable reads this bit)."""
    h = Harness(state_timeout_s=0.5)
    bit = mav.MAV_SYS_STATUS_PREARM_CHECK

    def health():
        assert h.cmd(mav.MAV_CMD_REQUEST_MESSAGE, mav.MAVLINK_MSG_ID_SYS_STATUS) \
            == mav.MAV_RESULT_ACCEPTED
        st = h.of_type("SYS_STATUS")[-1]
        assert st.onboard_control_sensors_present & bit
        return bool(st.onboard_control_sensors_health & bit)

    assert not health()                                  # no state: arming is refused
    h.state()
    assert health()
    h.core.tick(h.wall + 0.6)                            # state failsafe
    assert not health()
    assert h.cmd(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mav.MAV_RESULT_TEMPORARILY_REJECTED


def test_state_failsafe_and_recovery():
    h = Harness(state_timeout_s=0.5)
    h.state()
    h.cmd(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    h.cmd(mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, Mode.AUTO)
    h.state()
    h.sent.clear()
    h.core.tick(h.wall + 0.6)
    assert any("failsafe" in t for t in h.texts())
    hil = h.of_type("HIL_ACTUATOR_CONTROLS")[-1]
    assert hil.controls[0] == 0.0 and hil.controls[1] == 0.0
    h.core.tick(h.wall + 1.7)
    assert h.of_type("HEARTBEAT")[-1].system_status == mav.MAV_STATE_CRITICAL
    h.wall += 2.0
    h.state()
    assert any("recovered" in t for t in h.texts())
    assert not h.core.state_failsafe and h.core.mode is Mode.AUTO


@pytest.mark.parametrize("sim_gap_ms, replanned", [(5, False), (2000, True)])
def test_state_recovery_replans_only_when_sim_time_went_on(sim_gap_ms, replanned):
    # A lockstep run whose processes stall for a second of wall time: sim time stands still,
    # the next state is one step on, and the reference must stay (the run stays the same).
    # Real time: two seconds of sim time passed uncontrolled, so plan from where it is.
    h = Harness(state_timeout_s=0.5)
    h.state()
    h.cmd(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    h.cmd(mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, Mode.AUTO)
    h.state()
    h.state()
    nav = h.core.flight
    h.core.tick(h.wall + 1.0)
    assert h.core.state_failsafe
    h.wall += 1.0
    h.t_ms += sim_gap_ms - 5
    h.state()
    assert not h.core.state_failsafe
    assert (h.core.flight is not nav) == replanned
    if replanned:
        assert h.core.flight.t0 == pytest.approx((h.t_ms - 5) / 1000.0)


def test_gcs_heartbeat_loss_loiter_requires_planner_else_standby():
    h = Harness(gcs_failsafe="standby", gcs_timeout_s=2.0)
    h.state()
    h.gcs(GCS.heartbeat_encode(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0))
    h.cmd(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    h.cmd(mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, Mode.AUTO)
    h.core.tick(h.wall + 1.0)
    assert h.core.mode is Mode.AUTO
    h.core.tick(h.wall + 2.5)
    assert h.core.mode is Mode.STANDBY and any("GCS heartbeat lost" in t for t in h.texts())


def test_law_failure_switches_to_fallback_and_never_nan():
    h = Harness()
    h.state()
    h.cmd(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    h.cmd(mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, Mode.AUTO)
    # Vehicle 4 m north of the line's start facing north: the reference is behind, ud < 0.
    for _ in range(50):
        h.state(x=5.0, y=0.0, yaw=0.0)
    assert h.core.steps.supervisor.in_fallback and any("fallback" in t for t in h.texts())
    hil = h.of_type("HIL_ACTUATOR_CONTROLS")[-1]
    assert all(math.isfinite(c) for c in hil.controls)
    # Non-finite states are rejected, not flown.
    n = len(h.of_type("HIL_ACTUATOR_CONTROLS"))
    h.state(x=float("nan"))
    h.state(yaw=float("inf"))
    assert len(h.of_type("HIL_ACTUATOR_CONTROLS")) == n
    for m in h.sent:
        for name in m.get_fieldnames():
            value = getattr(m, name)
            values = value if isinstance(value, list) else [value]
            assert all(math.isfinite(v) for v in values if isinstance(v, float)), (m, name)


def test_law_resumes_after_recover_s_and_says_so():
    """The supervisor's events become STATUSTEXT: fallback with the time and the status, then
    'law resumed' once the law has been OK for recover_s (0.5 s here) on the reference."""
    h = Harness(recover_s=0.5)
    h.state()
    h.cmd(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    h.cmd(mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, Mode.AUTO)
    for _ in range(20):
        h.state(x=5.0, y=0.0, yaw=0.0)
    fallback = [t for t in h.texts() if "fallback law" in t]
    assert fallback == ["tsmc at t=0.01s: UD_NONPOSITIVE, fallback law"]
    heading = math.atan2(0.25, 0.5)               # the line's direction
    ok_from = h.t_ms / 1000                       # the first state on the reference
    for _ in range(200):
        r = h.core.flight.sample(h.t_ms / 1000)
        h.state(x=r.xd, y=r.yd, yaw=heading, vx=r.xd1, vy=r.yd1)
        if not h.core.steps.supervisor.in_fallback:
            break
    assert not h.core.steps.supervisor.in_fallback
    assert h.t_ms / 1000 - 0.005 == pytest.approx(ok_from + 0.5)  # the step that resumed
    assert h.texts()[-1] == "tsmc: assumptions hold again, law resumed"


def test_after_a_sim_restart_every_stream_and_the_law_resume_at_once():
    """The sim restarts (its time goes from 30 s back to 0): LOCAL_POSITION_NED,
    GLOBAL_POSITION_INT, NAV_CONTROLLER_OUTPUT, NAMED_VALUE_FLOAT and SYS_STATUS come in
    the first second of the new run, and the law runs from its first step."""
    h = Harness()
    h.state()
    h.cmd(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    h.cmd(mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, Mode.AUTO)
    while h.t_ms <= 30_000:
        h.state(x=0.1 * h.t_ms / 1000)
    h.sent.clear()
    h.t_ms = 0
    for _ in range(200):                         # the first second of the new run
        h.state()
    streams = {"LOCAL_POSITION_NED", "GLOBAL_POSITION_INT", "NAV_CONTROLLER_OUTPUT",
               "NAMED_VALUE_FLOAT", "SYS_STATUS"}
    assert streams <= {m.get_type() for m in h.sent}
    assert "sim time went backwards: restarting" in h.texts()
    assert h.core.steps.out.t == pytest.approx(0.995)     # the law ran at the last step
