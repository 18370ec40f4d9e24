"""Mission microservice, vehicle side: message-by-message transcripts against the spec.

https://mavlink.io/en/services/mission.html. Every message fed to `MissionServer` is
encoded and decoded with pymavlink (`wire`) so it carries a real header; time is passed
explicitly, so timeouts are tested without sleeping.
"""

import math

import pytest
from lossy_relay import wire
from pymavlink.dialects.v20 import common as mav

from autopilot.link.statustext import encode
from autopilot.mission.protocol import (
    UINT16_MAX,
    MissionItem,
    MissionRefused,
    describe_result,
    item_from_legacy,
    parse_refusal_text,
    refusal_text,
)
from autopilot.mission.server import MissionServer, MissionServerSettings, ServerState, Transfer

GCS = (255, 190)
OTHER_GCS = (254, 191)
LAT0, LON0 = 421234567, -709876543          # degE7, Woods Hole-ish


def wp(i: int, **kw) -> MissionItem:
    """A MAV_CMD_NAV_WAYPOINT at a distinct position; item 0 is marked current."""
    base = dict(x=LAT0 + 1000 * i, y=LON0 - 1000 * i, z=-2.0 - i, param2=1.5,
                current=int(i == 0))
    base.update(kw)
    return MissionItem(**base)


def same_items(got, want) -> bool:
    """Equal on the wire, with ``want`` renumbered seq == index (as the protocol does)."""
    return len(got) == len(want) and all(
        g.wire_equal(w.replace(seq=i)) for i, (g, w) in enumerate(zip(got, want, strict=True)))


OLD = tuple(wp(i, z=-10.0 - i, seq=i) for i in range(2))


def summary(m) -> tuple:
    """The fields of a sent message that the spec's sequence diagrams are about."""
    t = m.get_type()
    if t == "MISSION_REQUEST_INT":
        return (t, m.target_system, m.target_component, m.seq, m.mission_type)
    if t == "MISSION_ACK":
        return (t, m.target_system, m.target_component,
                mav.enums["MAV_MISSION_RESULT"][m.type].name, m.mission_type)
    if t == "MISSION_COUNT":
        return (t, m.target_system, m.target_component, m.count, m.mission_type)
    if t in ("MISSION_ITEM_INT", "MISSION_ITEM"):
        return (t, m.target_system, m.target_component, m.seq, m.current)
    if t == "MISSION_CURRENT":
        return (t, m.seq, m.total, mav.enums["MISSION_STATE"][m.mission_state].name)
    if t == "STATUSTEXT":
        return (t, m.text if isinstance(m.text, str) else m.text.decode())
    return (t,)


class Vehicle:
    """A MissionServer with recording callbacks and a validator that refuses commands
    other than NAV_WAYPOINT / DO_CHANGE_SPEED with MAV_MISSION_UNSUPPORTED."""

    SUPPORTED = (mav.MAV_CMD_NAV_WAYPOINT, mav.MAV_CMD_DO_CHANGE_SPEED)

    def __init__(self, old=OLD, **settings):
        self.out: list = []
        self.missions: list = []
        self.outcomes: list = []
        self.currents: list = []
        self.validated: list = []
        self.server = MissionServer(
            self.out.append, self.validate, lambda items, obj: self.missions.append(
                (items, obj)),
            settings=MissionServerSettings(**settings), on_outcome=self.outcomes.append,
            on_current=lambda seq, reset: self.currents.append((seq, reset)))
        if old:
            self.server.install(old, accepted="old")

    def validate(self, items):
        self.validated.append(items)
        for it in items:
            if it.command not in self.SUPPORTED:
                raise MissionRefused(mav.MAV_MISSION_UNSUPPORTED, it.seq,
                                     f"command {it.command} is not supported")
        return ("mission", len(items))

    def feed(self, msg, now: float = 0.0, src=GCS) -> list:
        """Hand ``msg`` (as sent by ``src``) to the server; the summaries it sent back."""
        self.out.clear()
        self.server.handle(wire(msg, *src), now)
        return summaries(self.out)

    def tick(self, now: float) -> list:
        self.out.clear()
        self.server.tick(now)
        return summaries(self.out)


def summaries(msgs) -> list:
    """`summary` of each message, with chunked STATUSTEXT joined into one entry."""
    out: list = []
    chunk_id = None
    for m in msgs:
        s = summary(m)
        if s[0] == "STATUSTEXT" and m.id and m.id == chunk_id:
            out[-1] = ("STATUSTEXT", out[-1][1] + s[1])
            continue
        chunk_id = m.id if s[0] == "STATUSTEXT" else None
        out.append(s)
    return out


