"""The vehicle core with an actuator vehicle: the wire encoding, the interface check against
the sim's HEARTBEAT, the demanded/available telemetry, the same commands as offline.

Messages are built the way they arrive (packed by a sender with its ids and parsed back).
"""

import math

import pytest
from pymavlink.dialects.v20 import common as mav

from autopilot.control.actuated import ControlPath
from autopilot.control.controller import Controller
from autopilot.control.supervisor import LawSupervisor, SupervisorSettings
from autopilot.guidance.analytic import paper_reference
from autopilot.link import hil, ids
from autopilot.model import load_vehicle
from autopilot.vehicle.core import AutopilotCore
from autopilot.vehicle.modes import Mode
from autopilot.vehicle.settings import AutopilotSettings
from tests.lossy_relay import wire

GCS = mav.MAVLink(None, ids.GCS_SYSID, ids.GCS_COMPID)
SIM = mav.MAVLink(None, ids.SIM_SYSID, ids.SIM_COMPID)
ACT = load_vehicle("remus100-prestero-2001")
FORCE = load_vehicle("remus100-paper")
ARM = mav.MAV_CMD_COMPONENT_ARM_DISARM


class Harness:
    def __init__(self, vehicle, autostart=False):
        self.sent = []
        self.core = AutopilotCore(AutopilotSettings(), vehicle, self.sent.append,
                                  analytic=paper_reference("line"), autostart=autostart)
        self.wall = 0.0
        self.t_ms = 0

    def cmd(self, command, *p):
        p = list(p) + [0.0] * (7 - len(p))
        before = len(self.sent)
        msg = GCS.command_long_encode(1, 1, command, 0, *p)
        self.core.handle(wire(msg, ids.GCS_SYSID, ids.GCS_COMPID), self.wall)
        acks = [m for m in self.sent[before:] if m.get_type() == "COMMAND_ACK"]
        assert len(acks) == 1
        return acks[0].result

    def sim_heartbeat(self, custom_mode):
        hb = SIM.heartbeat_encode(mav.MAV_TYPE_ONBOARD_CONTROLLER, mav.MAV_AUTOPILOT_INVALID,
                                  0, custom_mode, mav.MAV_STATE_ACTIVE)
        self.core.handle(wire(hb, ids.SIM_SYSID, ids.SIM_COMPID), self.wall)

    def state(self, x=1.0, y=0.5, yaw=0.4636, vx=0.0, vy=0.0, r=0.0):
        self.core.on_state(self.t_ms, x, y, vx, vy, yaw, r, self.wall)
        self.t_ms += 5
        self.wall += 0.005

    def of_type(self, mtype):
        return [m for m in self.sent if m.get_type() == mtype]

    def texts(self):
        return " | ".join(m.text for m in self.of_type("STATUSTEXT"))


def test_actuator_vehicle_waits_for_the_sims_announcement():
    h = Harness(ACT)
    h.state()
    assert h.cmd(ARM, 1) == mav.MAV_RESULT_TEMPORARILY_REJECTED
    assert "waiting for the sim's HEARTBEAT" in h.texts()
    status = h.of_type("SYS_STATUS")
    assert status and not status[-1].onboard_control_sensors_health \
        & mav.MAV_SYS_STATUS_PREARM_CHECK
    h.sim_heartbeat(hil.sim_custom_mode("actuators"))
    assert h.cmd(ARM, 1) == mav.MAV_RESULT_ACCEPTED


@pytest.mark.parametrize("vehicle, announced", [(ACT, "force"), (FORCE, "actuators")])
def test_mismatched_sim_is_refused_with_the_reason(vehicle, announced):
    h = Harness(vehicle)
    h.state()
    h.sim_heartbeat(hil.sim_custom_mode(announced))
    assert "interface mismatch" in h.texts()
    assert h.cmd(ARM, 1) == mav.MAV_RESULT_DENIED
    assert "arming refused: actuator interface mismatch" in h.texts()
    assert not h.core.armed


def test_unknown_announcement_refuses_both_kinds():
    for vehicle in (ACT, FORCE):
        h = Harness(vehicle)
        h.state()
        h.sim_heartbeat(9)
        assert h.cmd(ARM, 1) == mav.MAV_RESULT_DENIED
        assert "unknown actuator interface" in h.texts()


