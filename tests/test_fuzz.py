"""The fuzzer (tests/fuzz_mavlink.py) and a bounded, seeded fuzz run against the real processes.

The first tests check the fuzzer against pymavlink's own parser (its frames are well-formed,
from a ground station, seeded, and cover the common dialect) and the session's checks
against a fake vehicle. The last one (marked ``sitl``) starts ``auv-sim`` and
``auv-autopilot`` on a free loopback port, flies the square mission and sends the fuzz
stream to the sim's hub (which relays it to the vehicle) for ``--fuzz-seconds`` (default
25) at ``--fuzz-rate`` datagrams per second (default 250) from seed ``--fuzz-seed``
(default 1)::

    python -m pytest tests/test_fuzz.py -s --fuzz-seed 7 --fuzz-seconds 60

It fails if a process exits, any process prints a traceback or the vehicle's ``hdl_err``
count is not zero, a vehicle heartbeat gap exceeds 1.5 s (kernel receive times), a
PARAM_REQUEST_READ probe (every 3 s, the stream paused) goes unanswered for 2 s, or a
process's RSS grows by 50 MB or more (growth past 1 GB stops the run at once). A failure
prints the summary, the last datagrams sent (``python tests/fuzz_mavlink.py --seed S
--start K`` prints datagram K of seed S and on) and the tails of both processes' output.

The sim runs in real time, not lockstep: the vehicle's deadlines (a control step per state at
200 Hz, the state-age failsafe, the 1 Hz heartbeat) are wall-clock deadlines on a real
vehicle, and in real time a handler that blocks shows as missed steps and a heartbeat gap,
where lockstep would hold the sim and hide it. Real time also bounds the CPU both processes
take (lockstep runs them flat out), so the heartbeat-gap check measures the vehicle, not the
contention of a two-core CI machine.
"""

from __future__ import annotations

import collections
import math
import socket
import threading
import time
from pathlib import Path

import pytest
from fuzz_mavlink import (
    ALL_COMMANDS,
    MAX_UDP_PAYLOAD,
    FuzzSession,
    MavlinkFuzzer,
    vehicle_param_names,
)
from pymavlink.dialects.v20 import common as mav
from sitl import Gcs, free_udp_port, processes

NAMES = ("CTRL_SCHEME", "TSMC_W1", "LOIT_RADIUS_M", "GUID_ACC_MAX", "FS_STATE_TMO")
MISSION = Path(__file__).resolve().parent.parent / "missions" / "square.yaml"


def _parse(data: bytes) -> list:
    parser = mav.MAVLink(None)
    parser.robust_parsing = True
    return parser.parse_buffer(data) or []


def _floats(msg) -> list[float]:
    out = []
    for name, ftype in zip(msg.fieldnames, msg.fieldtypes, strict=True):
        if ftype in ("float", "double"):
            v = getattr(msg, name)
            out.extend(v if isinstance(v, list) else [v])
    return out


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_fuzz_frames_are_well_formed_and_from_a_ground_station(seed):
    fz = MavlinkFuzzer(seed, NAMES)
    for d in fz.stream(3000):
        assert len(d.data) <= MAX_UDP_PAYLOAD
        msgs = _parse(d.data)
        if d.family != "garbage":
            # pymavlink checks the CRC (with CRC_EXTRA): a bad one would be BAD_DATA.
            assert [m.get_type() for m in msgs] == [d.kind], d.what
            assert (msgs[0].get_srcSystem(), msgs[0].get_srcComponent()) == (255, 190)
            assert d.data[0] == 0xFD                       # MAVLink 2
        for m in msgs:
            # Garbage may hold frames of unknown ids (pymavlink cannot check their CRC);
            # every frame it can check is ours.
            if m.get_type() != "BAD_DATA" and not m.get_type().startswith("UNKNOWN_"):
                assert m.get_srcSystem() == 255, d.what


def test_fuzz_covers_every_type_every_command_and_the_extremes():
    fz = MavlinkFuzzer(11, NAMES)
    types, commands, names, floats = set(), set(), set(), []
    ints: dict[str, set] = collections.defaultdict(set)
    full_strings = 0
    for d in fz.stream(12000):
        if d.family == "garbage":
            continue
        (m,) = _parse(d.data)
        types.add(m.get_type())
        if m.get_type() in ("COMMAND_LONG", "COMMAND_INT"):
            commands.add(m.command)
        if m.get_type() == "PARAM_SET":
            names.add(m.param_id)
        floats.extend(_floats(m))
        for fname, ftype in zip(m.fieldnames, m.fieldtypes, strict=True):
            v = getattr(m, fname)
            if ftype.startswith(("int", "uint")) and isinstance(v, int):
                ints[ftype].add(v)
            if ftype == "char" and isinstance(v, str) and len(v) >= 16:
                full_strings += 1
    assert types == {cls.msgname for cls in mav.mavlink_map.values()}
    assert set(ALL_COMMANDS) <= commands
    assert set(NAMES) <= names
    assert any(math.isnan(v) for v in floats)
    for value in (math.inf, -math.inf, 1e38, -1e15, 1e15):
        assert any(v == pytest.approx(value, rel=1e-6) for v in floats
                   if not math.isnan(v)), value
    for ftype, (lo, hi) in (("uint8_t", (0, 255)), ("int16_t", (-32768, 32767)),
                            ("uint32_t", (0, 2 ** 32 - 1)), ("int32_t", (-(2 ** 31), 2 ** 31 - 1)),
                            ("uint64_t", (0, 2 ** 64 - 1))):
        assert {lo, hi} <= ints[ftype], ftype
    assert -1 in ints["int16_t"] and -1 in ints["int32_t"]
    assert full_strings > 0
    assert fz.sent_families.keys() == {"any_type", "command", "mission", "param", "guided",
                                       "garbage"}


