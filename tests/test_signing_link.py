"""Signing in the transport layer, in-process: the fast codec's signing encoders, the
verifier's short paths, MavUdp endpoints over loopback, the sim's command intake, the
listen-address policy and the refusals of the command lines before any socket exists.

The processes themselves are in tests/test_signing_e2e.py.
"""

from __future__ import annotations

import os
import random
import socket
import time

import pytest
from pymavlink.dialects.v20 import common as mav

from autopilot.link import fastcodec, hil, ids
from autopilot.link.signing.clock import EPOCH_UNIX_S, SigningClock
from autopilot.link.signing.signer import Signer
from autopilot.link.signing.verifier import Verdict, Verifier
from autopilot.link.udp import MavUdp, is_loopback, listen_policy, parse_listen
from autopilot.model.vehicle import load_vehicle
from gcs_tools.signing.keys import write_key
from sim.config import SimSettings
from sim.force_plant import ForcePlant
from sim.hub import Hub
from sim.server import SimServer

KEY = bytes(range(1, 33))
OTHER_KEY = bytes(range(2, 34))
T0_UNIX = EPOCH_UNIX_S + 300_000_000.0


class WallClock:
    """A settable wall clock (Unix seconds)."""

    def __init__(self, unix_s: float = T0_UNIX) -> None:
        self.unix_s = unix_s

    def __call__(self) -> float:
        return self.unix_s


def pymavlink_receiver(key: bytes) -> mav.MAVLink:
    m = mav.MAVLink(None, 0, 0)
    m.signing.secret_key = key
    m.signing.timestamp = (int(T0_UNIX) - EPOCH_UNIX_S) * 100_000
    return m


# --- the fast codec signs as it encodes ---------------------------------------------------

def test_signed_encoders_equal_signing_the_unsigned_frames_and_pymavlink_verifies():
    """encode_state/encode_hil with a signer give the bytes Signer.sign gives for the
    unsigned frames (same clock readings), and pymavlink accepts their signatures."""
    rng = random.Random(7)
    for _ in range(200):
        link_id = rng.randrange(256)
        a = Signer(KEY, SigningClock(WallClock()), link_id)
        b = Signer(KEY, SigningClock(WallClock()), link_id)
        seq, t_ms = rng.randrange(256), rng.randrange(1 << 32)
        floats = [rng.choice((0.0, rng.uniform(-1e3, 1e3))) for _ in range(7)]
        plain = fastcodec.encode_state(seq, 250, 191, t_ms, *floats)
        signed = fastcodec.encode_state(seq, 250, 191, t_ms, *floats, signer=b)
        assert signed == a.sign_datagram(plain)
        controls = [rng.choice((0.0, rng.uniform(-1, 1))) for _ in range(16)]
        t_us, mode, flags = rng.randrange(1 << 64), rng.randrange(256), rng.randrange(1 << 64)
        plain_hil = fastcodec.encode_hil(seq, 1, 1, t_us, controls, mode, flags)
        signed_hil = fastcodec.encode_hil(seq, 1, 1, t_us, controls, mode, flags, signer=b)
        assert signed_hil == a.sign(plain_hil)
        rx = pymavlink_receiver(KEY)
        msgs = rx.parse_buffer(signed + signed_hil)
        assert [m.get_type() for m in msgs] == ["LOCAL_POSITION_NED", "ATTITUDE",
                                                 "HIL_ACTUATOR_CONTROLS"]
        assert rx.signing.goodsig_count == 3 and rx.signing.badsig_count == 0
        assert fastcodec.decode_state(signed, 250) == fastcodec.decode_state(plain, 250)
        assert fastcodec.decode_hil(signed_hil) == fastcodec.decode_hil(plain_hil)