def test_force_vehicle_arms_before_any_announcement_and_disarms_on_a_mismatch():
    h = Harness(FORCE)
    h.state()
    assert h.cmd(ARM, 1) == mav.MAV_RESULT_ACCEPTED      # the contract of older sims
    h.sim_heartbeat(hil.sim_custom_mode("force"))
    assert h.core.armed
    h.sim_heartbeat(hil.sim_custom_mode("actuators"))
    assert not h.core.armed and "interface mismatch" in h.texts()


def test_autostart_waits_for_the_announcement():
    h = Harness(ACT, autostart=True)
    for _ in range(3):
        h.state()
    assert not h.core.armed and h.core.autostart
    h.sim_heartbeat(hil.sim_custom_mode("actuators"))
    h.state()
    assert h.core.armed and h.core.mode is Mode.AUTO


def test_commands_are_actuator_fractions_and_those_of_the_offline_control_path():
    """The core's commands are the shared ControlPath's on the same states: a second
    controller driven beside it gives the same channels, bit for bit."""
    h = Harness(ACT)
    h.sim_heartbeat(hil.sim_custom_mode("actuators"))
    h.state()
    assert h.cmd(ARM, 1) == mav.MAV_RESULT_ACCEPTED
    standby = h.of_type("HIL_ACTUATOR_CONTROLS")[-1]
    assert list(standby.controls[:2]) == [0.0, 0.0] and standby.controls[15] == 1.0
    custom = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert h.cmd(mav.MAV_CMD_DO_SET_MODE, custom, Mode.AUTO) == mav.MAV_RESULT_ACCEPTED
    settings = AutopilotSettings()
    path = ControlPath(ACT, LawSupervisor(SupervisorSettings("fallback", settings.recover_s,
                                                             settings.fallback), ACT))
    twin = None
    states = [(1.0 + 0.002 * k, 0.5 + 0.001 * k, 0.4636, 0.3, 0.1, 0.0) for k in range(400)]
    for x, y, yaw, vx, vy, r in states:
        t = h.t_ms / 1000.0
        before = len(h.sent)
        h.state(x, y, yaw, vx, vy, r)
        if twin is None:        # planned at the first state after the mode change
            twin = Controller(settings.law, ACT, h.core.flight, settings.rate_hz)
        c, s = math.cos(yaw), math.sin(yaw)
        cmd = path.step(twin, t, (x, y, yaw, vx * c + vy * s, -vx * s + vy * c, r))
        got = [m for m in h.sent[before:] if m.get_type() == "HIL_ACTUATOR_CONTROLS"][-1]
        want = hil.encode_actuator_controls(cmd.c0, cmd.c1)
        assert list(got.controls) == pytest.approx(want, abs=6e-8)   # float32 on the wire
        assert -1.0 <= got.controls[0] <= 1.0 and got.controls[15] == 1.0
    nv = {}
    for m in h.of_type("NAMED_VALUE_FLOAT"):
        nv[m.name] = m.value
    assert {"tau_u_dem", "tau_u_av", "tau_r_dem", "tau_r_av"} <= set(nv)
    assert all(math.isfinite(v) for v in nv.values())
    # at rest the propeller gives far less than the law asks: saturated, said so
    assert nv["tau_u_dem"] > nv["tau_u_av"] > 0.0


def test_the_sims_actuator_report_is_dropped_unread_by_the_vehicle():
    """ACTUATOR_OUTPUT_STATUS from the sim is for loggers; the vehicle's shell drops it by
    its length fields, without pymavlink (it comes every 4 steps of the lockstep)."""
    from autopilot.link import fastcodec
    from autopilot.vehicle.cli import serve_datagram
    h = Harness(ACT)
    report = fastcodec.encode_actuator_status(0, ids.SIM_SYSID, ids.SIM_COMPID,
                                              *hil.encode_actuator_status(1.0, 900.0, 3.0))
    decoded = []
    assert serve_datagram(h.core, lambda d: decoded.append(d) or [], report,
                          lambda: 0.0) is False
    assert decoded == []
    # the same message from another system is decoded and handled as usual
    other = fastcodec.encode_actuator_status(0, ids.GCS_SYSID, ids.GCS_COMPID,
                                             *hil.encode_actuator_status(1.0, 900.0, 3.0))
    serve_datagram(h.core, lambda d: decoded.append(d) or [], other, lambda: 0.0)
    assert decoded == [other]
