"""The sim's hub (sim/hub.py): peer limit with least-recently-heard eviction, per-peer rate
limit, bounded relaying under a burst, and the command timeout counted in sim time.

Two kinds of test: the real `auv-sim` process on loopback (what a peer sees), and the
server object driven in-process with a hand-advanced wall clock (exact token arithmetic).
No assertion is on wall-clock durations: the burst test reads the order in which one peer
received the sim's state stream and the relayed burst, and the timeout test reads sim time
from the state stream itself.
"""

from __future__ import annotations

import socket
import subprocess
import sys
import time

import pytest

from autopilot.link import fastcodec, hil, ids
from autopilot.link.udp import set_buffers
from autopilot.model.vehicle import load_vehicle
from autopilot.validation import ParameterError
from sim import hub as hubmod
from sim.config import SimSettings
from sim.force_plant import ForcePlant
from sim.server import SimServer
from tests.sitl import ManualClock, free_udp_port, processes


def _socket() -> socket.socket:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    set_buffers(s)
    s.bind(("127.0.0.1", 0))
    s.setblocking(False)
    return s


def _drain(s: socket.socket) -> list[bytes]:
    out = []
    while True:
        try:
            out.append(s.recv(65535))
        except BlockingIOError:
            return out


def _join(s: socket.socket, dst, first: bytes = b"join", timeout: float = 20.0) -> None:
    """Send ``first`` until the sim answers (it may still be starting up)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        s.sendto(first, dst)
        time.sleep(0.05)
        if _drain(s):
            return
    raise AssertionError("the sim did not answer")


def _is_state(data: bytes) -> bool:
    return fastcodec.decode_state(data, ids.SIM_SYSID) is not None


def _hil(time_usec: int, tau_u_N: float = 0.0) -> bytes:
    return fastcodec.encode_hil(0, ids.VEHICLE_SYSID, ids.VEHICLE_COMPID, time_usec,
                                hil.encode_controls(tau_u_N, 0.0), 0, hil.FLAG_LOCKSTEP)


# -- settings and documentation --------------------------------------------------------

def test_peer_limit_default_is_documented_and_configurable():
    assert SimSettings().max_peers == hubmod.DEFAULT_MAX_PEERS == 32
    assert "DEFAULT_MAX_PEERS" in hubmod.__doc__
    out = subprocess.run([sys.executable, "-m", "sim.cli", "--help"], capture_output=True,
                         text=True, check=True).stdout
    flat = " ".join(out.split())
    assert "--max-peers N relay to at most N peers" in flat
    assert "(default 32)" in flat
    assert SimSettings(max_peers=5).max_peers == 5


@pytest.mark.parametrize("fields, name", [
    (dict(max_peers=1), "max_peers"), (dict(max_peers=True), "max_peers"),
    (dict(max_peers=4.0), "max_peers"), (dict(max_peers=5000), "max_peers"),
    (dict(peer_burst=0), "peer_burst"), (dict(peer_rate_hz=float("nan")), "peer_rate_hz"),
    (dict(peer_rate_hz=0.0), "peer_rate_hz"),
    (dict(command_timeout_s=0.004), "command_timeout_s"),   # less than one 5 ms step
])
def test_hub_settings_refuse_bad_values(fields, name):
    with pytest.raises(ParameterError, match=name):
        SimSettings(**fields)


# -- peer limit and eviction order (the real process) ----------------------------------

def test_peer_limit_evicts_the_least_recently_heard(tmp_path):
    """With the default limit of 32: s0..s35 join in order (s0..s3 are evicted), s5 is
    heard again, s36 joins (evicting s4); s36's datagram reaches exactly s5..s35."""
    n = hubmod.DEFAULT_MAX_PEERS
    port = free_udp_port()
    sim = ("sim.cli", ["--udp", str(port), "--quiet"])
    socks = [_socket() for _ in range(n + 5)]
    try:
        with processes(sim, tmp_path=tmp_path):
            dst = ("127.0.0.1", port)
            _join(socks[0], dst)
            for i in range(1, n + 4):
                socks[i].sendto(b"join %d" % i, dst)
            socks[5].sendto(b"again 5", dst)
            socks[n + 4].sendto(b"join", dst)
            socks[n + 4].sendto(b"marker", dst)
            got: set[int] = set()
            deadline = time.monotonic() + 5.0
            while time.monotonic() < deadline and len(got) < n - 1:
                for i, s in enumerate(socks):
                    if b"marker" in _drain(s):
                        got.add(i)
                time.sleep(0.02)
            time.sleep(0.3)                # a datagram is relayed whole: nobody else now
            for i, s in enumerate(socks):
                if b"marker" in _drain(s):
                    got.add(i)
    finally:
        for s in socks:
            s.close()
    assert got == set(range(5, n + 4))


