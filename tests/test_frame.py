"""The MAVLink frame header (autopilot.link.frame) and every reader of raw frames agree.

The same datagrams (MAVLink 1, MAVLink 2, MAVLink 2 signed, several frames in one
datagram, truncated frames, garbage, frames whose length byte is wrong, and seeded random
mixtures of them) go to each reader's entry point: the frame module itself, the verifier
and the signer (autopilot.link.signing), the fast codec, the UDP link's skip test, the
sim's command intake and the logger's decoder (gcs_tools.mavjson). Every frame is built
by pymavlink, whose encoder and parser are independent of ours: what the frames are (their
bounds and header fields) is what pymavlink wrote, and each reader must see the same.
"""

from __future__ import annotations

import random

import pytest
from pymavlink.dialects.v20 import common as mav

from autopilot.link import fastcodec, frame, hil, ids
from autopilot.link.signing.clock import EPOCH_UNIX_S, SigningClock
from autopilot.link.signing.signer import Signer, strip_signature
from autopilot.link.signing.verifier import Verdict, Verifier
from autopilot.link.udp import is_lockstep_traffic, new_parser, parse_datagram
from autopilot.model.vehicle import load_vehicle
from gcs_tools.mavjson.codec import FrameDecoder
from gcs_tools.processes import free_udp_port
from sim.config import SimSettings
from sim.force_plant import ForcePlant
from sim.server import SimServer

KEY = bytes(range(1, 33))
T0 = 300_000_000 * 100_000                      # a signing timestamp in 2024
T0_UNIX = EPOCH_UNIX_S + 300_000_000.0
FAST = {mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED, mav.MAVLINK_MSG_ID_ATTITUDE,
        mav.MAVLINK_MSG_ID_HIL_ACTUATOR_CONTROLS}


def _sender(sysid: int, compid: int, seq: int, signed_ts: int | None = None) -> mav.MAVLink:
    m = mav.MAVLink(None, sysid, compid)
    m.seq = seq
    if signed_ts is not None:
        m.signing.secret_key = KEY
        m.signing.link_id = 2
        m.signing.timestamp = signed_ts
        m.signing.sign_outgoing = True
    return m


def _hil(m: mav.MAVLink) -> bytes:
    return m.hil_actuator_controls_encode(0, hil.encode_controls(1000.0, 0.0), 0, 0).pack(m)


def _lpn_att(m: mav.MAVLink) -> tuple[bytes, bytes]:
    lpn = m.local_position_ned_encode(10, 1.0, 2.0, 3.0, 0.5, 0.0, 0.0).pack(m)
    m.seq += 1
    att = m.attitude_encode(10, 0.0, 0.0, 0.3, 0.0, 0.0, 0.01).pack(m)
    return lpn, att


HB_V1 = (lambda m: m.heartbeat_encode(6, 8, 0, 0, 4).pack(m, force_mavlink1=True))(
    _sender(7, 8, 3))
HB_V2 = (lambda m: m.heartbeat_encode(6, 8, 0, 0, 4).pack(m))(_sender(255, 190, 4))
HIL_V2 = _hil(_sender(ids.VEHICLE_SYSID, ids.VEHICLE_COMPID, 5))
HIL_SIGNED = _hil(_sender(ids.VEHICLE_SYSID, ids.VEHICLE_COMPID, 6, T0))
LPN, ATT = _lpn_att(_sender(ids.SIM_SYSID, ids.SIM_COMPID, 7))
LPN_SIGNED, ATT_SIGNED = _lpn_att(_sender(ids.SIM_SYSID, ids.SIM_COMPID, 9, T0 + 10))
GENUINE = (HB_V1, HB_V2, HIL_V2, HIL_SIGNED, LPN, ATT, LPN_SIGNED, ATT_SIGNED)
SIGNED = {      # frame: its stream (sysid, compid, link id) and timestamp, as signed above
    HIL_SIGNED: ((ids.VEHICLE_SYSID, ids.VEHICLE_COMPID, 2), T0),
    LPN_SIGNED: ((ids.SIM_SYSID, ids.SIM_COMPID, 2), T0 + 10),
    ATT_SIGNED: ((ids.SIM_SYSID, ids.SIM_COMPID, 2), T0 + 11),   # pymavlink counts on by 1
}
assert HB_V1[0] == 0xFE and all(f[0] == 0xFD for f in GENUINE[1:])
assert all(f[2] == 1 and int.from_bytes(f[-12:-6], "little") == ts
           for f, (_stream, ts) in SIGNED.items())


