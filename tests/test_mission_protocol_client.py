"""Mission microservice, ground-station side: transcripts, then client and server together.

https://mavlink.io/en/services/mission.html. The client's output is checked message by
message against a scripted vehicle; then `MissionClient` and `MissionServer` talk over a
lossless in-memory `SimNet` (time simulated, no sleeps).
"""

import math
import random

import pytest
from lossy_relay import SimNet, wire
from pymavlink.dialects.v20 import common as mav
from test_mission_protocol import OLD, summaries, wp

from autopilot.mission.server import MissionServer, MissionServerSettings
from gcs_tools.mission.client import (
    ClientPhase,
    MissionClient,
    MissionClientSettings,
    Operation,
)

VEHICLE = (1, 1)
ME = (255, 190)


class Gcs:
    """A MissionClient whose sent messages are recorded."""

    def __init__(self, **settings):
        self.out: list = []
        self.progress: list = []
        self.client = MissionClient(self.out.append,
                                    settings=MissionClientSettings(**settings))

    def feed(self, msg, now: float = 0.0, src=VEHICLE) -> list:
        self.out.clear()
        self.client.handle(wire(msg, *src), now)
        return summaries(self.out)

    def tick(self, now: float) -> list:
        self.out.clear()
        self.client.tick(now)
        return summaries(self.out)

    def start(self, fn, *args, **kw) -> list:
        self.out.clear()
        fn(*args, **kw)
        return summaries(self.out)


def req_int(seq, mtype=0):
    return mav.MAVLink_mission_request_int_message(*ME, seq, mtype)


def ack_msg(result, mtype=0):
    return mav.MAVLink_mission_ack_message(*ME, result, mtype)


def sent_ack(name, mtype=0):
    return ("MISSION_ACK", *VEHICLE, f"MAV_MISSION_{name}", mtype)


# --------------------------------------------------------------------------- upload
def test_upload_transcript_and_progress():
    g = Gcs()
    items = [wp(i) for i in range(3)]
    assert g.start(g.client.upload, items, 0.0,
                   progress=lambda s, n: g.progress.append((s, n))) == [
        ("MISSION_COUNT", *VEHICLE, 3, 0)]
    assert g.client.phase is ClientPhase.SENDING and g.client.busy
    for i in range(3):
        assert g.feed(req_int(i), 0.01 * i) == [("MISSION_ITEM_INT", *VEHICLE, i, int(i == 0))]
    assert g.progress == [(0, 3), (1, 3)]         # item 2 not confirmed yet
    assert g.feed(ack_msg(mav.MAV_MISSION_ACCEPTED), 0.05) == []
    r = g.client.result
    assert r.ok and r.result == mav.MAV_MISSION_ACCEPTED and r.operation is Operation.UPLOAD
    assert r.message == "MAV_MISSION_ACCEPTED: mission accepted (3 items)"
    assert g.progress == [(0, 3), (1, 3), (2, 3)]
    assert not g.client.busy and r.elapsed_s == pytest.approx(0.05)


def test_upload_sends_item_int_also_for_a_legacy_request():
    """common.xml, MISSION_REQUEST (deprecated): answer with MISSION_ITEM_INT."""
    g = Gcs()
    g.start(g.client.upload, [wp(0)], 0.0)
    assert g.feed(mav.MAVLink_mission_request_message(*ME, 0, 0)) == [
        ("MISSION_ITEM_INT", *VEHICLE, 0, 1)]


def test_upload_re_sends_count_then_gives_up_and_cancels():
    """[timeout]: default timeout 1500 ms, 5 retries; then cancel [cancel]."""
    g = Gcs()
    g.start(g.client.upload, [wp(0)], 0.0)
    assert g.tick(1.49) == []
    for k in range(1, 6):
        assert g.tick(1.5 * k) == [("MISSION_COUNT", *VEHICLE, 1, 0)]
    assert g.tick(9.0) == [sent_ack("OPERATION_CANCELLED")]
    r = g.client.result
    assert not r.ok and r.result is None and r.resends == 5
    assert r.message == ("upload failed: vehicle 1/1, waiting on MISSION_COUNT: no answer "
                         "after 5 re-sends")


