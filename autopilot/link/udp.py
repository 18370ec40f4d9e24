"""UDP MAVLink endpoint on loopback, optionally signed (MAVLink 2 message signing).

The sim owns the port (default 127.0.0.1:14550) and relays every datagram to every other
peer that has sent it something recently; a client joins by sending (its heartbeat) to that
port from its own ephemeral port. :class:`MavUdp` only ever talks to loopback addresses: a
non-loopback target is refused. The sim alone may listen on another address
(:func:`listen_policy`: only with a signing key, or explicitly insecure).

With a signing key (:mod:`autopilot.link.signing`) an endpoint signs every frame it sends
and, unless told not to (the logger and the live bridge record everything), passes on only
the frames whose signature verifies and whose timestamp is new: the rest is dropped and
counted, for a report at most every 10 s (:meth:`MavUdp.signing_report`).
"""

from __future__ import annotations

import ipaddress
import os
import secrets
import select
import socket
import time
from collections.abc import Callable, Collection, Iterator

from pymavlink.dialects.v20 import common as mavlink2

from autopilot.link.frame import Header, header
from autopilot.link.sensors import AHRS_COMPID, DVL_COMPID, FIX_COMPID
from autopilot.link.signing.clock import SigningClock
from autopilot.link.signing.signer import Signer
from autopilot.link.signing.verifier import Verifier

BAD_DATA = "BAD_DATA"


def check_loopback(host: str) -> str:
    """Return ``host`` as an IPv4 loopback address string, or raise ValueError."""
    if host == "localhost":
        host = "127.0.0.1"
    try:
        addr = ipaddress.ip_address(host)
    except ValueError:
        raise ValueError(f"address {host!r}: expected a loopback IP such as 127.0.0.1") from None
    if not addr.is_loopback or addr.version != 4:
        raise ValueError(f"address {host!r}: only IPv4 loopback (127.0.0.0/8) is allowed")
    return host


def _split_host_port(text: str, default_port: int) -> tuple[str, str]:
    """'HOST:PORT', ':PORT', 'PORT' or 'HOST' -> (host, port text); no host is 127.0.0.1."""
    if ":" in text:
        host, port_s = text.rsplit(":", 1)
    elif text.isdigit():
        host, port_s = "", text
    else:
        host, port_s = text, str(default_port)
    return host or "127.0.0.1", port_s


def parse_endpoint(text: str, default_port: int) -> tuple[str, int]:
    """'127.0.0.1:14550', ':14550', '14550' or '127.0.0.1' -> (host, port), loopback only."""
    host, port_s = _split_host_port(text, default_port)
    try:
        port = int(port_s)
    except ValueError:
        raise ValueError(f"endpoint {text!r}: port {port_s!r} is not a number") from None
    if not 0 < port < 65536:
        raise ValueError(f"endpoint {text!r}: port {port} outside 1..65535")
    return check_loopback(host), port


def parse_listen(text: str, default_port: int) -> tuple[str, int]:
    """'HOST:PORT', ':PORT', 'PORT' or 'HOST' -> (host, port) for the sim to bind: any IPv4
    address ('0.0.0.0' = every interface; 'localhost' = 127.0.0.1). Raises ValueError.
    Whether the address may be bound is :func:`listen_policy`'s decision."""
    host, port_s = _split_host_port(text, default_port)
    if host == "localhost":
        host = "127.0.0.1"
    try:
        addr = ipaddress.ip_address(host)
    except ValueError:
        raise ValueError(f"listen address {text!r}: expected an IPv4 address such as "
                         "127.0.0.1 or 0.0.0.0") from None
    if addr.version != 4:
        raise ValueError(f"listen address {text!r}: only IPv4 is supported")
    try:
        port = int(port_s)
    except ValueError:
        raise ValueError(f"listen address {text!r}: port {port_s!r} is not a number") from None
    if not 0 < port < 65536:
        raise ValueError(f"listen address {text!r}: port {port} outside 1..65535")
    return str(addr), port


def is_loopback(host: str) -> bool:
    """True for an IPv4 loopback address (127.0.0.0/8)."""
    try:
        addr = ipaddress.ip_address(host)
    except ValueError:
        return False
    return addr.version == 4 and addr.is_loopback


def listen_policy(host: str, signed: bool, insecure: bool) -> str | None:
    """Whether the sim may bind ``host``: decided before any socket exists.

    A loopback address is always allowed (None). Any other address (another interface, or
    0.0.0.0 = all of them) lets other machines command the vehicle and drive the plant, so
    it is allowed only with a signing key (None) or with ``insecure``, for which the
    warning to print and broadcast is returned; otherwise ValueError says what to do.
    """
    if is_loopback(host) or signed:
        return None
    if insecure:
        return (f"WARNING: listening on {host} without signing: anyone who can reach "
                "this address can command the vehicle")
    raise ValueError(f"listen address {host} is not loopback: other machines could command "
                     "the vehicle. Give --signing-key FILE (make one with auv-gcs keygen), "
                     "or --insecure to accept that")


