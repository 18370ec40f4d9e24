"""Throughput, loss and crash-loss window of ``auv-gcs log`` over loopback UDP.

A sender (this process) blasts a synthetic sim/autopilot session
(:func:`tests/mcap_doubles.py: synthetic_session`, one message per datagram) at a fixed
rate to a logger subprocess, then stops the logger with SIGINT (or SIGKILL and ``recover``)
and counts what the file holds. By default the sender sends straight to the logger's socket
(``auv-gcs log --bind-port``: same receive path, no relay hop); ``--relay`` runs a relay
subprocess like the sim's port in between (three busy processes: on a 2-CPU machine the
relay competes with the logger).

Examples::

    python benchmarks/bench_logger.py --micro              # per-message costs, in process
    python benchmarks/bench_logger.py --rate 20000 --seconds 10
    python benchmarks/bench_logger.py --rate 20000 --seconds 10 --relay
    python benchmarks/bench_logger.py --rate 20000 --seconds 6 --kill   # SIGKILL + recover
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import socket
import sys
import tempfile
import time
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from mcap.reader import make_reader  # noqa: E402
from mcap_doubles import SentMessage, send_session, synthetic_session  # noqa: E402
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from gcs_tools.mavjson.codec import FrameDecoder  # noqa: E402
from gcs_tools.mcaplog.logger import LoggerSettings, McapLogger  # noqa: E402
from gcs_tools.mcaplog.recover import recover  # noqa: E402
from gcs_tools.processes import Child, free_udp_port, module_cmd, start  # noqa: E402

warnings.simplefilter("ignore")  # pymavlink's deprecation chatter


def session_of(n_messages: int) -> list[SentMessage]:
    """At least ``n_messages`` of realistic traffic (~1,100 messages per sim second)."""
    per_sim_s = len(synthetic_session(1.0, mission=False))
    return synthetic_session(n_messages / per_sim_s + 1.0)[:n_messages]


def micro(n: int) -> None:
    msgs = [m.data for m in session_of(n)]
    n = len(msgs)
    parser = mavlink2.MAVLink(None)
    parser.robust_parsing = True
    t0 = time.perf_counter()
    for data in msgs:
        for m in parser.parse_buffer(data):
            d = m.to_dict()
            json.dumps(d).encode()
    t_pym = (time.perf_counter() - t0) / n * 1e6
    dec = FrameDecoder()
    t0 = time.perf_counter()
    for data in msgs:
        dec.decode(data)
    t_dec = (time.perf_counter() - t0) / n * 1e6
    t0 = time.perf_counter()
    for data in msgs:
        for f in dec.decode(data):
            f.codec.json_bytes(f.values)
    t_json = (time.perf_counter() - t0) / n * 1e6
    with tempfile.TemporaryDirectory() as tmp:
        logger = McapLogger(LoggerSettings(out=Path(tmp) / "m.mcap"))
        wall = time.time_ns()
        t0 = time.perf_counter()
        for data in msgs:
            logger.add_datagram(data, wall)
        logger.flush()
        t_log = (time.perf_counter() - t0) / n * 1e6
        stats = logger.close()
    print(f"messages: {n} (synthetic session, realistic mix)")
    print(f"pymavlink parse_buffer + to_dict + json.dumps : {t_pym:6.2f} us/msg")
    print(f"FrameDecoder.decode (framing, CRC, unpack)     : {t_dec:6.2f} us/msg")
    print(f"  + MessageCodec.json_bytes                    : {t_json:6.2f} us/msg")
    print(f"McapLogger.add_datagram (all of it, zstd MCAP) : {t_log:6.2f} us/msg "
          f"-> {1e6 / t_log:,.0f} msg/s on one core; {stats.derived} Foxglove msgs, "
          f"{stats.bytes_written / n:.1f} B/msg on disk")


def count_mavlink(path: Path) -> list[tuple[str, int]]:
    """(topic, MAVLink seq) of every /mavlink/ message of a finished file, in file order."""
    out = []
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        if summary is None or not summary.chunk_indexes:
            raise SystemExit(f"{path}: no summary or chunk index")
        for _schema, channel, message in reader.iter_messages(log_time_order=False):
            if channel.topic.startswith("/mavlink/"):
                out.append((channel.topic, message.sequence))
    return out


def run(args) -> int:
    n_total = int(args.rate * args.seconds)
    print(f"encoding {n_total} messages ...", flush=True)
    msgs = session_of(n_total)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "bench.mcap"
        relay: Child | None = None
        log_args = ["log", "--out", str(out), "--quiet"]
        if args.relay:
            relay_port = free_udp_port()
            relay = start("relay", [sys.executable, str(ROOT / "tests" / "mcap_doubles.py"),
                                    "relay", "--port", str(relay_port)],
                          Path(tmp) / "relay.log")
            log_args += ["--udp", f"127.0.0.1:{relay_port}"]
            target = ("127.0.0.1", relay_port)
        else:
            port = free_udp_port()
            log_args += ["--bind-port", str(port), "--udp", f"127.0.0.1:{free_udp_port()}"]
            target = ("127.0.0.1", port)
        # cwd: the logger imports this tree's packages, as this script does
        logger = start("logger", module_cmd("gcs_tools.cli", *log_args),
                       Path(tmp) / "logger.log", cwd=ROOT)
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.bind(("127.0.0.1", 0))
        sock.setblocking(False)
        sent_at: list[float] = [0.0] * len(msgs)
        try:
            time.sleep(1.5)  # logger start-up (imports) and, with a relay, its first heartbeat
            if args.relay:
                sock.sendto(msgs[0].data, target)  # join the relay (one extra heartbeat)
                time.sleep(0.2)

            def on_sent(i, wall):
                sent_at[i] = wall

            wall = send_session(msgs, target, rate_msgs_s=args.rate, sock=sock,
                                on_sent=on_sent if args.kill else None)
            if args.kill:
                t_kill = time.monotonic()
                logger.proc.send_signal(signal.SIGKILL)
            else:
                time.sleep(1.0)  # let the logger drain its socket buffer
                logger.proc.send_signal(signal.SIGINT)
            # wait4, not Child.stop: its resource usage is the logger's CPU time
            _pid, status, usage = os.wait4(logger.proc.pid, 0)
            logger.proc.returncode = os.waitstatus_to_exitcode(status)
        finally:
            sock.close()
            for child in (logger, relay):
                if child is not None:
                    child.stop()
        err = logger.output()
        sent = len(msgs) + (1 if args.relay else 0)
        cpu = usage.ru_utime + usage.ru_stime
        print(f"sent     : {sent} messages in {wall:.2f} s = {sent / wall:,.0f} msg/s "
              f"({'via relay' if args.relay else 'straight to the logger socket'})")
        if args.kill:
            rec = Path(tmp) / "rec.mcap"
            report = recover(out, rec)
            logged = count_mavlink(rec)
            expected = [(m.topic, i) for i, m in enumerate(msgs)]
            # the file order is the arrival order: the recovered messages are a prefix
            k = len(logged)
            prefix_ok = [t for t, _ in logged] == [t for t, _ in expected[:k]]
            window = t_kill - sent_at[k] if k < len(msgs) else 0.0
            print(f"SIGKILL at the end of sending; recover: {report.messages} messages "
                  f"({report.stop_reason})")
            print(f"recovered: {k} of {len(msgs)} MAVLink messages; lost {len(msgs) - k}; "
                  f"recovered = prefix of sent: {prefix_ok}")
            print(f"loss window: the oldest lost message was sent {window:.3f} s before "
                  f"SIGKILL")
        else:
            logged = count_mavlink(out)
            lost = sent - len(logged)
            print(f"logged   : {len(logged)} MAVLink messages, lost {lost} "
                  f"({100 * lost / sent:.3f} %)")
            print(f"logger   : {cpu:.2f} s CPU for {len(logged)} messages = "
                  f"{cpu / max(len(logged), 1) * 1e6:.1f} us/msg; "
                  f"{out.stat().st_size / 2**20:.1f} MiB file")
            print("logger says: " + (err.strip().splitlines() or ["?"])[-1])
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rate", type=float, default=20000, help="messages/s sent (default 20000)")
    ap.add_argument("--seconds", type=float, default=10.0, help="sending time (default 10)")
    ap.add_argument("--relay", action="store_true", help="send through a relay subprocess")
    ap.add_argument("--kill", action="store_true",
                    help="SIGKILL the logger at the end of sending, then recover")
    ap.add_argument("--micro", action="store_true", help="in-process per-message costs")
    ap.add_argument("--n", type=int, default=100_000, help="messages for --micro")
    args = ap.parse_args(argv)
    if args.micro:
        micro(args.n)
        return 0
    return run(args)


if __name__ == "__main__":
    sys.exit(main())