def test_logger_and_live_decoders_read_signed_traffic_as_unsigned():
    """auv-gcs log and live decode (unverified) every frame of a signed network the same
    as its unsigned form: the JSON of the fields, the sim-time channel messages."""
    from gcs_tools.foxglove.live import LiveRouter, LiveSettings
    from gcs_tools.mavjson.codec import FrameDecoder
    rng = random.Random(3)
    tx = mav.MAVLink(None, 1, 1)
    signer = Signer(KEY, SigningClock(WallClock()), 9)
    plain, signed = [], []
    for k in range(40):
        msgs = (mav.MAVLink_heartbeat_message(12, 0, 129, 3, 4, 3),
                mav.MAVLink_local_position_ned_message(5 * k, rng.uniform(-9, 9), 0.5, 0.0,
                                                       rng.uniform(-1, 1), 0.0, 0.0),
                mav.MAVLink_statustext_message(6, b"waypoint 2 reached", 0, 0))
        tx.seq = k
        datagram = b"".join(m.pack(tx) for m in msgs)
        plain.append(datagram)
        signed.append(signer.sign_datagram(datagram))
    a, b = FrameDecoder(), FrameDecoder()
    for p, q in zip(plain, signed, strict=True):
        fa, fb = a.decode(p), b.decode(q)
        assert len(fa) == 3
        assert [(f.sysid, f.compid, f.seq, f.codec.name, f.codec.json_bytes(f.values))
                for f in fa] == [(f.sysid, f.compid, f.seq, f.codec.name,
                                  f.codec.json_bytes(f.values)) for f in fb]
    assert a.bad_frames == b.bad_frames == 0
    ra, rb = LiveRouter(LiveSettings()), LiveRouter(LiveSettings())
    out_a = [[(c.topic, t, pl) for c, t, pl in ra.feed(p, 0.1 * i)] for i, p in enumerate(plain)]
    out_b = [[(c.topic, t, pl) for c, t, pl in rb.feed(q, 0.1 * i)]
             for i, q in enumerate(signed)]
    assert out_a == out_b and any(out_a)


# --- the verifier's short paths -----------------------------------------------------------

def _two(signer: Signer, t_ms: int = 5) -> bytes:
    return fastcodec.encode_state(0, 250, 191, t_ms, 1.0, 2.0, 0.0, 0.1, 0.2, 0.3, 0.4,
                                  signer=signer)


def test_two_frame_datagrams_keep_exactly_their_good_frames():
    wall = WallClock()
    good = Signer(KEY, SigningClock(wall), 1)
    forger = Signer(OTHER_KEY, SigningClock(wall), 1)
    verifier = Verifier(KEY, SigningClock(wall))
    both = _two(good)
    assert verifier.filter(both) is both                    # all accepted: the datagram
    g = _two(good)
    f = _two(forger)
    g1, g2 = g[:g[1] + 25], g[g[1] + 25:]
    f1, f2 = f[:f[1] + 25], f[f[1] + 25:]
    assert verifier.filter(g1 + f2) == g1
    g = _two(good)
    g1, g2 = g[:g[1] + 25], g[g[1] + 25:]
    assert verifier.filter(f1 + g2) == g2
    assert verifier.filter(f1 + f2) == b""
    assert verifier.filter(g1 + g2) == b""                  # replayed, both
    assert verifier.totals[Verdict.BAD_SIGNATURE] == 4
    assert verifier.totals[Verdict.REPLAYED] == 2
    assert verifier.totals[Verdict.ACCEPTED] == 4


def test_second_frame_sees_the_clock_the_first_one_raised():
    """A frame more than a minute behind one accepted before it in the same datagram is
    too old, as if the two had come in two datagrams."""
    wall = WallClock()
    verifier = Verifier(KEY, SigningClock(wall))
    late = Signer(KEY, SigningClock(WallClock(T0_UNIX + 120.0)), 1)
    early = Signer(KEY, SigningClock(wall), 2)
    a = fastcodec.encode_hil(0, 1, 1, 0, [0.0] * 16, 0, 0, signer=late)
    b = fastcodec.encode_hil(0, 1, 1, 0, [0.0] * 16, 0, 0, signer=early)
    assert verifier.filter(a + b) == a
    assert verifier.totals[Verdict.TOO_OLD] == 1


# --- MavUdp endpoints ---------------------------------------------------------------------

def _endpoint(sysid: int, key: bytes | None = None, verify: bool = True) -> MavUdp:
    return MavUdp(("127.0.0.1", 9), sysid, 1, key=key, verify=verify)