SO_RCVBUFFORCE = getattr(socket, "SO_RCVBUFFORCE", 33)
SO_SNDBUFFORCE = getattr(socket, "SO_SNDBUFFORCE", 32)


def set_buffers(sock: socket.socket, size: int = 4 << 20) -> None:
    """Ask for ``size``-byte socket buffers: lockstep runs tens of times faster than real
    time, and a reader that is descheduled for a moment must not lose datagrams. The
    FORCE options pass the system's rmem_max where allowed (root); otherwise the plain
    request is capped by the kernel."""
    for force, plain in ((SO_RCVBUFFORCE, socket.SO_RCVBUF), (SO_SNDBUFFORCE, socket.SO_SNDBUF)):
        try:
            sock.setsockopt(socket.SOL_SOCKET, force, size)
        except OSError:
            sock.setsockopt(socket.SOL_SOCKET, plain, size)


_SIM_SENSOR_COMPIDS = frozenset((DVL_COMPID, AHRS_COMPID, FIX_COMPID))


def is_lockstep_traffic(data: bytes) -> bool:
    """True for the datagrams of the lockstep loop: the sim's state (LOCAL_POSITION_NED +
    ATTITUDE from system 250: the state, and with sensor errors on its truth), its sensor
    samples (from its DVL, AHRS and fix components) and the autopilot's
    HIL_ACTUATOR_CONTROLS. Checked on the MAVLink 2 header only (no CRC): used to skip,
    never to accept."""
    h = header(data)
    return h is not None and is_lockstep_header(h)


def is_lockstep_header(h: Header) -> bool:
    """:func:`is_lockstep_traffic` of a datagram whose first header is ``h``."""
    return h.version == 2 and ((h.sysid == 250 and (h.msgid == 32
                                                    or h.compid in _SIM_SENSOR_COMPIDS))
                               or h.msgid == 93)


def wait_readable(sock: socket.socket, timeout: float, spin_s: float = 0.0) -> bool:
    """Wait up to ``timeout`` s for ``sock`` to be readable; True if it is.

    With ``spin_s`` > 0 the first ``spin_s`` s are a busy poll: in lockstep the answer to a
    datagram comes back within tens of microseconds, and a process asleep in select() on
    an idle CPU takes longer than that to wake (measured ~40 us per wake-up here). Each poll
    yields the CPU, so a peer that shares it still runs at once.
    """
    if spin_s > 0.0 and timeout > 0.0:
        poll = select.select
        end = time.perf_counter() + min(spin_s, timeout)
        while True:
            if poll((sock,), (), (), 0.0)[0]:
                return True
            if time.perf_counter() >= end:
                break
            os.sched_yield()
        timeout -= spin_s   # the poll just before this found nothing
    return timeout > 0.0 and bool(select.select((sock,), (), (), timeout)[0])


def new_parser() -> mavlink2.MAVLink:
    """A pymavlink parser that skips bad bytes instead of raising (robust parsing)."""
    parser = mavlink2.MAVLink(None)
    parser.robust_parsing = True
    return parser


def parse_datagram(parser: mavlink2.MAVLink, data: bytes) -> tuple[list, int]:
    """(messages, bad frames) of one datagram.

    A UDP datagram carries whole frames: what is left in the parser at the end (a
    truncated frame) is dropped, so that it cannot swallow the start of the next datagram
    (pymavlink keeps unparsed bytes across calls). Exceptions pymavlink raises on some
    malformed input, despite robust parsing, count as one bad frame.
    """
    try:
        msgs = parser.parse_buffer(data) or []
    except Exception:
        msgs, bad = [], 1
    else:
        bad = 0
    if not bad and parser.buf_len():
        bad = 1
    if bad:
        # pymavlink's own initial state (MAVLink.__init__): nothing buffered
        parser.buf = bytearray()
        parser.buf_index = 0
        parser.expected_length = mavlink2.HEADER_LEN_V1 + 2
        parser.have_prefix_error = False
    good = []
    for m in msgs:
        if m.get_type() == BAD_DATA:
            bad += 1
        else:
            good.append(m)
    return good, bad


def new_link_id() -> int:
    """A random signing link id (0..255) for one endpoint.

    Replay protection keeps one timestamp per (system, component, link id). Processes
    that share ids (two ``auv-gcs`` commands at once, the logger and the live bridge) each
    sign with their own clock; with a link id of their own their streams do not interleave
    (a frame stamped a moment before another one's, but sent after it, would be taken for
    a replay). Two endpoints draw the same id with probability 1/256.
    """
    return secrets.randbelow(256)


