"""The sim's MAVLink hub: who is relayed to, how much each peer may send, bounded relaying.

Every datagram the sim's port receives is relayed unchanged to every other registered peer.
A peer registers by sending anything from a loopback address (from any address when the
sim listens beyond loopback, ``loopback_only=False``) and is forgotten after
``peer_timeout_s`` of silence (wall clock). Three limits keep a careless or hostile peer
from stalling the physics step (measured before them: 200 registered sockets turned 1,000
datagrams into 199,000 sends and held the physics 0.56 s):

- Peer limit (``max_peers``, default 32, :data:`DEFAULT_MAX_PEERS`): a new peer beyond it
  evicts the least recently heard peer, except the peer the actuator commands come from
  (the vehicle, ``pinned``), whose state stream must not stop. The sim's own emission
  therefore costs at most ``max_peers`` sends per step and a relayed datagram at most
  ``max_peers - 1`` (``max_peers`` if its sender was evicted before it was relayed).
- Per-peer input rate limit: a token bucket of ``burst`` datagrams refilled at ``rate_hz``
  datagrams per second of sim time or of wall time, whichever has advanced more since the
  peer's last datagram. Datagrams over the limit are dropped before any use (not relayed,
  not decoded) and counted. Counting sim time is what lets a lockstep autopilot through at
  any speed: it sends one HIL_ACTUATOR_CONTROLS and at most one telemetry datagram per
  control step, at most 2,000 per second of sim time at the 1 kHz maximum control rate,
  so the default 4,000 per second never limits it, be lockstep at 70x (28,000 datagrams
  per wall second) or faster. Counting wall time keeps ground stations (heartbeats,
  mission and parameter protocols, paced by the wall clock) served while lockstep holds
  sim time still. A flooding peer in lockstep gains from the sim-time credit only as fast
  as the sim steps, and its own traffic slows the stepping.
- Bounded relaying: received datagrams are queued (at most :data:`QUEUE_DATAGRAMS`
  datagrams and :data:`QUEUE_BYTES` bytes; when full the oldest is dropped and counted) and
  sent in chunks of at most :data:`RELAY_CHUNK` sends between physics steps, at most
  :data:`RELAY_PER_STEP` sends per sim step or per step period of wall time, whichever
  comes first (51,200 sends a second at 200 Hz real time, at 3.6-5 us a send here a fifth
  of a CPU; a legitimate lockstep run with a few ground stations relays about 10 per
  step). One receive call reads at most :data:`RX_BATCH` datagrams. No loop iteration of
  the sim does more than one chunk and one batch of network work before it checks whether
  a step is due, and a burst is spread over the following steps instead of being sent at
  once.
"""

from __future__ import annotations

import collections
import socket
import time
from collections.abc import Callable
from dataclasses import dataclass

from autopilot.link import ids

DEFAULT_MAX_PEERS = 32
DEFAULT_PEER_RATE_HZ = 4000.0
DEFAULT_PEER_BURST = 400
RX_BATCH = 64                 # datagrams read per receive call
RELAY_CHUNK = 64              # sends per relay call (0.2-0.3 ms of sendto here)
RELAY_PER_STEP = 256          # sends per sim step (or per step period of wall time)
QUEUE_DATAGRAMS = 1024        # relay queue bound, datagrams
QUEUE_BYTES = 1 << 20         # relay queue bound, bytes of payload
LOG_HOLDOFF_S = 10.0          # at most one eviction and one rate-limit log line this often

Addr = tuple[str, int]


@dataclass
class HubStats:
    """Counters of the hub (datagrams unless said otherwise)."""

    rx_datagrams: int = 0      # received from the socket, all of them
    foreign: int = 0           # from a non-loopback address (loopback_only): ignored
    rate_limited: int = 0      # over a peer's rate limit: dropped
    refused: int = 0           # from a new peer while every slot is pinned: dropped
    relayed: int = 0           # sends of relayed datagrams (one per destination)
    relay_dropped: int = 0     # dropped from a full relay queue (oldest first)
    evicted: int = 0           # peers evicted by the peer limit
    max_peers_seen: int = 0    # most peers registered at once


class _Peer:
    __slots__ = ("heard", "tokens", "t_wall", "k")

    def __init__(self, now: float, k: int, tokens: float) -> None:
        self.heard = now       # wall time (s) of the last datagram
        self.tokens = tokens   # rate-limit bucket, datagrams
        self.t_wall = now      # wall time (s) and sim step of the last refill
        self.k = k