def _receive(udp: MavUdp, want: int = 1, timeout: float = 2.0) -> list:
    out: list = []
    deadline = time.monotonic() + timeout
    while len(out) < want and time.monotonic() < deadline:
        out.extend(udp.recv(0.05))
    return out


def _heartbeat(udp: MavUdp) -> None:
    udp.send(udp.mav.heartbeat_encode(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0))


def test_signed_endpoint_accepts_signed_drops_the_rest_and_reports():
    rx = _endpoint(1, KEY)
    senders = {"signed": _endpoint(21, KEY), "unsigned": _endpoint(22),
               "wrong key": _endpoint(23, OTHER_KEY)}
    raw = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    capture = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    capture.bind(("127.0.0.1", 0))
    try:
        for s in senders.values():
            s.remote = ("127.0.0.1", rx.local_port)
            _heartbeat(s)
        got = _receive(rx, 1)
        time.sleep(0.2)
        got += rx.recv(0.0)
        assert [(m.get_srcSystem(), m.get_type()) for m in got] == [(21, "HEARTBEAT")]
        # the signed sender's next datagram, captured and then sent twice
        senders["signed"].remote = capture.getsockname()
        _heartbeat(senders["signed"])
        frame = capture.recv(65535)
        raw.sendto(frame, ("127.0.0.1", rx.local_port))
        assert [m.get_srcSystem() for m in _receive(rx, 1)] == [21]
        raw.sendto(frame, ("127.0.0.1", rx.local_port))
        time.sleep(0.2)
        assert rx.recv(0.0) == []
        assert rx.signing_report(100.0) == ("signing: rejected 1 unsigned, 1 badly signed, "
                                            "1 replayed messages from 21/1 (1), 22/1 (1), "
                                            "23/1 (1)")
        assert rx.signing_report(105.0) is None       # nothing new (and within 10 s)
    finally:
        for s in (rx, *senders.values()):
            s.close()
        raw.close()
        capture.close()


def test_recording_endpoint_signs_its_own_and_passes_everything_on():
    """verify=False (the logger, the live bridge): all traffic comes through; what it
    sends is signed."""
    logger = _endpoint(255, KEY, verify=False)
    vehicle = _endpoint(1, KEY)
    unsigned = _endpoint(22)
    try:
        unsigned.remote = ("127.0.0.1", logger.local_port)
        logger.remote = ("127.0.0.1", vehicle.local_port)
        _heartbeat(unsigned)
        assert [m.get_srcSystem() for m in _receive(logger, 1)] == [22]
        _heartbeat(logger)
        assert [m.get_srcSystem() for m in _receive(vehicle, 1)] == [255]
        assert logger.signing_report(0.0) is None
    finally:
        for s in (logger, vehicle, unsigned):
            s.close()


def test_skipped_datagrams_are_neither_verified_nor_counted():
    rx = _endpoint(255, KEY)
    rx.skip = lambda data: True
    tx = _endpoint(1)
    try:
        tx.remote = ("127.0.0.1", rx.local_port)
        _heartbeat(tx)
        time.sleep(0.2)
        assert rx.recv(0.05) == [] and rx.rx_datagrams == 1
        assert rx.signing_report(0.0) is None
    finally:
        rx.close()
        tx.close()


def test_the_vehicle_drops_the_sims_actuator_report_before_verifying_it():
    """auv-autopilot's main loop reads with ``skip=is_actuator_report``: the sim's report
    (signed or forged) is dropped unread and uncounted; its state datagram is verified."""
    from autopilot.vehicle.cli import is_actuator_report

    rx = _endpoint(1, KEY)
    tx = _endpoint(ids.SIM_SYSID)
    try:
        tx.remote = ("127.0.0.1", rx.local_port)
        forger = Signer(OTHER_KEY, SigningClock(time.time), 0)
        signer = Signer(KEY, SigningClock(time.time), 0)
        report = fastcodec.encode_actuator_status(0, ids.SIM_SYSID, ids.SIM_COMPID, 5, 3,
                                                  [1.0] * 32, forger)
        state = fastcodec.encode_state(1, ids.SIM_SYSID, ids.SIM_COMPID, 5, 1.0, 2.0, 0.0,
                                       0.5, 0.0, 0.1, 0.0, signer)
        assert is_actuator_report(report) and not is_actuator_report(state)
        for data in (report, state, report):
            tx.send_raw(data)
        time.sleep(0.2)
        got = list(rx.datagrams(0.05, skip=is_actuator_report))
        assert got == [state] and rx.rx_datagrams == 3
        assert rx.signing_report(0.0) is None          # the forged report was never checked
    finally:
        rx.close()
        tx.close()


