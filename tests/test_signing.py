"""MAVLink 2 signing (autopilot.link.signing) against pymavlink and MAVProxy, and keygen.

pymavlink is the reference implementation here: frames signed by its MAVLink.pack must be
byte-identical to ours for the same key, link id and timestamp, and frames we sign must pass
its check_signature and CRC check. Random messages cover every message of the common
dialect with seeded random field values (so payload lengths, truncated by MAVLink 2's
trailing-zero rule, vary from 1 to 255 bytes).
"""

import os
import random
import stat

import pytest
from pymavlink.dialects.v20 import common as mav

from autopilot.link import fastcodec
from autopilot.link.frame import SIGNATURE_LEN, frame_length, split_frames
from autopilot.link.signing.clock import (
    EPOCH_UNIX_S,
    WINDOW_TICKS,
    SigningClock,
    timestamp_from_unix,
)
from autopilot.link.signing.keys import (
    KEY_LEN,
    KeyFileError,
    SetupSigningRefused,
    load_key,
    setup_signing_key,
)
from autopilot.link.signing.signer import Signer, strip_signature
from autopilot.link.signing.verifier import REPORT_INTERVAL_S, Verdict, Verifier
from gcs_tools.cli import main as gcs_main
from gcs_tools.signing.keys import (
    PassphraseError,
    key_from_passphrase,
    mavproxy_command,
    new_key,
    write_key,
)

KEY = bytes(range(1, 33))
KEY2 = bytes(range(101, 133))
T0_UNIX = EPOCH_UNIX_S + 300_000_000.0          # some time in 2024
T0 = 300_000_000 * 100_000                      # the same, in 10 us units since 2015

_INT = {"uint8_t": 8, "uint16_t": 16, "uint32_t": 32, "uint64_t": 64,
        "int8_t": -8, "int16_t": -16, "int32_t": -32, "int64_t": -64}


def _value(rng: random.Random, t: str):
    if rng.random() < 0.2:                       # zeros, so payloads get truncated
        return 0.0 if t in ("float", "double") else 0
    if t in ("float", "double"):
        return rng.uniform(-1e3, 1e3)
    bits = _INT[t]
    return rng.randrange(1 << bits) if bits > 0 else rng.randrange(-(1 << (-bits - 1)),
                                                                    1 << (-bits - 1))


def random_message(rng: random.Random, cls):
    """An instance of pymavlink message class ``cls`` with random field values."""
    lengths = dict(zip(cls.ordered_fieldnames, cls.array_lengths, strict=True))
    args = []
    for name, t in zip(cls.fieldnames, cls.fieldtypes, strict=True):
        n = lengths[name]
        if t == "char":
            args.append(bytes(rng.randint(33, 126) for _ in range(rng.randint(0, max(n, 1)))))
        elif n:
            args.append([_value(rng, t) for _ in range(n)])
        else:
            args.append(_value(rng, t))
    return cls(*args)


def random_messages(seed: int, count: int):
    rng = random.Random(seed)
    classes = sorted(mav.mavlink_map.values(), key=lambda c: c.id)
    for i in range(count):
        cls = classes[i % len(classes)] if i < len(classes) else rng.choice(classes)
        yield rng, random_message(rng, cls)


class FixedClock:
    """A SigningClock stand-in handing out given timestamps."""

    def __init__(self, *timestamps: int) -> None:
        self.timestamps = list(timestamps)

    def next(self) -> int:
        return self.timestamps.pop(0)


class WallClock:
    """A settable wall clock (Unix seconds) for SigningClock."""

    def __init__(self, unix_s: float = T0_UNIX) -> None:
        self.unix_s = unix_s

    def __call__(self) -> float:
        return self.unix_s


def pymavlink_sender(sysid: int, compid: int, key: bytes | None = None, link_id: int = 0,
                     timestamp: int = 0) -> mav.MAVLink:
    m = mav.MAVLink(None, sysid, compid)
    if key is not None:
        m.signing.secret_key = key
        m.signing.link_id = link_id
        m.signing.timestamp = timestamp
        m.signing.sign_outgoing = True
    return m


