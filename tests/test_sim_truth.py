"""auv-sim with a truth model: the interface it announces and checks, the actuator report,
the sensor model on what it emits. The server object is driven in-process over loopback,
every message read back with pymavlink (what a peer sees).
"""

from __future__ import annotations

import math
import socket
import time

import pytest
from pymavlink.dialects.v20 import common as mav

from autopilot.link import fastcodec, hil, ids
from autopilot.link.udp import set_buffers
from sim.config import SimSettings
from sim.plants import make_plant
from sim.server import SimServer
from sim.truth import CurrentParams, SensorParams
from tests.sitl import ManualClock, free_udp_port


@pytest.fixture
def peer():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    set_buffers(s)
    s.bind(("127.0.0.1", 0))
    s.setblocking(False)
    yield s
    s.close()


def _server(vehicle="remus100-prestero-2001", sensors=None, current=None, **fields):
    srv = SimServer(SimSettings(port=free_udp_port(), **fields),
                    make_plant(vehicle, current), log=lambda text: None, clock=ManualClock(),
                    sensors=sensors)
    return srv


def _messages(s: socket.socket, wait_s: float = 0.05) -> list:
    parser = mav.MAVLink(None)
    out = []
    end = time.monotonic() + wait_s
    while time.monotonic() < end:
        try:
            data = s.recv(65535)
        except BlockingIOError:
            time.sleep(0.002)
            continue
        out.extend(parser.parse_buffer(data) or [])
    return out


def _command(srv, s, controls, k=None):
    t_us = hil.sim_time_usec((srv.k if k is None else k) * srv.dt)
    s.sendto(fastcodec.encode_hil(0, ids.VEHICLE_SYSID, ids.VEHICLE_COMPID, t_us, controls,
                                  0, hil.FLAG_LOCKSTEP), ("127.0.0.1", srv.port))
    time.sleep(0.01)
    srv.service(0.0)


def test_truth_sim_announces_actuators_at_once_to_a_new_peer(peer):
    srv = _server()
    try:
        peer.sendto(b"join", ("127.0.0.1", srv.port))
        time.sleep(0.01)
        srv.service(0.0)
        hbs = [m for m in _messages(peer) if m.get_type() == "HEARTBEAT"]
        assert hbs and hil.interface_from_custom_mode(hbs[0].custom_mode) == "actuators"
        assert hbs[0].type == mav.MAV_TYPE_ONBOARD_CONTROLLER
    finally:
        srv.close()
    force = _server("remus100-paper")
    try:
        peer.sendto(b"join", ("127.0.0.1", force.port))
        time.sleep(0.01)
        force.service(0.0)
        hbs = [m for m in _messages(peer) if m.get_type() == "HEARTBEAT"]
        assert hbs and hbs[0].custom_mode == 0
    finally:
        force.close()


def test_force_commands_are_refused_and_never_flown(peer):
    srv = _server()
    try:
        _command(srv, peer, hil.encode_controls(2000.0, 1000.0))
        assert srv.cmd == (0.0, 0.0) and srv.cmd_step is None     # lockstep would not step
        assert srv.stats.rejected_commands == 1
        texts = "".join(m.text for m in _messages(peer) if m.get_type() == "STATUSTEXT")
        assert "actuator interface mismatch" in texts and "sends force commands" in texts
        _command(srv, peer, hil.encode_actuator_controls(0.8, -0.5))
        assert srv.cmd == pytest.approx((0.8, -0.5)) and srv.cmd_step == srv.k
    finally:
        srv.close()


def test_actuator_commands_are_refused_by_a_force_sim(peer):
    srv = _server("remus100-paper")
    try:
        _command(srv, peer, hil.encode_actuator_controls(0.8, -0.5))
        assert srv.cmd == (0.0, 0.0) and srv.cmd_step is None
        _command(srv, peer, [0.5, 0.25] + [0.0] * 13 + [0.7])       # unknown marker
        assert srv.stats.rejected_commands == 2 and srv.cmd_step is None
        _command(srv, peer, hil.encode_controls(100.0, 5.0))
        assert srv.cmd == pytest.approx((100.0, 5.0))
    finally:
        srv.close()


