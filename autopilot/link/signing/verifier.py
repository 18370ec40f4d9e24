"""Accepting signed MAVLink 2 frames with replay protection, and reporting the rest.

Spec (mavlink.io "Message Signing", "Timestamp Handling", "Accepting Signed Packets"): a
frame is accepted only if its signature verifies, its timestamp is newer than the last
accepted one of its stream ``(system, component, link id)``, and it is not more than one
minute (:data:`~autopilot.link.signing.clock.WINDOW_TICKS`) behind the receiver's
timestamp; the receiver's timestamp is the larger of its own clock and the newest
timestamp it accepted (:class:`~autopilot.link.signing.clock.SigningClock`).

One deliberate difference from pymavlink 2.4 (``MAVLink.check_signature``): pymavlink
records a stream's timestamp *before* it checks the signature, so one forged frame with a
late timestamp makes it reject the genuine stream afterwards; here only a frame whose
signature verifies moves a stream's timestamp or the receiver's clock.
"""

from __future__ import annotations

import enum
import hashlib
import hmac
from collections.abc import Collection

from autopilot.link.frame import (
    IFLAG_SIGNED,
    SIGNATURE_LEN,
    STX_V2,
    V2_COMPID,
    V2_INCOMPAT,
    V2_SYSID,
    frame_length,
    source,
)
from autopilot.link.signing.clock import WINDOW_TICKS, SigningClock
from autopilot.link.signing.keys import check_key
from autopilot.link.signing.signer import SIG_ONLY


class Verdict(enum.IntEnum):
    """What :meth:`Verifier.check` made of a frame."""

    ACCEPTED = 0
    UNSIGNED = 1          # MAVLink 1, or MAVLink 2 without the signed flag
    BAD_SIGNATURE = 2     # signature does not match the key (wrong key, or altered)
    REPLAYED = 3          # timestamp not newer than the last accepted one of its stream
    TOO_OLD = 4           # more than one minute behind the receiver's timestamp
    MALFORMED = 5         # not one whole frame


_REJECT_WORDS = {
    Verdict.UNSIGNED: "unsigned",
    Verdict.BAD_SIGNATURE: "badly signed",
    Verdict.REPLAYED: "replayed",
    Verdict.TOO_OLD: "too old",
    Verdict.MALFORMED: "malformed",
}
REPORT_INTERVAL_S = 10.0
"""Shortest time between two :meth:`Verifier.report` texts."""
_ACCEPTED = Verdict.ACCEPTED            # module globals: faster than the enum's attributes
_UNSIGNED = Verdict.UNSIGNED
_BAD_SIGNATURE = Verdict.BAD_SIGNATURE
_REPLAYED = Verdict.REPLAYED
_TOO_OLD = Verdict.TOO_OLD
_TS_AT = SIGNATURE_LEN - 1              # the timestamp: frame[-12:-6]; the link id frame[-13]
_compare_digest = hmac.compare_digest