def count(n, mission_type=0, target=(1, 1)):
    return mav.MAVLink_mission_count_message(*target, n, mission_type)


def item_msg(it: MissionItem, seq: int, target=(1, 1)):
    return it.to_int_msg(*target, seq=seq)


def req(seq, target=GCS, mission_type=0):
    return ("MISSION_REQUEST_INT", *target, seq, mission_type)


def ack(name, target=GCS, mission_type=0):
    return ("MISSION_ACK", *target, f"MAV_MISSION_{name}", mission_type)


# --------------------------------------------------------------------------- upload
def test_upload_transcript_matches_the_spec_sequence():
    """[upload]: COUNT -> REQUEST_INT(0) -> ITEM_INT(0) -> ... -> ACK(ACCEPTED)."""
    v = Vehicle()
    new = [wp(i) for i in range(3)]
    assert v.feed(count(3)) == [req(0)]
    assert v.feed(item_msg(new[0], 0), 0.01) == [req(1)]
    assert v.feed(item_msg(new[1], 1), 0.02) == [req(2)]
    assert v.missions == []                      # nothing replaced before the end
    assert v.feed(item_msg(new[2], 2), 0.03) == [
        ack("ACCEPTED"), ("MISSION_CURRENT", 0, 3, "MISSION_STATE_NOT_STARTED")]
    assert len(v.missions) == 1
    items, obj = v.missions[0]
    assert obj == ("mission", 3)
    assert same_items(items, new)
    assert v.server.items == items and v.server.accepted == obj
    assert v.server.state is ServerState.IDLE
    assert v.outcomes[-1].accepted and v.outcomes[-1].count == 3


def test_reply_goes_to_the_sender_and_foreign_targets_are_ignored():
    v = Vehicle()
    # Addressed to system 2, or to component 5 of system 1: not ours.
    assert not v.server.handle(wire(count(3, target=(2, 1)), *GCS), 0.0)
    assert not v.server.handle(wire(count(3, target=(1, 5)), *GCS), 0.0)
    assert v.out == []
    # Broadcast (0/0) is ours; the reply targets the sender's ids, whatever they are.
    assert v.feed(count(1, target=(0, 0)), src=(7, 42)) == [req(0, target=(7, 42))]


def test_count_zero_upload_clears_the_mission():
    """[upload]: "Uploading an empty mission (MISSION_COUNT is 0) has the same effect as
    clearing the mission"."""
    v = Vehicle()
    assert v.feed(count(0)) == [
        ack("ACCEPTED"), ("MISSION_CURRENT", 0, UINT16_MAX, "MISSION_STATE_NO_MISSION")]
    assert v.missions == [((), ("mission", 0))]
    assert v.server.items == ()


def test_repeated_clear_is_re_acknowledged_not_applied_twice():
    """A GCS whose ACK was lost re-sends COUNT 0 / MISSION_CLEAR_ALL: same answer, one
    on_mission; after final_ack_linger_s (or once the mission changed) it clears anew."""
    v = Vehicle()
    first = v.feed(count(0), 0.0)
    assert v.feed(count(0), 1.5) == [ack("ACCEPTED")]
    clear = mav.MAVLink_mission_clear_all_message(1, 1, 0)
    assert v.feed(clear, 1.6) == [ack("ACCEPTED")]
    assert len(v.missions) == 1 and first[0] == ack("ACCEPTED")
    assert v.feed(clear, 10.0)[0] == ack("ACCEPTED") and len(v.missions) == 2
    assert v.feed(clear, 10.1, src=OTHER_GCS)[0] == ack("ACCEPTED", target=OTHER_GCS)
    assert len(v.missions) == 3                   # another partner's clear is its own


def test_count_above_the_limit_is_no_space_and_the_limit_itself_is_fine():
    v = Vehicle(max_items=10)
    out = v.feed(count(11))
    assert out[-1] == ack("NO_SPACE")
    assert out[0] == ("STATUSTEXT", "mission refused: 11 items exceed the limit of 10")
    assert v.server.items == OLD and v.server.state is ServerState.IDLE
    assert v.feed(count(10)) == [req(0)]


