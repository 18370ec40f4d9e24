"""STATUSTEXT: the one encoder and reassembler (autopilot/link/statustext.py), and long texts
from the vehicle delivered whole by the mission client and the live bridge.

The spec (common.xml STATUSTEXT): id 0 is a single message; a longer text shares a non-zero
id over chunk_seq 0, 1, ...; a NUL in the text marks the last chunk, so a text whose length
is a multiple of 50 needs an empty terminating chunk.
"""

from __future__ import annotations

import json
import random

import pytest
from pymavlink.dialects.v20 import common as mav

from autopilot.link import ids
from autopilot.link.statustext import MAX_TEXT_CHARS, Reassembler, TextIds, chunks, encode
from autopilot.model import load_vehicle
from autopilot.vehicle.core import AutopilotCore
from autopilot.vehicle.settings import AutopilotSettings
from gcs_tools.foxglove.live import LiveRouter, LiveSettings
from gcs_tools.mission.client import MissionClient
from tests.lossy_relay import wire

SRC = (ids.VEHICLE_SYSID, ids.VEHICLE_COMPID)


def _text(n: int, seed: int = 0) -> str:
    rng = random.Random(seed)
    return "".join(rng.choice("abcdefghij KLMNOP:0123") for _ in range(n))


@pytest.mark.parametrize("n, sizes", [(0, [0]), (1, [1]), (50, [50]), (51, [50, 1]),
                                      (100, [50, 50, 0]), (120, [50, 50, 20]),
                                      (200, [50, 50, 50, 50, 0])])
def test_chunks_follow_the_spec(n, sizes):
    parts = chunks("x" * n, 7)
    assert [len(p) for p, _, _ in parts] == sizes
    assert [seq for _, _, seq in parts] == list(range(len(sizes)))
    # id 0 only for a single chunk; every chunk of a longer text shares the id
    assert {i for _, i, _ in parts} == ({0} if len(sizes) == 1 else {7})
    # the last chunk is the only one shorter than the field: it carries the NUL on the wire
    assert all(len(p) == 50 for p, _, _ in parts[:-1]) and len(parts[-1][0]) < 50 or n <= 50


def test_encode_draws_ids_only_for_long_texts_and_cuts_at_the_maximum():
    ids_ = TextIds()
    assert encode("short", mav.MAV_SEVERITY_INFO, ids_)[0].id == 0
    first = encode("y" * 60, mav.MAV_SEVERITY_INFO, ids_)
    second = encode("y" * 60, mav.MAV_SEVERITY_INFO, ids_)
    assert (first[0].id, second[0].id) == (1, 2)
    long = encode("z" * 5000, mav.MAV_SEVERITY_INFO, ids_)
    assert sum(len(m.text) for m in long) == MAX_TEXT_CHARS
    with pytest.raises(ValueError):
        chunks("q" * 60, 0)


def test_text_ids_wrap_and_never_give_zero():
    t = TextIds()
    got = [t.next() for _ in range(65536)]
    assert got[0] == 1 and got[65534] == 65535 and got[65535] == 1 and 0 not in got


@pytest.mark.parametrize("n", [1, 49, 50, 51, 99, 100, 101, 150, 200, 333])
def test_reassembler_round_trips_in_order_and_shuffled(n):
    text = _text(n, n)
    wired = [wire(m, *SRC) for m in encode(text, mav.MAV_SEVERITY_INFO, 42)]
    r = Reassembler()
    out = [r.feed(SRC, m.text, m.id, m.chunk_seq) for m in wired]
    assert out[-1] == text and all(o is None for o in out[:-1])
    # chunks that arrive out of order (the terminator last) still give the text
    shuffled = wired[:-1]
    random.Random(n).shuffle(shuffled)
    r = Reassembler()
    out = [r.feed(SRC, m.text, m.id, m.chunk_seq) for m in [*shuffled, wired[-1]]]
    assert out[-1] == text


def test_reassembler_keeps_sources_and_ids_apart_and_bounds_memory():
    r = Reassembler(timeout_s=1.0, max_pending=4)
    a, b = _text(120, 1), _text(120, 2)
    ma = [wire(m, *SRC) for m in encode(a, 6, 3)]
    mb = [wire(m, 250, 191) for m in encode(b, 6, 3)]    # same id, another source
    got = []
    for x, y in zip(ma, mb, strict=True):
        got.append(r.feed(SRC, x.text, x.id, x.chunk_seq))
        got.append(r.feed((250, 191), y.text, y.id, y.chunk_seq))
    assert got[-2:] == [a, b]
    for k in range(1, 10):                 # unfinished texts: only the newest 4 are kept
        r.feed(SRC, "w" * 50, k, 0, now=0.0)
    assert len(r._pending) == 4
    stale = r.expire(now=5.0)
    assert [t for _, t in stale] == ["w" * 50 + "..."] * 4 and r.expire(now=99.0) == []


def test_a_lost_terminator_is_given_up_with_what_arrived():
    r = Reassembler(timeout_s=2.0)
    msgs = [wire(m, *SRC) for m in encode("k" * 100, 6, 9)]
    for m in msgs[:2]:
        assert r.feed(SRC, m.text, m.id, m.chunk_seq, now=1.0) is None
    assert r.expire(now=2.5) == []
    assert r.expire(now=3.5) == [(SRC, "k" * 100 + "...")]


def _vehicle_texts(texts: list[str]) -> list[bytes]:
    """Datagrams of the vehicle's core saying ``texts`` (as its UDP shell sends them)."""
    out: list = []
    core = AutopilotCore(AutopilotSettings(), load_vehicle("remus100-paper"), out.append)
    for t in texts:
        core.statustext(t, mav.MAV_SEVERITY_WARNING)
    return [m.pack(core.mav) for m in out]


@pytest.mark.parametrize("n", [100, 200])
def test_long_vehicle_text_is_delivered_whole_by_client_and_live_bridge(n):
    text = _text(n, n)
    datagrams = _vehicle_texts(["before", text, "after"])
    assert len(datagrams) == 1 + n // 50 + 1 + 1      # full chunks, terminator, two short
    # the mission client: texts the vehicle said during an operation
    client = MissionClient(lambda m: None)
    client.clear(0.0)
    parser = mav.MAVLink(None)
    for d in datagrams:
        for m in parser.parse_buffer(d) or []:
            client.handle(m, 0.1)
    result = client.cancel(0.2)
    assert result.vehicle_text == ("before", text, "after")
    # the live bridge: the /log channel (foxglove.Log) carries the whole text once
    router = LiveRouter(LiveSettings())
    logs = []
    for k, d in enumerate(datagrams):
        for ch, _t, payload in router.feed(d, float(k)):
            if ch.topic == "/log":
                logs.append(json.loads(payload)["message"])
    assert logs == ["before", text, "after"]
