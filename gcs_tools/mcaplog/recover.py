"""Salvage a truncated or damaged MCAP file into a proper one (``auv-gcs recover``).

A logger killed with SIGKILL leaves a file without summary and footer, possibly ending
inside a record. :func:`recover` reads it front to back, record by record, keeps the schemas,
channels, messages (from every chunk whose data is intact), metadata and attachments, and
writes them, in file order, to a new file with summary, chunk and message indexes. It stops
at the first record that cannot be read (the truncation point) and skips chunks whose
contents fail their CRC or decompression. The input is never modified.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from mcap.records import (
    Attachment,
    Channel,
    Chunk,
    DataEnd,
    Footer,
    Header,
    Message,
    Metadata,
    Schema,
)
from mcap.stream_reader import MAGIC_SIZE, StreamReader, breakup_chunk
from mcap.writer import Writer

from gcs_tools.mcaplog.logger import COMPRESSIONS, compression_type

MCAP_MAGIC = b"\x89MCAP0\r\n"


class RecoveryError(Exception):
    """Nothing could be recovered, or the input/output paths are unusable (names the file)."""


@dataclass(frozen=True)
class RecoveryReport:
    """What :func:`recover` found and wrote.

    Attributes
    ----------
    source, output : str
        Input and output paths.
    complete : bool
        The input had its footer (it was not truncated).
    messages, channels, schemas, chunks, metadata, attachments : int
        Records written to the output (chunks: intact chunks read from the input).
    bad_chunks : int
        Chunks skipped because their data failed CRC or decompression.
    orphan_messages : int
        Messages skipped because their channel record was lost.
    readable_bytes, size_bytes : int
        Bytes of the input read before the stop point, and its size.
    stop_reason : str
        Why reading stopped (``"footer"`` for a complete file).
    start_time_ns, end_time_ns : int
        Log time range of the recovered messages (0, 0 if none).
    """

    source: str
    output: str
    complete: bool
    messages: int
    channels: int
    schemas: int
    chunks: int
    metadata: int
    attachments: int
    bad_chunks: int
    orphan_messages: int
    readable_bytes: int
    size_bytes: int
    stop_reason: str
    start_time_ns: int
    end_time_ns: int


def default_output(src: Path) -> Path:
    """``run.mcap`` -> ``run.recovered.mcap``."""
    return src.with_name(src.stem + ".recovered" + (src.suffix or ".mcap"))


class _Copier:
    """Re-registers schemas/channels under new ids and copies messages to a Writer."""

    def __init__(self, writer: Writer) -> None:
        self.writer = writer
        self.schema_ids: dict[int, int] = {}
        self.channel_ids: dict[int, int] = {}
        self.messages = self.orphans = self.metadata = self.attachments = 0
        self.start_ns: int | None = None
        self.end_ns = 0

    def record(self, rec) -> None:
        if isinstance(rec, Schema):
            if rec.id not in self.schema_ids:
                self.schema_ids[rec.id] = self.writer.register_schema(rec.name, rec.encoding,
                                                                      rec.data)
        elif isinstance(rec, Channel):
            if rec.id not in self.channel_ids:
                sid = self.schema_ids.get(rec.schema_id, 0) if rec.schema_id else 0
                self.channel_ids[rec.id] = self.writer.register_channel(
                    rec.topic, rec.message_encoding, sid, dict(rec.metadata))
        elif isinstance(rec, Message):
            cid = self.channel_ids.get(rec.channel_id)
            if cid is None:
                self.orphans += 1
                return
            self.writer.add_message(cid, rec.log_time, rec.data, rec.publish_time,
                                    rec.sequence)
            self.messages += 1
            self.start_ns = rec.log_time if self.start_ns is None else min(self.start_ns,
                                                                           rec.log_time)
            self.end_ns = max(self.end_ns, rec.log_time)
        elif isinstance(rec, Metadata):
            self.writer.add_metadata(rec.name, dict(rec.metadata))
            self.metadata += 1
        elif isinstance(rec, Attachment):
            self.writer.add_attachment(rec.create_time, rec.log_time, rec.name,
                                       rec.media_type, rec.data)
            self.attachments += 1


def _check_input(src: Path) -> int:
    if not src.exists():
        raise RecoveryError(f"{src}: no such file")
    if not src.is_file():
        raise RecoveryError(f"{src}: not a regular file")
    size = src.stat().st_size
    if size == 0:
        raise RecoveryError(f"{src}: empty file (the logger wrote nothing)")
    with open(src, "rb") as f:
        magic = f.read(MAGIC_SIZE)
    if magic != MCAP_MAGIC[:len(magic)] or len(magic) < MAGIC_SIZE:
        if magic == MCAP_MAGIC[:len(magic)]:
            raise RecoveryError(f"{src}: only {size} bytes, shorter than the MCAP magic")
        raise RecoveryError(f"{src}: not an MCAP file (it does not start with the MCAP magic "
                            f"bytes; starts with {magic[:8]!r})")
    return size


def recover(src: Path | str, dst: Path | str | None = None, compression: str = "zstd",
            overwrite: bool = False) -> RecoveryReport:
    """Rewrite what is readable in ``src`` as a complete MCAP file ``dst``.

    Parameters
    ----------
    src : path
        The (possibly truncated) MCAP file.
    dst : path, optional
        Output file (default :func:`default_output`). Written to ``dst.partial`` first and
        renamed when complete.
    compression : str
        Chunk compression of the output: ``"zstd"``, ``"lz4"`` or ``"none"``.
    overwrite : bool
        Replace an existing ``dst``.

    Returns
    -------
    RecoveryReport

    Raises
    ------
    RecoveryError
        If ``src`` is missing, empty, not MCAP, holds no readable message, or ``dst`` is
        ``src`` or exists (without ``overwrite``).
    """
    src = Path(src)
    dst = Path(dst) if dst is not None else default_output(src)
    if compression not in COMPRESSIONS:
        raise RecoveryError(f"compression: expected one of {list(COMPRESSIONS)}, "
                            f"got {compression!r}")
    size = _check_input(src)
    if dst.exists() and dst.resolve() == src.resolve():
        raise RecoveryError(f"{dst}: output would overwrite the input")
    if dst.exists() and not overwrite:
        raise RecoveryError(f"{dst}: exists (use --force to overwrite)")
    partial = dst.with_name(dst.name + ".partial")
    complete = False
    chunks = bad_chunks = 0
    reason = "end of file"
    try:
        with open(src, "rb") as fin, open(partial, "wb") as fout:
            writer = Writer(fout, compression=compression_type(compression))
            copier = _Copier(writer)
            reader = StreamReader(fin, emit_chunks=True, record_size_limit=size)
            records = reader.records
            header: Header | None = None
            readable = MAGIC_SIZE
            while True:
                try:
                    rec = next(records)
                except StopIteration:
                    break
                except Exception as exc:  # any decoding error of damaged bytes ends the scan
                    reason = _describe_stop(exc, readable, size)
                    break
                readable = fin.tell()
                if isinstance(rec, Header):
                    header = rec
                    writer.start(profile=rec.profile, library=rec.library or "auv-gcs recover")
                    continue
                if header is None:
                    reason = f"first record is {type(rec).__name__}, not a Header"
                    break
                if isinstance(rec, Chunk):
                    try:
                        inner = breakup_chunk(rec, validate_crc=True)
                    except Exception:  # corrupt chunk (CRC, zstd, lz4, struct): skip it
                        bad_chunks += 1
                        continue
                    chunks += 1
                    for r in inner:
                        copier.record(r)
                elif isinstance(rec, DataEnd):
                    continue
                elif isinstance(rec, Footer):
                    complete = True
                    reason = "footer"
                    break
                else:
                    copier.record(rec)
            if header is None:
                raise RecoveryError(f"{src}: no readable MCAP header ({reason})")
            if copier.messages == 0:
                raise RecoveryError(
                    f"{src}: no readable message ({reason}; {readable} of {size} bytes "
                    f"readable, {bad_chunks} corrupt chunks)")
            writer.finish()
        os.replace(partial, dst)
    finally:
        if partial.exists():
            partial.unlink()
    return RecoveryReport(
        source=str(src), output=str(dst), complete=complete, messages=copier.messages,
        channels=len(copier.channel_ids), schemas=len(copier.schema_ids), chunks=chunks,
        metadata=copier.metadata, attachments=copier.attachments, bad_chunks=bad_chunks,
        orphan_messages=copier.orphans, readable_bytes=readable, size_bytes=size,
        stop_reason=reason, start_time_ns=copier.start_ns or 0, end_time_ns=copier.end_ns)


def _describe_stop(exc: Exception, readable: int, size: int) -> str:
    """Why the scan stopped, given the end of the last good record and the file size."""
    if readable >= size:
        return ("no footer: the file ends after its last complete record (the writer did "
                "not finish)")
    if type(exc).__name__ == "EndOfFile" or isinstance(exc, EOFError):
        return (f"truncated: the last {size - readable} bytes are an incomplete record "
                f"(from byte {readable})")
    return f"unreadable record at byte {readable}: {exc or type(exc).__name__}"