def test_fuzz_is_seeded():
    a = [d.data for d in MavlinkFuzzer(5, NAMES).stream(500)]
    b = [d.data for d in MavlinkFuzzer(5, NAMES).stream(500)]
    c = [d.data for d in MavlinkFuzzer(6, NAMES).stream(500)]
    assert a == b
    assert a != c


def test_fuzz_refuses_the_vehicle_and_the_sim_as_source():
    for src in ((1, 1), (250, 191)):
        with pytest.raises(ValueError, match="spoofing them is for signing to stop"):
            MavlinkFuzzer(1, src=src)


def test_fuzz_answers_the_vehicle_item_requests_without_changing_its_stream():
    fz, ref = MavlinkFuzzer(9, NAMES), MavlinkFuzzer(9, NAMES)
    for _ in range(5000):
        d, r = fz.next(), ref.next()
        assert d.data == r.data
        (m,) = _parse(d.data) if d.family != "garbage" else (None,)
        if m is not None and m.get_type() == "MISSION_COUNT" and 1 <= m.count <= 6:
            break
    else:
        pytest.fail("no small MISSION_COUNT in 5000 datagrams")
    for seq in range(m.count):
        req = mav.MAVLink_mission_request_int_message(255, 190, seq, m.mission_type)
        (item_dg,) = fz.answer(req, now=float(seq))
        (item,) = _parse(item_dg.data)
        assert item.get_type() in ("MISSION_ITEM_INT", "MISSION_ITEM") and item.seq == seq
    other = mav.MAVLink_mission_request_int_message(255, 191, 0, m.mission_type)
    assert fz.answer(other, now=100.0) == []               # not asked of us
    beyond = mav.MAVLink_mission_request_int_message(255, 190, m.count, m.mission_type)
    assert fz.answer(beyond, now=100.0) == []
    assert [fz.next().data for _ in range(200)] == [ref.next().data for _ in range(200)]


@pytest.mark.wallclock
@pytest.mark.sitl
def test_fuzz_stream_leaves_sim_and_vehicle_flying(tmp_path, request):
    from gcs_tools.mission.client import upload_blocking
    from gcs_tools.mission.files import load_items

    seed = request.config.getoption("--fuzz-seed")
    seconds = request.config.getoption("--fuzz-seconds")
    rate = request.config.getoption("--fuzz-rate")
    port = free_udp_port()
    sim = ("sim.cli", ["--udp", str(port)])
    ap = ("autopilot.vehicle.cli", ["--connect", f"127.0.0.1:{port}"])
    with processes(sim, ap, tmp_path=tmp_path) as procs:
        gcs = Gcs(port)
        try:
            assert gcs.wait_vehicle(15) is not None, procs[1].output()
            names = list(gcs.param_list(timeout=10))
            assert len(names) > 20, names
            for _ in range(3):       # the setup, not under test: a loaded machine may be slow
                result = upload_blocking(gcs.link, load_items(MISSION), timeout_s=30)
                if result.ok:
                    break
            assert result.ok, result.message
            assert gcs.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mav.MAV_RESULT_ACCEPTED
            assert gcs.command(mav.MAV_CMD_MISSION_START) == mav.MAV_RESULT_ACCEPTED
        finally:
            gcs.close()
        session = FuzzSession(port, MavlinkFuzzer(seed, names),
                              {"auv-sim": procs[0].proc, "auv-autopilot": procs[1].proc},
                              duration_s=seconds, rate_hz=rate)
        report = session.run()
        time.sleep(0.2)
        outputs = {"auv-sim": procs[0].output(), "auv-autopilot": procs[1].output()}
        alive = {"auv-sim": procs[0].alive(), "auv-autopilot": procs[1].alive()}
    lines = report.lines()
    print("\n".join(["", "fuzz summary:", *lines]))
    failures = []
    for name, ok in alive.items():
        if not ok or name in report.exits:
            failures.append(f"{name} exited")
    if report.aborted and not report.exits:
        failures.append(report.aborted)          # the RSS guard
    for name, text in outputs.items():
        if "Traceback" in text:
            failures.append(f"{name} printed a traceback (a handler exception)")
    bad_counts = [(t, n, v) for t, n, v in report.hdl_err if v != 0]
    if bad_counts:
        failures.append(f"handler-exception count not zero: {bad_counts[:5]}")
    if report.hdl_err and report.hdl_err_final is None and not report.exits:
        failures.append("no hdl_err reading after the fuzz stopped (the vehicle sent them "
                        "before)")
    if report.heartbeats == 0:
        failures.append("no vehicle heartbeat during the fuzz")
    if report.heartbeat_gaps:
        failures.append(f"vehicle heartbeat gaps over 1.5 s (t, gap): "
                        f"{[(round(t, 2), round(g, 2)) for t, g in report.heartbeat_gaps]}")
    if not report.probes or report.unanswered():
        failures.append(f"PARAM_REQUEST_READ unanswered: "
                        f"{[(round(p.t, 2), p.what) for p in report.unanswered()]} "
                        f"of {len(report.probes)} probes")
    for name in alive:
        growth = report.rss_growth_mb(name)
        if name not in report.exits and (growth is None or growth >= 50.0):
            failures.append(f"{name} RSS growth {growth} MB (limit 50)")
    if failures:
        tails = [f"--- {name} output (tail) ---\n" + "\n".join(text.splitlines()[-40:])
                 for name, text in outputs.items()]
        params = "" if names == vehicle_param_names() else " --params " + ",".join(names)
        pytest.fail("\n".join([f"seed {seed}: " + "; ".join(failures), *lines,
                               "--- last datagrams sent (t, #index, what); the stream: "
                               f"python tests/fuzz_mavlink.py --seed {seed} --start K{params}",
                               *list(report.history)[-25:],
                               "--- vehicle STATUSTEXT (last) ---", *list(report.texts)[-15:],
                               *tails]), pytrace=False)


