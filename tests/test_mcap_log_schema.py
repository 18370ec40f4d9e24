"""JSON Schemas generated from pymavlink's message definitions, and the fast JSON codec."""

from __future__ import annotations

import json
import math
import warnings

import jsonschema
import pytest
from hypothesis import given
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as mavlink2

from gcs_tools.mavjson.codec import FrameDecoder, MessageCodec, UnknownCodec
from gcs_tools.mavjson.schema import (
    INT_RANGES,
    message_class,
    message_fields,
    message_schema,
    schema_name,
)

warnings.filterwarnings("ignore", message=".*deprecated.*")

VALIDATOR = jsonschema.Draft202012Validator


def schema_of(name: str) -> dict:
    return message_schema(message_class(name))


def test_scalar_fields_types_ranges_units_in_declaration_order():
    s = schema_of("ATTITUDE")
    assert s["title"] == "mavlink.common.ATTITUDE"
    assert list(s["properties"]) == list(mavlink2.MAVLink_attitude_message.fieldnames)
    assert s["required"] == list(s["properties"]) and s["additionalProperties"] is False
    t = s["properties"]["time_boot_ms"]
    assert (t["type"], t["minimum"], t["maximum"]) == ("integer", 0, 2 ** 32 - 1)
    assert t["x-mavlink-units"] == "ms"
    assert s["properties"]["roll"]["type"] == ["number", "null"]
    assert s["properties"]["roll"]["x-mavlink-units"] == "rad"
    assert "Euler" in s["description"] or "attitude" in s["description"].lower()
    assert s["x-mavlink-id"] == 30


def test_numeric_array_and_bitmask_enum():
    s = schema_of("HIL_ACTUATOR_CONTROLS")
    c = s["properties"]["controls"]
    assert (c["type"], c["minItems"], c["maxItems"]) == ("array", 16, 16)
    assert c["items"]["type"] == ["number", "null"]
    mode = s["properties"]["mode"]
    assert mode["x-mavlink-enum"] == "MAV_MODE_FLAG" and mode["x-mavlink-bitmask"] is True
    assert s["properties"]["flags"]["maximum"] == 2 ** 64 - 1
    # wire order (uint64 first) differs from declaration order; the schema keeps the latter
    assert list(s["properties"]) == ["time_usec", "controls", "mode", "flags"]


def test_char_arrays_are_strings_and_enum_listed():
    s = schema_of("STATUSTEXT")
    assert s["properties"]["text"] == {**s["properties"]["text"], "type": "string",
                                       "maxLength": 50}
    sev = s["properties"]["severity"]
    assert sev["x-mavlink-enum"] == "MAV_SEVERITY" and "x-mavlink-bitmask" not in sev
    assert "4 MAV_SEVERITY_WARNING" in sev["description"]
    # NAMED_VALUE_FLOAT's char[10] sits last on the wire but second in the declaration
    nvf = schema_of("NAMED_VALUE_FLOAT")
    assert list(nvf["properties"]) == ["time_boot_ms", "name", "value"]
    assert nvf["properties"]["name"]["maxLength"] == 10


def test_every_common_message_gives_a_valid_schema():
    for cls in mavlink2.mavlink_map.values():
        s = message_schema(cls)
        VALIDATOR.check_schema(s)
        assert s["title"] == schema_name(cls)
        assert set(s["properties"]) == set(cls.fieldnames), cls.msgname


def test_unknown_message_names_dialect():
    with pytest.raises(KeyError, match="NO_SUCH_MESSAGE.*common"):
        message_class("NO_SUCH_MESSAGE")
    with pytest.raises(KeyError, match="60000"):
        message_class(60000)


# --- the JSON codec against pymavlink ------------------------------------------------
CODEC_MESSAGES = ("ATTITUDE", "LOCAL_POSITION_NED", "GLOBAL_POSITION_INT",
                  "HIL_ACTUATOR_CONTROLS", "STATUSTEXT", "NAMED_VALUE_FLOAT", "SYS_STATUS",
                  "MISSION_ITEM_INT", "POSITION_TARGET_LOCAL_NED", "HEARTBEAT",
                  "PARAM_VALUE", "GPS_STATUS", "HOME_POSITION")


def _value_strategy(f):
    if f.is_string:
        n = max(f.array_length, 1)
        return st.one_of(st.text(st.characters(min_codepoint=32, max_codepoint=126),
                                 max_size=n).map(str.encode),
                         st.binary(max_size=n))  # not UTF-8, embedded NULs
    if f.is_float:
        el = st.floats(width=32 if f.c_type == "float" else 64, allow_nan=True,
                       allow_infinity=True)
    else:
        lo, hi = INT_RANGES[f.c_type]
        el = st.integers(lo, hi)
    if f.array_length:
        return st.lists(el, min_size=f.array_length, max_size=f.array_length)
    return el


@st.composite
def encoded_message(draw):
    name = draw(st.sampled_from(CODEC_MESSAGES))
    cls = message_class(name)
    fields = message_fields(cls)
    values = {f.name: draw(_value_strategy(f)) for f in fields}
    mav = mavlink2.MAVLink(None, draw(st.integers(1, 255)), draw(st.integers(0, 255)))
    mav.seq = draw(st.integers(0, 255))
    msg = cls(**values)
    return cls, bytes(msg.pack(mav))