class _TextCore:
    """The part of AutopilotCore a signed handler uses: it records texts and messages."""

    def __init__(self) -> None:
        self.texts: list[str] = []
        self.handled: list[str] = []

    def statustext(self, text: str, severity: int) -> None:
        self.texts.append(text)

    def handle(self, msg, wall: float) -> None:
        self.handled.append(msg.get_type())


def _setup_signing(sysid: int, key, initial_timestamp: int = 0, target=(1, 1)):
    m = mav.MAVLink(None, sysid, 190)
    msg = m.setup_signing_encode(target[0], target[1], list(key), initial_timestamp)
    msg.pack(m)                        # gives it its header: source system and component
    return msg


def _command(sysid: int, key: bytes, clock: SigningClock) -> bytes:
    m = mav.MAVLink(None, sysid, 190)
    frame = m.command_long_encode(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0).pack(m)
    return Signer(key, clock, 3).sign(frame)


def test_the_vehicle_applies_setup_signing_to_ground_stations_only():
    """auv-autopilot's signed handler: a SETUP_SIGNING (verified with the current key) for
    this vehicle moves what it signs and accepts from ground stations to the new key,
    raises its timestamp to initial_timestamp, and leaves the sim's link on the start key.
    From the sim's or our own id, for another vehicle, or with the all-zero key it changes
    nothing."""
    from autopilot.vehicle.cli import signed_handler

    wall = WallClock()
    link = MavUdp(("127.0.0.1", 9), ids.VEHICLE_SYSID, ids.VEHICLE_COMPID, key=KEY,
                  wall_time_s=wall)
    sim_signer = link.signer
    core = _TextCore()
    handle = signed_handler(core, link, lambda text: None)
    now = link.clock.now()
    try:
        for msg in (_setup_signing(ids.SIM_SYSID, OTHER_KEY),
                    _setup_signing(ids.VEHICLE_SYSID, OTHER_KEY),
                    _setup_signing(255, OTHER_KEY, target=(7, 1)),
                    _setup_signing(255, OTHER_KEY, target=(1, 5))):
            handle(msg, 0.0)
        assert core.texts == [] and link.signer is sim_signer
        handle(_setup_signing(255, bytes(32)), 0.0)
        assert link.signer is sim_signer and "all-zero" in core.texts[-1]
        handle(_setup_signing(255, OTHER_KEY, now + 10 * 100_000), 0.0)
        assert core.texts[-1].startswith("signing: new key from 255/190")
        assert link.clock.now() == now + 10 * 100_000
        assert link.signer is not sim_signer and link.signer.link_id == sim_signer.link_id
        # What the vehicle sends now: ground traffic with the new key, HIL with the old.
        unsigned = mav.MAVLink(None, 1, 1).heartbeat_encode(1, 2, 3, 4, 5).pack(
            mav.MAVLink(None, 1, 1))
        new_rx = Verifier(OTHER_KEY, SigningClock(wall))
        old_rx = Verifier(KEY, SigningClock(wall))
        assert new_rx.check(link.signer.sign(unsigned)) is Verdict.ACCEPTED
        assert old_rx.check(sim_signer.sign(unsigned)) is Verdict.ACCEPTED
        # What it accepts now: ground stations with the new key only; the sim with the old.
        clock = SigningClock(lambda: wall() + 20)
        verify = link.verifier.filter
        assert verify(_command(255, KEY, clock)) == b""
        good = _command(255, OTHER_KEY, clock)
        assert verify(good) == good
        assert verify(_command(ids.SIM_SYSID, OTHER_KEY, clock)) == b""
        sim = _command(ids.SIM_SYSID, KEY, clock)
        assert verify(sim) == sim
        # Other messages go to the core, as before.
        gcs = mav.MAVLink(None, 255, 190)
        heartbeat = gcs.heartbeat_encode(6, 8, 0, 0, 4)
        heartbeat.pack(gcs)
        handle(heartbeat, 0.0)
        assert core.handled == ["HEARTBEAT"]
    finally:
        link.close()


