"""autopilot/link/fastcodec.py against pymavlink, for the three lockstep messages.

LOCAL_POSITION_NED + ATTITUDE (one datagram, ``encode_state`` / ``decode_state``) and
HIL_ACTUATOR_CONTROLS (``encode_hil`` / ``decode_hil``): frames fastcodec writes are the
bytes pymavlink writes for the same fields and decode in pymavlink to the same values;
frames pymavlink writes decode in fastcodec to the same values. Field values are drawn by
hypothesis (seeded: the conftest profile derandomizes), floats both float32-exact (NaN,
infinities, subnormals, -0.0) and doubles that the wire rounds to float32; integers over
their whole range (hypothesis tries the limits) plus the limits explicitly. Floats are
compared by their float32 bit patterns, so NaN and -0.0 compare exactly. Damaged frames
(any byte changed, any truncation, signed, MAVLink 1, payload longer than the message) are
refused, so the caller hands them to pymavlink.
"""

from __future__ import annotations

import struct

import pytest
from hypothesis import given
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as mav

from autopilot.link import fastcodec

U8 = st.integers(0, 2**8 - 1)
U32 = st.integers(0, 2**32 - 1)
U64 = st.integers(0, 2**64 - 1)
FLT_MAX = struct.unpack("<f", b"\xff\xff\x7f\x7f")[0]
# float32-exact values (NaN, inf, subnormals, -0.0 included) and doubles rounded on the wire
F32 = st.one_of(st.floats(width=32),
                st.floats(min_value=-FLT_MAX, max_value=FLT_MAX, allow_subnormal=True))
STATE = st.tuples(U8, U8, U8, U32, *[F32] * 7)     # seq, sysid, compid, time_boot_ms, floats
HIL_ARGS = st.tuples(U8, U8, U8, U64, st.lists(F32, min_size=16, max_size=16), U8, U64)
F7 = struct.Struct("<Iffffff")      # LOCAL_POSITION_NED and ATTITUDE payloads (common.xml)


def f32_bits(v: float) -> bytes:
    """The float32 the wire carries for ``v`` (round to nearest even), as its 4 bytes."""
    return struct.pack("<f", v)


def same_f32(got, sent) -> bool:
    return [f32_bits(g) for g in got] == [f32_bits(s) for s in sent]


def pymav(sysid: int, compid: int) -> mav.MAVLink:
    return mav.MAVLink(None, srcSystem=sysid, srcComponent=compid)


def pymav_pack(link: mav.MAVLink, msg, seq: int, **kw) -> bytes:
    link.seq = seq & 0xFF
    return msg.pack(link, **kw)


def pymav_state(seq, sysid, compid, t, x, y, z, vx, vy, yaw, yawspeed) -> bytes:
    """pymavlink's frames for what ``fastcodec.encode_state`` sends (vz, roll, pitch,
    rollspeed and pitchspeed are zero on that wire)."""
    link = pymav(sysid, compid)
    return (pymav_pack(link, mav.MAVLink_local_position_ned_message(t, x, y, z, vx, vy, 0.0),
                       seq)
            + pymav_pack(link, mav.MAVLink_attitude_message(t, 0.0, 0.0, yaw, 0.0, 0.0,
                                                            yawspeed), seq + 1))


def pymav_hil(seq, sysid, compid, t_us, controls, mode, flags, **kw) -> bytes:
    return pymav_pack(pymav(sysid, compid),
                      mav.MAVLink_hil_actuator_controls_message(t_us, controls, mode, flags),
                      seq, **kw)


def pymav_parse(data: bytes) -> list:
    """Every message pymavlink decodes from ``data`` (it raises on a bad CRC)."""
    return pymav(255, 0).parse_buffer(data) or []


# --- fastcodec encodes, pymavlink decodes ------------------------------------------------