@pytest.mark.parametrize("mtype", [mav.MAV_MISSION_TYPE_FENCE, mav.MAV_MISSION_TYPE_RALLY])
def test_fence_and_rally_are_unsupported_for_upload_download_and_clear(mtype):
    v = Vehicle()
    assert v.feed(count(3, mission_type=mtype)) == [ack("UNSUPPORTED", mission_type=mtype)]
    assert v.feed(mav.MAVLink_mission_request_list_message(1, 1, mtype)) == [
        ack("UNSUPPORTED", mission_type=mtype)]
    assert v.feed(mav.MAVLink_mission_request_int_message(1, 1, 0, mtype)) == [
        ack("UNSUPPORTED", mission_type=mtype)]
    assert v.feed(mav.MAVLink_mission_clear_all_message(1, 1, mtype)) == [
        ack("UNSUPPORTED", mission_type=mtype)]
    assert v.server.items == OLD and v.missions == []


def test_out_of_sequence_item_is_dropped_and_the_expected_one_re_requested():
    """[upload]: "If an item is received out-of-sequence the expected item should be
    re-requested by the vehicle (the out-of-sequence item is dropped)"."""
    v = Vehicle()
    new = [wp(i) for i in range(4)]
    v.feed(count(4))
    v.feed(item_msg(new[0], 0))
    assert v.feed(item_msg(new[2], 2), 0.05) == [req(1)]      # ahead: re-request 1
    assert v.feed(item_msg(new[0], 0), 0.06) == []            # duplicate: ignored
    assert v.feed(item_msg(new[1], 1), 0.07) == [req(2)]
    assert v.feed(item_msg(new[1], 1), 0.08) == []            # duplicate again
    v.feed(item_msg(new[2], 2), 0.09)
    assert v.feed(item_msg(new[3], 3), 0.10)[0] == ack("ACCEPTED")
    assert [it.z for it in v.server.items] == [it.z for it in new]


def test_item_timeout_re_requests_then_abandons_keeping_the_old_mission():
    """[timeout]: re-request after 250 ms, 5 retries, then cancel and go idle."""
    v = Vehicle()
    assert v.feed(count(2), 10.0) == [req(0)]
    assert v.tick(10.249) == []
    for k in range(1, 6):                                     # 5 re-requests
        assert v.tick(10.0 + 0.25 * k) == [req(0)]
    out = v.tick(11.5)
    assert out[-1] == ack("OPERATION_CANCELLED")
    assert out[0][0] == "STATUSTEXT" and "abandoned" in out[0][1]
    assert v.server.state is ServerState.IDLE
    assert v.server.items == OLD and v.server.accepted == "old" and v.missions == []
    assert v.outcomes[-1].result == mav.MAV_MISSION_OPERATION_CANCELLED
    assert v.tick(20.0) == []


def test_upload_cut_off_halfway_leaves_the_old_mission_in_force():
    v = Vehicle()
    new = [wp(i) for i in range(6)]
    v.feed(count(6), 0.0)
    for i in range(3):
        v.feed(item_msg(new[i], i), 0.01 * (i + 1))
    t = 0.03
    while v.server.state is ServerState.RECEIVING and t < 10:  # the GCS went silent
        t += 0.05
        v.tick(t)
    assert v.server.state is ServerState.IDLE
    assert t == pytest.approx(0.03 + 1.5, abs=0.06)          # 6 x 250 ms after item 2
    assert v.server.items == OLD and v.missions == []
    # ... and a download returns the old mission.
    assert v.feed(mav.MAVLink_mission_request_list_message(1, 1, 0), t) == [
        ("MISSION_COUNT", *GCS, 2, 0)]
    v.feed(mav.MAVLink_mission_request_int_message(1, 1, 1, 0), t)
    assert MissionItem.from_int_msg(v.out[0]).wire_equal(OLD[1].replace(seq=1))


def test_retries_restart_when_the_uploader_is_heard():
    """A duplicate from the uploader shows it is alive: the retry count restarts (the
    spec counts retries without a response)."""
    v = Vehicle()
    new = [wp(i) for i in range(2)]
    v.feed(count(2), 0.0)
    v.feed(item_msg(new[0], 0), 0.0)
    for k in range(1, 6):
        v.tick(0.25 * k)
    v.feed(item_msg(new[0], 0), 1.3)                          # alive, still lost our req
    assert v.tick(1.5) == [req(1)]                            # not abandoned
    assert v.server.state is ServerState.RECEIVING