def pymavlink_receiver(key: bytes, timestamp: int) -> mav.MAVLink:
    m = mav.MAVLink(None, 0, 0)
    m.signing.secret_key = key
    m.signing.timestamp = timestamp
    return m


# --- signing and verifying against pymavlink ------------------------------------------------

def test_signed_frames_equal_pymavlinks_byte_for_byte():
    """Same key, link id, timestamp and seq: our signature of pymavlink's unsigned frame is
    pymavlink's signed frame (flag, recomputed CRC, link id, timestamp, signature)."""
    plens = set()
    for rng, msg in random_messages(seed=1, count=600):
        sysid, compid, link = rng.randrange(256), rng.randrange(256), rng.randrange(256)
        ts = rng.randrange(1 << 48)
        seq = rng.randrange(256)
        unsigned_tx = pymavlink_sender(sysid, compid)
        signed_tx = pymavlink_sender(sysid, compid, KEY, link, ts)
        unsigned_tx.seq = signed_tx.seq = seq
        unsigned = msg.pack(unsigned_tx)
        expected = msg.pack(signed_tx)
        assert Signer(KEY, FixedClock(ts), link).sign(unsigned) == expected, msg.msgname
        assert strip_signature(expected) == unsigned
        plens.add(unsigned[1])
    assert min(plens) == 1 and max(plens) > 200      # the CRC deltas were exercised widely


def test_pymavlink_signed_frames_verify_with_ours():
    for rng, msg in random_messages(seed=2, count=400):
        tx = pymavlink_sender(rng.randrange(256), rng.randrange(256), KEY, rng.randrange(256),
                              T0 + rng.randrange(1000))
        verifier = Verifier(KEY, SigningClock(WallClock()))
        assert verifier.check(msg.pack(tx)) is Verdict.ACCEPTED, msg.msgname


def test_our_signed_frames_pass_pymavlinks_signature_and_crc_checks():
    for rng, msg in random_messages(seed=3, count=400):
        unsigned = msg.pack(pymavlink_sender(rng.randrange(256), rng.randrange(256)))
        signed = Signer(KEY, SigningClock(WallClock()), rng.randrange(256)).sign(unsigned)
        rx = pymavlink_receiver(KEY, T0)
        decoded = rx.decode(bytearray(signed))            # raises on bad CRC or signature
        assert decoded.get_msgId() == type(msg).id and rx.signing.goodsig_count == 1
        wrong = pymavlink_receiver(bytes(32 * [7]), T0)
        with pytest.raises(mav.MAVError, match="signature"):
            wrong.decode(bytearray(signed))


def test_fastcodec_frames_signed_and_stripped():
    """The lockstep loop's own frames: the two-frame state datagram signs frame by frame."""
    state = fastcodec.encode_state(9, 250, 191, 12345, 1.0, 2.0, 3.0, 0.4, 0.5, 0.6, 0.7)
    signer = Signer(KEY, SigningClock(WallClock()), 2)
    signed = signer.sign_datagram(state)
    frames, rest = split_frames(signed)
    assert rest == 0 and len(frames) == 2
    assert b"".join(strip_signature(f) for f in frames) == state
    assert fastcodec.decode_state(b"".join(strip_signature(f) for f in frames), 250) \
        == fastcodec.decode_state(state, 250)
    rx = pymavlink_receiver(KEY, T0)
    msgs = rx.parse_buffer(signed)
    assert [m.get_type() for m in msgs] == ["LOCAL_POSITION_NED", "ATTITUDE"]
    assert Verifier(KEY, SigningClock(WallClock())).filter(signed) == signed