@given(STATE)
def test_state_frames_are_pymavlinks_bytes_and_decode_there(args):
    seq, sysid, compid, t, x, y, z, vx, vy, yaw, yawspeed = args
    data = fastcodec.encode_state(*args)
    assert data == pymav_state(*args)
    lpn, att = pymav_parse(data)
    assert (lpn.get_type(), att.get_type()) == ("LOCAL_POSITION_NED", "ATTITUDE")
    for m, s in ((lpn, seq & 0xFF), (att, (seq + 1) & 0xFF)):
        assert (m.get_seq(), m.get_srcSystem(), m.get_srcComponent()) == (s, sysid, compid)
        assert m.time_boot_ms == t
    assert same_f32((lpn.x, lpn.y, lpn.z, lpn.vx, lpn.vy, lpn.vz), (x, y, z, vx, vy, 0.0))
    assert same_f32((att.roll, att.pitch, att.yaw, att.rollspeed, att.pitchspeed,
                     att.yawspeed), (0.0, 0.0, yaw, 0.0, 0.0, yawspeed))


@given(HIL_ARGS)
def test_hil_frame_is_pymavlinks_bytes_and_decodes_there(args):
    seq, sysid, compid, t_us, controls, mode, flags = args
    data = fastcodec.encode_hil(*args)
    assert data == pymav_hil(*args)
    (m,) = pymav_parse(data)
    assert m.get_type() == "HIL_ACTUATOR_CONTROLS"
    assert (m.get_seq(), m.get_srcSystem(), m.get_srcComponent()) == (seq, sysid, compid)
    assert (m.time_usec, m.mode, m.flags) == (t_us, mode, flags)
    assert same_f32(m.controls, controls)


# --- pymavlink encodes, fastcodec decodes ------------------------------------------------

@given(STATE)
def test_pymavlink_state_decodes_in_fastcodec(args):
    seq, sysid, compid, t, x, y, z, vx, vy, yaw, yawspeed = args
    got = fastcodec.decode_state(pymav_state(*args), sysid)
    assert got is not None and got[0] == t
    assert same_f32(got[1:], (x, y, vx, vy, yaw, yawspeed))


@given(STATE)
def test_pymavlink_full_state_frames_give_every_field(args):
    """iter_frames hands back the whole (zero-padded) payload: every field pymavlink sent,
    not only those decode_state returns."""
    seq, sysid, compid, t, *v = args
    link = pymav(sysid, compid)
    msgs = (mav.MAVLink_local_position_ned_message(t, *v[:6]),
            mav.MAVLink_attitude_message(t, *v[1:7]))
    data = b"".join(pymav_pack(link, m, seq + k) for k, m in enumerate(msgs))
    frames = list(fastcodec.iter_frames(data))
    assert [f[:3] for f in frames] == [(m.id, sysid, compid) for m in msgs]
    for (_, _, _, payload), m, floats in zip(frames, msgs, (v[:6], v[1:7]), strict=True):
        fields = m.unpacker.unpack(payload)
        assert fields[0] == t and same_f32(fields[1:], floats)


@given(HIL_ARGS)
def test_pymavlink_hil_decodes_in_fastcodec(args):
    seq, sysid, compid, t_us, controls, mode, flags = args
    got = fastcodec.decode_hil(pymav_hil(*args))
    assert got is not None
    g_sysid, g_t, g_controls, g_mode, g_flags = got
    assert (g_sysid, g_t, g_mode, g_flags) == (sysid, t_us, mode, flags)
    assert same_f32(g_controls, controls)


# --- limits --------------------------------------------------------------------------------

LIMIT_STATES = [
    (0, 0, 0, 0, *[0.0] * 7),                          # all zero: one payload byte left
    (255, 255, 255, 2**32 - 1, *[-0.0] * 7),           # seq wraps to 0 for ATTITUDE
    (1, 1, 1, 1, FLT_MAX, -FLT_MAX, 2.0**-149, -2.0**-149, float("inf"), float("-inf"),
     float("nan")),
    (7, 250, 191, 123, 0.1, 1e-46, 3.4e38, -1e-40, 1.0000000596046448, 16777217.0, 2.0**-126),
]