def test_stall_guard_abandons_a_partner_that_never_progresses():
    v = Vehicle(stall_timeout_s=2.0)
    new = [wp(i) for i in range(3)]
    v.feed(count(3), 0.0)
    v.feed(item_msg(new[0], 0), 0.0)
    t = 0.0
    while v.server.state is ServerState.RECEIVING and t < 5:
        t += 0.1
        v.feed(item_msg(new[0], 0), t)                        # stuck re-sending item 0
        v.tick(t)
    assert t == pytest.approx(2.0, abs=0.11)
    assert v.server.items == OLD


def test_same_partner_count_retry_and_restart():
    """A repeated MISSION_COUNT before any item is a retry (our request 0 was lost); after
    items arrived it is a new upload and starts over, so two attempts never mix."""
    v = Vehicle()
    first = [wp(i) for i in range(3)]
    second = [wp(i, z=-50.0 - i) for i in range(3)]
    assert v.feed(count(3), 0.0) == [req(0)]
    assert v.feed(count(3), 1.5) == [req(0)]      # the GCS's retry
    v.feed(item_msg(first[0], 0), 1.6)
    assert v.feed(count(3), 1.7) == [req(0)]      # a new upload of the same size
    for i in range(3):
        v.feed(item_msg(second[i], i), 1.8 + 0.1 * i)
    assert same_items(v.server.items, second)
    assert v.feed(count(2), 3.0) == [req(0)]
    v.feed(item_msg(first[0], 0), 3.1)
    assert v.feed(count(4), 3.2) == [req(0)]      # and a new count restarts too
    assert [o.reason for o in v.outcomes].count(
        "upload restarted by the partner (new MISSION_COUNT)") == 2


def test_second_partner_is_refused_while_an_upload_is_in_progress():
    v = Vehicle()
    new = [wp(i) for i in range(2)]
    v.feed(count(2))
    out = v.feed(count(5), src=OTHER_GCS)
    assert out == [("STATUSTEXT", "mission busy: upload from 255/190"),
                   ack("ERROR", target=OTHER_GCS)]
    out = v.feed(mav.MAVLink_mission_clear_all_message(1, 1, 0), src=OTHER_GCS)
    assert out[-1] == ack("ERROR", target=OTHER_GCS)
    # A download by the other partner is served from the mission in force meanwhile.
    assert v.feed(mav.MAVLink_mission_request_list_message(1, 1, 0), src=OTHER_GCS) == [
        ("MISSION_COUNT", *OTHER_GCS, 2, 0)]
    # Items from the other partner do not enter the upload.
    assert v.feed(item_msg(wp(9), 0), src=OTHER_GCS) == []
    v.feed(item_msg(new[0], 0))
    assert v.feed(item_msg(new[1], 1))[0] == ack("ACCEPTED")
    assert [it.x for it in v.server.items] == [new[0].x, new[1].x]


def test_uploader_cancel_and_uploader_switching_to_download_abandon_the_upload():
    v = Vehicle()
    v.feed(count(2))
    assert v.feed(mav.MAVLink_mission_ack_message(
        1, 1, mav.MAV_MISSION_OPERATION_CANCELLED, 0)) == []
    assert v.server.state is ServerState.IDLE and v.server.items == OLD
    v.feed(count(2))
    assert v.feed(mav.MAVLink_mission_request_list_message(1, 1, 0)) == [
        ("MISSION_COUNT", *GCS, 2, 0)]
    assert v.server.state is ServerState.IDLE and v.server.items == OLD


def test_lost_final_ack_is_re_sent_when_the_uploader_repeats_its_last_item():
    v = Vehicle()
    new = [wp(0)]
    v.feed(count(1), 0.0)
    v.feed(item_msg(new[0], 0), 0.0)
    assert v.feed(item_msg(new[0], 0), 0.25) == [ack("ACCEPTED")]
    assert len(v.missions) == 1                   # not applied twice
    assert v.feed(item_msg(new[0], 0), 3.5) == []  # after final_ack_linger_s


# --------------------------------------------------------------------------- item checks
def legacy(seq, frame=mav.MAV_FRAME_GLOBAL_INT, x=42.1234567, y=-70.9876543, z=-3.0,
           params=(0.0, 0.0, 0.0, 0.0), command=mav.MAV_CMD_NAV_WAYPOINT):
    return mav.MAVLink_mission_item_message(1, 1, seq, frame, command, 0, 1, *params,
                                            x, y, z, 0)