class Hub:
    """Peer table, per-peer rate limit and bounded relay queue on the sim's socket.

    ``peers`` maps address -> peer in order of last datagram (least recently heard first).
    ``dt`` (s) converts the sim step index passed to :meth:`receive` into sim time for the
    rate limit. ``clock`` is the wall clock (s, monotonic).
    """

    def __init__(self, sock: socket.socket, dt: float, max_peers: int = DEFAULT_MAX_PEERS,
                 peer_timeout_s: float = 10.0, rate_hz: float = DEFAULT_PEER_RATE_HZ,
                 burst: int = DEFAULT_PEER_BURST, clock: Callable[[], float] = time.monotonic,
                 log: Callable[[str], None] = lambda text: None,
                 stats: HubStats | None = None, loopback_only: bool = True) -> None:
        self.sock = sock
        self.loopback_only = loopback_only
        self.dt = dt
        self.max_peers = max_peers
        self.peer_timeout_s = peer_timeout_s
        self.rate_hz = rate_hz
        self.burst = float(burst)
        self.clock = clock
        self.log = log
        self.stats = stats if stats is not None else HubStats()
        self.peers: dict[Addr, _Peer] = {}
        self.pinned: Addr | None = None
        self.queue: collections.deque[tuple[bytes, Addr]] = collections.deque()
        self.queued_bytes = 0
        self.budget = RELAY_PER_STEP            # relay sends left in this step
        self._budget_wall = self._now = clock()  # wall time of the last refill / receive
        self._evict_logged = self._limit_logged = -LOG_HOLDOFF_S - 1.0

    # -- peers ---------------------------------------------------------------------------
    def _admit(self, addr: Addr, now: float, k: int) -> _Peer | None:
        """A new peer, after evicting the least recently heard unpinned one if full."""
        peers = self.peers
        if len(peers) >= self.max_peers:
            victim = next((a for a in peers if a != self.pinned), None)
            if victim is None:
                self.stats.refused += 1
                return None
            del peers[victim]
            self.stats.evicted += 1
            if now - self._evict_logged > LOG_HOLDOFF_S:
                self._evict_logged = now
                self.log(f"sim: peer limit {self.max_peers} reached: evicting the least "
                         f"recently heard peers (first {victim[0]}:{victim[1]}; --max-peers)")
        return _Peer(now, k, self.burst)

    def expire(self, now: float) -> None:
        """Forget the peers silent for more than ``peer_timeout_s`` (wall clock)."""
        limit = self.peer_timeout_s
        for a in [a for a, p in self.peers.items() if now - p.heard > limit]:
            del self.peers[a]

    # -- traffic -------------------------------------------------------------------------
    def receive(self, k: int, handle: Callable[[bytes, Addr], None]) -> int:
        """Read up to :data:`RX_BATCH` waiting datagrams (sim at step ``k``): register their
        senders, apply the rate limit, queue the accepted ones for relaying and pass each
        to ``handle(data, sender)`` at once (so a command pins its sender before the next
        datagram can evict it). Returns the number accepted."""
        now = self._now = self.clock()
        peers = self.peers
        stats = self.stats
        queue = self.queue
        recvfrom = self.sock.recvfrom
        rate, burst, dt = self.rate_hz, self.burst, self.dt
        accepted = 0
        for _ in range(RX_BATCH):
            try:
                data, addr = recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                break
            except ConnectionResetError:
                continue
            stats.rx_datagrams += 1
            p = peers.pop(addr, None)
            if p is None:
                if addr[0] != ids.LOOPBACK and self.loopback_only:
                    stats.foreign += 1   # only loopback peers exist on this network
                    continue
                p = self._admit(addr, now, k)
                if p is None:
                    continue
            peers[addr] = p              # re-inserted last: most recently heard
            p.heard = now
            credit = now - p.t_wall
            sim_credit = (k - p.k) * dt
            if sim_credit > credit:
                credit = sim_credit
            tokens = p.tokens + credit * rate
            if tokens > burst:
                tokens = burst
            p.t_wall = now
            p.k = k
            if tokens < 1.0:
                p.tokens = tokens
                stats.rate_limited += 1
                if now - self._limit_logged > LOG_HOLDOFF_S:
                    self._limit_logged = now
                    self.log(f"sim: {addr[0]}:{addr[1]} over its rate limit "
                             f"({rate:g} datagrams/s, burst {burst:g}): input dropped")
                continue
            p.tokens = tokens - 1.0
            if len(peers) > 1:          # queue for relaying (inline: the lockstep hot path)
                queue.append((data, addr))
                self.queued_bytes += len(data)
                if len(queue) > QUEUE_DATAGRAMS or self.queued_bytes > QUEUE_BYTES:
                    self._trim()
            accepted += 1
            handle(data, addr)
        if len(peers) > stats.max_peers_seen:
            stats.max_peers_seen = len(peers)
        return accepted

    def _trim(self) -> None:
        """Drop the oldest queued datagrams until the queue is within its bounds."""
        q = self.queue
        while len(q) > QUEUE_DATAGRAMS or self.queued_bytes > QUEUE_BYTES:
            old, _ = q.popleft()
            self.queued_bytes -= len(old)
            self.stats.relay_dropped += 1

    def new_step(self) -> None:
        """The sim stepped: a new relay budget of :data:`RELAY_PER_STEP` sends (stamped
        with the wall time of the last receive, which saves a clock read per step)."""
        self.budget = RELAY_PER_STEP
        self._budget_wall = self._now

    def relay(self, max_sends: int = RELAY_CHUNK) -> int:
        """Relay queued datagrams, oldest first, each to every registered peer but its
        sender, until the queue is empty, ``max_sends`` sends are done or the step's budget
        is spent (a datagram is never split, so up to ``max_peers - 1`` more). The budget
        is refilled by :meth:`new_step` or after one step period ``dt`` of wall time (so
        relaying goes on while lockstep holds sim time still). Returns the sends done."""
        if self.budget <= 0:
            now = self.clock()
            if now - self._budget_wall < self.dt:
                return 0
            self.budget = RELAY_PER_STEP
            self._budget_wall = now
        if max_sends > self.budget:
            max_sends = self.budget
        q = self.queue
        peers = self.peers
        sendto = self.sock.sendto
        sent = 0
        while q and sent < max_sends:
            data, src = q.popleft()
            self.queued_bytes -= len(data)
            for addr in peers:
                if addr != src:
                    try:
                        sendto(data, addr)
                    except OSError:
                        pass
                    sent += 1
        self.budget -= sent
        self.stats.relayed += sent
        return sent

    def send_all(self, data: bytes) -> None:
        """Send the sim's own datagram to every registered peer."""
        sendto = self.sock.sendto
        for addr in self.peers:
            try:
                sendto(data, addr)
            except OSError:
                pass
