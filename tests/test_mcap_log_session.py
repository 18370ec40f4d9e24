"""End to end over loopback UDP: a relay like the sim's port, a synthetic sim/autopilot
session, and ``auv-gcs log`` in a subprocess; plus the time rule in process."""

from __future__ import annotations

import collections
import json
import signal
import socket
import subprocess
import sys
import time
import warnings

import jsonschema
import pytest
from mcap.reader import make_reader
from mcap_doubles import (
    LoggerProcess,
    LoopbackRelay,
    expected_log_times,
    send_session,
    synthetic_session,
)
from pymavlink.dialects.v20 import common as mavlink2

from gcs_tools.mcaplog.logger import LoggerSettings, McapLogger

warnings.filterwarnings("ignore", message=".*deprecated.*")

FOXGLOVE_TOPICS = {"/tf": "foxglove.FrameTransform", "/vehicle/pose": "foxglove.PoseInFrame",
                   "/vehicle/location": "foxglove.LocationFix",
                   "/reference/path": "foxglove.PosesInFrame",
                   "/mission/waypoints": "foxglove.PosesInFrame", "/log": "foxglove.Log"}


@pytest.fixture
def relay():
    r = LoopbackRelay().start()
    try:
        yield r
    finally:
        r.stop()


@pytest.fixture
def sender():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    try:
        yield s
    finally:
        s.close()


def join_and_send(relay, sender, msgs, realtime_factor):
    """Wait for the logger to join, join with the first message, send the rest paced."""
    assert relay.wait_for_peers(1, 20), "logger never sent its heartbeat to the relay"
    sender.sendto(msgs[0].data, ("127.0.0.1", relay.port))
    assert relay.wait_for_peers(2, 5)
    send_session(msgs[1:], ("127.0.0.1", relay.port), realtime_factor=realtime_factor,
                 sock=sender)
    time.sleep(0.3)  # the relay thread's hop; the logger drains its socket when stopped


def read_all(path):
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        msgs = [(s, c, m) for s, c, m in reader.iter_messages(log_time_order=False)]
    return summary, msgs


@pytest.mark.sitl
def test_logged_session_reads_back_complete_with_sim_time(tmp_path, relay, sender):
    msgs = synthetic_session(duration_s=3.0)
    out = tmp_path / "run.mcap"
    with LoggerProcess(out, ["--udp", f"127.0.0.1:{relay.port}"]) as logger:
        join_and_send(relay, sender, msgs, realtime_factor=4.0)
        rc = logger.stop(signal.SIGINT)
    assert rc == 0, logger.stderr
    assert "msg/s" in logger.stderr and "channels" in logger.stderr  # status lines

    summary, records = read_all(out)
    # a finished file: summary with statistics, chunk indexes and message indexes
    assert summary is not None and summary.statistics is not None
    assert summary.chunk_indexes and all(ci.message_index_offsets
                                         for ci in summary.chunk_indexes)
    mav = [(s, c, m) for s, c, m in records if c.topic.startswith("/mavlink/")]
    # every message, in order, on its (source, type) channel, with its MAVLink seq
    assert [c.topic for _, c, _ in mav] == [m.topic for m in msgs]
    assert [m.sequence for _, _, m in mav] == [m.data[4] for m in msgs]
    assert [m.log_time for _, _, m in mav] == expected_log_times(msgs)
    # sim-time facts that do not depend on the rule's implementation
    for (_, c, m), sent in zip(mav, msgs, strict=True):
        if c.topic == "/mavlink/250/191/LOCAL_POSITION_NED":
            assert m.log_time == sent.time_field_ns
        assert m.publish_time > 1.6e18  # receive wall time, ns since the epoch
    assert mav[-1][2].log_time == 3_000_000_000
    times = [m.log_time for _, _, m in records]
    assert times == sorted(times)
    assert summary.statistics.message_count == len(records)

    validators = {}
    for schema, channel, message in records:
        assert channel.message_encoding == "json" and schema.encoding == "jsonschema"
        if schema.id not in validators:
            validators[schema.id] = jsonschema.Draft202012Validator(json.loads(schema.data))
        validators[schema.id].validate(json.loads(message.data))
    by_topic = {c.topic: (s, c) for s, c, _ in records}
    s, c = by_topic["/mavlink/1/1/HIL_ACTUATOR_CONTROLS"]
    assert s.name == "mavlink.common.HIL_ACTUATOR_CONTROLS"
    assert (c.metadata["sysid"], c.metadata["compid"], c.metadata["msgid"]) == ("1", "1", "93")
    for topic, schema_name in FOXGLOVE_TOPICS.items():
        assert by_topic[topic][0].name == schema_name, topic
    counts = collections.Counter(c.topic for _, c, _ in records)
    assert counts["/vehicle/pose"] == counts["/mavlink/1/1/LOCAL_POSITION_NED"] == 30
    last_wp = [m for _, c, m in records if c.topic == "/mission/waypoints"][-1]
    assert len(json.loads(last_wp.data)["poses"]) == 4
    meta = {}
    with open(out, "rb") as f:
        for rec in make_reader(f).iter_metadata():
            meta[rec.name] = rec.metadata
    assert "time_rule" in meta["auv-gcs.log"]
    assert meta["auv-gcs.log.stats"]["messages"] == str(len(msgs))
    assert meta["auv-gcs.log.stats"]["seq_gaps"] == "0"