NAN, INF = math.nan, math.inf
BAD_INT_ITEMS = (
    ("INVALID_PARAM1", dict(param1=INF), "param1 is invalid (inf)"),
    ("INVALID_PARAM2", dict(param2=-INF), "param2 is invalid (inf)"),
    ("INVALID_PARAM3", dict(param3=INF), "param3 is invalid (inf)"),
    ("INVALID_PARAM4", dict(param4=-INF), "param4 is invalid (inf)"),
    ("INVALID_PARAM7", dict(z=NAN), "z/altitude is invalid (NaN or inf)"),
    ("INVALID_PARAM7", dict(z=-INF), "z/altitude is invalid (NaN or inf)"),
)


@pytest.mark.parametrize("name,fields,reason", BAD_INT_ITEMS)
def test_non_finite_fields_of_item_int_are_refused_on_arrival(name, fields, reason):
    v = Vehicle()
    v.feed(count(3))
    v.feed(item_msg(wp(0), 0))
    out = v.feed(item_msg(wp(1, **fields), 1))                # item 2 never requested
    assert out == [("STATUSTEXT", f"mission item 1: {reason}"), ack(name)]
    assert v.server.items == OLD and v.missions == [] and v.validated == []
    assert describe_result(getattr(mav, f"MAV_MISSION_{name}"), 1, reason) == \
        f"MAV_MISSION_{name}: item 1: {reason}"


BAD_LEGACY = (
    ("INVALID_PARAM5_X", dict(x=NAN), "x/latitude is invalid (NaN or inf)"),
    ("INVALID_PARAM5_X", dict(x=INF), "x/latitude is invalid (NaN or inf)"),
    ("INVALID_PARAM5_X", dict(x=1e30), "x/latitude is out of range (1e+30)"),
    ("INVALID_PARAM6_Y", dict(y=-INF), "y/longitude is invalid (NaN or inf)"),
    ("INVALID_PARAM6_Y", dict(y=NAN), "y/longitude is invalid (NaN or inf)"),
    ("INVALID_PARAM7", dict(z=INF), "z/altitude is invalid (NaN or inf)"),
    ("INVALID_PARAM1", dict(params=(INF, 0, 0, 0)), "param1 is invalid (inf)"),
    ("UNSUPPORTED_FRAME", dict(frame=mav.MAV_FRAME_RESERVED_13), "frame 13 is not supported"),
)


@pytest.mark.parametrize("name,fields,reason", BAD_LEGACY)
def test_non_finite_fields_of_legacy_item_are_refused_on_arrival(name, fields, reason):
    v = Vehicle()
    v.feed(count(2))
    out = v.feed(legacy(0, **fields))
    assert out == [("STATUSTEXT", f"mission item 0: {reason}"), ack(name)]
    assert v.server.items == OLD and v.missions == []


def test_nan_in_param1_to_4_is_accepted_as_use_the_default():
    """common.xml, MISSION_ITEM_INT: "NaN ... may be used in float ... params to indicate
    optional/default values"."""
    v = Vehicle()
    it = wp(0, param1=NAN, param2=NAN, param3=NAN, param4=NAN)
    v.feed(count(1))
    assert v.feed(item_msg(it, 0))[0] == ack("ACCEPTED")
    assert v.server.items[0].wire_equal(it) and math.isnan(v.server.items[0].param4)


def test_nan_z_is_accepted_only_where_z_is_no_position():
    """MAV_FRAME_MISSION items (DO_CHANGE_SPEED as MAVSDK sends it: z = NaN) pass; the
    same NaN z on a waypoint is an altitude the vehicle would have to guess."""
    v = Vehicle()
    speed = wp(1, command=mav.MAV_CMD_DO_CHANGE_SPEED, frame=mav.MAV_FRAME_MISSION,
               param1=1.0, param2=1.5, param3=-1.0, x=0, y=0, z=NAN)
    v.feed(count(2))
    v.feed(item_msg(wp(0), 0))
    assert v.feed(item_msg(speed, 1))[0] == ack("ACCEPTED")
    assert math.isnan(v.server.items[1].z)
    v = Vehicle()
    v.feed(count(2))
    v.feed(item_msg(wp(0), 0))
    out = v.feed(item_msg(wp(1, frame=mav.MAV_FRAME_MISSION, z=INF), 1))
    assert out[-1] == ack("INVALID_PARAM7")


