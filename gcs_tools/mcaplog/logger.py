"""MAVLink datagrams -> a crash-safe MCAP file, and the UDP loop of ``auv-gcs log``.

:class:`McapLogger` is the socket-free core: feed it datagrams with their receive wall time.
:func:`run_logger` joins the network (a heartbeat to the sim's port every second from an
ephemeral loopback port, through :class:`autopilot.link.udp.MavUdp`), feeds the logger,
flushes and prints status until its duration ends or ``stop`` is set.

Crash safety: chunks are bounded (``chunk_size``) and every ``flush_interval_s`` of wall time
the chunk in progress is closed, written with its message indexes and the file object is
flushed to the OS (``fsync`` optional), so a SIGKILL loses at most that interval plus what
was still in the socket buffer. A killed file lacks the summary and footer; ``auv-gcs
recover`` rewrites it. A clean finish (duration, SIGINT, SIGTERM) writes summary, chunk
indexes, statistics and footer.
"""

from __future__ import annotations

import json
import math
import os
import sys
import threading
import time
from dataclasses import asdict, dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import IO

from mcap.writer import CompressionType, Writer
from pymavlink.dialects.v20 import common as mavlink2

from autopilot.link import ids
from autopilot.link.udp import MavUdp
from gcs_tools.foxglove.derived import DeriverSettings, FoxgloveDeriver, load_schema
from gcs_tools.mavjson.codec import FrameDecoder, MessageCodec, UnknownCodec
from gcs_tools.mavjson.schema import dialect_name
from gcs_tools.mcaplog.clock import SimClock

COMPRESSIONS = ("zstd", "lz4", "none")
PROFILE = ""  # no MCAP profile: JSON messages with jsonschema schemas
MAVLINK_TOPIC = "/mavlink/{sysid}/{compid}/{name}"
DRAIN_LIMIT_S = 0.5
"""On stop, datagrams already queued are still logged, for at most this long."""
METADATA_NAME = "auv-gcs.log"
STATS_METADATA_NAME = "auv-gcs.log.stats"
TIME_RULE = ("log_time: sim time in ns, the running maximum of time_boot_ms/time_usec of "
             "messages from the clock sources; messages without a time field or from "
             "other sources get the latest sim time seen. publish_time: receive wall time "
             "in ns since the Unix epoch.")


@dataclass(frozen=True)
class LoggerSettings:
    """Settings of one ``auv-gcs log`` run.

    Attributes
    ----------
    out : Path
        MCAP file to write.
    remote : (str, int)
        The sim's (relay's) loopback endpoint, joined with a heartbeat every
        ``heartbeat_interval_s``.
    bind_port : int
        Local loopback port to receive on; 0 = ephemeral (normal). A fixed port lets a sender
        bypass the relay (benchmarks); the code path is the same.
    duration_s : float or None
        Stop after this much wall time; None = until stopped.
    chunk_size : int
        Close a chunk when it holds this many bytes (uncompressed).
    flush_interval_s : float
        Close the chunk and flush the file at least this often (wall time).
    compression : str
        Chunk compression: ``"zstd"``, ``"lz4"`` or ``"none"``.
    fsync : bool
        Also ``os.fsync`` at every flush (survives power loss, not only a killed process).
    overwrite : bool
        Replace an existing ``out``.
    foxglove : bool
        Also write the Foxglove channels (:mod:`gcs_tools.foxglove.derived`).
    clock_sources : tuple of (int, int)
        Sources whose time fields are sim time (see :mod:`gcs_tools.mcaplog`).
    heartbeat_interval_s, status_interval_s : float
        Join heartbeat period; status line period (0 = no status line).
    sysid, compid : int
        The logger's own MAVLink ids (GCS system 255, MAV_COMP_ID_LOG); its heartbeat is
        MAV_TYPE_LOG / MAV_AUTOPILOT_INVALID.
    signing_key : bytes or None
        MAVLink 2 signing key: the join heartbeat is signed with it (a signed vehicle drops
        and reports unsigned ones). What is received is recorded whether signed or not
        and not verified (the file shows the unsigned traffic a signed vehicle ignored;
        the decoder skips signatures).
    """

    out: Path
    remote: tuple[str, int] = (ids.LOOPBACK, ids.DEFAULT_PORT)
    bind_port: int = 0
    duration_s: float | None = None
    chunk_size: int = 1 << 20
    flush_interval_s: float = 0.5
    compression: str = "zstd"
    fsync: bool = False
    overwrite: bool = False
    foxglove: bool = True
    clock_sources: tuple[tuple[int, int], ...] = (
        (ids.SIM_SYSID, ids.SIM_COMPID), (ids.VEHICLE_SYSID, ids.VEHICLE_COMPID))
    heartbeat_interval_s: float = 1.0
    status_interval_s: float = 1.0
    sysid: int = ids.GCS_SYSID
    compid: int = ids.LOGGER_COMPID
    deriver: DeriverSettings = field(default_factory=DeriverSettings)
    signing_key: bytes | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "out", Path(self.out))
        if self.compression not in COMPRESSIONS:
            raise ValueError(f"compression: expected one of {list(COMPRESSIONS)}, "
                             f"got {self.compression!r}")
        if self.duration_s is not None and not (math.isfinite(self.duration_s)
                                                and self.duration_s > 0):
            raise ValueError(f"duration_s: expected a finite value > 0, got {self.duration_s!r}")
        if not (isinstance(self.chunk_size, int) and self.chunk_size >= 1024):
            raise ValueError(f"chunk_size: expected an integer >= 1024 bytes, "
                             f"got {self.chunk_size!r}")
        for name in ("flush_interval_s", "heartbeat_interval_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name}: expected a finite value > 0, got {value!r}")
        if not (math.isfinite(self.status_interval_s) and self.status_interval_s >= 0):
            raise ValueError(f"status_interval_s: expected a finite value >= 0, "
                             f"got {self.status_interval_s!r}")
        if not 0 <= self.bind_port < 65536:
            raise ValueError(f"bind_port: expected 0..65535, got {self.bind_port!r}")


