"""The command table: which MAV_CMD each handler serves, what it passes on, what it refuses.

The handlers are driven with a recording vehicle (the CommandedVehicle protocol), and the
whole path (COMMAND_LONG / COMMAND_INT -> table -> COMMAND_ACK) with the real core on
seeded random parameters, NaN and inf included.
"""

import math
import random

import pytest
from pymavlink.dialects.v20 import common as mav

from autopilot.geo import ned_to_latlon
from autopilot.guidance.analytic import paper_reference
from autopilot.link import ids
from autopilot.model import load_vehicle
from autopilot.vehicle import commands
from autopilot.vehicle.core import AutopilotCore
from autopilot.vehicle.modes import Mode
from autopilot.vehicle.settings import AutopilotSettings
from autopilot.vehicle.telemetry import TelemetrySchedule
from tests.lossy_relay import wire

NAN, INF = float("nan"), float("inf")
GCS = mav.MAVLink(None, ids.GCS_SYSID, ids.GCS_COMPID)


class Recorder:
    """A vehicle that records what the handlers ask of it and accepts everything."""

    def __init__(self, mode=Mode.STANDBY, can_navigate=True):
        self.mode = mode
        self.settings = AutopilotSettings()
        self.telemetry = TelemetrySchedule(10.0)
        self.can_navigate = can_navigate
        self.calls = []

    def __getattr__(self, name):
        if name in ("arm", "set_mode", "statustext", "start_mission", "goto",
                    "set_mission_current"):
            def call(*args):
                self.calls.append((name, *args))
                return mav.MAV_RESULT_ACCEPTED
            return call
        raise AttributeError(name)


def p7(*p):
    return tuple(float(x) for x in p) + (0.0,) * (7 - len(p))


def test_table_serves_the_documented_commands_and_names_them():
    assert set(commands.HANDLERS) == {
        mav.MAV_CMD_COMPONENT_ARM_DISARM, mav.MAV_CMD_DO_SET_MODE, mav.MAV_CMD_MISSION_START,
        mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAV_CMD_REQUEST_MESSAGE,
        mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, mav.MAV_CMD_DO_REPOSITION,
        mav.MAV_CMD_DO_SET_MISSION_CURRENT}
    names = {v: k for k, v in vars(mav).items() if k.startswith("MAV_CMD_")
             and isinstance(v, int)}
    for number, handler in commands.HANDLERS.items():
        doc = handler.__doc__ or ""
        assert f"{names[number]} ({number})" in doc, handler.__name__
        assert "param1" in doc, handler.__name__
    assert commands.execute(Recorder(), mav.MAV_CMD_NAV_TAKEOFF, p7()) == \
        mav.MAV_RESULT_UNSUPPORTED


def test_arm_and_mode_handlers():
    v = Recorder()
    assert commands.execute(v, mav.MAV_CMD_COMPONENT_ARM_DISARM, p7(1)) == 0
    assert commands.execute(v, mav.MAV_CMD_COMPONENT_ARM_DISARM, p7(0, 21196)) == 0
    assert commands.execute(v, mav.MAV_CMD_COMPONENT_ARM_DISARM, p7(1, NAN)) == 0   # MAVSDK
    custom = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    commands.execute(v, mav.MAV_CMD_DO_SET_MODE, p7(custom, Mode.LOITER))
    commands.execute(v, mav.MAV_CMD_DO_SET_MODE, p7(custom, 4, 4))     # PX4 AUTO.MISSION
    commands.execute(v, mav.MAV_CMD_DO_SET_MODE, p7(custom, Mode.GUIDED, NAN))
    assert v.calls == [("arm", True), ("arm", False), ("arm", True),
                       ("set_mode", Mode.LOITER), ("set_mode", Mode.AUTO),
                       ("set_mode", Mode.GUIDED)]