def test_legacy_items_are_converted_per_frame():
    """[frames]: degE7 for global frames, metres * 1e4 for local frames, as-is for
    MAV_FRAME_MISSION."""
    v = Vehicle()
    v.feed(count(3))
    v.feed(legacy(0, frame=mav.MAV_FRAME_GLOBAL_RELATIVE_ALT, x=42.1234567, y=-70.9876543))
    v.feed(legacy(1, frame=mav.MAV_FRAME_LOCAL_NED, x=12.3456, y=-0.0001, z=4.0))
    out = v.feed(legacy(2, frame=mav.MAV_FRAME_MISSION, x=7.0, y=-3.0,
                        command=mav.MAV_CMD_DO_CHANGE_SPEED))
    assert out[0] == ack("ACCEPTED")
    a, b, c = v.server.items
    # float32 holds 42.1234567 as 42.12345504...; degE7 rounding keeps that to 1e-7 deg.
    assert (a.x, a.y) == (421234550, -709876556)
    assert (b.x, b.y) == (123456, -1)
    assert (c.x, c.y) == (7, -3)
    assert a.frame == mav.MAV_FRAME_GLOBAL_RELATIVE_ALT       # frame kept


def test_item_from_legacy_nan_as_unset_maps_to_int32_max():
    m = wire(legacy(0, x=NAN), *GCS)
    assert item_from_legacy(m, nan_as_unset=True).x == 2**31 - 1
    with pytest.raises(MissionRefused):
        item_from_legacy(m)


# --------------------------------------------------------------------------- validator
def test_validator_refusal_names_the_item_and_keeps_the_old_mission():
    v = Vehicle()
    new = [wp(0), wp(1, command=31000), wp(2)]
    v.feed(count(3))
    v.feed(item_msg(new[0], 0))
    v.feed(item_msg(new[1], 1))
    out = v.feed(item_msg(new[2], 2))
    assert out == [("STATUSTEXT", "mission item 1: command 31000 is not supported"),
                   ack("UNSUPPORTED")]
    assert v.server.items == OLD and v.missions == []
    assert v.outcomes[-1].seq == 1 and v.outcomes[-1].transfer is Transfer.UPLOAD


def test_validator_may_return_a_refusal_and_a_crashing_validator_is_an_error():
    v = Vehicle()
    v.validate = lambda items: MissionRefused(mav.MAV_MISSION_INVALID_PARAM5_X, 0,
                                              "latitude outside the operating area")
    v.server._validate = v.validate
    v.feed(count(1))
    out = v.feed(item_msg(wp(0), 0))
    assert out[-1] == ack("INVALID_PARAM5_X")
    assert out[0] == ("STATUSTEXT", "mission item 0: latitude outside the operating area")

    def boom(items):
        raise ZeroDivisionError("bug")
    v.server._validate = boom
    v.feed(count(1))
    out = v.feed(item_msg(wp(0), 0))
    assert out == [("STATUSTEXT", "mission refused: validator failed: ZeroDivisionError"),
                   ack("ERROR")]
    assert v.server.items == OLD


def test_refusal_result_must_be_an_error_code():
    with pytest.raises(ValueError, match="not a MAV_MISSION_RESULT error"):
        MissionRefused(mav.MAV_MISSION_ACCEPTED)
    with pytest.raises(ValueError):
        MissionRefused(99)


# --------------------------------------------------------------------------- download
def test_download_transcript_returns_exactly_what_was_uploaded():
    """[download]: REQUEST_LIST -> COUNT -> REQUEST_INT(i) -> ITEM_INT(i) ... -> ACK."""
    v = Vehicle(old=())
    new = [wp(0, param1=NAN), wp(1, autocontinue=0, frame=mav.MAV_FRAME_LOCAL_NED),
           wp(2, command=mav.MAV_CMD_DO_CHANGE_SPEED, frame=mav.MAV_FRAME_MISSION)]
    v.feed(count(3))
    for i, it in enumerate(new):
        v.feed(item_msg(it, i))
    assert v.feed(mav.MAVLink_mission_request_list_message(1, 1, 0)) == [
        ("MISSION_COUNT", *GCS, 3, 0)]
    got = []
    for i in range(3):
        out = v.feed(mav.MAVLink_mission_request_int_message(1, 1, i, 0))
        assert [summary(m) for m in v.out] == out == [
            ("MISSION_ITEM_INT", *GCS, i, int(i == 0))]
        got.append(MissionItem.from_int_msg(wire(v.out[0], 1, 1)))
    assert v.feed(mav.MAVLink_mission_ack_message(1, 1, mav.MAV_MISSION_ACCEPTED, 0)) == []
    assert same_items(got, new)


