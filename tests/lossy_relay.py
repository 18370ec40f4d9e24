"""Lossy networks for protocol tests: a UDP relay and an in-memory discrete-event twin.

`LossyRelay` behaves like ``auv-sim``'s port (a MAVLink hub on 127.0.0.1 that relays every
datagram to every other peer heard from in the last ``peer_timeout_s``), but drops a
fraction of the datagrams and duplicates some, independently for each direction (each
source -> destination pair), from a seeded RNG. It runs in a thread started by `start` (or
``with``) and always joined by `stop`.

`SimNet` is the same hub without sockets or threads: datagrams are delivered after a random
latency (so they also arrive reordered), and time only moves when `drive` moves it, so a
test of timeouts and retries runs in milliseconds and is reproducible from its seed.

`wire` encodes a message the way a sender with (sysid, compid) would and decodes it again,
so a test gets a message with a real header, as a parser would deliver it.
"""

from __future__ import annotations

import heapq
import ipaddress
import math
import random
import select
import socket
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from mcap_doubles import LoopbackRelay
from pymavlink.dialects.v20 import common as mavlink2


def wire(msg, sysid: int, compid: int):
    """``msg`` as received from (sysid, compid): packed with MAVLink 2 and parsed back."""
    data = msg.pack(mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=compid))
    decoded = mavlink2.MAVLink(None).parse_buffer(data)
    assert decoded is not None and len(decoded) == 1, decoded
    return decoded[0]


def _check_fraction(name: str, value: float) -> float:
    if not 0.0 <= value < 1.0:
        raise ValueError(f"{name}: expected a fraction in [0, 1), got {value!r}")
    return float(value)


# --------------------------------------------------------------------- UDP relay
class LossyRelay(LoopbackRelay):
    """The package's loopback hub (``tests/mcap_doubles.py: LoopbackRelay``) with
    this module's defaults: 20 % drop and 5 % duplication in each direction.

    Arguments: ``drop``, ``duplicate``, ``seed``, ``port``, ``peer_timeout_s``.
    """

    def __init__(self, drop: float = 0.2, duplicate: float = 0.05, seed: int = 0,
                 port: int = 0, peer_timeout_s: float = 10.0) -> None:
        super().__init__(port=port, peer_timeout_s=peer_timeout_s, drop=drop,
                         duplicate=duplicate, seed=seed)


# --------------------------------------------------------------------- in-memory twin
@dataclass
class SimEndpoint:
    """One program on a `SimNet`: ``send(msg)`` packs with its ids and hands the bytes to
    the hub; ``party`` (a state machine with ``handle(msg, now)``, ``tick(now)`` and
    ``next_deadline()``, such as MissionServer or MissionClient) gets what it delivers."""

    net: SimNet
    name: str
    sysid: int
    compid: int
    party: object = None
    mav: object = field(init=False)
    parser: object = field(init=False)
    sent: list = field(default_factory=list)

    def __post_init__(self) -> None:
        self.mav = mavlink2.MAVLink(None, srcSystem=self.sysid, srcComponent=self.compid)
        self.parser = mavlink2.MAVLink(None)

    def send(self, msg) -> None:
        self.sent.append(msg)
        self.net.transmit(self, msg.pack(self.mav))