def test_signer_refuses_what_it_cannot_sign():
    signer = Signer(KEY, SigningClock(WallClock()))
    unsigned = fastcodec.encode_hil(1, 1, 1, 5, [0.0] * 16, 0, 0)
    signed = signer.sign(unsigned)
    tx = pymavlink_sender(1, 1)
    v1 = tx.heartbeat_encode(6, 8, 0, 0, 4).pack(tx, force_mavlink1=True)
    for bad in (signed, unsigned[:-1], unsigned + b"\0", v1, b""):
        with pytest.raises(ValueError):
            signer.sign(bad)
    for bad in (unsigned + b"\xfd", unsigned + unsigned[:-1], unsigned + signed, v1):
        with pytest.raises(ValueError):
            signer.sign_datagram(bad)
    for key in (b"\0" * 32, b"short", KEY + b"x"):
        with pytest.raises(ValueError):
            Signer(key, SigningClock(WallClock()))


def test_timestamps_stop_at_48_bits():
    """The last 48-bit timestamp signs; the next one raises OverflowError, in every path
    that signs (sign, sign_datagram, seal, seal_pair), rather than wrapping to 0."""
    last = (1 << 48) - 1
    hil = fastcodec.encode_hil(1, 1, 1, 5, [0.0] * 16, 0, 0)
    flagged = fastcodec.encode_hil(1, 1, 1, 5, [0.0] * 16, 0, 0,
                                   Signer(KEY, SigningClock(WallClock())))[:-SIGNATURE_LEN]
    signed = Signer(KEY, FixedClock(last), 3).seal(flagged)
    assert signed == Signer(KEY, FixedClock(last), 3).sign(hil)
    assert signed[-12:-6] == b"\xff" * 6
    for sign in (lambda s: s.sign(hil), lambda s: s.sign_datagram(hil + hil),
                 lambda s: s.seal(flagged), lambda s: s.seal_pair(flagged, flagged)):
        with pytest.raises(OverflowError):
            sign(Signer(KEY, FixedClock(last + 1, last + 2), 3))


# --- rejections -----------------------------------------------------------------------------

def signed_frame(key=KEY, sysid=255, compid=190, link=0, ts=T0, seq=0) -> bytes:
    tx = pymavlink_sender(sysid, compid, key, link, ts)
    tx.seq = seq
    return tx.command_long_encode(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0).pack(tx)


def test_wrong_key_rejected():
    verifier = Verifier(KEY, SigningClock(WallClock()))
    assert verifier.check(signed_frame(key=bytes(32 * [9]))) is Verdict.BAD_SIGNATURE
    assert verifier.check(signed_frame()) is Verdict.ACCEPTED


def test_every_tampered_byte_rejected():
    """A bit flipped anywhere (header, payload, CRC, link id, timestamp, signature) is not
    accepted; flips of the length or the flag byte make the frame malformed or unsigned."""
    frame = signed_frame()
    rng = random.Random(4)
    for i in range(len(frame)):
        for _ in range(3):
            bad = bytearray(frame)
            bad[i] ^= 1 << rng.randrange(8)
            verdict = Verifier(KEY, SigningClock(WallClock())).check(bytes(bad))
            assert verdict is not Verdict.ACCEPTED, (i, verdict)
            if i not in (0, 1, 2):
                assert verdict is Verdict.BAD_SIGNATURE, (i, verdict)


def test_replayed_packet_rejected():
    verifier = Verifier(KEY, SigningClock(WallClock()))
    frame = signed_frame()
    assert verifier.check(frame) is Verdict.ACCEPTED
    assert verifier.check(frame) is Verdict.REPLAYED
    assert verifier.check(signed_frame(ts=T0 - 1)) is Verdict.REPLAYED    # older, same stream
    assert verifier.check(signed_frame(ts=T0 + 1)) is Verdict.ACCEPTED


def test_timestamp_window_is_one_minute_behind_the_receivers_time():
    """Spec: reject a frame more than 6,000,000 units (1 min) behind the local timestamp;
    one exactly 1 min behind is still accepted. Later timestamps are accepted."""
    clock = SigningClock(WallClock())
    verifier = Verifier(KEY, clock)
    assert verifier.check(signed_frame(sysid=1, ts=T0 - WINDOW_TICKS - 1)) is Verdict.TOO_OLD
    assert verifier.check(signed_frame(sysid=2, ts=T0 - WINDOW_TICKS)) is Verdict.ACCEPTED
    assert verifier.check(signed_frame(sysid=3, ts=T0 + 50 * WINDOW_TICKS)) is Verdict.ACCEPTED