def _accepted(frames: list[bytes]) -> list[bytes]:
    """The signed frames a verifier accepts from ``frames`` in turn (each stream's
    timestamps must rise: a frame again, or an older one of its stream, is a replay)."""
    last: dict[tuple[int, int, int], int] = {}
    out = []
    for f in frames:
        if f in SIGNED:
            stream, ts = SIGNED[f]
            if ts > last.get(stream, -1):
                last[stream] = ts
                out.append(f)
    return out


def _longer(f: bytes) -> bytes:
    """``f`` with a length byte one larger than its payload: runs past the datagram."""
    return f[:1] + bytes((f[1] + 1,)) + f[2:]


def _shorter(f: bytes) -> bytes:
    """``f`` with a length byte one smaller: a (bad-CRC) frame and one byte left over."""
    return f[:1] + bytes((f[1] - 1,)) + f[2:]


GARBAGE = bytes(b for b in random.Random(1).randbytes(40) if b not in (0xFD, 0xFE))

# name: (datagram, whole frames by their length fields, bytes left over)
CASES = {
    "empty": (b"", [], 0),
    "v1": (HB_V1, [HB_V1], 0),
    "v2": (HB_V2, [HB_V2], 0),
    "v2 command": (HIL_V2, [HIL_V2], 0),
    "v2 signed": (HIL_SIGNED, [HIL_SIGNED], 0),
    "state, two frames": (LPN + ATT, [LPN, ATT], 0),
    "state, signed": (LPN_SIGNED + ATT_SIGNED, [LPN_SIGNED, ATT_SIGNED], 0),
    "mixed versions": (HB_V1 + HIL_SIGNED + HB_V2, [HB_V1, HIL_SIGNED, HB_V2], 0),
    "command then state": (HIL_V2 + LPN, [HIL_V2, LPN], 0),
    "truncated": (HIL_V2[:-1], [], len(HIL_V2) - 1),
    "truncated signed": (HIL_SIGNED[:-1], [], len(HIL_SIGNED) - 1),
    "truncated after a frame": (HB_V2 + HIL_SIGNED[:20], [HB_V2], 20),
    "start byte alone": (b"\xfd", [], 1),
    "v1 start and length alone": (HB_V1[:2], [], 2),
    "garbage": (GARBAGE, [], len(GARBAGE)),
    "garbage after a frame": (HB_V2 + GARBAGE[:3], [HB_V2], 3),
    "length too long": (_longer(HIL_V2), [], len(HIL_V2)),
    "length too long, v1": (_longer(HB_V1), [], len(HB_V1)),
    "length too short": (_shorter(HIL_V2), [_shorter(HIL_V2)[:-1]], 1),
    "length too short, after a frame": (LPN + _shorter(ATT), [LPN, _shorter(ATT)[:-1]], 1),
}


def _pymavlink_header(f: bytes) -> frame.Header:
    """The header pymavlink's own parser reads from the genuine frame ``f``."""
    parser = mav.MAVLink(None)
    (msg,) = parser.parse_buffer(f)
    h = msg.get_header()
    return frame.Header(1 if f[0] == 0xFE else 2, h.mlen, h.incompat_flags, h.compat_flags,
                        h.seq, h.srcSystem, h.srcComponent, h.msgId)


@pytest.fixture(scope="module")
def sims():
    """An unsigned and a signed sim (sockets bound, never run) for their command intake."""
    out = []
    try:
        for key in (None, KEY):
            settings = SimSettings(port=free_udp_port(), clock="lockstep")
            out.append(SimServer(settings, ForcePlant(load_vehicle("remus100-paper")),
                                 log=lambda t: None, key=key))
        yield out
    finally:
        for s in out:
            s.close()