def test_upload_re_sends_the_last_requested_item():
    g = Gcs()
    g.start(g.client.upload, [wp(0), wp(1)], 0.0)
    g.feed(req_int(0), 0.0)
    g.feed(req_int(1), 0.1)
    assert g.tick(0.34) == []
    assert g.tick(0.35) == [("MISSION_ITEM_INT", *VEHICLE, 1, 0)]   # 250 ms after the send
    g.feed(req_int(0), 0.4)                        # old request: answered, not a regression
    assert g.out[0].seq == 0
    assert g.tick(0.65) == [("MISSION_ITEM_INT", *VEHICLE, 1, 0)]


def test_upload_ignores_stale_accepted_but_takes_errors_at_any_time():
    g = Gcs()
    g.start(g.client.upload, [wp(0), wp(1)], 0.0)
    g.feed(req_int(0))
    g.feed(ack_msg(mav.MAV_MISSION_ACCEPTED))      # before item 1 was requested: stale
    assert g.client.busy
    g.feed(ack_msg(mav.MAV_MISSION_NO_SPACE))
    assert not g.client.result.ok
    assert g.client.result.message == ("MAV_MISSION_NO_SPACE: mission has more items than "
                                       "the vehicle can store")


def test_refusal_is_put_into_words_with_the_item_the_vehicle_named():
    g = Gcs()
    g.start(g.client.upload, [wp(i) for i in range(5)], 0.0)
    for i in range(4):
        g.feed(req_int(i))
    g.feed(mav.MAVLink_statustext_message(
        mav.MAV_SEVERITY_ERROR, b"mission item 3: x/latitude is invalid (NaN or inf)", 0, 0))
    g.feed(ack_msg(mav.MAV_MISSION_INVALID_PARAM5_X))
    r = g.client.result
    assert r.message == "MAV_MISSION_INVALID_PARAM5_X: item 3: x/latitude is invalid (NaN or inf)"
    assert (r.seq, r.result_name) == (3, "MAV_MISSION_INVALID_PARAM5_X")
    assert r.vehicle_text == ("mission item 3: x/latitude is invalid (NaN or inf)",)
    # Without the STATUSTEXT the enum's words are used and the item is unknown.
    g = Gcs()
    g.start(g.client.upload, [wp(0)], 0.0)
    g.feed(ack_msg(mav.MAV_MISSION_INVALID_PARAM5_X))
    assert g.client.result.message == "MAV_MISSION_INVALID_PARAM5_X: x/latitude (param5) is invalid"
    assert g.client.result.seq is None


def test_chunked_statustext_is_reassembled():
    g = Gcs()
    g.start(g.client.upload, [wp(0)], 0.0)
    text = "mission item 0: " + "w" * 60
    data = text.encode()
    g.feed(mav.MAVLink_statustext_message(3, data[:50], 7, 0))
    g.feed(mav.MAVLink_statustext_message(3, data[50:], 7, 1))
    g.feed(ack_msg(mav.MAV_MISSION_INVALID))
    assert g.client.result.seq == 0 and g.client.result.message.endswith("w" * 60)


def test_messages_from_others_or_for_others_are_ignored():
    g = Gcs()
    g.start(g.client.upload, [wp(0)], 0.0)
    assert g.feed(req_int(0), src=(2, 1)) == []                      # another system
    assert g.feed(mav.MAVLink_mission_request_int_message(254, 190, 0, 0)) == []  # not me
    assert g.feed(req_int(0, mtype=mav.MAV_MISSION_TYPE_FENCE)) == []  # other plan type
    assert g.feed(mav.MAVLink_mission_request_int_message(0, 0, 0, 0)) != []  # broadcast


def test_one_operation_at_a_time_and_cancel():
    g = Gcs()
    g.start(g.client.upload, [wp(0)], 0.0)
    with pytest.raises(RuntimeError, match="in progress"):
        g.client.download(0.1)
    g.out.clear()
    r = g.client.cancel(0.2)
    assert summaries(g.out) == [sent_ack("OPERATION_CANCELLED")]
    assert not r.ok and "cancelled by the caller" in r.message
    g.client.download(0.3)                                           # now allowed