def test_the_sim_flies_the_command_through_the_truth_and_reports_the_actuators(peer):
    """Full shaft and rudder commands for 2 s: the reported shaft speed and rudder angle are
    the plant's own state at those steps, the rudder turning the vehicle to starboard."""
    srv = _server(actuator_report_steps=4)
    try:
        peer.sendto(b"join", ("127.0.0.1", srv.port))
        time.sleep(0.01)
        srv.service(0.0)
        _messages(peer)
        states = []
        for _ in range(400):
            srv.step((1.0, 1.0))
            states.append(srv.x)
        msgs = [m for m in _messages(peer, 0.2) if m.get_type() == "ACTUATOR_OUTPUT_STATUS"]
        assert len(msgs) == 100
        plant = srv.plant
        for m in msgs:
            t_s, rpm, deg = hil.decode_actuator_status(m.time_usec, m.active, m.actuator)
            k = round(t_s / srv.dt)
            x = states[k - 1]
            assert rpm == pytest.approx(plant.shaft_rpm(x), rel=1e-6)
            assert deg == pytest.approx(plant.rudder_deg(x), rel=1e-6, abs=1e-6)
        assert plant.rudder_deg(states[-1]) == pytest.approx(13.6, abs=0.01)
        assert states[-1][5] > 0.0          # positive rudder command: turning to starboard
    finally:
        srv.close()


def test_sensor_model_on_the_emitted_state(peer):
    """With a heading bias of 2 deg and a velocity bias the emitted yaw and the body
    velocity recovered as the autopilot does (NED velocity rotated by the emitted yaw) are
    the truth plus the biases."""
    sen = SensorParams(heading_bias_deg=2.0, velocity_bias_surge_m_s=0.1,
                       velocity_bias_sway_m_s=-0.05)
    srv = _server(sensors=sen, current=CurrentParams(0.2, 45.0))
    try:
        peer.sendto(b"join", ("127.0.0.1", srv.port))
        time.sleep(0.01)
        srv.service(0.0)
        _messages(peer)
        for _ in range(50):
            srv.step((0.5, 0.2))
        truth = srv.x
        got: dict[int, dict[str, object]] = {ids.SIM_COMPID: {}, ids.TRUTH_COMPID: {}}
        for m in _messages(peer, 0.2):
            if m.get_type() in ("LOCAL_POSITION_NED", "ATTITUDE") \
                    and m.get_srcSystem() == ids.SIM_SYSID and m.time_boot_ms == 250 \
                    and m.get_srcComponent() in got:       # not the AHRS's own ATTITUDE
                got[m.get_srcComponent()][m.get_type()] = m
        # the measured state on the sim's component, its truth on the truth component
        assert got[ids.TRUTH_COMPID]["ATTITUDE"].yaw == pytest.approx(truth[2], abs=1e-6)
        lp, att = got[ids.SIM_COMPID]["LOCAL_POSITION_NED"], got[ids.SIM_COMPID]["ATTITUDE"]
        assert att.yaw == pytest.approx(truth[2] + math.radians(2.0), abs=1e-6)
        c, s = math.cos(att.yaw), math.sin(att.yaw)
        u, v = lp.vx * c + lp.vy * s, -lp.vx * s + lp.vy * c
        assert (u, v) == pytest.approx((truth[3] + 0.1, truth[4] - 0.05), abs=1e-6)
        assert (lp.x, lp.y) == pytest.approx((truth[0], truth[1]), abs=1e-5)
    finally:
        srv.close()


def test_sim_refuses_a_current_for_a_force_plant_and_both_noise_options():
    from sim.cli import main
    assert main(["--vehicle", "remus100-paper", "--current", "0.3", "90", "--duration",
                 "0.1"]) == 2
    assert main(["--vehicle", "remus100-prestero-2001", "--position-noise-m", "0.1",
                 "--position-sigma", "0.1", "--duration", "0.1"]) == 2


def test_initial_speed_starts_the_truth_model_at_speed_with_its_shaft_at_trim():
    """--initial-speed: the surge speed at step 0, the shaft at the speed that holds it
    (so a steady shaft command keeps it); out-of-range speeds are refused by name."""
    from autopilot.validation import ParameterError
    srv = _server(initial_speed_m_s=1.5)
    try:
        x0 = srv.x
        assert x0[3] == 1.5 and x0[4] == 0.0 and x0[5] == 0.0
        rpm = srv.plant.shaft_rpm(x0)
        assert rpm == pytest.approx(srv.plant.trim_shaft_rpm(1.5), rel=1e-9) and rpm > 0
        frac = rpm / srv.plant.truth.propeller.max_rpm
        for _ in range(400):        # 2 s with the shaft held: the speed holds
            srv.step((frac, 0.0))
        assert srv.x[3] == pytest.approx(1.5, abs=1e-3)
    finally:
        srv.close()
    for bad in (-0.1, 3.5, math.nan):
        with pytest.raises(ParameterError, match="initial_speed_m_s"):
            SimSettings(port=free_udp_port(), initial_speed_m_s=bad)