def _verifier() -> Verifier:
    """A verifier of KEY whose clock reads the frames' time (T0), no stream seen yet."""
    return Verifier(KEY, SigningClock(lambda: T0_UNIX))


def check_readers_agree(data: bytes, whole: list[bytes], rest: int, sims) -> None:
    """Every reader's view of ``data``, whose frames by length are ``whole`` (the genuine
    ones among them built by pymavlink) followed by ``rest`` bytes that are no frame."""
    genuine = [f for f in whole if f in GENUINE]
    junk = rest > 0 or len(genuine) < len(whole)

    # the frame module: bounds, and the header fields pymavlink wrote
    assert frame.split_frames(data) == (whole, rest)
    for f in genuine:
        assert frame.header(f) == _pymavlink_header(f)
        assert frame.frame_length(f) == len(f)
        assert frame.source(f) == (frame.header(f).sysid, frame.header(f).compid)
    first = frame.header(data)
    if whole:
        assert first == frame.header(whole[0])
    assert frame.msgid(data) == (first.msgid if first is not None else -1)

    # pymavlink's parser (the link's slow path): the genuine frames, in order
    msgs, bad = parse_datagram(new_parser(), data)
    headers = [m.get_header() for m in msgs]
    assert [(h.srcSystem, h.srcComponent, h.seq, h.msgId) for h in headers] == \
        [(frame.header(f).sysid, frame.header(f).compid, frame.header(f).seq,
          frame.header(f).msgid) for f in genuine]
    assert (bad > 0) == junk

    # the logger's decoder: the same frames, each junk byte run counted as bad
    decoder = FrameDecoder()
    decoded = decoder.decode(data)
    assert [(d.sysid, d.compid, d.seq, d.codec.msgid) for d in decoded] == \
        [(frame.header(f).sysid, frame.header(f).compid, frame.header(f).seq,
          frame.header(f).msgid) for f in genuine]
    assert (decoder.bad_frames > 0) == junk

    # the verifier: one verdict per frame by length, one more for the bytes left over
    verifier = _verifier()
    accepted = _accepted(whole)
    assert verifier.filter(data) == b"".join(accepted)
    totals = verifier.totals
    assert sum(totals.values()) == len(whole) + (1 if rest else 0)
    assert totals[Verdict.ACCEPTED] == len(accepted)
    assert totals[Verdict.REPLAYED] == sum(f in SIGNED for f in whole) - len(accepted)
    assert totals[Verdict.MALFORMED] == (1 if rest else 0)
    flagged = [f[0] == 0xFD and f[2] == 1 for f in whole]
    assert totals[Verdict.UNSIGNED] == flagged.count(False)
    assert totals[Verdict.BAD_SIGNATURE] == sum(f not in SIGNED and flag      # length altered
                                                for f, flag in zip(whole, flagged, strict=True))
    for f, flag in zip(whole, flagged, strict=True):
        expected = Verdict.ACCEPTED if f in SIGNED else (
            Verdict.BAD_SIGNATURE if flag else Verdict.UNSIGNED)
        assert _verifier().check(f) is expected
    if rest:
        assert verifier.check(data[len(data) - rest:]) is Verdict.MALFORMED

    # the signer: a datagram of whole unsigned MAVLink 2 frames signs frame by frame
    signer = Signer(KEY, SigningClock(lambda: T0_UNIX), 4)
    if not rest and all(f[0] == 0xFD and f[2] == 0 for f in whole):
        signed, left = frame.split_frames(signer.sign_datagram(data))
        assert left == 0 and [strip_signature(f) for f in signed] == whole
    else:
        with pytest.raises(ValueError):
            signer.sign_datagram(data)

    # the fast codec
    single = len(whole) == 1 and not rest and whole[0][0] == 0xFD
    assert fastcodec.single_frame_msgid(data) == (
        (frame.header(data).msgid, frame.header(data).sysid) if single else None)
    got = []
    try:
        for msgid, sysid, compid, _payload in fastcodec.iter_frames(data):
            got.append((msgid, sysid, compid))
    except ValueError:
        raised = True
    else:
        raised = False
    fast = []
    for f in whole:
        h = frame.header(f)
        if f not in genuine or h.version != 2 or h.msgid not in FAST:
            break
        fast.append((h.msgid, h.sysid, h.compid))
    assert got == fast
    assert raised == (len(fast) < len(whole) or rest > 0)

    # the link's skip test (the sim's state, the vehicle's command)
    assert is_lockstep_traffic(data) == (
        first is not None and first.version == 2
        and first.msgid in (mav.MAVLINK_MSG_ID_HIL_ACTUATOR_CONTROLS,
                            mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED)
        and (first.msgid != mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED
             or first.sysid == ids.SIM_SYSID))

    # the sim's command intake: commands are taken from datagrams whose first frame is
    # one; the unsigned sim takes every genuine one, the signed sim only the signed ones
    command = mav.MAVLINK_MSG_ID_HIL_ACTUATOR_CONTROLS
    for sim, wanted in zip(sims, (genuine, accepted), strict=True):
        if sim.verifier is not None:
            sim.verifier = _verifier()      # on the frames' clock, no stream seen yet
        before = sim.stats.commands
        sim._on_datagram(data, ("127.0.0.1", 40000))
        taken = sim.stats.commands - before
        expected = sum(frame.header(f).msgid == command for f in wanted) \
            if frame.msgid(data) == command else 0
        assert taken == expected