@dataclass(frozen=True)
class LogStats:
    """Counters of a logging run (a snapshot).

    ``messages`` are MAVLink messages written, ``derived`` Foxglove messages written,
    ``bad_frames`` frames dropped by the length/CRC checks, ``seq_gaps`` messages missing
    according to the per-source MAVLink sequence numbers (lost before reaching the logger;
    a repeated number counts as none, for senders that never advance it; a lower bound when
    256 or more in a row are lost; several links sharing one sysid/compid inflate it),
    ``clock_regressions`` trusted times that went backwards (sim restart).
    """

    path: str
    datagrams: int
    messages: int
    derived: int
    bad_frames: int
    seq_gaps: int
    channels: int
    chunks_flushed: int
    clock_regressions: int
    sim_time_ns: int
    bytes_written: int


def compression_type(name: str) -> CompressionType:
    """mcap's CompressionType for ``"zstd"``, ``"lz4"`` or ``"none"``."""
    return {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
            "none": CompressionType.NONE}[name]


def channel_traits(sysid: int, compid: int, codec: MessageCodec | UnknownCodec,
                   clock: SimClock, deriver: FoxgloveDeriver | None
                   ) -> tuple[str, str, bool, bool]:
    """(topic, JSON schema text, advances the sim clock, feeds the deriver) of the
    channel of ``codec``'s messages from ``(sysid, compid)``; shared by the logger and
    ``auv-gcs live`` so both serve the same channels."""
    return (MAVLINK_TOPIC.format(sysid=sysid, compid=compid, name=codec.name),
            json.dumps(codec.schema(), separators=(",", ":")),
            clock.trusts(sysid, compid) and codec.time_index is not None,
            deriver is not None and deriver.wants(sysid, compid, codec.name))