def test_download_of_an_empty_mission_is_count_zero():
    v = Vehicle(old=())
    assert v.feed(mav.MAVLink_mission_request_list_message(1, 1, 0)) == [
        ("MISSION_COUNT", *GCS, 0, 0)]
    out = v.feed(mav.MAVLink_mission_request_int_message(1, 1, 0, 0))
    assert out[-1] == ack("INVALID_SEQUENCE")


def test_download_current_flag_follows_the_current_item():
    v = Vehicle()
    v.server.set_current(1)
    v.feed(mav.MAVLink_mission_request_int_message(1, 1, 0, 0))
    assert v.out[0].current == 0
    v.feed(mav.MAVLink_mission_request_int_message(1, 1, 1, 0))
    assert v.out[0].current == 1


def test_legacy_request_gets_legacy_item_unscaled():
    """[legacy] "must also support MISSION_ITEM and MISSION_REQUEST in the same way"."""
    v = Vehicle()
    out = v.feed(mav.MAVLink_mission_request_message(1, 1, 1, 0))
    assert out == [("MISSION_ITEM", *GCS, 1, 0)]
    m = wire(v.out[0], 1, 1)
    # float32 of degrees: ~1e-6 deg resolution at 42 deg (7 significant digits).
    assert m.x == pytest.approx(OLD[1].x / 1e7, abs=2e-6)
    assert m.y == pytest.approx(OLD[1].y / 1e7, abs=4e-6)
    assert m.z == OLD[1].z


def test_legacy_request_reply_int_setting_follows_the_deprecation_note():
    """common.xml, MISSION_REQUEST: "respond with MISSION_ITEM_INT (as though
    MISSION_REQUEST_INT was received)"."""
    v = Vehicle(legacy_request_reply_int=True)
    assert v.feed(mav.MAVLink_mission_request_message(1, 1, 1, 0)) == [
        ("MISSION_ITEM_INT", *GCS, 1, 0)]


def test_download_straddling_a_new_mission_is_cancelled():
    v = Vehicle()
    v.feed(mav.MAVLink_mission_request_list_message(1, 1, 0), src=OTHER_GCS)
    v.feed(mav.MAVLink_mission_request_int_message(1, 1, 0, 0), src=OTHER_GCS)
    v.feed(count(1))
    v.feed(item_msg(wp(0), 0))                                # new mission in force
    out = v.feed(mav.MAVLink_mission_request_int_message(1, 1, 1, 0), src=OTHER_GCS)
    assert out == [("STATUSTEXT", "mission changed during download"),
                   ack("OPERATION_CANCELLED", target=OTHER_GCS)]
    # A fresh download works.
    v.feed(mav.MAVLink_mission_request_list_message(1, 1, 0), src=OTHER_GCS)
    assert v.feed(mav.MAVLink_mission_request_int_message(1, 1, 0, 0), src=OTHER_GCS) == [
        ("MISSION_ITEM_INT", *OTHER_GCS, 0, 1)]


# --------------------------------------------------------------------------- clear
@pytest.mark.parametrize("mtype", [mav.MAV_MISSION_TYPE_MISSION, mav.MAV_MISSION_TYPE_ALL])
def test_clear_all(mtype):
    """[clear]: MISSION_CLEAR_ALL -> MISSION_ACK(ACCEPTED); the model hears of it."""
    v = Vehicle()
    assert v.feed(mav.MAVLink_mission_clear_all_message(1, 1, mtype)) == [
        ack("ACCEPTED", mission_type=mtype),
        ("MISSION_CURRENT", 0, UINT16_MAX, "MISSION_STATE_NO_MISSION")]
    assert v.missions == [((), ("mission", 0))]
    assert v.server.items == () and v.outcomes[-1].transfer is Transfer.CLEAR


def test_clear_by_the_uploader_abandons_its_upload_and_clears():
    v = Vehicle()
    v.feed(count(2))
    assert v.feed(mav.MAVLink_mission_clear_all_message(1, 1, 0))[0] == ack("ACCEPTED")
    assert v.server.state is ServerState.IDLE and v.server.items == ()