def _sanitize(v):
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, list):
        return [_sanitize(x) for x in v]
    return v


@given(encoded_message())
def test_codec_matches_pymavlink_and_validates(case):
    cls, data = case
    [ref] = mavlink2.MAVLink(None).parse_buffer(data)
    expected = {k: _sanitize(v) for k, v in ref.to_dict().items() if k != "mavpackettype"}
    for f in message_fields(cls):
        if f.is_string:  # pymavlink decodes ASCII (U+FFFD for others); we decode UTF-8
            raw = getattr(ref, f"_{f.name}_raw", None)
            if raw is not None and not raw.split(b"\0", 1)[0].isascii():
                expected[f.name] = raw.split(b"\0", 1)[0].decode("utf-8", "replace")
    [frame] = FrameDecoder().decode(data)
    assert (frame.sysid, frame.compid, frame.seq) == (ref.get_srcSystem(),
                                                      ref.get_srcComponent(), ref.get_seq())
    text = frame.codec.json_bytes(frame.values)
    # byte-identical to json.dumps of pymavlink's dict (NaN/inf -> null)
    assert text == json.dumps(expected, separators=(",", ":")).encode()
    VALIDATOR(message_schema(cls)).validate(json.loads(text))


def test_strings_stop_at_nul_and_keep_utf8():
    enc = mavlink2.MAVLink(None, 1, 1)
    data = enc.statustext_encode(6, "depth 3 m, 20 \u00b0C\x00junk".encode(), 0, 0).pack(enc)
    [f] = FrameDecoder().decode(data)
    assert json.loads(f.codec.json_bytes(f.values))["text"] == "depth 3 m, 20 \u00b0C"


def test_json_is_strict_json_without_nan():
    enc = mavlink2.MAVLink(None, 1, 1)
    data = enc.named_value_float_encode(5, b"nan-inf", math.nan).pack(enc)
    [f] = FrameDecoder().decode(data)
    text = f.codec.json_bytes(f.values).decode()
    assert json.loads(text, parse_constant=lambda c: pytest.fail(f"non-JSON {c}")) == {
        "time_boot_ms": 5, "name": "nan-inf", "value": None}


def test_time_field_preference_and_scale():
    assert MessageCodec(message_class("ATTITUDE")).time_scale_ns == 1_000_000
    assert MessageCodec(message_class("HIL_ACTUATOR_CONTROLS")).time_scale_ns == 1_000
    # SYSTEM_TIME has time_unix_usec and time_boot_ms: the latter is sim time
    codec = MessageCodec(message_class("SYSTEM_TIME"))
    enc = mavlink2.MAVLink(None, 250, 191)
    [f] = FrameDecoder().decode(enc.system_time_encode(1_700_000_000_000_000, 1234).pack(enc))
    assert codec.time_ns(f.values) == 1234 * 1_000_000
    assert MessageCodec(message_class("HEARTBEAT")).time_index is None


# --- framing -------------------------------------------------------------------------
def _att(mav, t=10):
    return bytes(mav.attitude_encode(t, 0.1, 0.2, 0.3, 0.0, 0.0, 0.0).pack(mav))


def test_mavlink1_two_frames_per_datagram_and_junk():
    mav = mavlink2.MAVLink(None, 1, 1)
    v1 = bytes(mav.attitude_encode(7, 0.1, 0.2, 0.3, 0, 0, 0).pack(mav, force_mavlink1=True))
    dec = FrameDecoder()
    frames = dec.decode(b"\x00junk" + v1 + _att(mav, 8))
    assert [f.codec.time_ns(f.values) for f in frames] == [7_000_000, 8_000_000]
    assert dec.bad_frames == 1  # the junk run


def test_bad_crc_and_truncated_frames_are_dropped():
    mav = mavlink2.MAVLink(None, 1, 1)
    good = _att(mav)
    bad = bytearray(good)
    bad[-1] ^= 0xFF
    dec = FrameDecoder()
    assert dec.decode(bytes(bad)) == []
    assert dec.decode(good[:-3]) == []
    assert dec.bad_frames == 2
    assert len(dec.decode(bytes(bad) + good)) == 1


def test_signed_frame_is_decoded():
    mav = mavlink2.MAVLink(None, 1, 1)
    mav.signing.secret_key = bytes(range(32))
    mav.signing.link_id = 3
    mav.signing.timestamp = 1
    mav.signing.sign_outgoing = True
    data = _att(mav)
    assert data[2] & 1  # incompat flag: signed
    [f] = FrameDecoder().decode(data)
    assert f.codec.name == "ATTITUDE"


def test_unknown_message_id_is_kept_as_hex():
    mav = mavlink2.MAVLink(None, 1, 1)
    frame = bytearray(_att(mav))
    frame[7:10] = (60000).to_bytes(3, "little")  # an id common.xml does not define
    [f] = FrameDecoder().decode(bytes(frame))
    assert isinstance(f.codec, UnknownCodec) and f.codec.name == "UNKNOWN_60000"
    d = json.loads(f.codec.json_bytes(f.values))
    VALIDATOR(f.codec.schema()).validate(d)
    assert d["msgid"] == 60000 and bytes.fromhex(d["payload_hex"]) == bytes(frame[10:-2])