class McapLogger:
    """Writes MAVLink datagrams to an MCAP file.

    Parameters
    ----------
    settings : LoggerSettings
        Where and how to write (``out``, ``chunk_size``, ``compression``, ``fsync``,
        ``foxglove``, ``clock_sources``).
    dialect : module
        pymavlink dialect used to decode (default ``common``).

    Raises
    ------
    FileExistsError
        If ``settings.out`` exists and ``settings.overwrite`` is False.
    """

    def __init__(self, settings: LoggerSettings, dialect=mavlink2) -> None:
        self.settings = settings
        self.dialect = dialect
        mode = "wb" if settings.overwrite else "xb"
        try:
            self._file: IO[bytes] = open(settings.out, mode)
        except FileExistsError:
            raise FileExistsError(f"{settings.out}: exists (use --force to overwrite)") \
                from None
        self._writer = Writer(self._file, chunk_size=settings.chunk_size,
                              compression=compression_type(settings.compression))
        self._writer.start(profile=PROFILE, library="auv-gcs log (mcap-python)")
        self._writer.add_metadata(METADATA_NAME, {
            "tool": "auv-gcs log",
            "started_utc": datetime.now(UTC).isoformat(timespec="seconds"),
            "remote": f"{settings.remote[0]}:{settings.remote[1]}",
            "dialect": dialect_name(dialect),
            "clock_sources": json.dumps([list(s) for s in settings.clock_sources]),
            "time_rule": TIME_RULE,
            "frames": "world (ENU, z up) -> ned (MAVLink local NED) -> base_link (FRD)",
        })
        self._file.flush()
        self._decoder = FrameDecoder(dialect)
        self.clock = SimClock(settings.clock_sources)
        self._deriver = FoxgloveDeriver(settings.deriver) if settings.foxglove else None
        # (sysid, compid, msgid) -> (channel id, advances clock, feeds the deriver)
        self._mav_channels: dict[tuple[int, int, int], tuple[int, bool, bool]] = {}
        self._fox_channels: dict[str, int] = {}
        self._schemas: dict[str, int] = {}
        self._last_seq: dict[tuple[int, int], int] = {}
        self.datagrams = 0
        self.messages = 0
        self.derived = 0
        self.seq_gaps = 0
        self.chunks_flushed = 0
        self._final: LogStats | None = None

    # channels --------------------------------------------------------------------------
    def _schema_id(self, name: str, data: bytes) -> int:
        sid = self._schemas.get(name)
        if sid is None:
            sid = self._writer.register_schema(name, "jsonschema", data)
            self._schemas[name] = sid
        return sid

    def _mavlink_channel(self, sysid: int, compid: int,
                         codec: MessageCodec | UnknownCodec) -> tuple[int, bool, bool]:
        topic, schema, advances, derive = channel_traits(sysid, compid, codec, self.clock,
                                                         self._deriver)
        sid = self._schema_id(codec.schema_name, schema.encode())
        cid = self._writer.register_channel(topic, "json", sid, {
            "sysid": str(sysid), "compid": str(compid), "msgid": str(codec.msgid),
            "msgname": codec.name, "dialect": dialect_name(self.dialect)})
        entry = (cid, advances, derive)
        self._mav_channels[(sysid, compid, codec.msgid)] = entry
        return entry

    def _foxglove_channel(self, topic: str, schema: str) -> int:
        cid = self._fox_channels.get(topic)
        if cid is None:
            sid = self._schema_id(schema, load_schema(schema))
            cid = self._writer.register_channel(topic, "json", sid, {"source": "derived"})
            self._fox_channels[topic] = cid
        return cid

    @property
    def channels(self) -> int:
        return len(self._mav_channels) + len(self._fox_channels)

    # hot path --------------------------------------------------------------------------
    def add_datagram(self, data: bytes, wall_ns: int) -> int:
        """Decode and write every MAVLink frame of one datagram; return how many.

        Parameters
        ----------
        data : bytes
            The datagram as received.
        wall_ns : int
            Receive wall time, ns since the Unix epoch (written as ``publish_time``).
        """
        self.datagrams += 1
        frames = self._decoder.decode(data)
        add = self._writer.add_message
        clock = self.clock
        for sysid, compid, seq, codec, values in frames:
            entry = self._mav_channels.get((sysid, compid, codec.msgid))
            if entry is None:
                entry = self._mavlink_channel(sysid, compid, codec)
            cid, advances, derive = entry
            now = (clock.observe(values[codec.time_index] * codec.time_scale_ns) if advances
                   else clock.now_ns)
            add(cid, now, codec.json_bytes(values), wall_ns, seq)
            last = self._last_seq.get((sysid, compid))
            if last is not None and seq != last:  # equal: a sender that never advances seq
                self.seq_gaps += (seq - last - 1) & 0xFF
            self._last_seq[(sysid, compid)] = seq
            if derive:
                for topic, schema, payload in self._deriver.feed(
                        sysid, compid, codec.name, codec.as_dict(values), now):
                    add(self._foxglove_channel(topic, schema), now, payload, wall_ns, 0)
                    self.derived += 1
        self.messages += len(frames)
        return len(frames)

    # flushing and finishing ------------------------------------------------------------
    def flush(self) -> None:
        """Close the chunk in progress, write it and its indexes, flush to the OS."""
        self._writer.flush()
        self.chunks_flushed += 1
        if self.settings.fsync:
            os.fsync(self._file.fileno())

    def stats(self) -> LogStats:
        """A snapshot of the counters (the final ones once closed)."""
        if self._final is not None:
            return self._final
        return LogStats(
            path=str(self.settings.out), datagrams=self.datagrams, messages=self.messages,
            derived=self.derived, bad_frames=self._decoder.bad_frames, seq_gaps=self.seq_gaps,
            channels=self.channels, chunks_flushed=self.chunks_flushed,
            clock_regressions=self.clock.regressions, sim_time_ns=self.clock.now_ns,
            bytes_written=self._file.tell())

    def close(self) -> LogStats:
        """Write pending Foxglove messages, the stats metadata, summary and footer; close.

        Returns the final counters (``bytes_written`` is then the file size).
        """
        if self._final is not None:
            return self._final
        try:
            if self._deriver is not None:
                now = self.clock.now_ns
                for topic, schema, payload in self._deriver.finish(now):
                    self._writer.add_message(self._foxglove_channel(topic, schema), now,
                                             payload, time.time_ns(), 0)
                    self.derived += 1
            self._writer.flush()
            self._writer.add_metadata(STATS_METADATA_NAME,
                                      {k: str(v) for k, v in asdict(self.stats()).items()})
            self._writer.finish()
            self._file.flush()
            if self.settings.fsync:
                os.fsync(self._file.fileno())
            stats = self.stats()
        finally:
            self._file.close()
        self._final = LogStats(**{**asdict(stats),
                                  "bytes_written": self.settings.out.stat().st_size})
        return self._final

    def __enter__(self) -> McapLogger:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def join_heartbeat(udp: MavUdp) -> None:
    """The join heartbeat. MAV_TYPE_LOG, not MAV_TYPE_GCS: the logger must not keep a
    vehicle's GCS-loss failsafe from firing (the autopilot counts GCS-type heartbeats)."""
    udp.send(udp.mav.heartbeat_encode(mavlink2.MAV_TYPE_LOG, mavlink2.MAV_AUTOPILOT_INVALID,
                                      0, 0, mavlink2.MAV_STATE_ACTIVE))