# --------------------------------------------------------------------------- current
def test_mission_set_current_broadcasts_mission_current():
    """[current]: on success broadcast MISSION_CURRENT, on failure a STATUSTEXT."""
    v = Vehicle()
    assert v.feed(mav.MAVLink_mission_set_current_message(1, 1, 1)) == [
        ("MISSION_CURRENT", 1, 2, "MISSION_STATE_NOT_STARTED")]
    assert v.currents == [(1, False)] and v.server.current_seq == 1
    assert v.feed(mav.MAVLink_mission_set_current_message(1, 1, 5)) == [
        ("STATUSTEXT", "mission set current refused: seq 5, 2 items")]
    assert v.server.current_seq == 1 and v.currents == [(1, False)]


def test_do_set_mission_current_results():
    """common.xml MAV_CMD_DO_SET_MISSION_CURRENT: FAILED out of range or no mission,
    param2 not 0/1 invalid; -1 keeps the item (reset only)."""
    v = Vehicle()
    assert v.server.do_set_mission_current(1, 0) == mav.MAV_RESULT_ACCEPTED
    assert v.server.do_set_mission_current(-1, 1) == mav.MAV_RESULT_ACCEPTED
    assert v.currents == [(1, False), (1, True)]
    assert v.server.do_set_mission_current(2, 0) == mav.MAV_RESULT_FAILED
    assert v.server.do_set_mission_current(0.5, 0) == mav.MAV_RESULT_DENIED
    assert v.server.do_set_mission_current(NAN, 0) == mav.MAV_RESULT_DENIED
    assert v.server.do_set_mission_current(0, 2) == mav.MAV_RESULT_DENIED
    assert v.server.do_set_mission_current(-2, 0) == mav.MAV_RESULT_DENIED
    empty = Vehicle(old=())
    assert empty.server.do_set_mission_current(0, 0) == mav.MAV_RESULT_FAILED
    assert empty.server.do_set_mission_current(-1, 0) == mav.MAV_RESULT_FAILED


def test_mission_current_and_item_reached_builders():
    v = Vehicle()
    v.server.set_mission_state(mav.MISSION_STATE_ACTIVE, 1)
    m = wire(v.server.mission_current_msg(), 1, 1)
    assert (m.seq, m.total, m.mission_state, m.mission_mode) == (
        0, 2, mav.MISSION_STATE_ACTIVE, 1)
    assert wire(MissionServer.mission_item_reached_msg(1), 1, 1).seq == 1
    with pytest.raises(ValueError):
        v.server.set_mission_state(99)
    with pytest.raises(ValueError):
        MissionServer.mission_item_reached_msg(70000)


# --------------------------------------------------------------------------- pieces
def test_statustext_chunking_round_trips():
    short = encode("mission item 3: x/latitude is invalid (NaN or inf)", 3, 9)
    assert len(short) == 1 and short[0].id == 0          # exactly 50 bytes: one message
    text = "y" * 120
    parts = [wire(m, 1, 1) for m in encode(text, 3, 9)]
    assert [(p.id, p.chunk_seq, len(p.text)) for p in parts] == [(9, 0, 50), (9, 1, 50),
                                                                  (9, 2, 20)]
    parts = [wire(m, 1, 1) for m in encode("z" * 100, 3, 9)]
    assert [len(p.text) for p in parts] == [50, 50, 0]  # empty chunk ends a 100-byte text
    assert parse_refusal_text(refusal_text(12, "why")) == (12, "why")
    assert parse_refusal_text("mission refused: x") is None


@pytest.mark.parametrize("field,value", [("x", 2**31), ("y", -(2**31) - 1), ("seq", -1),
                                         ("command", 70000), ("frame", 256)])
def test_mission_item_refuses_values_that_do_not_pack(field, value):
    with pytest.raises(ValueError, match=field):
        MissionItem(**{field: value})
    with pytest.raises(TypeError):
        MissionItem(x=1.5)


@pytest.mark.parametrize("kw,field", [
    (dict(item_timeout_s=0), "item_timeout_s"), (dict(item_timeout_s=NAN), "item_timeout_s"),
    (dict(max_retries=-1), "max_retries"), (dict(max_items=0), "max_items"),
    (dict(max_items=70000), "max_items"), (dict(stall_timeout_s=0.1), "stall_timeout_s"),
    (dict(final_ack_linger_s=-1), "final_ack_linger_s")])
def test_server_settings_are_validated(kw, field):
    with pytest.raises(ValueError, match=field):
        MissionServerSettings(**kw)


def test_next_deadline_tracks_the_item_timer():
    v = Vehicle()
    assert v.server.next_deadline() is None
    v.feed(count(2), 5.0)
    assert v.server.next_deadline() == pytest.approx(5.25)