class MavUdp:
    """A MAVLink 2 endpoint on an ephemeral loopback port, talking to one remote port.

    ``send(msg)`` packs with this endpoint's system/component ids; ``recv(timeout)``
    returns the decoded messages of the datagrams waiting (bad frames are dropped and
    counted in ``bad_frames``).

    With ``key`` (32 bytes, :func:`autopilot.link.signing.keys.load_key`) every frame
    sent is signed (link id ``link_id``, default :func:`new_link_id`; timestamps from
    ``wall_time_s``, Unix seconds). With ``verify`` as well (the default), received
    datagrams keep only the frames whose signature verifies and whose timestamp is new
    (:class:`autopilot.link.signing.verifier.Verifier`); a datagram left with none is
    dropped. The rejected frames are counted for :meth:`signing_report`.
    """

    def __init__(self, remote: tuple[str, int], sysid: int, compid: int,
                 bind_port: int = 0, *, key: bytes | None = None, verify: bool = True,
                 link_id: int | None = None,
                 wall_time_s: Callable[[], float] = time.time) -> None:
        self.remote = (check_loopback(remote[0]), int(remote[1]))
        self.signer: Signer | None = None
        self.verifier: Verifier | None = None
        self.clock: SigningClock | None = None
        if key is not None:
            clock = self.clock = SigningClock(wall_time_s)
            self.signer = Signer(key, clock, new_link_id() if link_id is None else link_id)
            if verify:
                self.verifier = Verifier(key, clock)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        set_buffers(self.sock)
        self.sock.bind(("127.0.0.1", bind_port))
        self.sock.setblocking(False)
        self.mav = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self.mav.robust_parsing = True
        self.parser = new_parser()
        self.bad_frames = 0
        self.rx_datagrams = 0
        self.skip: Callable[[bytes], bool] | None = None

    @property
    def local_port(self) -> int:
        return self.sock.getsockname()[1]

    def send(self, msg) -> None:
        """Pack and send one message to the remote port (drops silently if refused)."""
        data = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) % 256   # pack() does not advance it
        self.send_bytes(data)

    def send_bytes(self, data: bytes) -> None:
        """Send a datagram of whole unsigned MAVLink 2 frames, each signed first if this
        endpoint has a key (drops silently if refused)."""
        if self.signer is not None:
            data = self.signer.sign_datagram(data)
        self.send_raw(data)

    def send_raw(self, data: bytes) -> None:
        """Send a datagram as it is (already signed, e.g. by an encoder given
        ``self.signer``; drops silently if refused)."""
        try:
            self.sock.sendto(data, self.remote)
        except OSError:
            pass  # nobody listening yet; UDP semantics

    def rekey(self, key: bytes, keep_systems: Collection[int] = ()) -> None:
        """Sign what is sent from now on with ``key`` (the same clock and link id), and
        verify frames from every system but ``keep_systems`` against it (those keep the
        old key: :meth:`autopilot.link.signing.verifier.Verifier.rekey`). A signer taken from
        ``self.signer`` earlier keeps the old key. ValueError without a key, or for an
        unusable one."""
        if self.signer is None or self.clock is None:
            raise ValueError("this endpoint signs nothing: it has no key to change")
        signer = Signer(key, self.clock, self.signer.link_id)
        if self.verifier is not None:
            self.verifier.rekey(key, keep_systems)
        self.signer = signer

    def datagrams(self, timeout: float = 0.0, spin_s: float = 0.0,
                  skip: Callable[[bytes], bool] | None = None) -> Iterator[bytes]:
        """Yield waiting datagrams, waiting up to ``timeout`` s for the first one (the first
        ``spin_s`` of it polling, see :func:`wait_readable`); with a verifier, each is
        reduced to its accepted frames (see the class) and dropped if none is left.
        Datagrams ``skip`` is true for are dropped first, unread: not verified, not
        counted (for what the caller would ignore anyway)."""
        return self._datagrams(timeout, spin_s, skip)

    def _datagrams(self, timeout: float, spin_s: float,
                   skip: Callable[[bytes], bool] | None) -> Iterator[bytes]:
        """:meth:`datagrams`, dropping first (unverified, uncounted) those ``skip`` is
        true for."""
        if timeout > 0 and not wait_readable(self.sock, timeout, spin_s):
            return
        verify = self.verifier.filter if self.verifier is not None else None
        while True:
            try:
                data, _addr = self.sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                return
            except ConnectionRefusedError:
                continue
            self.rx_datagrams += 1
            if skip is not None and skip(data):
                continue
            if verify is not None:
                data = verify(data)
                if not data:
                    continue
            yield data

    def signing_report(self, now_s: float) -> str | None:
        """What the verifier rejected since its last report, at most every 10 s (see
        :meth:`autopilot.link.signing.verifier.Verifier.report`); None without a verifier."""
        return self.verifier.report(now_s) if self.verifier is not None else None

    def decode(self, data: bytes) -> list:
        """Decode every frame of one datagram; bad frames are counted and dropped."""
        msgs, bad = parse_datagram(self.parser, data)
        self.bad_frames += bad
        return msgs

    def recv(self, timeout: float = 0.0) -> list:
        """Decoded messages of all waiting datagrams (waits up to ``timeout`` s), of those
        :meth:`datagrams` passes on.

        Datagrams for which ``self.skip(data)`` is true are dropped undecoded and before
        any verification (a ground station that does not need the sim's 200 Hz state can
        save most of its CPU)."""
        out: list = []
        for data in self._datagrams(timeout, 0.0, self.skip):
            out.extend(self.decode(data))
        return out

    def close(self) -> None:
        self.sock.close()

    def __enter__(self) -> MavUdp:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