# (command, params, the parameter the STATUSTEXT must name): every one DENIED, nothing done.
REFUSED = [
    (mav.MAV_CMD_COMPONENT_ARM_DISARM, p7(2), "param1 (arm)"),
    (mav.MAV_CMD_COMPONENT_ARM_DISARM, p7(NAN), "param1 (arm)"),
    (mav.MAV_CMD_COMPONENT_ARM_DISARM, p7(1, 3), "param2 (force)"),
    (mav.MAV_CMD_DO_SET_MODE, p7(1, 7.9), "param2 (custom mode) 7.9"),
    (mav.MAV_CMD_DO_SET_MODE, p7(1, 99), "param2 (custom mode) 99"),
    (mav.MAV_CMD_DO_SET_MODE, p7(1, INF), "param2 (custom mode)"),
    (mav.MAV_CMD_DO_SET_MODE, p7(1, NAN), "param2 (custom mode)"),
    (mav.MAV_CMD_DO_SET_MODE, p7(1, 1e30), "param2 (custom mode)"),
    (mav.MAV_CMD_DO_SET_MODE, p7(0, 3), "param1 (base mode) 0"),
    (mav.MAV_CMD_DO_SET_MODE, p7(NAN, 3), "param1 (base mode)"),
    (mav.MAV_CMD_DO_SET_MODE, p7(1.5, 3), "param1 (base mode)"),
    (mav.MAV_CMD_DO_SET_MODE, p7(1, 4, 2), "PX4 mode (4, 2)"),
    (mav.MAV_CMD_DO_SET_MODE, p7(1, 4, 0.5), "param3 (custom sub mode)"),
    (mav.MAV_CMD_DO_SET_MODE, p7(1, 4, INF), "param3 (custom sub mode)"),
    (mav.MAV_CMD_MISSION_START, p7(-2), "param1 (first item) -2"),
    (mav.MAV_CMD_MISSION_START, p7(1.5), "param1 (first item)"),
    (mav.MAV_CMD_MISSION_START, p7(INF), "param1 (first item)"),
    (mav.MAV_CMD_MISSION_START, p7(0, -1), "param2 (last item)"),
    (mav.MAV_CMD_SET_MESSAGE_INTERVAL, p7(NAN, 1), "param1 (message id)"),
    (mav.MAV_CMD_SET_MESSAGE_INTERVAL, p7(32.5, 1), "param1 (message id)"),
    (mav.MAV_CMD_SET_MESSAGE_INTERVAL, p7(2**24, 1), "param1 (message id)"),
    (mav.MAV_CMD_SET_MESSAGE_INTERVAL, p7(32, -5), "param2 (interval) -5"),
    (mav.MAV_CMD_SET_MESSAGE_INTERVAL, p7(32, NAN), "param2 (interval)"),
    (mav.MAV_CMD_SET_MESSAGE_INTERVAL, p7(32, 1e30), "param2 (interval)"),
    (mav.MAV_CMD_REQUEST_MESSAGE, p7(INF), "param1 (message id)"),
    (mav.MAV_CMD_REQUEST_MESSAGE, p7(-1), "param1 (message id)"),
    (mav.MAV_CMD_REQUEST_MESSAGE, p7(148.2), "param1 (message id)"),
    (mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, p7(2), "param1 (request)"),
    (mav.MAV_CMD_DO_REPOSITION, p7(-1, 1.5, 0, 0, 41.5, -70.6), "param2 (flags)"),
    (mav.MAV_CMD_DO_REPOSITION, p7(-1, INF, 0, 0, 41.5, -70.6), "param2 (flags)"),
    (mav.MAV_CMD_DO_REPOSITION, p7(-1, 1, 0, 0, NAN, -70.6), "param5 (latitude)"),
    (mav.MAV_CMD_DO_REPOSITION, p7(-1, 1, 0, 0, 91, -70.6), "param5 (latitude)"),
    (mav.MAV_CMD_DO_REPOSITION, p7(-1, 1, 0, 0, 41.5, INF), "param6 (longitude)"),
    (mav.MAV_CMD_DO_REPOSITION, p7(-1, 0, 0, 0, 41.5, -70.6), "param2 (flags) 0"),
    (mav.MAV_CMD_DO_SET_MISSION_CURRENT, p7(NAN), "param1 (item)"),
    (mav.MAV_CMD_DO_SET_MISSION_CURRENT, p7(2.5), "param1 (item)"),
    (mav.MAV_CMD_DO_SET_MISSION_CURRENT, p7(-2), "param1 (item)"),
    (mav.MAV_CMD_DO_SET_MISSION_CURRENT, p7(1, 2), "param2 (reset)"),
]


@pytest.mark.parametrize("command, params, named", REFUSED)
def test_a_bad_parameter_is_denied_with_a_text_naming_it(command, params, named):
    v = Recorder()
    assert commands.execute(v, command, params) == mav.MAV_RESULT_DENIED
    assert len(v.calls) == 1 and v.calls[0][0] == "statustext", v.calls
    text = v.calls[0][1]
    assert text.startswith(f"{commands.command_name(command)} refused: "), text
    assert named in text, text
    assert v.telemetry.take_requested() == []
    assert all(v.telemetry.interval_s(m) == TelemetrySchedule(10.0).interval_s(m)
               for m in v.telemetry.streams)