@pytest.mark.sitl
@pytest.mark.parametrize("how", ["SIGTERM", "duration"])
def test_sigterm_and_duration_finish_the_file(tmp_path, relay, sender, how):
    msgs = synthetic_session(duration_s=0.5, mission=False)
    out = tmp_path / "run.mcap"
    args = ["--udp", f"127.0.0.1:{relay.port}", "--quiet"]
    if how == "duration":
        args += ["--duration", "4"]
    with LoggerProcess(out, args) as logger:
        join_and_send(relay, sender, msgs, realtime_factor=5.0)
        rc = logger.stop(signal.SIGTERM) if how == "SIGTERM" else logger.wait(timeout=20)
    assert rc == 0, logger.stderr
    summary, records = read_all(out)
    assert summary is not None and summary.chunk_indexes
    assert sum(c.topic.startswith("/mavlink/") for _, c, _ in records) == len(msgs)


@pytest.mark.sitl
def test_logger_joins_with_a_log_heartbeat_not_a_gcs_one(tmp_path, relay, sender):
    """A GCS-type heartbeat would keep the autopilot's GCS-loss failsafe from firing."""
    with LoggerProcess(tmp_path / "hb.mcap", ["--udp", f"127.0.0.1:{relay.port}",
                                              "--quiet"]) as logger:
        assert relay.wait_for_peers(1, 20)
        sender.sendto(b"hello", ("127.0.0.1", relay.port))  # join: get the logger's traffic
        sender.settimeout(5)
        data, _ = sender.recvfrom(65535)
        [hb] = mavlink2.MAVLink(None).parse_buffer(data)
        assert logger.stop(signal.SIGINT) == 0
    assert hb.get_type() == "HEARTBEAT"
    assert (hb.get_srcSystem(), hb.get_srcComponent()) == (255, 155)
    assert (hb.type, hb.autopilot) == (mavlink2.MAV_TYPE_LOG, mavlink2.MAV_AUTOPILOT_INVALID)


def test_existing_output_is_refused_cleanly(tmp_path):
    out = tmp_path / "run.mcap"
    out.write_bytes(b"precious")
    proc = subprocess.run([sys.executable, "-m", "gcs_tools.cli", "log", "--out", str(out),
                           "--udp", "127.0.0.1:9", "--duration", "1"],
                          capture_output=True, text=True, timeout=30)
    assert proc.returncode == 2
    assert "exists" in proc.stderr and "--force" in proc.stderr
    assert "Traceback" not in proc.stderr
    assert out.read_bytes() == b"precious"


def test_non_loopback_endpoint_is_refused(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "gcs_tools.cli", "log", "--out",
                           str(tmp_path / "x.mcap"), "--udp", "10.0.0.1:14550"],
                          capture_output=True, text=True, timeout=30)
    assert proc.returncode == 2 and "loopback" in proc.stderr
    assert "Traceback" not in proc.stderr


# --- the time rule, in process ---------------------------------------------------------
def test_time_rule_trusts_sim_and_autopilot_only(tmp_path):
    sim = mavlink2.MAVLink(None, 250, 191)
    ap = mavlink2.MAVLink(None, 1, 1)
    gcs = mavlink2.MAVLink(None, 255, 190)
    frames = [
        (gcs, gcs.heartbeat_encode(6, 8, 0, 0, 4)),                        # before any: 0
        (sim, sim.attitude_encode(1000, 0, 0, 0, 0, 0, 0)),                # 1.000 s
        (ap, ap.hil_actuator_controls_encode(1_005_000, [0.0] * 16, 0, 0)),  # 1.005 s (us)
        (gcs, gcs.system_time_encode(0, 999_999)),                         # GCS: ignored
        (ap, ap.local_position_ned_encode(900, 0, 0, 0, 0, 0, 0)),         # older: holds
        (ap, ap.heartbeat_encode(12, 0, 0, 0, 4)),                         # no time field
    ]
    out = tmp_path / "t.mcap"
    logger = McapLogger(LoggerSettings(out=out))
    for link, msg in frames:
        logger.add_datagram(bytes(msg.pack(link)), 1)
    logger.close()
    _, records = read_all(out)
    got = [m.log_time for _, c, m in records if c.topic.startswith("/mavlink/")]
    assert got == [0, 1_000_000_000, 1_005_000_000, 1_005_000_000, 1_005_000_000,
                   1_005_000_000]