@pytest.fixture
def server():
    """A SimServer on a free port with a hand-advanced clock; the test calls its methods."""
    made = []

    def make(**fields) -> tuple[SimServer, ManualClock]:
        clock = ManualClock()
        srv = SimServer(SimSettings(port=free_udp_port(), **fields),
                        ForcePlant(load_vehicle("remus100-paper")), log=lambda text: None,
                        clock=clock)
        made.append(srv)
        return srv, clock
    yield make
    for srv in made:
        srv.close()


def _flush(srv: SimServer) -> None:
    """Receive everything waiting and relay everything queued."""
    for _ in range(1000):
        srv.service(0.0)
        if not srv.hub.queue:
            srv.service(0.0)
            if not srv.hub.queue:
                return
    raise AssertionError("relay queue did not drain")


def test_the_vehicle_is_never_evicted(server):
    srv, clock = server(max_peers=3)
    dst = ("127.0.0.1", srv.port)
    vehicle, a, b, c = (_socket() for _ in range(4))
    try:
        vehicle.sendto(_hil(0), dst)     # the command source: pinned
        _flush(srv)
        for s in (a, b, c):              # each newcomer evicts the least recently heard
            clock.t += 1.0
            s.sendto(b"hello", dst)
            _flush(srv)
        peers = list(srv.peers)
        assert peers == [vehicle.getsockname(), b.getsockname(), c.getsockname()]
        assert srv.stats.evicted == 1    # a: the vehicle was heard longer ago, but pinned
        assert srv.stats.max_peers_seen == 3
    finally:
        for s in (vehicle, a, b, c):
            s.close()


# -- per-peer rate limit (in-process, exact) -------------------------------------------

def test_rate_limit_token_bucket_in_wall_and_sim_time(server):
    srv, clock = server(peer_rate_hz=100.0, peer_burst=10)
    dst = ("127.0.0.1", srv.port)
    src, sink = _socket(), _socket()
    try:
        sink.sendto(b"sink", dst)
        _flush(srv)

        def burst(n: int) -> int:
            for i in range(n):
                src.sendto(b"d%d" % i, dst)
            _flush(srv)
            return sum(1 for d in _drain(sink) if d.startswith(b"d"))

        assert burst(30) == 10                  # a full bucket: 10, then nothing
        assert srv.stats.rate_limited == 20
        clock.t += 0.0625                       # 1/16 s of wall time: 6.25 datagrams
        assert burst(10) == 6
        srv.k += 4                              # 0.02 s of sim time (200 Hz): 2 more
        assert burst(10) == 2                   # (2.25 in the bucket)
        srv.k += 200                            # 1 s of sim time and 1/16 s of wall time:
        clock.t += 0.0625                       # the larger credit counts, bucket full
        assert burst(30) == 10
        assert srv.stats.rate_limited == 20 + 4 + 8 + 20
        # The dropped ones were never used: a command over the limit is not applied.
        src.sendto(_hil(srv.k * 5000, 1000.0), dst)
        _flush(srv)
        assert srv.stats.commands == 0
    finally:
        src.close()
        sink.close()