def test_endpoints_draw_their_own_link_ids():
    ids_seen = set()
    for _ in range(40):
        with _endpoint(255, KEY) as udp:
            signed = udp.signer.sign(fastcodec.encode_hil(0, 1, 1, 0, [0.0] * 16, 0, 0))
            ids_seen.add(signed[-13])
    assert len(ids_seen) > 20           # 40 draws from 256: all alike has probability ~0


# --- the sim's command intake -------------------------------------------------------------

@pytest.fixture
def signed_sim():
    settings = SimSettings(port=_free_port(), clock="lockstep")
    server = SimServer(settings, ForcePlant(load_vehicle("remus100-paper")), log=lambda t: None,
                       key=KEY)
    try:
        yield server
    finally:
        server.close()


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_sim_integrates_only_signed_actuator_commands(signed_sim):
    addr = ("127.0.0.1", 40000)
    controls = hil.encode_controls(2000.0, 0.0)
    unsigned = fastcodec.encode_hil(0, ids.VEHICLE_SYSID, ids.VEHICLE_COMPID, 0, controls, 0,
                                    hil.FLAG_LOCKSTEP)
    forged = fastcodec.encode_hil(0, ids.VEHICLE_SYSID, ids.VEHICLE_COMPID, 0, controls, 0,
                                  hil.FLAG_LOCKSTEP,
                                  Signer(OTHER_KEY, SigningClock(time.time), 0))
    for data in (unsigned, forged):
        signed_sim._on_datagram(data, addr)
    assert signed_sim.stats.commands == 0 and signed_sim.cmd_step is None
    assert signed_sim.hub.pinned is None               # nor may they pin a peer slot
    signer = Signer(KEY, SigningClock(time.time), 0)
    good = fastcodec.encode_hil(0, ids.VEHICLE_SYSID, ids.VEHICLE_COMPID, 0, controls, 0,
                                hil.FLAG_LOCKSTEP, signer)
    signed_sim._on_datagram(good, addr)
    assert signed_sim.stats.commands == 1 and signed_sim.cmd == (2000.0, 0.0)
    assert signed_sim.cmd_step == 0 and signed_sim.hub.pinned == addr
    signed_sim._on_datagram(good, addr)                # the same again: a replay
    assert signed_sim.stats.commands == 1
    texts = []
    signed_sim._statustext = lambda severity, text: texts.append(text)
    signed_sim._signing_duties(1000.0)
    assert texts == ["sim: signing: rejected 1 unsigned, 1 badly signed, 1 replayed messages "
                     "from 1/1 (3)"]


def test_insecure_warning_repeats_every_30_s(signed_sim):
    texts = []
    signed_sim._statustext = lambda severity, text: texts.append((severity, text))
    signed_sim.insecure_warning = "WARNING: listening on 0.0.0.0 without signing"
    for now in (5.0, 20.0, 34.0, 35.0, 66.0):
        signed_sim._signing_duties(now)
    assert [t for _, t in texts] == ["sim: WARNING: listening on 0.0.0.0 without signing"] * 3
    assert {s for s, _ in texts} == {mav.MAV_SEVERITY_CRITICAL}


# --- where the sim may listen -------------------------------------------------------------

@pytest.mark.parametrize("text, expected", [
    ("0.0.0.0:14550", ("0.0.0.0", 14550)),
    ("192.168.1.20:5760", ("192.168.1.20", 5760)),
    ("localhost", ("127.0.0.1", 14550)),
    (":14551", ("127.0.0.1", 14551)),
])
def test_parse_listen(text, expected):
    assert parse_listen(text, 14550) == expected


@pytest.mark.parametrize("text, words", [
    ("[::1]:14550", "IPv4"), ("::", "IPv4"), ("example.com:1", "IPv4 address"),
    ("0.0.0.0:0", "outside"), ("0.0.0.0:x", "not a number")])
def test_parse_listen_refuses(text, words):
    with pytest.raises(ValueError, match=words):
        parse_listen(text, 14550)


