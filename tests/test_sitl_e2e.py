"""End to end over real loopback UDP: auv-sim and auv-autopilot as separate processes."""

import random
import re
import socket
import time

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mav

from autopilot.link import ids
from experiments.case import Case, run_case
from tests.sitl import Gcs, free_udp_port, handler_errors, processes, value_name

pytestmark = pytest.mark.sitl


def _collect_surfaces(gcs: Gcs, t_end_s: float, timeout: float = 60.0):
    """S1 and S2 by sim ms, and every hdl_err value heard (handler exceptions: 0)."""
    s1, s2, hdl = {}, {}, []
    deadline = time.monotonic() + timeout
    t_max = 0
    while time.monotonic() < deadline and t_max < t_end_s * 1000:
        for m in gcs.poll(0.05):
            if m.get_type() == "NAMED_VALUE_FLOAT" and m.get_srcSystem() == ids.VEHICLE_SYSID:
                name = value_name(m)
                if name in ("s1", "s2"):
                    (s1 if name == "s1" else s2)[m.time_boot_ms] = m.value
                    t_max = max(t_max, m.time_boot_ms)
                elif name == "hdl_err":
                    hdl.append(m.value)
    return s1, s2, hdl


def _reach(series: dict, phi: float = 0.01):
    for t_ms in sorted(series):
        if abs(series[t_ms]) <= phi:
            return t_ms / 1000.0
    return None


# spin_us 0: both processes sleep in select() for every datagram instead of polling first;
# pace 10: lockstep held to at most 10x real time. Lockstep makes the run the same.
@pytest.mark.parametrize("scheme, spin_us, pace", [
    ("tsmc", "200", None), ("ftsmc", "200", None), ("ntsmc", "200", None),
    ("tsmc", "0", None), ("tsmc", "200", 10.0)])