def test_receivers_time_includes_the_newest_accepted_timestamp():
    """An accepted later timestamp raises the local timestamp (spec rule), so the window
    moves with it; and a known stream is held to the window too (spec: every packet)."""
    clock = SigningClock(WallClock())
    verifier = Verifier(KEY, clock)
    ahead = T0 + 10 * WINDOW_TICKS
    assert verifier.check(signed_frame(sysid=1, ts=ahead)) is Verdict.ACCEPTED
    assert clock.now() == ahead
    assert verifier.check(signed_frame(sysid=2, ts=T0)) is Verdict.TOO_OLD
    assert verifier.check(signed_frame(sysid=2, ts=ahead - WINDOW_TICKS)) is Verdict.ACCEPTED
    assert clock.next() == ahead + 1                     # and the signer follows it


def test_unsigned_rejected():
    verifier = Verifier(KEY, SigningClock(WallClock()))
    tx = pymavlink_sender(255, 190)
    v2 = tx.heartbeat_encode(6, 8, 0, 0, 4).pack(tx)
    v1 = tx.heartbeat_encode(6, 8, 0, 0, 4).pack(tx, force_mavlink1=True)
    assert v1[0] == 0xFE
    assert verifier.check(v2) is Verdict.UNSIGNED
    assert verifier.check(v1) is Verdict.UNSIGNED
    assert verifier.check(strip_signature(signed_frame())) is Verdict.UNSIGNED
    for junk in (b"", b"\xfd", b"\x00" * 30, signed_frame()[:-1], signed_frame() + b"\0"):
        assert verifier.check(junk) is Verdict.MALFORMED


def test_streams_are_ordered_per_system_component_and_link():
    verifier = Verifier(KEY, SigningClock(WallClock()))
    assert verifier.check(signed_frame(link=0, ts=T0 + 100)) is Verdict.ACCEPTED
    assert verifier.check(signed_frame(link=1, ts=T0 + 50)) is Verdict.ACCEPTED
    assert verifier.check(signed_frame(link=0, ts=T0 + 99)) is Verdict.REPLAYED
    assert verifier.check(signed_frame(link=1, ts=T0 + 51)) is Verdict.ACCEPTED
    assert verifier.check(signed_frame(compid=191, ts=T0 + 10)) is Verdict.ACCEPTED
    assert verifier.check(signed_frame(sysid=254, ts=T0 + 10)) is Verdict.ACCEPTED
    assert verifier.check(signed_frame(sysid=254, ts=T0 + 10)) is Verdict.REPLAYED


def test_a_forged_frame_does_not_move_the_stream():
    """Unlike pymavlink 2.4 (which stores the timestamp before checking the signature), a
    badly signed frame with a late timestamp does not lock the genuine stream out."""
    clock = SigningClock(WallClock())
    verifier = Verifier(KEY, clock)
    forged = signed_frame(key=bytes(32 * [9]), ts=T0 + 1000)
    assert verifier.check(forged) is Verdict.BAD_SIGNATURE
    assert verifier.check(signed_frame(ts=T0 + 1)) is Verdict.ACCEPTED
    assert clock.now() == T0 + 1


def test_filter_keeps_only_accepted_frames_of_a_datagram():
    verifier = Verifier(KEY, SigningClock(WallClock()))
    good1, good2 = signed_frame(ts=T0 + 1), signed_frame(ts=T0 + 2)
    forged = signed_frame(key=bytes(32 * [9]), ts=T0 + 3)
    assert verifier.filter(good1 + forged + good2 + b"\xfd\x05") == good1 + good2
    assert verifier.filter(good1) == b""                            # replayed
    totals = verifier.totals
    assert totals[Verdict.ACCEPTED] == 2 and totals[Verdict.BAD_SIGNATURE] == 1
    assert totals[Verdict.MALFORMED] == 1 and totals[Verdict.REPLAYED] == 1