class _FakeVehicle(threading.Thread):
    """A stand-in for the hub and the vehicle on one socket: heartbeats every 0.25 s (none
    from ``pause[0]`` to ``pause[1]`` s), a PARAM_VALUE for each PARAM_REQUEST_READ, or, with
    ``burst``, every parameter at once (as a PARAM_REQUEST_LIST answer)."""

    def __init__(self, pause=(None, None), burst=False):
        super().__init__(daemon=True)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.05)
        self.port = self.sock.getsockname()[1]
        self.pause, self.burst = pause, burst
        self.mav = mav.MAVLink(None, srcSystem=1, srcComponent=1)
        self.stop = threading.Event()

    def _values(self, names):
        return b"".join(mav.MAVLink_param_value_message(n.encode(), 1.0, 9, len(NAMES),
                                                        NAMES.index(n)).pack(self.mav)
                        for n in names)

    def run(self):
        peer, t0, next_hb = None, time.monotonic(), 0.0
        while not self.stop.is_set():
            try:
                data, peer = self.sock.recvfrom(65535)
                msgs = _parse(data)        # a fresh parser per datagram, as UDP wants
            except (TimeoutError, OSError, mav.MAVError):
                msgs = []
            for m in msgs:
                if m.get_type() != "PARAM_REQUEST_READ":
                    continue
                i = m.param_index
                name = m.param_id if i < 0 else NAMES[i] if i < len(NAMES) else None
                if name in NAMES:
                    self.sock.sendto(self._values(NAMES if self.burst else [name]), peer)
            t = time.monotonic() - t0
            paused = self.pause[0] is not None and self.pause[0] <= t < self.pause[1]
            if peer is not None and t >= next_hb and not paused:
                next_hb = t + 0.25
                self.sock.sendto(mav.MAVLink_heartbeat_message(
                    mav.MAV_TYPE_SUBMARINE, mav.MAV_AUTOPILOT_GENERIC, 0, 0, 3, 3)
                    .pack(self.mav), peer)


def _fake_session(fake, seconds=4.0):
    fake.start()
    try:
        return FuzzSession(fake.port, MavlinkFuzzer(4, NAMES, weights={"garbage": 1}), {},
                           duration_s=seconds, rate_hz=50, probe_every_s=0.8,
                           probe_timeout_s=0.6).run()
    finally:
        fake.stop.set()
        fake.join(2)
        fake.sock.close()


@pytest.mark.slow
def test_fuzz_session_sees_a_heartbeat_pause_and_answered_probes():
    rep = _fake_session(_FakeVehicle(pause=(1.5, 4.0)))
    assert rep.heartbeats >= 4
    assert len(rep.heartbeat_gaps) == 1 and rep.heartbeat_gaps[0][1] >= 2.0
    assert rep.probes and not rep.unanswered()


@pytest.mark.slow
def test_fuzz_session_does_not_take_a_parameter_burst_for_the_probe_answer():
    rep = _fake_session(_FakeVehicle(burst=True), seconds=2.5)
    assert rep.probes and len(rep.unanswered()) == len(rep.probes)
    assert not rep.heartbeat_gaps