@pytest.mark.parametrize("speed", [70.0, 2000.0])
def test_a_lockstep_autopilot_is_never_rate_limited(server, speed):
    """One command and one telemetry datagram per step, at 70x and 2000x real time: the
    sim-time credit covers it, with the default limit."""
    srv, clock = server(clock="lockstep")
    dst = ("127.0.0.1", srv.port)
    ap, gcs = _socket(), _socket()
    try:
        gcs.sendto(b"gcs", dst)
        _flush(srv)
        for _ in range(3000):
            ap.sendto(_hil(hil.sim_time_usec(srv.t)), dst)
            ap.sendto(b"telemetry", dst)
            srv.service(0.0)
            assert srv.cmd_step == srv.k
            srv.step(srv.cmd)
            clock.t += srv.dt / speed
            _drain(gcs)
        _flush(srv)
        assert srv.stats.rate_limited == 0
        assert srv.stats.commands == 3000
    finally:
        ap.close()
        gcs.close()


def test_a_burst_from_200_peers_is_relayed_within_the_budget_of_each_step(server):
    """In-process, wall clock stopped: 200 registered peers send 5 datagrams each. Between
    two steps the sim never sends more than one step's relay budget (a datagram is not
    split: up to max_peers - 1 over), the burst is spread over many steps, and no
    datagram leaves more than max_peers times. (The old hub sent all of it, 199,000 sends,
    inside one receive call.)"""
    srv, clock = server()
    dst = ("127.0.0.1", srv.port)
    vehicle = _socket()
    peers = [_socket() for _ in range(200)]
    socks = [vehicle, *peers]
    bound = hubmod.RELAY_PER_STEP + hubmod.DEFAULT_MAX_PEERS - 1

    def run_steps(limit: int) -> list[int]:
        """Service and step until all is relayed; the sends between consecutive steps."""
        per_step = []
        for _ in range(limit):
            before = srv.stats.relayed
            for _ in range(50):
                srv.service(0.0)
            per_step.append(srv.stats.relayed - before)
            srv.step((0.0, 0.0))
            for s in socks:
                _drain(s)
            if not srv.hub.queue and per_step[-1] == 0:
                return per_step
        raise AssertionError("the relay queue did not drain")

    try:
        vehicle.sendto(_hil(0), dst)
        for s in peers:
            s.sendto(b"join", dst)
        run_steps(1000)
        rx, relayed = srv.stats.rx_datagrams, srv.stats.relayed
        for k in range(5):
            for i, s in enumerate(peers):
                s.sendto(b"burst %d %d" % (i, k), dst)
        per_step = run_steps(1000)
        assert srv.stats.rx_datagrams - rx == 1000
        assert max(per_step) <= bound
        assert sum(1 for n in per_step if n > 0) >= 30000 // bound   # spread over steps
        assert srv.stats.relayed - relayed <= 1000 * hubmod.DEFAULT_MAX_PEERS
        assert srv.stats.relay_dropped == 0 and srv.stats.rate_limited == 0
        assert list(srv.peers)[0] == vehicle.getsockname()   # pinned, heard longest ago
    finally:
        for s in socks:
            s.close()


# -- a burst from 200 registered peers (the real process, real time) -------------------