class Verifier:
    """Accepts incoming frames signed with one key, with replay protection, and counts the
    rest per reason and per source (system, component).

    Rules (see the module), in this order: the frame must be one whole MAVLink 2 frame
    with the signed flag; its signature must match; its timestamp must be greater than the
    last accepted timestamp of its stream (system, component, link id); and it must not be
    more than one minute behind ``clock.now()``, for a new stream and a known one alike.
    An accepted frame sets its stream's timestamp and raises the clock
    (:meth:`SigningClock.observe`); a rejected one changes neither. The key is chosen by
    the frame's system id: one for all, until :meth:`rekey` gives some systems another.

    :meth:`check` (one frame) and :meth:`filter` (a datagram) are one checking path,
    :meth:`_scan`.
    """

    def __init__(self, key: bytes, clock: SigningClock) -> None:
        # By system id: the copy method of the keyed hash state (key hashed once) a frame
        # from that system is checked against, one key for all until rekey; a list, so
        # the lookup costs one index per frame.
        self._copies = [hashlib.sha256(check_key(key)).copy] * 256
        self._now = clock.now
        self._observe = clock.observe
        self._streams: dict[int, int] = {}       # sys << 16 | comp << 8 | link -> last ts
        self._pending: dict[tuple[int, int] | None, list[int]] = {}
        self._totals = [0] * len(Verdict)
        self._last_report_s: float | None = None

    def rekey(self, key: bytes, keep_systems: Collection[int] = ()) -> None:
        """From now on check frames from every system id except ``keep_systems`` against
        ``key``; those keep the key they were checked against. Stream timestamps, the
        clock and the counts carry over (a frame is still new only if its timestamp is
        newer than its stream's last). ValueError for an unusable key (:func:`check_key`)."""
        copy = hashlib.sha256(check_key(key)).copy
        for system in range(256):
            if system not in keep_systems:
                self._copies[system] = copy

    @property
    def totals(self) -> dict[Verdict, int]:
        """Frames seen since construction, by verdict."""
        return {v: self._totals[v] for v in Verdict}

    def forget_streams(self) -> None:
        """Forget every stream's last timestamp (the clock keeps its own): for benchmarks
        that verify one frame over and over, never for a link."""
        self._streams.clear()

    def check(self, frame: bytes) -> Verdict:
        """The verdict on one frame (exactly one whole frame by its length fields, else
        MALFORMED); rejections are counted for :meth:`report`. The same code as
        :meth:`filter` (:meth:`_scan`)."""
        n = len(frame)
        if not n or frame_length(frame) != n:
            return self._reject(frame, Verdict.MALFORMED)
        return self._scan(frame)[1]

    def accept(self, frame: bytes) -> bool:
        """True if :meth:`check` accepts ``frame``."""
        return self.check(frame) is Verdict.ACCEPTED

    def filter(self, data: bytes) -> bytes:
        """The accepted frames of a datagram, concatenated in order (b"" if none; ``data``
        itself if all are accepted); bytes after the last whole frame (as
        :func:`autopilot.link.frame.split_frames` splits it) count as one malformed frame.
        The verdicts are those of :meth:`check` on each frame in turn (:meth:`_scan`)."""
        return self._scan(data)[0]

    def _scan(self, data: bytes) -> tuple[bytes, Verdict]:
        """The accepted frames of ``data`` (as :meth:`filter` returns them) and the verdict
        on its last frame (for :meth:`check`, the verdict on its one frame).

        Frames are judged in turn, their bounds from :func:`frame_length`, at the
        receiver's timestamp ``clock.now()``, read once per datagram and raised by each
        frame accepted (as :meth:`SigningClock.observe` raises the clock, which is told
        the newest accepted timestamp at the end). Accepted frames move their streams;
        rejected ones are counted for :meth:`report`.

        One loop, with no call per accepted frame beyond :func:`frame_length`: in lockstep
        every step verifies one datagram on each side, on the critical path."""
        n = len(data)
        now = self._now()
        newest = -1
        accepted = 0
        streams = self._streams
        copies = self._copies
        kept: list[bytes] | None = None      # made at the first frame not accepted
        verdict = _ACCEPTED
        i = 0
        while i < n:
            end = i + frame_length(data, i)
            if end == i or end > n:
                if kept is None:
                    kept = [data[:i]] if i else []    # every frame before was accepted
                verdict = self._reject(data[i:], Verdict.MALFORMED)
                break
            if data[i] != STX_V2 or not data[i + V2_INCOMPAT] & IFLAG_SIGNED:
                verdict = _UNSIGNED
            else:
                h = copies[data[i + V2_SYSID]]()
                h.update(data[i:end - SIG_ONLY])
                if not _compare_digest(h.digest()[:SIG_ONLY], data[end - SIG_ONLY:end]):
                    verdict = _BAD_SIGNATURE
                else:
                    ts = int.from_bytes(data[end - _TS_AT:end - SIG_ONLY], "little")
                    stream = (data[i + V2_SYSID] << 16 | data[i + V2_COMPID] << 8
                              | data[end - SIGNATURE_LEN])
                    if ts <= streams.get(stream, -1):
                        verdict = _REPLAYED
                    elif ts + WINDOW_TICKS < now:
                        verdict = _TOO_OLD
                    else:
                        streams[stream] = ts
                        if ts > now:
                            now = ts
                        if ts > newest:
                            newest = ts
                        accepted += 1
                        verdict = _ACCEPTED
                        if kept is not None:
                            kept.append(data[i:end])
                        i = end
                        continue
            if kept is None:
                kept = [data[:i]] if i else []        # every frame before was accepted
            self._reject(data[i:end], verdict)
            i = end
        if accepted:
            self._totals[0] += accepted
            self._observe(newest)
        return (data if kept is None else b"".join(kept)), verdict

    def _reject(self, frame: bytes, verdict: Verdict) -> Verdict:
        self._totals[verdict] += 1
        sender = source(frame)
        counts = self._pending.get(sender)
        if counts is None:
            counts = self._pending[sender] = [0] * len(Verdict)
        counts[verdict] += 1
        return verdict

    def report(self, now_s: float, max_sources: int = 4) -> str | None:
        """A STATUSTEXT-ready summary of the frames rejected since the last report, or None
        if there were none or the last report was less than :data:`REPORT_INTERVAL_S` ago.

        ``now_s`` is any monotonic time in seconds. The text reads e.g. "signing: rejected
        12 unsigned, 1 badly signed messages from 255/190 (12), 7/1 (1)", sources by
        count, at most ``max_sources`` of them named ("?" for a frame too short to say).
        It can exceed STATUSTEXT's 50 characters; MAVLink 2 senders split it in chunks.
        """
        if not self._pending:
            return None
        if self._last_report_s is not None \
                and now_s - self._last_report_s < REPORT_INTERVAL_S:
            return None
        self._last_report_s = now_s
        pending, self._pending = self._pending, {}
        by_reason = [0] * len(Verdict)
        per_source = []
        for sender, counts in pending.items():
            for v in range(1, len(Verdict)):
                by_reason[v] += counts[v]
            per_source.append((sum(counts), sender))
        per_source.sort(key=lambda item: (-item[0], _source_text(item[1])))
        reasons = ", ".join(f"{by_reason[v]} {word}" for v, word in _REJECT_WORDS.items()
                            if by_reason[v])
        named = ", ".join(f"{_source_text(s)} ({count})"
                          for count, s in per_source[:max_sources])
        more = len(per_source) - max_sources
        if more > 0:
            named += f" and {more} more"
        return f"signing: rejected {reasons} messages from {named}"


def _source_text(sender: tuple[int, int] | None) -> str:
    return "?" if sender is None else f"{sender[0]}/{sender[1]}"