@pytest.mark.parametrize("name", sorted(CASES))
def test_every_reader_sees_the_same_frames(name, sims):
    data, whole, rest = CASES[name]
    check_readers_agree(data, whole, rest, sims)


def test_every_reader_sees_the_same_frames_in_random_datagrams(sims):
    """300 seeded datagrams of 0-4 genuine frames, then perhaps a truncated frame, garbage
    or a frame with a wrong length byte."""
    rng = random.Random(7)
    tails = 0
    for case in range(300):
        whole = [rng.choice(GENUINE) for _ in range(rng.randint(0, 4))]
        tail, rest = b"", 0
        kind = rng.choice(["none", "none", "truncated", "garbage", "longer", "shorter"])
        f = rng.choice(GENUINE)
        if kind == "truncated":
            tail = f[:rng.randint(1, len(f) - 1)]
        elif kind == "garbage":
            tail = GARBAGE[:rng.randint(1, len(GARBAGE))]
        elif kind == "longer":
            tail = _longer(f)
        elif kind == "shorter":
            tail = _shorter(f)
        if kind == "shorter":
            whole = whole + [tail[:-1]]
            rest = 1
        else:
            rest = len(tail)
        tails += rest > 0
        data = b"".join(f for f in whole if f in GENUINE) + tail
        try:
            check_readers_agree(data, whole, rest, sims)
        except AssertionError as exc:
            raise AssertionError(f"case {case} ({kind})") from exc
    assert 150 < tails < 300                     # both kinds were exercised


def test_frame_length_and_split_on_the_spec_layout():
    """Lengths from the spec's layout, for every payload length and both flags."""
    for plen in range(256):
        v2 = bytes((0xFD, plen, 0)) + bytes(plen + 9)
        signed = bytes((0xFD, plen, 1)) + bytes(plen + 22)
        v1 = bytes((0xFE, plen)) + bytes(plen + 6)
        assert frame.frame_length(v2) == len(v2) == plen + 12
        assert frame.frame_length(signed) == len(signed) == plen + 25
        assert frame.frame_length(v1) == len(v1) == plen + 8
        assert frame.split_frames(v2 + signed + v1) == ([v2, signed, v1], 0)
    for junk in (b"", b"\xfd", b"\xfd\x01", b"\xfe", b"\x00\x01\x02", b"\x55" * 30):
        assert frame.frame_length(junk) == 0
    assert frame.frame_length(b"\xfe\x05") == 13      # MAVLink 1: 2 bytes say the length
    assert frame.next_start(b"\x00\x01\xfe\x00\xfd", 0) == 2
    assert frame.next_start(b"\x00\x01\xfe\x00\xfd", 3) == 4
    assert frame.next_start(b"\x00\x01", 0) == 2
