"""STATUSTEXT: the one encoder (chunking with the spec's terminator) and the one reassembler.

common.xml, STATUSTEXT: ``text`` is char[50] "without null termination character"; ``id``
is a "unique (opaque) identifier for this statustext message ... A value of zero indicates
this is the only chunk in the sequence and the message can be emitted immediately";
``chunk_seq`` is "this chunk's sequence number; indexing is from zero. Any null character
in the text field is taken to mean this was the last chunk."

So a text of at most 50 bytes goes in one message with id 0. A longer one is cut into
50-byte chunks that share a non-zero id, chunk_seq 0, 1, ...; the last chunk must contain
a NUL, i.e. be shorter than 50 bytes: a text whose length is a multiple of 50 ends with an
empty chunk. A decoder sees the NUL as a chunk shorter than 50 characters (pymavlink and
:mod:`gcs_tools.mavjson` strip it).

Every sender draws its ids from one :class:`TextIds` (the vehicle's core and its mission
server share one), so that two long texts in flight never share an id. Texts are sent as
ASCII ('?' for anything else) and cut at :data:`MAX_TEXT_CHARS`.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mavlink2

STATUSTEXT_LEN = 50
"""Bytes in one STATUSTEXT.text."""
MAX_TEXT_CHARS = 1000
"""Longest text sent (20 full chunks and the terminating one); longer texts are cut."""
MAX_ID = 65535


class TextIds:
    """The ids of one sender's multi-chunk texts: 1, 2, ..., 65535, 1, ... (0 is "single")."""

    def __init__(self) -> None:
        self._last = 0

    def next(self) -> int:
        self._last = self._last % MAX_ID + 1
        return self._last


def chunks(text: str, chunk_id: int) -> list[tuple[bytes, int, int]]:
    """``(text bytes, id, chunk_seq)`` of each STATUSTEXT carrying ``text``.

    ``chunk_id`` (1..65535) is used only when the text needs more than one chunk.
    """
    data = text[:MAX_TEXT_CHARS].encode("ascii", errors="replace")
    if len(data) <= STATUSTEXT_LEN:
        return [(data, 0, 0)]
    if not 1 <= chunk_id <= MAX_ID:
        raise ValueError(f"chunk_id {chunk_id}: expected 1..{MAX_ID}")
    parts = [data[i:i + STATUSTEXT_LEN] for i in range(0, len(data), STATUSTEXT_LEN)]
    if len(parts[-1]) == STATUSTEXT_LEN:
        parts.append(b"")            # the terminating chunk (its text is all NULs)
    return [(p, chunk_id, seq) for seq, p in enumerate(parts)]


def encode(text: str, severity: int, ids: TextIds | int) -> list:
    """pymavlink STATUSTEXT message(s) for ``text`` (see :func:`chunks`).

    ``ids`` is the sender's :class:`TextIds` (an id is drawn only for a multi-chunk text)
    or a fixed id.
    """
    data = text[:MAX_TEXT_CHARS].encode("ascii", errors="replace")
    if len(data) <= STATUSTEXT_LEN:
        return [mavlink2.MAVLink_statustext_message(severity, data, 0, 0)]
    chunk_id = ids.next() if isinstance(ids, TextIds) else ids
    return [mavlink2.MAVLink_statustext_message(severity, p, i, seq)
            for p, i, seq in chunks(text, chunk_id)]


@dataclass
class _Partial:
    parts: dict[int, str]
    first_seen: float


class Reassembler:
    """Whole texts from STATUSTEXT chunks, per source (system, component) and id.

    :meth:`feed` returns the whole text when the last chunk (one shorter than 50 characters)
    of a sequence has arrived, or at once for id 0. Chunks are placed by ``chunk_seq``, so
    duplicates and reordering before the last chunk do no harm. Memory is bounded: at most
    ``max_pending`` unfinished texts (the oldest is given up first) and 256 chunks each; a
    text whose last chunk never comes is returned by :meth:`expire` after ``timeout_s``,
    with "..." where chunks are missing, so nothing a vehicle said is silently lost.
    """

    def __init__(self, timeout_s: float = 5.0, max_pending: int = 32) -> None:
        self.timeout_s = timeout_s
        self.max_pending = max_pending
        self._pending: OrderedDict[tuple, _Partial] = OrderedDict()

    def feed(self, source: tuple[int, int], text: str, chunk_id: int, chunk_seq: int,
             now: float = 0.0) -> str | None:
        """One decoded STATUSTEXT (text without NULs); the whole text when complete."""
        if not chunk_id:
            return text
        key = (source, chunk_id)
        part = self._pending.get(key)
        if part is None or now - part.first_seen > self.timeout_s:
            # a new text (also: the id re-used long after a terminator was lost)
            if part is not None:
                self._pending.pop(key)
            part = _Partial({}, now)
            self._pending[key] = part
            while len(self._pending) > self.max_pending:
                self._pending.popitem(last=False)
        if 0 <= chunk_seq < 256:
            part.parts[chunk_seq] = text
        if len(text) >= STATUSTEXT_LEN:
            return None
        self._pending.pop(key, None)
        return _join(part.parts, chunk_seq)

    def expire(self, now: float) -> list[tuple[tuple[int, int], str]]:
        """``(source, text)`` of unfinished texts older than ``timeout_s`` (given up now)."""
        out = []
        for key in [k for k, p in self._pending.items() if now - p.first_seen > self.timeout_s]:
            part = self._pending.pop(key)
            out.append((key[0], _join(part.parts, max(part.parts)) + "..."))
        return out


def _join(parts: dict[int, str], last: int) -> str:
    return "".join(parts.get(i, "...") for i in range(last + 1))


__all__ = ["MAX_TEXT_CHARS", "STATUSTEXT_LEN", "Reassembler", "TextIds", "chunks", "encode"]