def test_lockstep_line_matches_offline(tmp_path, scheme, spin_us, pace):
    port = free_udp_port()
    paced = ["--speedup", f"{pace:g}"] if pace else ["--quiet"]
    sim = ("sim.cli", ["--udp", str(port), "--lockstep", "--duration", "8",
                       "--spin-us", spin_us, *paced])
    with processes(sim, tmp_path=tmp_path) as procs:
        gcs = Gcs(port)
        try:
            time.sleep(0.2)
            ap = ("autopilot.vehicle.cli", ["--connect", f"127.0.0.1:{port}", "--scheme", scheme,
                                    "--reference", "line", "--autostart",
                                    "--telem-rate-hz", "200", "--quiet",
                                    "--spin-us", spin_us])
            with processes(ap, tmp_path=tmp_path, settle_s=0.0):
                s1, s2, hdl = _collect_surfaces(gcs, 7.9)
        finally:
            gcs.close()
        assert procs[0].alive() or procs[0].proc.returncode == 0, procs[0].output()
        if pace:   # the sim's own account of the run: never faster than the pace
            procs[0].proc.wait(10)
            speed = re.search(r"([\d.]+)x real time", procs[0].output())
            assert speed is not None, procs[0].output()
            assert float(speed.group(1)) <= pace * 1.02
    result, off = run_case(Case(scheme=scheme, duration_s=8.0))
    # Every control step's S1 and S2 came over the wire at 200 Hz; no handler exception.
    assert len(s1) >= 1500 and min(s1) == 0
    assert hdl and set(hdl) == {0.0}
    for name, series, offline in (("s1", s1, off["s1_reach_s"]), ("s2", s2, off["s2_reach_s"])):
        assert offline is not None
        # The same run: at every instant received, the surface equals the offline one.
        # The wire carries float32 and the law sees the state as float32, nothing else
        # differs. Measured (8 s of the line, every scheme): before the surface reaches
        # the layer |dS| <= 2.5e-7 (4 float32 steps of S ~ 1); inside the layer, where
        # the switching term's slope W/phi amplifies the rounding, <= 2.3e-4 (TSMC,
        # FTSMC S2). Tolerances: 4x those figures.
        keys = np.array(sorted(series))
        got = np.array([series[k] for k in keys])
        want = result[name][keys // 5]
        before = keys < round(offline * 1000)
        np.testing.assert_allclose(got[before], want[before], rtol=0, atol=1e-6)
        np.testing.assert_allclose(got[~before], want[~before], rtol=0, atol=1e-3)
        # so the surface enters the boundary layer at the same control step: the first
        # instant received at or after the offline one (a lost datagram delays only
        # the observation)
        first = min(k for k in series if k >= round(offline * 1000)) / 1000.0
        assert _reach(series) == first, (name, _reach(series), offline)


def _garbage(rng: random.Random) -> list[bytes]:
    good = mav.MAVLink(None, 255, 190)
    frame = good.command_long_encode(1, 1, mav.MAV_CMD_REQUEST_MESSAGE, 0,
                                     mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0, 0, 0, 0, 0,
                                     0).pack(good)
    bad_crc = bytearray(frame)
    bad_crc[-1] ^= 0x5A
    out = [bytes(rng.getrandbits(8) for _ in range(rng.randint(1, 300))) for _ in range(50)]
    out += [frame[:k] for k in range(1, len(frame))]           # truncated frames
    out += [bytes(bad_crc)] * 5
    out += [b"\xfd" * 40, b"\xfe\xff" + b"\x00" * 300, b""]
    return out


def test_bad_input_leaves_sim_and_autopilot_running(tmp_path):
    port = free_udp_port()
    sim = ("sim.cli", ["--udp", str(port), "--speedup", "5"])
    ap = ("autopilot.vehicle.cli", ["--connect", f"127.0.0.1:{port}", "--reference", "line"])
    with processes(sim, ap, tmp_path=tmp_path) as procs:
        gcs = Gcs(port, skip_sim_stream=False)   # it checks the sim still streams
        try:
            assert gcs.wait_type("HEARTBEAT", 5) is not None
            out = procs[1].output()
            ap_port = int(re.search(r"from 127\.0\.0\.1:(\d+)", out).group(1))
            rng = random.Random(7)
            raw = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            for data in _garbage(rng):
                raw.sendto(data, ("127.0.0.1", port))      # to the sim (relayed to all)
                raw.sendto(data, ("127.0.0.1", ap_port))   # straight to the autopilot
            raw.close()
            # A bad-CRC request must not be answered; a good one must.
            gcs.seen.clear()
            deadline = time.monotonic() + 0.5
            while time.monotonic() < deadline:
                gcs.poll(0.05)
            assert not any(m.get_type() == "AUTOPILOT_VERSION" for m in gcs.seen)
            assert gcs.command(mav.MAV_CMD_REQUEST_MESSAGE,
                               mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION) == mav.MAV_RESULT_ACCEPTED
            assert gcs.wait_type("AUTOPILOT_VERSION", 3) is not None
            state = gcs.wait_type("LOCAL_POSITION_NED", 3, src=ids.SIM_SYSID)
            assert state is not None
            assert gcs.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mav.MAV_RESULT_ACCEPTED
            assert handler_errors(gcs) == 0
        finally:
            gcs.close()
        assert all(p.alive() for p in procs), [p.output() for p in procs]


def test_sim_zeroes_actuators_without_commands(tmp_path):
    port = free_udp_port()
    sim = ("sim.cli", ["--udp", str(port), "--command-timeout", "0.3"])
    with processes(sim, tmp_path=tmp_path):
        gcs = Gcs(port, skip_sim_stream=False)
        fake = Gcs(port, sysid=ids.VEHICLE_SYSID, compid=ids.VEHICLE_COMPID)
        try:
            for k in range(20):   # a vehicle that commands full thrust, then goes silent
                fake.send(fake.mav.hil_actuator_controls_encode(k * 5000, [1.0] + [0.0] * 15,
                                                                0, 1))
                fake.poll(0.01)
            text = gcs.wait(lambda m: m.get_type() == "STATUSTEXT"
                            and "no actuator command" in m.text, 5)
            assert text is not None and text.get_srcSystem() == ids.SIM_SYSID
            # After the timeout the sim keeps running and the surge decays (zero thrust).
            a = gcs.wait_type("LOCAL_POSITION_NED", 2, src=ids.SIM_SYSID)
            deadline = time.monotonic() + 1.0
            while time.monotonic() < deadline:
                gcs.poll(0.05)
            gcs.backlog.clear()
            b = gcs.wait_type("LOCAL_POSITION_NED", 2, src=ids.SIM_SYSID)
            assert b.time_boot_ms > a.time_boot_ms
            assert abs(b.vx) < abs(a.vx)
        finally:
            gcs.close()
            fake.close()