def test_rekey_changes_the_key_of_every_system_but_the_kept_ones():
    clock = SigningClock(WallClock())
    verifier = Verifier(KEY, clock)
    assert verifier.check(signed_frame(sysid=255, ts=T0 + 10)) is Verdict.ACCEPTED
    verifier.rekey(KEY2, keep_systems=(250,))
    assert verifier.check(signed_frame(sysid=255, ts=T0 + 20)) is Verdict.BAD_SIGNATURE
    assert verifier.check(signed_frame(key=KEY2, sysid=255, ts=T0 + 20)) is Verdict.ACCEPTED
    assert verifier.check(signed_frame(key=KEY2, sysid=7, ts=T0 + 21)) is Verdict.ACCEPTED
    assert verifier.check(signed_frame(sysid=250, ts=T0 + 22)) is Verdict.ACCEPTED
    assert verifier.check(signed_frame(key=KEY2, sysid=250, ts=T0 + 23)) is \
        Verdict.BAD_SIGNATURE
    # The stream's timestamp carried over: not newer than the last accepted is a replay,
    # whatever the key.
    assert verifier.check(signed_frame(key=KEY2, sysid=255, ts=T0 + 15)) is Verdict.REPLAYED
    assert verifier.filter(signed_frame(sysid=250, ts=T0 + 30)
                           + signed_frame(sysid=1, ts=T0 + 31)) == \
        signed_frame(sysid=250, ts=T0 + 30)
    with pytest.raises(ValueError):
        verifier.rekey(bytes(32))
    assert clock.now() == T0 + 30


def test_setup_signing_key_takes_a_usable_key_and_a_timestamp_within_a_minute():
    now = T0
    assert setup_signing_key(list(KEY2), 0, now) == KEY2
    assert setup_signing_key(KEY2, now + WINDOW_TICKS, now) == KEY2
    refusals = {
        "all-zero": ([0] * 32, now),
        "31 bytes": (list(KEY2)[:31], now),
        "not 32 bytes": ([256] + [1] * 31, now),
        "not a timestamp": (list(KEY2), -1),
        "61 s ahead": (list(KEY2), now + WINDOW_TICKS + 100_000),
    }
    for words, (key, ts) in refusals.items():
        with pytest.raises(SetupSigningRefused, match=words):
            setup_signing_key(key, ts, now)
    with pytest.raises(SetupSigningRefused, match="not a timestamp"):
        setup_signing_key(list(KEY2), True, now)
    with pytest.raises(SetupSigningRefused, match="not 32 bytes"):
        setup_signing_key("abc", 0, now)


def _filter_by_check(verifier: Verifier, data: bytes) -> bytes:
    """Verifier.filter written as its rule: split at the frames' length fields, check each
    frame in turn, count what is left after the last whole frame as one malformed frame."""
    kept, i = [], 0
    while i < len(data):
        flen = frame_length(data, i)
        if flen == 0 or i + flen > len(data):
            assert verifier.check(data[i:]) is Verdict.MALFORMED
            break
        if verifier.check(data[i:i + flen]) is Verdict.ACCEPTED:
            kept.append(data[i:i + flen])
        i += flen
    return b"".join(kept)