class SimNet:
    """A lossy, duplicating, reordering hub in simulated time (see module docstring).

    Parameters
    ----------
    rng : random.Random
        Source of every drop/duplicate/latency decision.
    drop, duplicate : float
        As for `LossyRelay`, per datagram and destination.
    latency_s : (float, float)
        Each delivered copy is delayed by a uniform draw from this range, seconds; copies
        overtake each other, which is the reordering.
    """

    def __init__(self, rng: random.Random, drop: float = 0.2, duplicate: float = 0.05,
                 latency_s: tuple[float, float] = (0.001, 0.040)) -> None:
        self.rng = rng
        self.drop = _check_fraction("drop", drop)
        self.duplicate = _check_fraction("duplicate", duplicate)
        self.latency_s = latency_s
        self.now = 0.0
        self.endpoints: list[SimEndpoint] = []
        self._queue: list = []
        self._n = 0
        self.delivered = 0
        self.dropped = 0
        self.duplicated = 0
        self.reordered = 0          # deliveries overtaken by a later-sent datagram
        self.muted: set[str] = set()
        self._last_n: dict[str, int] = {}

    def endpoint(self, name: str, sysid: int, compid: int) -> SimEndpoint:
        ep = SimEndpoint(self, name, sysid, compid)
        self.endpoints.append(ep)
        return ep

    def transmit(self, src: SimEndpoint, data: bytes) -> None:
        if src.name in self.muted:
            return
        for dst in self.endpoints:
            if dst is src:
                continue
            if self.rng.random() < self.drop:
                self.dropped += 1
                continue
            copies = 2 if self.rng.random() < self.duplicate else 1
            self.duplicated += copies - 1
            for _ in range(copies):
                self._n += 1
                t = self.now + self.rng.uniform(*self.latency_s)
                heapq.heappush(self._queue, (t, self._n, dst.name, data))

    def _by_name(self, name: str) -> SimEndpoint:
        return next(e for e in self.endpoints if e.name == name)

    def drive(self, until: Callable[[], bool], t_max: float,
              parties: Sequence[SimEndpoint] | None = None) -> bool:
        """Advance time event by event until ``until()`` holds or ``t_max`` (absolute
        simulated seconds) is reached; True if ``until()`` held."""
        parties = list(parties if parties is not None else self.endpoints)
        while not until():
            t_next = self._queue[0][0] if self._queue else math.inf
            for ep in parties:
                if ep.party is not None:
                    d = ep.party.next_deadline()
                    if d is not None:
                        t_next = min(t_next, d)
            if t_next == math.inf or t_next > t_max:
                self.now = max(self.now, t_max)
                return until()
            self.now = max(self.now, t_next)
            while self._queue and self._queue[0][0] <= self.now:
                _, n, name, data = heapq.heappop(self._queue)
                if n < self._last_n.get(name, 0):
                    self.reordered += 1
                self._last_n[name] = max(n, self._last_n.get(name, 0))
                dst = self._by_name(name)
                if dst.party is None or name in self.muted:
                    continue
                for msg in dst.parser.parse_buffer(data) or []:
                    self.delivered += 1
                    dst.party.handle(msg, self.now)
            for ep in parties:
                if ep.party is not None:
                    ep.party.tick(self.now)
        return True


# --------------------------------------------------------------------- lossy bridge
class LossyBridge:
    """A lossy link between one client and an upstream port (the sim's), on loopback.

    The client sends to ``address``; the bridge forwards from its own socket to
    ``upstream`` (so the sim sees the bridge as one of its peers) and forwards what comes
    back to the last client address. Each datagram is dropped with probability ``drop``
    and duplicated with probability ``duplicate``, independently in each direction, from
    a seeded RNG. ``cut()`` stops forwarding (a link that goes dead); ``restore()``
    resumes. Runs in a thread; ``stop`` always joins it.
    """

    def __init__(self, upstream: tuple[str, int], drop: float = 0.2, duplicate: float = 0.05,
                 seed: int = 0) -> None:
        if not ipaddress.ip_address(upstream[0]).is_loopback:
            raise ValueError(f"upstream {upstream}: loopback only")
        self.upstream = upstream
        self.drop = _check_fraction("drop", drop)
        self.duplicate = _check_fraction("duplicate", duplicate)
        self._rng = random.Random(seed)
        self._client: tuple[str, int] | None = None
        self._stop = threading.Event()
        self._cut = threading.Event()
        self._thread: threading.Thread | None = None
        self.down = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)   # client side
        self.up = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)     # upstream side
        for s in (self.down, self.up):
            s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
            s.bind(("127.0.0.1", 0))
            s.setblocking(False)
        self.forwarded = {"up": 0, "down": 0}
        self.dropped = {"up": 0, "down": 0}

    @property
    def address(self) -> tuple[str, int]:
        return self.down.getsockname()

    def cut(self) -> None:
        self._cut.set()

    def restore(self) -> None:
        self._cut.clear()

    def _forward(self, sock: socket.socket, data: bytes, dest, direction: str) -> None:
        if self._cut.is_set() or self._rng.random() < self.drop:
            self.dropped[direction] += 1
            return
        copies = 2 if self._rng.random() < self.duplicate else 1
        for _ in range(copies):
            try:
                sock.sendto(data, dest)
                self.forwarded[direction] += 1
            except OSError:
                pass

    def _run(self) -> None:
        while not self._stop.is_set():
            ready, _, _ = select.select([self.down, self.up], [], [], 0.05)
            for s in ready:
                while True:
                    try:
                        data, addr = s.recvfrom(65535)
                    except (BlockingIOError, InterruptedError):
                        break
                    if s is self.down:
                        self._client = addr
                        self._forward(self.up, data, self.upstream, "up")
                    elif self._client is not None:
                        self._forward(self.down, data, self._client, "down")

    def start(self) -> LossyBridge:
        self._thread = threading.Thread(target=self._run, name="lossy-bridge", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        self.down.close()
        self.up.close()

    def __enter__(self) -> LossyBridge:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()