@pytest.mark.parametrize("args", LIMIT_STATES)
def test_state_limits_round_trip_both_ways(args):
    seq, sysid, compid, t, x, y, z, vx, vy, yaw, yawspeed = args
    data = fastcodec.encode_state(*args)
    assert data == pymav_state(*args)
    got = fastcodec.decode_state(data, sysid)
    assert got is not None and got[0] == t
    assert same_f32(got[1:], (x, y, vx, vy, yaw, yawspeed))
    lpn, att = pymav_parse(data)
    assert (lpn.get_seq(), att.get_seq()) == (seq, (seq + 1) & 0xFF)


def test_float32_rounding_is_round_to_nearest_even():
    """1 + 2^-24 lies half way between float32 neighbours: it goes to 1.0 (even), and
    1 + 3 * 2^-24 to 1 + 2^-22; what both codecs carry, independently of struct."""
    data = fastcodec.encode_state(0, 1, 1, 0, 1 + 2**-24, 1 + 3 * 2**-24, 0.0, 0.0, 0.0,
                                  0.0, 0.0)
    _t, x, y, *_ = fastcodec.decode_state(data, 1)
    assert (x, y) == (1.0, 1 + 2**-22)
    (lpn, _att) = pymav_parse(data)
    assert (lpn.x, lpn.y) == (1.0, 1 + 2**-22)


@pytest.mark.parametrize("t_us, mode, flags", [(0, 0, 0), (2**64 - 1, 255, 2**64 - 1),
                                               (2**63, 128, 1)])
def test_hil_limits_round_trip_both_ways(t_us, mode, flags):
    controls = [FLT_MAX, -FLT_MAX, float("nan"), float("inf"), -0.0, 2.0**-149] + [1.0] * 10
    data = fastcodec.encode_hil(255, 255, 255, t_us, controls, mode, flags)
    assert data == pymav_hil(255, 255, 255, t_us, controls, mode, flags)
    sysid, g_t, g_controls, g_mode, g_flags = fastcodec.decode_hil(data)
    assert (sysid, g_t, g_mode, g_flags) == (255, t_us, mode, flags)
    assert same_f32(g_controls, controls)


@pytest.mark.parametrize("field, value", [("time_boot_ms", 2**32), ("time_boot_ms", -1),
                                          ("x", 2 * FLT_MAX)])
def test_state_out_of_range_is_refused_not_wrapped(field, value):
    args = dict(seq=0, sysid=1, compid=1, time_boot_ms=0, x=0.0, y=0.0, z=0.0, vx=0.0,
                vy=0.0, yaw=0.0, yawspeed=0.0)
    args[field] = value
    with pytest.raises((struct.error, OverflowError)):
        fastcodec.encode_state(**args)


@pytest.mark.parametrize("t_us, mode, flags", [(2**64, 0, 0), (0, 256, 0), (0, 0, -1)])
def test_hil_out_of_range_is_refused_not_wrapped(t_us, mode, flags):
    with pytest.raises(struct.error):
        fastcodec.encode_hil(0, 1, 1, t_us, [0.0] * 16, mode, flags)


# --- damaged frames --------------------------------------------------------------------------

STATE_DATA = fastcodec.encode_state(42, 250, 191, 123456, 1.5, -2.25, 3.0, 0.5, -0.75,
                                    1.25, -0.125)
HIL_DATA = fastcodec.encode_hil(42, 1, 1, 123456789, [0.25 * k for k in range(16)], 0, 1)


def test_damaged_samples_are_good_to_start_with():
    assert fastcodec.decode_state(STATE_DATA, 250) is not None
    assert fastcodec.decode_hil(HIL_DATA) is not None


@pytest.mark.parametrize("mask", [0x01, 0x80, 0xFF])
def test_any_changed_byte_is_refused(mask):
    """Every single-byte change anywhere (header, payload, CRC) of either datagram."""
    for i in range(len(STATE_DATA)):
        bad = bytearray(STATE_DATA)
        bad[i] ^= mask
        got = fastcodec.decode_state(bytes(bad), 250)
        assert got is None, (i, got)
    for i in range(len(HIL_DATA)):
        bad = bytearray(HIL_DATA)
        bad[i] ^= mask
        got = fastcodec.decode_hil(bytes(bad))
        assert got is None, (i, got)


