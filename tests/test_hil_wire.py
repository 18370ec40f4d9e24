"""The wire contract of autopilot/link/hil.py: commands, interface marker, actuator report.

Checked through pymavlink's own encoder and parser (the bytes a real peer would see), so a
field in the wrong place or the wrong type fails here.
"""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as mav

from autopilot.link import hil
from autopilot.model.vehicle import load_vehicle

F32 = st.floats(-4.0, 4.0, width=32)


def _roundtrip(msg):
    """Pack with pymavlink and parse back (float32 on the wire)."""
    sender = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    parser = mav.MAVLink(None)
    out = parser.parse_buffer(msg.pack(sender))
    assert out is not None and len(out) == 1
    return out[0]


def test_force_encoding_is_unchanged_and_marked_force():
    c = hil.encode_controls(500.0, -250.0)
    assert c[:2] == [0.25, -0.25] and c[2:] == [0.0] * 14
    assert hil.controls_interface(c) == hil.INTERFACE_FORCE
    assert hil.decode_controls(c) == (500.0, -250.0, True)


@given(a=F32, b=F32)
def test_actuator_encoding_roundtrips_through_pymavlink(a, b):
    c = hil.encode_actuator_controls(a, b)
    assert len(c) == 16 and c[2:15] == [0.0] * 13
    m = _roundtrip(mav.MAVLink_hil_actuator_controls_message(123, c, 129, hil.FLAG_LOCKSTEP))
    assert hil.controls_interface(m.controls) == hil.INTERFACE_ACTUATORS
    shaft, rudder, ok = hil.decode_actuator_controls(m.controls)
    assert ok
    assert shaft == min(1.0, max(-1.0, a)) and rudder == min(1.0, max(-1.0, b))


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_actuator_encoding_never_sends_non_finite(bad):
    c = hil.encode_actuator_controls(bad, bad)
    assert c[0] == 0.0 and c[1] == 0.0 and c[15] == 1.0
    bad_in = [bad, 0.5] + [0.0] * 13 + [1.0]
    assert hil.decode_actuator_controls(bad_in) == (0.0, 0.0, False)


def test_today_autopilots_are_read_as_force():
    """A controls array with 0 in channel 15 (every autopilot before the marker)."""
    legacy = [0.1, 0.2] + [0.0] * 14
    assert hil.controls_interface(legacy) == hil.INTERFACE_FORCE


@pytest.mark.parametrize("marker", [0.5, -1.0, 2.0, math.nan])
def test_unknown_marker_is_no_interface(marker):
    c = [0.0] * 15 + [marker]
    assert hil.controls_interface(c) is None
    assert hil.pairing_error(None, hil.INTERFACE_FORCE) is not None
    assert hil.controls_interface([0.0] * 4) is None


def test_encode_command_dispatches_on_interface():
    assert hil.encode_command("force", 2000.0, 0.0) == hil.encode_controls(2000.0, 0.0)
    assert hil.encode_command("actuators", 0.5, -0.5) == hil.encode_actuator_controls(0.5, -0.5)
    with pytest.raises(ValueError, match="interface"):
        hil.encode_command("thrusters", 0.0, 0.0)


def test_interface_of_vehicle_files():
    assert hil.interface_of(load_vehicle("remus100-paper")) == "force"
    assert hil.interface_of(load_vehicle("remus100-prestero")) == "force"
    assert hil.interface_of(load_vehicle("remus100-prestero-2001")) == "actuators"
    assert hil.interface_of(load_vehicle("remus100-fossen-2021")) == "actuators"


@pytest.mark.parametrize("ap, sim, ok", [
    ("force", "force", True), ("actuators", "actuators", True),
    ("force", "actuators", False), ("actuators", "force", False),
    ("actuators", None, False), (None, None, False),
])
def test_pairing_error_says_which_sides(ap, sim, ok):
    err = hil.pairing_error(ap, sim)
    assert (err is None) == ok
    if not ok:
        assert "mismatch" in err and "refused" in err
        if ap == "force" and sim == "actuators":
            assert "sends force commands" in err and "takes actuator commands" in err
        if ap == "actuators" and sim == "force":
            assert "sends actuator commands" in err and "takes force commands" in err


def test_sim_heartbeat_announces_interface_through_pymavlink():
    for interface in hil.INTERFACES:
        hb = mav.MAVLink_heartbeat_message(mav.MAV_TYPE_ONBOARD_CONTROLLER,
                                           mav.MAV_AUTOPILOT_INVALID, 0,
                                           hil.sim_custom_mode(interface),
                                           mav.MAV_STATE_ACTIVE, 3)
        got = _roundtrip(hb)
        assert hil.interface_from_custom_mode(got.custom_mode) == interface
    # Today's sims send custom_mode 0: force.
    assert hil.interface_from_custom_mode(0) == "force"
    assert hil.interface_from_custom_mode(7) is None


@given(t=st.floats(0, 1e5), rpm=st.floats(-2000, 2000), deg=st.floats(-45, 45))
def test_actuator_status_roundtrips_through_pymavlink(t, rpm, deg):
    time_usec, active, actuator = hil.encode_actuator_status(t, rpm, deg)
    m = _roundtrip(mav.MAVLink_actuator_output_status_message(time_usec, active, actuator))
    got = hil.decode_actuator_status(m.time_usec, m.active, m.actuator)
    assert got is not None
    t_s, rpm2, deg2 = got
    assert t_s == round(t * 1e6) * 1e-6
    # float32 on the wire: the values rounded to float32, exactly
    assert rpm2 == float(np.float32(rpm)) and deg2 == float(np.float32(deg))
    assert m.actuator[2:] == [0.0] * 30


@pytest.mark.parametrize("active, actuator", [
    (0b01, [1000.0, 3.0]),                 # rudder not marked active
    (0b10, [1000.0, 3.0]),                 # shaft not marked active
    (0b11, [math.nan, 3.0]),
    (0b11, [1000.0, math.inf]),
    (0b11, [1000.0, 120.0]),               # not a rudder angle
    (0b11, [2e5, 0.0]),                    # not a shaft speed
    (0b11, [1000.0]),                      # too short
    ("x", [1000.0, 3.0]),                  # not an integer
])
def test_actuator_status_refuses_bad_reports(active, actuator):
    assert hil.decode_actuator_status(10, active, actuator) is None


def test_actuator_status_never_sends_non_finite():
    _, _, actuator = hil.encode_actuator_status(1.0, math.nan, math.inf)
    assert actuator[:2] == [0.0, 0.0]