def test_filter_gives_the_verdicts_of_check_frame_by_frame():
    """filter of a datagram against check applied to its frames in turn (the two share
    one loop, Verifier._scan; this holds what filter adds: the split at the length fields,
    the clock read once per datagram, the concatenation), over seeded random datagrams of
    1-4 frames: good, replayed, too old, ahead of the clock (which
    raises it), wrongly keyed, tampered, unsigned, MAVLink 1, and truncated or foreign
    bytes; from a few streams. Half way both are rekeyed with system 250 kept on the old
    key (Verifier.rekey), and frames signed with the key a system no longer has join the
    mix. Same output bytes, same counts, same clock, same streams."""
    rng = random.Random(12)
    keys = {sysid: KEY for sysid in (1, 250, 255)}
    wall = WallClock()
    fast_clock, slow_clock = SigningClock(wall), SigningClock(wall)
    fast, slow = Verifier(KEY, fast_clock), Verifier(KEY, slow_clock)
    sent: list[bytes] = []
    kinds = ["good"] * 6 + ["replay", "old", "ahead", "wrong key", "tampered", "unsigned",
                            "v1", "tail"]
    for case in range(600):
        if case == 300:
            for v in (fast, slow):
                v.rekey(KEY2, keep_systems=(250,))
            keys.update({1: KEY2, 255: KEY2})
            kinds.append("old key")
        wall.unix_s = T0_UNIX + case * 0.01
        now = fast_clock.now()
        frames = []
        for _ in range(rng.randint(1, 4)):
            kind = rng.choice(kinds)
            sysid, link = rng.choice([(1, 0), (1, 1), (250, 0), (255, 3)])
            ts = now + rng.randint(1, 50)
            if kind == "good":
                f = signed_frame(key=keys[sysid], sysid=sysid, link=link, ts=ts, seq=case & 255)
                sent.append(f)
            elif kind == "old key":
                f = signed_frame(key=KEY if keys[sysid] == KEY2 else KEY2, sysid=sysid,
                                 link=link, ts=ts)
            elif kind == "replay" and sent:
                f = rng.choice(sent)
            elif kind == "old":
                f = signed_frame(key=keys[sysid], sysid=sysid, link=link,
                                 ts=now - WINDOW_TICKS - rng.randint(1, 9))
            elif kind == "ahead":
                f = signed_frame(key=keys[sysid], sysid=sysid, link=link,
                                 ts=now + rng.randint(1, 3) * WINDOW_TICKS)
            elif kind == "wrong key":
                f = signed_frame(key=bytes(32 * [9]), sysid=sysid, ts=ts)
            elif kind == "tampered":
                bad = bytearray(signed_frame(key=keys[sysid], sysid=sysid, link=link, ts=ts))
                bad[rng.randrange(3, len(bad))] ^= 1 << rng.randrange(8)
                f = bytes(bad)
            elif kind == "unsigned":
                f = pymavlink_sender(sysid, 1).heartbeat_encode(1, 2, 3, 4, 5).pack(
                    pymavlink_sender(sysid, 1))
            elif kind == "v1":
                f = b"\xfe\x09" + bytes(rng.randrange(256) for _ in range(15))
            else:
                f = bytes(rng.randrange(256) for _ in range(rng.randint(1, 30)))
            frames.append(f)
        data = b"".join(frames)
        expected = _filter_by_check(slow, data)
        got = fast.filter(data)
        assert got == expected, case
        if got == data:
            assert got is data, case        # all accepted: the datagram itself
        assert fast.totals == slow.totals, case
        assert fast._pending == slow._pending, case
        assert fast._streams == slow._streams, case
        assert fast_clock.now() == slow_clock.now(), case
    totals = fast.totals
    assert all(totals[v] > 0 for v in Verdict), totals      # every verdict was exercised


def test_report_counts_per_reason_and_source_at_most_every_10_s():
    verifier = Verifier(KEY, SigningClock(WallClock()))
    tx = pymavlink_sender(255, 190)
    unsigned = tx.heartbeat_encode(6, 8, 0, 0, 4).pack(tx)
    assert verifier.report(0.0) is None                             # nothing rejected
    for _ in range(3):
        verifier.check(unsigned)
    verifier.check(signed_frame(sysid=7, compid=1, key=bytes(32 * [9])))
    verifier.check(signed_frame(sysid=7, compid=1))
    verifier.check(signed_frame(sysid=7, compid=1))
    assert verifier.report(100.0) == ("signing: rejected 3 unsigned, 1 badly signed, "
                                      "1 replayed messages from 255/190 (3), 7/1 (2)")
    verifier.check(unsigned)
    assert verifier.report(100.0 + REPORT_INTERVAL_S - 0.01) is None    # too soon
    assert verifier.report(100.0 + REPORT_INTERVAL_S) == \
        "signing: rejected 1 unsigned messages from 255/190 (1)"
    assert verifier.report(1000.0) is None                          # nothing new
    for sysid in range(6):
        verifier.check(signed_frame(sysid=sysid, key=bytes(32 * [9])))
    assert verifier.report(2000.0, max_sources=4).endswith("0/190 (1), 1/190 (1), "
                                                             "2/190 (1), 3/190 (1) and 2 more")