def test_bad_crc_raises_in_iter_frames():
    bad = bytearray(HIL_DATA)
    bad[-1] ^= 0x01
    with pytest.raises(ValueError, match="bad crc"):
        list(fastcodec.iter_frames(bytes(bad)))


def test_every_truncation_is_refused():
    for n in range(len(STATE_DATA)):
        assert fastcodec.decode_state(STATE_DATA[:n], 250) is None, n
    for n in range(len(HIL_DATA)):
        assert fastcodec.decode_hil(HIL_DATA[:n]) is None, n


def test_trailing_bytes_and_extra_frames_are_refused():
    assert fastcodec.decode_state(STATE_DATA + b"\0", 250) is None
    assert fastcodec.decode_hil(HIL_DATA + b"\xfd") is None
    assert fastcodec.decode_hil(HIL_DATA + HIL_DATA) is None
    assert fastcodec.decode_state(STATE_DATA + STATE_DATA[:40], 250) is None


def test_wrong_sender_or_mismatched_times_are_refused():
    assert fastcodec.decode_state(STATE_DATA, 251) is None
    lpn = fastcodec.frame(fastcodec.LPN.id, F7.pack(1, *[0.5] * 6), 0, 250, 191)
    att = fastcodec.frame(fastcodec.ATT.id, F7.pack(2, *[0.5] * 6), 1, 250, 191)
    assert fastcodec.decode_state(lpn + att, 250) is None
    assert fastcodec.decode_state(att + lpn, 250) is None     # the order is part of it
    assert fastcodec.decode_state(lpn, 250) is None


def test_signed_frames_decode_as_their_unsigned_form_signature_unchecked():
    """Signed by pymavlink: the fast decoders skip the 13-byte signature (the link
    verifies before them); a flag other than signed is left to pymavlink."""
    controls = [0.5] * 16
    link = pymav(1, 1)
    link.signing.secret_key = bytes(range(32))
    link.signing.sign_outgoing = True
    signed = pymav_pack(link, mav.MAVLink_hil_actuator_controls_message(7, controls, 0, 1), 3)
    assert signed[2] & mav.MAVLINK_IFLAG_SIGNED
    unsigned = pymav_hil(3, 1, 1, 7, controls, 0, 1)
    assert fastcodec.decode_hil(signed) == fastcodec.decode_hil(unsigned) is not None
    assert fastcodec.decode_hil(signed[:-1]) is None              # signature cut short
    assert fastcodec.decode_hil(signed + signed) is None          # not exactly one frame
    sim = pymav(250, 191)
    sim.signing.secret_key = bytes(range(32))
    sim.signing.sign_outgoing = True
    msgs = (mav.MAVLink_local_position_ned_message(5, *[0.5] * 6),
            mav.MAVLink_attitude_message(5, *[0.25] * 6))
    signed_state = b"".join(pymav_pack(sim, m, k) for k, m in enumerate(msgs))
    plain_state = b"".join(pymav_pack(pymav(250, 191), m, k) for k, m in enumerate(msgs))
    assert fastcodec.decode_state(signed_state, 250) == \
        fastcodec.decode_state(plain_state, 250) is not None
    other_flag = bytearray(unsigned)
    other_flag[2] = 0x02
    assert fastcodec.decode_hil(bytes(other_flag)) is None


def test_mavlink1_frames_are_left_to_pymavlink():
    controls = [0.5] * 16
    v1 = pymav_hil(3, 1, 1, 7, controls, 0, 1, force_mavlink1=True)
    assert v1[0] == 0xFE
    assert fastcodec.decode_hil(v1) is None
    v1_state = b"".join(
        pymav_pack(pymav(250, 191), m, k, force_mavlink1=True)
        for k, m in enumerate((mav.MAVLink_local_position_ned_message(1, *[0.5] * 6),
                               mav.MAVLink_attitude_message(1, *[0.5] * 6))))
    assert fastcodec.decode_state(v1_state, 250) is None