# --------------------------------------------------------------------------- download
def test_download_transcript():
    """[download]: REQUEST_LIST -> COUNT -> REQUEST_INT(i)/ITEM_INT(i) ... -> ACK."""
    g = Gcs()
    assert g.start(g.client.download, 0.0,
                   progress=lambda s, n: g.progress.append((s, n))) == [
        ("MISSION_REQUEST_LIST",)]
    assert g.feed(mav.MAVLink_mission_count_message(*ME, 2, 0)) == [
        ("MISSION_REQUEST_INT", *VEHICLE, 0, 0)]
    assert g.feed(OLD[0].to_int_msg(*ME)) == [("MISSION_REQUEST_INT", *VEHICLE, 1, 0)]
    assert g.feed(OLD[0].to_int_msg(*ME)) == []                      # duplicate
    assert g.feed(mav.MAVLink_mission_count_message(*ME, 2, 0)) == []  # duplicate count
    assert g.feed(OLD[1].to_int_msg(*ME)) == [sent_ack("ACCEPTED")]
    r = g.client.result
    assert r.ok and all(a.wire_equal(b) for a, b in zip(r.items, OLD, strict=True))
    assert g.progress == [(0, 2), (1, 2)]


def test_download_out_of_sequence_and_timeouts():
    g = Gcs()
    g.start(g.client.download, 0.0)
    assert g.tick(1.5) == [("MISSION_REQUEST_LIST",)]                 # count lost
    g.feed(mav.MAVLink_mission_count_message(*ME, 2, 0), 1.6)
    assert g.feed(OLD[1].to_int_msg(*ME), 1.7) == [("MISSION_REQUEST_INT", *VEHICLE, 0, 0)]
    assert g.tick(1.94) == []
    assert g.tick(1.95) == [("MISSION_REQUEST_INT", *VEHICLE, 0, 0)]  # item lost
    g.feed(mav.MAVLink_mission_item_message(                           # legacy answer
        *ME, 0, mav.MAV_FRAME_LOCAL_NED, 16, 0, 1, 0, 0, 0, 0, 1.25, -2.5, 3.0, 0), 2.0)
    g.feed(OLD[1].to_int_msg(*ME), 2.1)
    r = g.client.result
    assert r.ok and (r.items[0].x, r.items[0].y) == (12500, -25000)


def test_download_of_an_empty_mission_and_an_unsupported_type():
    g = Gcs()
    g.start(g.client.download, 0.0)
    assert g.feed(mav.MAVLink_mission_count_message(*ME, 0, 0)) == [sent_ack("ACCEPTED")]
    assert g.client.result.ok and g.client.result.items == ()
    g.start(g.client.download, 1.0, mission_type=mav.MAV_MISSION_TYPE_FENCE)
    g.feed(ack_msg(mav.MAV_MISSION_UNSUPPORTED, mav.MAV_MISSION_TYPE_FENCE))
    assert g.client.result.message == ("MAV_MISSION_UNSUPPORTED: command or mission type is "
                                       "not supported")


# --------------------------------------------------------------------------- clear, current
def test_clear_transcript_and_retry():
    g = Gcs()
    assert g.start(g.client.clear, 0.0) == [("MISSION_CLEAR_ALL",)]
    assert g.tick(1.5) == [("MISSION_CLEAR_ALL",)]
    g.feed(ack_msg(mav.MAV_MISSION_ACCEPTED), 1.6)
    assert g.client.result.ok and g.client.result.message == (
        "MAV_MISSION_ACCEPTED: mission cleared")


