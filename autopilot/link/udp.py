"""UDP MAVLink endpoint on loopback.

The sim owns the port (default 127.0.0.1:14550) and relays every datagram to every other
peer that has sent it something recently; a client joins by sending (its heartbeat) to that
port from its own ephemeral port. This module only ever talks to loopback addresses: a
non-loopback target is refused.
"""

from __future__ import annotations

import ipaddress
import os
import select
import socket
import time
from collections.abc import Iterator

from pymavlink.dialects.v20 import common as mavlink2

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


def parse_endpoint(text: str, default_port: int) -> tuple[str, int]:
    """'127.0.0.1:14550', ':14550', '14550' or '127.0.0.1' -> (host, port), loopback only."""
    if ":" in text:
        host, port_s = text.rsplit(":", 1)
    elif text.isdigit():
        host, port_s = "", text
    else:
        host, port_s = text, str(default_port)
    host = host or "127.0.0.1"
    try:
        port = int(port_s)
    except ValueError:
        raise ValueError(f"endpoint {text!r}: port {port_s!r} is not a number") from None
    if not 0 < port < 65536:
        raise ValueError(f"endpoint {text!r}: port {port} outside 1..65535")
    return check_loopback(host), port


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


def is_lockstep_traffic(data: bytes) -> bool:
    """True for the datagrams of the lockstep loop: the sim's state (LOCAL_POSITION_NED +
    ATTITUDE from system 250) and the autopilot's HIL_ACTUATOR_CONTROLS. Checked on the
    MAVLink 2 header only (no CRC): used to skip, never to accept."""
    if len(data) < 10 or data[0] != 0xFD:
        return False
    msgid = data[7] | (data[8] << 8) | (data[9] << 16)
    return (msgid == 32 and data[5] == 250) or msgid == 93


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


class MavUdp:
    """A MAVLink 2 endpoint on an ephemeral loopback port, talking to one remote port.

    ``send(msg)`` packs with this endpoint's system/component ids; ``recv(timeout)``
    returns the decoded messages of the datagrams waiting (bad frames are dropped and
    counted in ``bad_frames``).
    """

    def __init__(self, remote: tuple[str, int], sysid: int, compid: int,
                 bind_port: int = 0) -> None:
        self.remote = (check_loopback(remote[0]), int(remote[1]))
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        set_buffers(self.sock)
        self.sock.bind(("127.0.0.1", bind_port))
        self.sock.setblocking(False)
        self.mav = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self.mav.robust_parsing = True
        self.parser = new_parser()
        self.bad_frames = 0
        self.rx_datagrams = 0
        self.skip = None

    @property
    def local_port(self) -> int:
        return self.sock.getsockname()[1]

    def send(self, msg) -> None:
        """Pack and send one message to the remote port (drops silently if refused)."""
        data = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) % 256   # pack() does not advance it
        self.send_bytes(data)

    def send_bytes(self, data: bytes) -> None:
        try:
            self.sock.sendto(data, self.remote)
        except OSError:
            pass  # nobody listening yet; UDP semantics

    def datagrams(self, timeout: float = 0.0, spin_s: float = 0.0) -> Iterator[bytes]:
        """Yield waiting datagrams, waiting up to ``timeout`` s for the first one (the first
        ``spin_s`` of it polling, see :func:`wait_readable`)."""
        if timeout > 0 and not wait_readable(self.sock, timeout, spin_s):
            return
        while True:
            try:
                data, _addr = self.sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                return
            except ConnectionRefusedError:
                continue
            self.rx_datagrams += 1
            yield data

    def decode(self, data: bytes) -> list:
        """Decode every frame of one datagram; bad frames are counted and dropped."""
        msgs, bad = parse_datagram(self.parser, data)
        self.bad_frames += bad
        return msgs

    def recv(self, timeout: float = 0.0) -> list:
        """Decoded messages of all waiting datagrams (waits up to ``timeout`` s).

        Datagrams for which ``self.skip(data)`` is true are dropped undecoded (a ground
        station that does not need the sim's 200 Hz state can save most of its CPU)."""
        out: list = []
        skip = self.skip
        for data in self.datagrams(timeout):
            if skip is not None and skip(data):
                continue
            out.extend(self.decode(data))
        return out

    def close(self) -> None:
        self.sock.close()

    def __enter__(self) -> MavUdp:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