def test_burst_from_200_peers_is_bounded_and_does_not_stall_stepping(tmp_path):
    """200 peers register, then each sends 5 datagrams (1,000). A listener that is always
    registered (the vehicle: it sends commands) reads, in order, the sim's state stream and
    the relayed burst. Stepping continues while the burst is relayed (states arrive between
    the first and the last relayed datagram; the old hub relayed all 199,000 sends before
    its next step), and no burst datagram leaves the sim more than ``max_peers`` times (to
    every peer but its sender, or to all if its sender was evicted meanwhile; the old hub:
    200 times)."""
    port = free_udp_port()
    sim = ("sim.cli", ["--udp", str(port), "--quiet"])
    listener = _socket()
    peers = [_socket() for _ in range(200)]
    try:
        with processes(sim, tmp_path=tmp_path):
            dst = ("127.0.0.1", port)
            _join(listener, dst, _hil(0))
            for s in peers:
                s.sendto(b"join", dst)
            time.sleep(0.3)
            listener.sendto(_hil(0), dst)
            time.sleep(0.05)
            _drain(listener)
            for s in peers:
                _drain(s)
            for k in range(5):
                for i, s in enumerate(peers):
                    s.sendto(b"burst %d %d" % (i, k), dst)
            seen: list[bytes] = []
            copies = 0
            quiet_since = time.monotonic()
            deadline = time.monotonic() + 30.0
            while time.monotonic() < deadline and time.monotonic() - quiet_since < 1.0:
                got = _drain(listener)
                seen += got
                n = sum(1 for d in got if d.startswith(b"burst"))
                for s in peers:
                    n += sum(1 for d in _drain(s) if d.startswith(b"burst"))
                copies += n
                if n:
                    quiet_since = time.monotonic()
                time.sleep(0.01)
    finally:
        listener.close()
        for s in peers:
            s.close()
    marks = [i for i, d in enumerate(seen) if d.startswith(b"burst")]
    assert marks, "no relayed datagram reached the listener"
    states = {fastcodec.decode_state(d, ids.SIM_SYSID)[0] for d in seen[marks[0]:marks[-1]]
              if _is_state(d)}
    assert len(states) >= 2, "no step between the first and the last relayed datagram"
    assert copies <= 1000 * hubmod.DEFAULT_MAX_PEERS


# -- command timeout in sim time -------------------------------------------------------

def test_command_timeout_counts_sim_time_at_speedup_4(tmp_path):
    """A vehicle commands full surge thrust for 1.5 s of sim time (answering the newest
    state each time), then goes silent. With
    --command-timeout 1 at --speedup 4 the thrust acts 1 s of sim time after the last
    command arrived (the surge speed peaks there), not 1 s of wall time (4 s of sim time,
    the old behaviour)."""
    port = free_udp_port()
    sim = ("sim.cli", ["--udp", str(port), "--speedup", "4", "--command-timeout", "1",
                       "--quiet"])
    fake = _socket()
    samples: dict[float, float] = {}
    try:
        with processes(sim, tmp_path=tmp_path):
            dst = ("127.0.0.1", port)
            _join(fake, dst)
            t_first = t_last = None
            deadline = time.monotonic() + 20.0
            while time.monotonic() < deadline:
                newest = None
                for d in _drain(fake):
                    state = fastcodec.decode_state(d, ids.SIM_SYSID)
                    if state is not None:
                        t, vx = state[0] / 1000.0, state[3]
                        samples[t] = vx
                        newest = t if newest is None else max(newest, t)
                if newest is not None:
                    t_first = newest if t_first is None else t_first
                    if newest < t_first + 1.5:    # answer the newest state
                        fake.sendto(_hil(hil.sim_time_usec(newest), 2000.0), dst)
                        t_last = newest
                if t_first is not None and max(samples) > t_first + 7.0:
                    break
                time.sleep(0.0005)
    finally:
        fake.close()
    assert t_last is not None and t_last > t_first + 1.4
    after = {t: v for t, v in samples.items() if t >= t_last}
    t_peak = max(after, key=after.get)
    # The command arrived at or after t_last (it answered the state of t_last), so the
    # thrust ends 1 s of sim time later plus the fake's reaction (a few steps, more on a
    # loaded machine: 0.5 s of sim time is 125 ms of wall time here).
    assert 1.0 - 0.002 <= t_peak - t_last <= 1.5
    assert after[t_peak] > samples[t_first] + 0.1                          # it accelerated
    assert after[max(after)] < after[t_peak]                              # then coasted