@pytest.mark.parametrize("host", ["127.0.0.1", "127.3.2.1"])
def test_loopback_needs_nothing(host):
    assert is_loopback(host)
    assert listen_policy(host, signed=False, insecure=False) is None


@pytest.mark.parametrize("host", ["0.0.0.0", "10.1.2.3", "192.0.2.7"])
def test_other_addresses_need_a_key_or_insecure(host):
    assert not is_loopback(host)
    with pytest.raises(ValueError, match="--signing-key"):
        listen_policy(host, signed=False, insecure=False)
    assert listen_policy(host, signed=True, insecure=False) is None
    warning = listen_policy(host, signed=False, insecure=True)
    assert warning is not None and host in warning and "without signing" in warning


def test_hub_takes_foreign_peers_only_beyond_loopback():
    class Datagrams:
        def __init__(self, items):
            self.items = list(items)

        def recvfrom(self, n):
            if not self.items:
                raise BlockingIOError
            return self.items.pop(0)

        def sendto(self, data, addr):
            pass

    items = [(b"a", ("192.0.2.7", 5000)), (b"b", ("127.0.0.1", 5001))]
    seen: list = []
    for loopback_only, expected in ((True, [("127.0.0.1", 5001)]),
                                    (False, [("192.0.2.7", 5000), ("127.0.0.1", 5001)])):
        hub = Hub(Datagrams(items), 0.005, loopback_only=loopback_only)  # type: ignore[arg-type]
        seen.clear()
        hub.receive(0, lambda data, addr: seen.append(addr))
        assert seen == expected
        assert hub.stats.foreign == (1 if loopback_only else 0)


# --- command lines refuse before any socket exists ---------------------------------------

@pytest.fixture
def no_sockets(monkeypatch):
    """Fail the test if anything binds or sends."""
    def refuse(*args, **kwargs):
        raise AssertionError("a socket was bound or used")
    monkeypatch.setattr(socket.socket, "bind", refuse)
    monkeypatch.setattr(socket.socket, "sendto", refuse)


def _open_key(tmp_path):
    path = write_key(tmp_path / "open.key", KEY)
    os.chmod(path, 0o644)
    return path


def test_sim_refuses_a_non_loopback_listen_without_a_key(no_sockets, capsys):
    from sim.cli import main as sim_main
    assert sim_main(["--listen", "0.0.0.0:14550", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "0.0.0.0 is not loopback" in err and "--signing-key" in err and "--insecure" in err


def test_sim_server_refuses_it_too(no_sockets):
    with pytest.raises(ValueError, match="not loopback"):
        SimServer(SimSettings(), ForcePlant(load_vehicle("remus100-paper")), host="0.0.0.0")


def test_sim_refuses_a_key_file_others_can_read(no_sockets, capsys, tmp_path):
    from sim.cli import main as sim_main
    path = _open_key(tmp_path)
    assert sim_main(["--listen", "0.0.0.0:14550", "--signing-key", str(path)]) == 2
    assert "mode 0644" in capsys.readouterr().err


def test_autopilot_refuses_a_key_file_others_can_read(no_sockets, capsys, tmp_path):
    from autopilot.vehicle.cli import main as autopilot_main
    assert autopilot_main(["--signing-key", str(_open_key(tmp_path))]) == 2
    assert "group or others have access" in capsys.readouterr().err


@pytest.mark.parametrize("argv", [["status"], ["log", "--out", "x.mcap"], ["live"],
                                  ["upload", "missions/square.yaml"], ["param", "list"]])
def test_every_networked_gcs_command_takes_the_key_and_refuses_an_open_one(
        no_sockets, capsys, tmp_path, argv):
    from gcs_tools.cli import main as gcs_main
    assert gcs_main([*argv, "--signing-key", str(_open_key(tmp_path))]) == 2
    assert "chmod 600" in capsys.readouterr().err


def test_auv_run_refuses_an_open_key_before_starting_anything(no_sockets, capsys, tmp_path):
    from gcs_tools.run import main as run_main
    assert run_main(["--signing-key", str(_open_key(tmp_path)), "--out",
                     str(tmp_path / "out")]) == 2
    assert "mode 0644" in capsys.readouterr().err
