"""Crash safety: SIGKILL mid-run then ``recover``; truncated, corrupt and garbage inputs."""

from __future__ import annotations

import signal
import socket
import struct
import subprocess
import sys
import threading
import time
import warnings

import pytest
from mcap.exceptions import McapError
from mcap.reader import NonSeekingReader, make_reader
from mcap_doubles import (
    LoggerProcess,
    LoopbackRelay,
    send_session,
    synthetic_session,
)

from gcs_tools.mcaplog.logger import LoggerSettings, McapLogger
from gcs_tools.mcaplog.recover import RecoveryError, default_output, recover

warnings.filterwarnings("ignore", message=".*deprecated.*")

MAX_LOSS_S = 1.0  # the requirement: a SIGKILL loses at most the last second


def mavlink_records(path):
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        recs = [(c.topic, m.log_time, m.sequence)
                for _s, c, m in reader.iter_messages(log_time_order=False)
                if c.topic.startswith("/mavlink/")]
    return summary, recs


@pytest.mark.sitl
def test_sigkill_then_recover_loses_at_most_the_last_second(tmp_path):
    msgs = synthetic_session(duration_s=8.0)
    out = tmp_path / "run.mcap"
    sent_at = [0.0] * len(msgs)
    stop = threading.Event()

    def on_sent(i, wall):
        sent_at[i] = wall

    with LoopbackRelay() as relay, LoggerProcess(out, ["--udp", f"127.0.0.1:{relay.port}",
                                                       "--quiet"]) as logger:
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.bind(("127.0.0.1", 0))
        try:
            assert relay.wait_for_peers(1, 20)
            sock.sendto(msgs[0].data, ("127.0.0.1", relay.port))
            assert relay.wait_for_peers(2, 5)
            sent_at[0] = time.monotonic()
            # 2x real time: 8 s of sim in 4 s; kill the logger 3 s in, while sending
            th = threading.Thread(target=send_session, args=(msgs[1:], ("127.0.0.1",
                                                                         relay.port)),
                                  kwargs=dict(realtime_factor=2.0, sock=sock, stop=stop,
                                              on_sent=lambda i, w: on_sent(i + 1, w)))
            th.start()
            time.sleep(3.0)
            logger.send_signal(signal.SIGKILL)
            t_kill = time.monotonic()
            logger.wait()
            stop.set()
            th.join(timeout=10)
        finally:
            stop.set()
            sock.close()
    assert logger.proc.returncode == -signal.SIGKILL

    # the killed file has no footer/summary but its chunks read sequentially
    with open(out, "rb") as f:
        partial = []
        with pytest.raises((McapError, struct.error)):  # ends inside a record / no footer
            for _s, _c, m in NonSeekingReader(f).iter_messages(log_time_order=False):
                partial.append(m)
    assert partial

    rep = recover(out)
    assert not rep.complete and rep.output == str(default_output(out))
    summary, recs = mavlink_records(default_output(out))
    assert summary is not None and summary.chunk_indexes and summary.statistics
    sent_before = [i for i, m in enumerate(msgs) if 0 < sent_at[i] <= t_kill - MAX_LOSS_S]
    assert len(sent_before) > 1000  # the test exercised a real amount of traffic
    # file order is arrival order: the recovered messages are the first k sent, intact
    k = len(recs)
    assert [(t, seq) for t, _lt, seq in recs] == [(m.topic, m.data[4]) for m in msgs[:k]]
    assert k >= len(sent_before), (f"lost messages sent more than {MAX_LOSS_S} s "
                                   f"before the kill: recovered {k}, needed "
                                   f"{len(sent_before)}")
    # and their log times are the sim times they were sent with
    for (topic, log_time, _), m in zip(recs, msgs, strict=False):
        if topic == "/mavlink/250/191/ATTITUDE":
            assert log_time == m.time_field_ns


@pytest.fixture
def complete_file(tmp_path):
    """A finished log of a 2 s session with small chunks, written in process."""
    out = tmp_path / "full.mcap"
    msgs = synthetic_session(duration_s=2.0)
    logger = McapLogger(LoggerSettings(out=out, chunk_size=8192))
    for i, m in enumerate(msgs):
        logger.add_datagram(m.data, 1_700_000_000_000_000_000 + i)
    logger.close()
    return out, len(msgs)