def raw_frame(msg, payload: bytes, incompat: int = 0, seq: int = 0) -> bytes:
    """A MAVLink 2 frame built here, with pymavlink's CRC (over header and payload, then
    the message's CRC_EXTRA) and no signature whatever ``incompat`` says."""
    # STX, len, incompat, compat, seq, sysid, compid, msgid (24 bits)
    header = struct.pack("<BBBBBBBHB", 0xFD, len(payload), incompat, 0, seq, 250, 191,
                         msg.id, 0)
    crc = mav.x25crc(header[1:] + payload)
    crc.accumulate(bytes((msg.crc_extra,)))
    return header + payload + struct.pack("<H", crc.crc)


def test_raw_frame_is_a_good_frame():
    lpn = raw_frame(mav.MAVLink_local_position_ned_message, F7.pack(1, *[0.5] * 6))
    att = raw_frame(mav.MAVLink_attitude_message, F7.pack(1, *[0.5] * 6), seq=1)
    assert fastcodec.decode_state(lpn + att, 250) == (1, *[0.5] * 6)


def test_payload_longer_than_the_message_is_refused():
    """A good CRC over 29 bytes for LOCAL_POSITION_NED (28 on the wire at most)."""
    data = raw_frame(mav.MAVLink_local_position_ned_message, F7.pack(1, *[0.5] * 6) + b"\x01")
    with pytest.raises(ValueError, match="too long"):
        list(fastcodec.iter_frames(data))


@pytest.mark.parametrize("incompat", [mav.MAVLINK_IFLAG_SIGNED, 0x02, 0x80])
def test_incompatibility_flags_are_refused_even_with_a_good_crc(incompat):
    """A frame flagged signed (its signature would follow) or with a flag this code does
    not know must go to pymavlink, however good its CRC."""
    lpn = raw_frame(mav.MAVLink_local_position_ned_message, F7.pack(1, *[0.5] * 6),
                    incompat=incompat)
    att = raw_frame(mav.MAVLink_attitude_message, F7.pack(1, *[0.5] * 6), seq=1)
    assert fastcodec.decode_state(lpn + att, 250) is None
    assert fastcodec.decode_state(att + lpn, 250) is None


def test_other_messages_are_refused():
    hb = pymav_pack(pymav(1, 1), mav.MAVLink_heartbeat_message(12, 0, 0, 0, 0, 3), 0)
    assert fastcodec.decode_hil(hb) is None
    assert fastcodec.decode_state(hb, 1) is None
    assert fastcodec.decode_state(b"", 1) is None and fastcodec.decode_hil(b"") is None


@given(U8, U8, U8, U64, U32, st.lists(F32, min_size=32, max_size=32))
def test_actuator_status_frame_is_pymavlinks_bytes_and_decodes_there(seq, sysid, compid,
                                                                     t_us, active, actuator):
    """The sim's actuator report (ACTUATOR_OUTPUT_STATUS) as pymavlink encodes it."""
    data = fastcodec.encode_actuator_status(seq, sysid, compid, t_us, active, actuator)
    expected = pymav_pack(pymav(sysid, compid),
                          mav.MAVLink_actuator_output_status_message(t_us, active, actuator),
                          seq)
    assert data == expected
    (msg,) = pymav_parse(data)
    assert (msg.time_usec, msg.active) == (t_us, active)
    assert same_f32(msg.actuator, actuator)
    assert fastcodec.single_frame_msgid(data) == (mav.MAVLINK_MSG_ID_ACTUATOR_OUTPUT_STATUS,
                                                  sysid)


def test_single_frame_msgid_by_lengths_only():
    state = fastcodec.encode_state(0, 250, 191, 5, 1.0, 2.0, 0.0, 0.5, 0.1, 0.2, 0.01)
    assert fastcodec.single_frame_msgid(state) is None            # two frames
    one = state[:12 + state[1]]                                  # its first frame
    assert fastcodec.single_frame_msgid(one) == (mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED, 250)
    assert fastcodec.single_frame_msgid(one[:-1]) is None         # truncated
    assert fastcodec.single_frame_msgid(b"") is None
    assert fastcodec.single_frame_msgid(b"\xfe" + one[1:]) is None   # MAVLink 1 / garbage