def test_mission_start_first_item():
    v = Recorder()
    for p1, first in ((0, None), (1, 1), (3.0, 3), (NAN, None), (65535, 65535)):
        commands.execute(v, mav.MAV_CMD_MISSION_START, p7(p1))
        assert v.calls[-1] == ("start_mission", first)


def test_message_commands_reach_the_schedule():
    v = Recorder()
    att = mav.MAVLINK_MSG_ID_ATTITUDE
    assert commands.execute(v, mav.MAV_CMD_SET_MESSAGE_INTERVAL, p7(att, 50_000)) == 0
    assert v.telemetry.interval_s(att) == pytest.approx(0.05)
    assert commands.execute(v, mav.MAV_CMD_SET_MESSAGE_INTERVAL, p7(att, -1)) == 0
    assert v.telemetry.interval_s(att) < 0
    assert commands.execute(v, mav.MAV_CMD_REQUEST_MESSAGE,
                            p7(mav.MAVLINK_MSG_ID_HEARTBEAT)) == 0
    assert commands.execute(v, mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, p7(1)) == 0
    assert v.telemetry.take_requested() == [mav.MAVLINK_MSG_ID_HEARTBEAT,
                                            mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION]


def test_reposition_converts_degrees_and_deg_e7_to_ned():
    s = AutopilotSettings()
    lat, lon = ned_to_latlon(-25.0, 40.0, s.origin_lat_deg, s.origin_lon_deg)
    change = mav.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE
    v = Recorder()
    commands.execute(v, mav.MAV_CMD_DO_REPOSITION, p7(-1, change, 0, NAN, lat, lon, 0))
    commands.execute(v, mav.MAV_CMD_DO_REPOSITION,
                     p7(-1, change, 0, NAN, round(lat * 1e7), round(lon * 1e7), 0),
                     frame=mav.MAV_FRAME_GLOBAL)
    for call in v.calls:
        assert call[0] == "goto"
        # degE7 resolves ~1 cm
        assert call[1:3] == pytest.approx((-25.0, 40.0), abs=0.02)
    v.calls.clear()
    # NaN flags (not given) in GUIDED; a local frame, no planner (the refusals: REFUSED)
    assert commands.execute(Recorder(Mode.GUIDED), mav.MAV_CMD_DO_REPOSITION,
                            p7(-1, NAN, 0, 0, lat, lon)) == 0
    assert commands.execute(v, mav.MAV_CMD_DO_REPOSITION, p7(-1, change, 0, 0, 1, 1),
                            frame=mav.MAV_FRAME_LOCAL_NED) == mav.MAV_RESULT_UNSUPPORTED
    assert commands.execute(Recorder(can_navigate=False), mav.MAV_CMD_DO_REPOSITION,
                            p7(-1, change, 0, 0, lat, lon)) == mav.MAV_RESULT_UNSUPPORTED
    assert v.calls == []


@pytest.mark.parametrize("seed", range(5))
def test_random_and_non_finite_params_never_crash_the_core(seed):
    """Every command of the table with random params (NaN, inf, huge, negative): exactly one
    COMMAND_ACK per command, with the command's number, and no exception."""
    rng = random.Random(seed)
    sent = []
    core = AutopilotCore(AutopilotSettings(), load_vehicle("remus100-paper"), sent.append,
                         analytic=paper_reference("line"))
    core.on_state(0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    specials = [NAN, INF, -INF, 0.0, 1.0, -1.0, 1e30, 3.0, 4.0, 209.0]
    for _ in range(60):
        command = rng.choice(sorted(commands.HANDLERS))
        p = [rng.choice(specials) if rng.random() < 0.5 else rng.uniform(-1e3, 1e3)
             for _ in range(7)]
        before = len(sent)
        if rng.random() < 0.5:
            msg = GCS.command_long_encode(1, 1, command, 0, *p)
        else:
            x, y = (rng.randint(-2**31, 2**31 - 1) for _ in range(2))
            msg = GCS.command_int_encode(1, 1, rng.choice([0, 1, 5, 6]), command, 0, 0,
                                         p[0], p[1], p[2], p[3], x, y, p[6])
        core.handle(wire(msg, ids.GCS_SYSID, ids.GCS_COMPID), 0.0)
        acks = [m for m in sent[before:] if m.get_type() == "COMMAND_ACK"]
        assert len(acks) == 1 and acks[0].command == command
    assert all(math.isfinite(c) for m in sent if m.get_type() == "HIL_ACTUATOR_CONTROLS"
               for c in m.controls)