def test_recover_complete_file_is_lossless(complete_file, tmp_path):
    src, n = complete_file
    rep = recover(src, tmp_path / "copy.mcap")
    assert rep.complete and rep.stop_reason == "footer" and rep.bad_chunks == 0
    _, before = mavlink_records(src)
    _, after = mavlink_records(tmp_path / "copy.mcap")
    assert after == before and len(after) == n


def test_truncation_anywhere_recovers_a_prefix_or_says_why(complete_file, tmp_path):
    src, n = complete_file
    data = src.read_bytes()
    _, full = mavlink_records(src)
    cuts = sorted({0, 3, 8, 20, 60, *range(100, len(data), max(len(data) // 37, 1)),
                   len(data) - 1})
    recovered_some = 0
    for cut in cuts:
        bad = tmp_path / f"cut{cut}.mcap"
        bad.write_bytes(data[:cut])
        try:
            rep = recover(bad, tmp_path / f"cut{cut}.out.mcap")
        except RecoveryError as exc:
            assert str(bad) in str(exc)  # names the file
            continue
        recovered_some += 1
        _, recs = mavlink_records(rep.output)
        assert recs == full[:len(recs)]
        assert rep.messages >= len(recs)
    assert recovered_some > len(cuts) // 2


def test_corrupt_chunk_is_skipped_and_the_rest_kept(complete_file, tmp_path):
    src, n = complete_file
    data = bytearray(src.read_bytes())
    with open(src, "rb") as f:
        summary = make_reader(f).get_summary()
    ci = summary.chunk_indexes[len(summary.chunk_indexes) // 2]
    mid = ci.chunk_start_offset + ci.chunk_length - 20  # inside its compressed records
    data[mid:mid + 8] = b"\xde\xad\xbe\xef" * 2
    bad = tmp_path / "corrupt.mcap"
    bad.write_bytes(bytes(data))
    rep = recover(bad, tmp_path / "fixed.mcap")
    assert rep.bad_chunks == 1
    _, recs = mavlink_records(tmp_path / "fixed.mcap")
    assert 0 < len(recs) < n


@pytest.mark.parametrize("content,needle", [
    (b"", "empty"),
    (b"hello, this is not an mcap file at all", "not an MCAP file"),
    (b"\x89MCAP0\r\n", "no readable"),
    (b"\x89MCAP0\r\n" + bytes(range(256)) * 4, "no readable"),
    (b"\x89MC", "shorter than the MCAP magic"),
])
def test_garbage_gives_a_clear_error(tmp_path, content, needle):
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(content)
    with pytest.raises(RecoveryError, match=needle):
        recover(bad)
    assert not default_output(bad).exists()
    assert not list(tmp_path.glob("*.partial"))


@pytest.mark.slow
def test_cli_recover_errors_without_traceback(tmp_path, complete_file):
    bad = tmp_path / "garbage.mcap"
    bad.write_bytes(b"\x00" * 1000)
    proc = subprocess.run([sys.executable, "-m", "gcs_tools.cli", "recover", str(bad)],
                          capture_output=True, text=True, timeout=30)
    assert proc.returncode == 2
    assert "error:" in proc.stderr and str(bad) in proc.stderr
    assert "Traceback" not in proc.stderr
    proc = subprocess.run([sys.executable, "-m", "gcs_tools.cli", "recover",
                           str(tmp_path / "missing.mcap")],
                          capture_output=True, text=True, timeout=30)
    assert proc.returncode == 2 and "no such file" in proc.stderr
    src, _ = complete_file
    out = tmp_path / "o.mcap"
    proc = subprocess.run([sys.executable, "-m", "gcs_tools.cli", "recover", str(src),
                           "--out", str(out)], capture_output=True, text=True, timeout=30)
    assert proc.returncode == 0 and "recovered" in proc.stderr and out.exists()
    proc = subprocess.run([sys.executable, "-m", "gcs_tools.cli", "recover", str(src),
                           "--out", str(out)], capture_output=True, text=True, timeout=30)
    assert proc.returncode == 2 and "exists" in proc.stderr


def test_recover_never_overwrites_its_input(complete_file):
    src, _ = complete_file
    with pytest.raises(RecoveryError, match="overwrite the input"):
        recover(src, src, overwrite=True)
