"""The UDP link helpers: loopback-only endpoints and the lockstep wait (poll, then sleep)."""

import socket
import threading

import pytest
from pymavlink.dialects.v20 import common as mav

from autopilot.link.udp import (
    check_loopback,
    new_parser,
    parse_datagram,
    parse_endpoint,
    wait_readable,
)
from autopilot.validation import ParameterError
from autopilot.vehicle.cli import main as autopilot_main
from sim.config import SimSettings


@pytest.mark.parametrize("text, expected", [
    ("127.0.0.1:14551", ("127.0.0.1", 14551)),
    (":14552", ("127.0.0.1", 14552)),
    ("14553", ("127.0.0.1", 14553)),
    ("localhost", ("127.0.0.1", 14550)),
    ("127.0.0.2:9", ("127.0.0.2", 9)),
])
def test_parse_endpoint_loopback(text, expected):
    assert parse_endpoint(text, 14550) == expected


@pytest.mark.parametrize("text, words", [
    ("10.0.0.1:14550", "only IPv4 loopback"),
    ("example.com:14550", "expected a loopback IP"),
    ("127.0.0.1:x", "is not a number"),
    ("127.0.0.1:70000", "outside 1..65535"),
])
def test_parse_endpoint_refuses_non_loopback_and_bad_ports(text, words):
    with pytest.raises(ValueError, match=words):
        parse_endpoint(text, 14550)


def test_check_loopback_refuses_ipv6_loopback():
    with pytest.raises(ValueError, match="IPv4 loopback"):
        check_loopback("::1")


@pytest.fixture
def pair():
    a = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    b = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    a.bind(("127.0.0.1", 0))
    b.bind(("127.0.0.1", 0))
    a.setblocking(False)
    yield a, b
    a.close()
    b.close()


@pytest.mark.parametrize("spin_s", [0.0, 200e-6, 1.0])
def test_wait_readable_sees_a_waiting_datagram(pair, spin_s):
    a, b = pair
    b.sendto(b"x", a.getsockname())
    assert wait_readable(a, 1.0, spin_s)
    assert a.recvfrom(16)[0] == b"x"


@pytest.mark.parametrize("timeout, spin_s", [(0.02, 0.0), (0.02, 200e-6), (0.01, 0.05)])
def test_wait_readable_false_without_data(pair, timeout, spin_s):
    a, _ = pair
    assert not wait_readable(a, timeout, spin_s)


@pytest.mark.parametrize("spin_s", [0.0, 0.002])
def test_wait_readable_wakes_for_a_late_datagram(pair, spin_s):
    """A datagram sent after the poll window (or during it) still ends the wait."""
    a, b = pair
    timer = threading.Timer(0.01, lambda: b.sendto(b"late", a.getsockname()))
    timer.start()
    try:
        assert wait_readable(a, 5.0, spin_s)
        assert a.recvfrom(16)[0] == b"late"
    finally:
        timer.cancel()


@pytest.mark.parametrize("value", [-1.0, float("nan"), 2e6])
def test_sim_settings_refuse_bad_spin(value):
    with pytest.raises(ParameterError, match="spin_us"):
        SimSettings(spin_us=value)


@pytest.mark.parametrize("fields, words", [
    (dict(clock="lockstep", max_speedup=0.0), "a positive finite factor"),
    (dict(clock="lockstep", max_speedup=float("inf")), "a positive finite factor"),
    (dict(clock="speedup", speedup=4.0, max_speedup=4.0), "unless clock is 'lockstep'"),
])
def test_sim_settings_refuse_bad_max_speedup(fields, words):
    with pytest.raises(ParameterError, match=f"max_speedup.*{words}"):
        SimSettings(**fields)


@pytest.mark.parametrize("args", [["--speedup", "0"], ["--lockstep", "--speedup", "-2"]])
def test_sim_cli_refuses_a_non_positive_speedup(args, capsys):
    from sim.cli import main as sim_main
    assert sim_main(["--udp", "0", *args]) == 2
    assert "--speedup" in capsys.readouterr().err


def test_autopilot_refuses_bad_spin(capsys):
    assert autopilot_main(["--spin-us", "-5"]) == 2
    assert "--spin-us" in capsys.readouterr().err


@pytest.mark.parametrize("skip", [True, False])
def test_vehicle_link_drops_the_lockstep_loop_undecoded_by_default(skip):
    """A ground station skips the sim's per-step state and the per-step actuator commands
    (relayed to every peer, ~28,000/s in lockstep) but still reads everything else,
    including the sim's other messages and the vehicle's LOCAL_POSITION_NED."""
    from pymavlink.dialects.v20 import common as mav

    from gcs_tools.vehicle.link import VehicleLink

    hub = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    hub.bind(("127.0.0.1", 0))
    link = VehicleLink(hub.getsockname()[1], skip_sim_stream=skip)
    try:
        sim, veh = mav.MAVLink(None, 250, 191), mav.MAVLink(None, 1, 1)
        sent = [sim.local_position_ned_encode(5, 1, 2, 0, 0, 0, 0).pack(sim)
                + sim.attitude_encode(5, 0, 0, 0.5, 0, 0, 0).pack(sim),
                veh.hil_actuator_controls_encode(5000, [0.1] * 16, 0, 0).pack(veh),
                sim.system_time_encode(1, 5).pack(sim),
                veh.local_position_ned_encode(5, 1, 2, 0, 0, 0, 0).pack(veh),
                veh.heartbeat_encode(12, 0, 0, 0, 4).pack(veh)]
        for data in sent:
            hub.sendto(data, ("127.0.0.1", link.link.local_port))
        got = []
        for _ in range(20):
            got += [(m.get_srcSystem(), m.get_type()) for m in link.poll(0.05)]
            if len(got) >= (3 if skip else 6):
                break
        got += [(m.get_srcSystem(), m.get_type()) for m in link.poll(0.1)]   # nothing more
        kept = [(250, "SYSTEM_TIME"), (1, "LOCAL_POSITION_NED"), (1, "HEARTBEAT")]
        loop = [(250, "LOCAL_POSITION_NED"), (250, "ATTITUDE"), (1, "HIL_ACTUATOR_CONTROLS")]
        assert sorted(got) == sorted(kept if skip else kept + loop)
    finally:
        link.close()
        hub.close()


def test_a_truncated_frame_does_not_swallow_the_next_datagram():
    # Found by the fuzzer: pymavlink keeps unparsed bytes between calls, so a datagram that
    # ends in a truncated frame ate the start of the next one (0 of 10 requests answered).
    enc = mav.MAVLink(None, 255, 190)
    good = enc.param_request_read_encode(1, 1, b"TSMC_W1", -1).pack(enc)
    parser = new_parser()
    answered = 0
    for k in range(10):
        msgs, bad = parse_datagram(parser, good[:12 - k % 3])     # a truncated frame
        assert msgs == [] and bad == 1
        msgs, bad = parse_datagram(parser, good)
        answered += [m.get_type() for m in msgs] == ["PARAM_REQUEST_READ"] and bad == 0
    assert answered == 10
    # garbage around whole frames: the frames still come out, the garbage is counted
    msgs, bad = parse_datagram(parser, b"\x01\x02" + good + good)
    assert [m.param_id for m in msgs] == ["TSMC_W1", "TSMC_W1"] and bad >= 1