# --- the clock --------------------------------------------------------------------------

def test_clock_starts_at_wall_time_and_never_repeats_or_goes_back():
    wall = WallClock(EPOCH_UNIX_S + 1.5)
    clock = SigningClock(wall)
    assert clock.next() == 150_000                      # 1.5 s in 10 us units
    assert clock.next() == 150_001                      # same wall time: +1
    wall.unix_s -= 3600.0                               # the wall clock steps back
    assert clock.next() == 150_002
    wall.unix_s = EPOCH_UNIX_S + 10.0
    assert clock.next() == 1_000_000
    assert timestamp_from_unix(EPOCH_UNIX_S - 5.0) == 0
    pre_2015 = SigningClock(WallClock(0.0))
    assert [pre_2015.next() for _ in range(3)] == [0, 1, 2]


def test_pymavlink_initial_timestamp_agrees():
    """pymavlink's mavutil.setup_signing starts at (time - 1420070400) * 1e5."""
    wall = WallClock(1_700_000_000.25)
    assert SigningClock(wall).next() == int((1_700_000_000.25 - 1420070400) * 100 * 1000)


# --- keys -------------------------------------------------------------------------------

def mavproxy_passphrase_to_key(passphrase: str) -> bytes:
    """MAVProxy's own derivation (MAVProxy/modules/mavproxy_signing.py,
    ``SigningModule.passphrase_to_key``, which does not use ``self``)."""
    from MAVProxy.modules.mavproxy_signing import SigningModule  # the test extra has it
    return SigningModule.passphrase_to_key(None, passphrase)


@pytest.mark.mavproxy
def test_passphrase_key_equals_mavproxys():
    """Our key of a passphrase is MAVProxy's, computed by MAVProxy's own function, over
    seeded random printable-ASCII passphrases; and for "abc" it is the FIPS 180-2 SHA-256
    test vector (MAVProxy hashes the ASCII bytes), a fact independent of both."""
    assert key_from_passphrase("abc").hex() == \
        "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
    assert mavproxy_passphrase_to_key("abc") == key_from_passphrase("abc")
    rng = random.Random(5)
    for _ in range(50):
        p = "".join(chr(rng.randint(32, 126)) for _ in range(rng.randint(1, 64)))
        assert key_from_passphrase(p) == mavproxy_passphrase_to_key(p), p
    for bad in ("", "pässword"):
        with pytest.raises(PassphraseError):
            key_from_passphrase(bad)


@pytest.mark.mavproxy
def test_mavproxy_command_survives_mavproxys_line_parser():
    """What we tell the user to type, split as MAVProxy splits a line, gives back the
    passphrase as the third argument (mavproxy.py: shlex_quotes, then quote stripping)."""
    from MAVProxy.mavproxy import shlex_quotes  # the test extra has it
    for p in ("simple", "with two spaces", "sym!@#$%^&*()_+-=[]{};':,./<>?", " lead"):
        args = [a[1:-1] if len(a) > 1 and a[0] == a[-1] and a[0] in "'\"" else a
                for a in shlex_quotes(mavproxy_command(p))]
        assert args == ["signing", "key", p]
    for bad in ('has"quote', "tab\there"):
        with pytest.raises(PassphraseError):
            mavproxy_command(bad)