class StatusPrinter:
    """One status line per call on ``stream`` (``\\r``-overwritten on a terminal)."""

    def __init__(self, stream=None) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self._last: tuple[float, int, int] = (time.monotonic(), 0, 0)  # wall, msgs, sim ns
        self._width = 0

    def line(self, stats: LogStats, wall: float) -> str:
        rate, factor = 0.0, 0.0
        if wall > self._last[0]:
            dt = wall - self._last[0]
            rate = (stats.messages - self._last[1]) / dt
            factor = (stats.sim_time_ns - self._last[2]) / 1e9 / dt
        self._last = (wall, stats.messages, stats.sim_time_ns)
        text = (f"log {stats.path}: {stats.messages} msgs, {rate:.0f} msg/s, "
                f"{stats.channels} channels, {stats.bytes_written / 2**20:.1f} MiB, "
                f"sim {stats.sim_time_ns / 1e9:.2f} s ({factor:.1f}x), "
                f"seq gaps {stats.seq_gaps}, bad {stats.bad_frames}")
        if stats.clock_regressions:
            text += f", clock regressions {stats.clock_regressions}"
        return text

    def show(self, stats: LogStats, wall: float) -> None:
        text = self.line(stats, wall)
        if self.tty:
            self.stream.write("\r" + text.ljust(self._width))
            self._width = len(text)
        else:
            self.stream.write(text + "\n")
        self.stream.flush()

    def end(self) -> None:
        if self.tty and self._width:
            self.stream.write("\n")
            self.stream.flush()


def run_logger(settings: LoggerSettings, stop: threading.Event | None = None,
               status_stream=None) -> LogStats:
    """Record the network into ``settings.out`` until ``duration_s`` or ``stop``.

    Parameters
    ----------
    settings : LoggerSettings
    stop : threading.Event, optional
        Set it (e.g. from a signal handler) to finish the file and return.
    status_stream : file, optional
        Where status lines go (default stderr); ``settings.status_interval_s == 0``
        disables them.

    Returns
    -------
    LogStats
        Counters at the end (the file is finished: summary, indexes, footer).
    """
    stop = stop if stop is not None else threading.Event()
    printer = StatusPrinter(status_stream) if settings.status_interval_s > 0 else None
    with MavUdp(settings.remote, settings.sysid, settings.compid, bind_port=settings.bind_port,
                key=settings.signing_key, verify=False) as udp, McapLogger(settings) as logger:
        start = time.monotonic()
        deadline = start + settings.duration_s if settings.duration_s else math.inf
        next_hb = start
        next_flush = start + settings.flush_interval_s
        next_status = start + settings.status_interval_s if printer else math.inf
        add = logger.add_datagram
        wall_ns = time.time_ns
        monotonic = time.monotonic
        while not stop.is_set():
            now = monotonic()
            if now >= deadline:
                break
            if now >= next_hb:
                join_heartbeat(udp)
                next_hb = now + settings.heartbeat_interval_s
            if now >= next_flush:
                logger.flush()
                next_flush = now + settings.flush_interval_s
            if now >= next_status:
                printer.show(logger.stats(), now)
                next_status = now + settings.status_interval_s
            due = min(deadline, next_hb, next_flush, next_status)
            k = 0
            for data in udp.datagrams(timeout=max(min(due - now, 0.05), 0.001)):
                add(data, wall_ns())
                k += 1
                if not k & 63 and monotonic() >= due:
                    break
        # what already waits in the socket buffer belongs to the run: drain it (bounded)
        drain_end = monotonic() + DRAIN_LIMIT_S
        for k, data in enumerate(udp.datagrams(timeout=0.0), 1):
            add(data, wall_ns())
            if not k & 63 and monotonic() >= drain_end:
                break
        stats = logger.close()
    if printer is not None:
        printer.show(stats, time.monotonic())
        printer.end()
    return stats