def test_set_current_waits_for_the_matching_mission_current():
    g = Gcs()
    assert g.start(g.client.set_current, 2, 0.0) == [("MISSION_SET_CURRENT",)]
    g.feed(mav.MAVLink_mission_current_message(0, 3, 2, 0), 0.1)    # the 1 Hz stream
    assert g.client.busy
    assert g.tick(1.5) == [("MISSION_SET_CURRENT",)]
    g.feed(mav.MAVLink_mission_current_message(2, 3, 2, 0), 1.6)
    assert g.client.result.ok and g.client.result.seq == 2
    g.start(g.client.set_current, 9, 2.0)
    g.feed(mav.MAVLink_statustext_message(4, b"mission set current refused: seq 9, 3 items",
                                          0, 0))
    r = g.client.result
    assert not r.ok and r.message == ("set current failed: the vehicle said: mission set "
                                      "current refused: seq 9, 3 items")


@pytest.mark.parametrize("kw,field", [(dict(default_timeout_s=0), "default_timeout_s"),
                                      (dict(item_timeout_s=math.inf), "item_timeout_s"),
                                      (dict(max_retries=-1), "max_retries")])
def test_client_settings_are_validated(kw, field):
    with pytest.raises(ValueError, match=field):
        MissionClientSettings(**kw)


# --------------------------------------------------------------------------- together
class Pair:
    """A server with OLD installed and a client on a SimNet; by default lossless with a
    fixed 5 ms latency, so that messages keep their order (a STATUSTEXT explaining a
    refusal arrives before the MISSION_ACK, as on one UDP path)."""

    def __init__(self, drop=0.0, duplicate=0.0, seed=1, server_settings=None,
                 client_settings=None, latency_s=(0.005, 0.005)):
        self.net = SimNet(random.Random(seed), drop=drop, duplicate=duplicate,
                          latency_s=latency_s)
        self.vehicle = self.net.endpoint("vehicle", *VEHICLE)
        self.gcs = self.net.endpoint("gcs", *ME)
        self.missions: list = []
        self.server = MissionServer(self.vehicle.send, lambda items: len(items),
                                    lambda items, obj: self.missions.append(items),
                                    settings=server_settings or MissionServerSettings())
        self.server.install(OLD)
        self.client = MissionClient(self.gcs.send, settings=client_settings)
        self.vehicle.party = self.server
        self.gcs.party = self.client

    def run(self, start, t=120.0):
        """``start(now)`` an operation and drive the network until it ends."""
        start(self.net.now)
        assert self.net.drive(lambda: not self.client.busy, self.net.now + t)
        return self.client.result


def test_client_and_server_agree_on_every_operation():
    p = Pair()
    new = [wp(i, seq=i) for i in range(4)]
    r = p.run(lambda now: p.client.upload(new, now))
    assert r.ok and len(p.missions) == 1
    assert all(a.wire_equal(b) for a, b in zip(p.server.items, new, strict=True))
    r = p.run(p.client.download)
    assert r.ok and all(a.wire_equal(b) for a, b in zip(r.items, new, strict=True))
    r = p.run(lambda now: p.client.set_current(3, now))
    assert r.ok and p.server.current_seq == 3
    r = p.run(p.client.clear)
    assert r.ok and p.server.items == () and p.missions[-1] == ()
    r = p.run(p.client.download)
    assert r.ok and r.items == ()
    r = p.run(lambda now: p.client.set_current(0, now))
    assert not r.ok and "refused" in r.message


def test_nan_altitude_is_refused_end_to_end_with_words():
    p = Pair()
    r = p.run(lambda now: p.client.upload([wp(0), wp(1, z=math.nan), wp(2)], now))
    assert not r.ok
    assert r.message == "MAV_MISSION_INVALID_PARAM7: item 1: z/altitude is invalid (NaN or inf)"
    assert p.server.items == OLD and p.missions == []


def test_no_space_and_unsupported_type_end_to_end():
    p = Pair(server_settings=MissionServerSettings(max_items=3))
    r = p.run(lambda now: p.client.upload([wp(i) for i in range(4)], now))
    assert r.result == mav.MAV_MISSION_NO_SPACE
    assert r.message == "MAV_MISSION_NO_SPACE: 4 items exceed the limit of 3"
    r = p.run(lambda now: p.client.upload([wp(0)], now,
                                            mission_type=mav.MAV_MISSION_TYPE_RALLY))
    assert r.result == mav.MAV_MISSION_UNSUPPORTED and p.server.items == OLD