def test_key_file_round_trip_and_mode(tmp_path):
    old = os.umask(0)                                   # a permissive umask changes nothing
    try:
        path = write_key(tmp_path / "k.key", KEY)
    finally:
        os.umask(old)
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    assert path.read_text() == KEY.hex() + "\n"
    assert load_key(path) == KEY
    assert not [p for p in tmp_path.iterdir() if p.name != "k.key"]    # no temporary left


def test_key_file_readable_by_others_refused(tmp_path):
    path = write_key(tmp_path / "k.key", KEY)
    for mode in (0o644, 0o640, 0o604, 0o620, 0o602, 0o610):
        path.chmod(mode)
        with pytest.raises(KeyFileError, match=f"{path}.*mode {mode:04o}.*chmod 600"):
            load_key(path)
    for mode in (0o600, 0o400):
        path.chmod(mode)
        assert load_key(path) == KEY


def test_key_file_content_checked(tmp_path):
    path = tmp_path / "k.key"
    for text, ok in ((KEY.hex(), True), ("  " + KEY.hex().upper() + "\r\n\n", True),
                     (KEY.hex()[:-1], False), (KEY.hex() + "0", False),
                     (KEY.hex()[:-1] + "g", False), ("00" * 32, False), ("", False),
                     (KEY.hex()[:32] + " " + KEY.hex()[32:], False)):
        path.write_text(text)
        path.chmod(0o600)
        if ok:
            assert load_key(path) == KEY
        else:
            with pytest.raises(KeyFileError, match=str(path)) as info:
                load_key(path)
            assert KEY.hex() not in str(info.value).lower()
    with pytest.raises(KeyFileError, match="does not exist"):
        load_key(tmp_path / "missing.key")
    with pytest.raises(KeyFileError, match="not a regular file"):
        (tmp_path / "d").mkdir(mode=0o700)
        load_key(tmp_path / "d")


def test_write_key_refuses_to_overwrite(tmp_path):
    path = write_key(tmp_path / "k.key", KEY)
    other = new_key()
    with pytest.raises(KeyFileError, match="exists"):
        write_key(path, other)
    assert load_key(path) == KEY
    write_key(path, other, overwrite=True)
    assert load_key(path) == other
    assert len(other) == KEY_LEN and other != new_key()


# --- auv-gcs keygen ---------------------------------------------------------------------

def test_keygen_random_key(tmp_path, capsys):
    path = tmp_path / "run.key"
    assert gcs_main(["keygen", str(path)]) == 0
    out = capsys.readouterr().out
    assert str(path) in out and "--passphrase" in out
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    key = load_key(path)
    signed = Signer(key, SigningClock(WallClock())).sign(
        fastcodec.encode_hil(1, 1, 1, 5, [0.0] * 16, 0, 0))
    assert pymavlink_receiver(key, T0).decode(bytearray(signed)).get_type() \
        == "HIL_ACTUATOR_CONTROLS"
    assert len(signed) == 12 + signed[1] + SIGNATURE_LEN


def test_keygen_passphrase_refuses_overwrite_unless_forced(tmp_path, capsys):
    path = tmp_path / "mav.key"
    assert gcs_main(["keygen", str(path), "--passphrase", "correct horse"]) == 0
    out = capsys.readouterr().out
    assert 'signing key "correct horse"' in out
    assert load_key(path) == mavproxy_passphrase_to_key("correct horse")
    assert gcs_main(["keygen", str(path), "--passphrase", "other"]) == 2
    err = capsys.readouterr().err
    assert "exists" in err and "--force" in err
    assert load_key(path) == mavproxy_passphrase_to_key("correct horse")
    assert gcs_main(["keygen", str(path), "--passphrase", "other", "--force"]) == 0
    assert load_key(path) == mavproxy_passphrase_to_key("other")
    assert gcs_main(["keygen", str(tmp_path / "x.key"), "--passphrase", "pässword"]) == 2
    assert "ASCII" in capsys.readouterr().err and not (tmp_path / "x.key").exists()
