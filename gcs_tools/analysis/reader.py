"""Stage 1 of ``auv-gcs analyze``: reading the channels of an MCAP log into arrays.

:func:`read_channels` reads only the channels it needs straight from the chunk and message
indexes of the file (mcap's own reader for files without them) and decodes their JSON with
the standard library; the functions below it turn the decoded messages into time-ordered
arrays. Later stages: :mod:`~gcs_tools.analysis.alignment` (reference at the state times),
:mod:`~gcs_tools.analysis.arrivals` (window, mission, arrivals),
:mod:`~gcs_tools.analysis.report` (the result and its metrics).

What is read (file layout: :mod:`gcs_tools.mcaplog`)
----------------------------------------------------
- Vehicle state: the sim's (250/191) LOCAL_POSITION_NED and ATTITUDE, the true state at
  every sim step (with sensor errors on, its truth channels 250/192 instead:
  :mod:`~gcs_tools.analysis.navigation`, which also reads the vehicle's reported position
  for the navigation error), paired by ``time_boot_ms``; ``u, v`` are the NED velocity
  rotated by the yaw (as the autopilot does), ``r`` is ``yawspeed``.
- Reference: the autopilot's (1/1) POSITION_TARGET_LOCAL_NED (x, y, vx, vy, afx, afy),
  matched to the state samples by :mod:`~gcs_tools.analysis.alignment`.
- Controls: HIL_ACTUATOR_CONTROLS, one per control step (``controls[0] * 2000`` N,
  ``controls[1] * 1000`` N m, :mod:`autopilot.link.hil`: float32, clipped to that full
  scale); without them NAMED_VALUE_FLOAT ``tau_u`` / ``tau_r`` (telemetry rate). An
  actuator vehicle's commands (marker ``controls[15] = 1``) are shaft and rudder fractions:
  its forces are the NAMED_VALUE_FLOATs ``tau_u`` / ``tau_r`` (demanded) and
  ``tau_u_av`` / ``tau_r_av`` (available).
- Actuators: the sim's (250/191) ACTUATOR_OUTPUT_STATUS, ``actuator[0]`` the actual shaft
  speed (rpm), ``actuator[1]`` the actual rudder angle (deg, positive to starboard)
  (:func:`autopilot.link.hil.decode_actuator_status`; reports it refuses are skipped).
- Sliding variables: NAMED_VALUE_FLOAT ``s1`` / ``s2`` (telemetry rate, not interpolated).
- Mission: MISSION_COUNT, MISSION_ITEM_INT, MISSION_ACK, MISSION_CLEAR_ALL of every system
  (replayed by :mod:`~gcs_tools.analysis.arrivals`), the vehicle's GPS_GLOBAL_ORIGIN,
  MISSION_ITEM_REACHED, MISSION_CURRENT, HEARTBEAT, STATUSTEXT.
- Parameters, when a ground station read them while the logger ran (PARAM_VALUE):
  ``CTRL_SCHEME``, ``<SCHEME>_PHI``, ``KIN_*`` (used by :mod:`~gcs_tools.analysis.report`).
"""

from __future__ import annotations

import io
import json
import math
import re
import struct
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from itertools import chain
from operator import itemgetter
from pathlib import Path
from types import MappingProxyType

import numpy as np

from autopilot.link import hil, ids
from gcs_tools.analysis.navigation import TOPICS as NAV_TOPICS
from gcs_tools.analysis.navigation import state_topics


class AnalysisError(ValueError):
    """A file cannot be analysed; the message names the file and what is wrong or missing."""


_SIM = f"/mavlink/{ids.SIM_SYSID}/{ids.SIM_COMPID}/"
_VEH = f"/mavlink/{ids.VEHICLE_SYSID}/{ids.VEHICLE_COMPID}/"
TOPIC_STATE_POS = _SIM + "LOCAL_POSITION_NED"
TOPIC_STATE_ATT = _SIM + "ATTITUDE"
TOPIC_ACTUATOR_STATUS = _SIM + "ACTUATOR_OUTPUT_STATUS"
TOPIC_REFERENCE = _VEH + "POSITION_TARGET_LOCAL_NED"
TOPIC_HIL = _VEH + "HIL_ACTUATOR_CONTROLS"
TOPIC_NVF = _VEH + "NAMED_VALUE_FLOAT"
TOPIC_HEARTBEAT = _VEH + "HEARTBEAT"
TOPIC_STATUSTEXT = _VEH + "STATUSTEXT"
TOPIC_MISSION_ITEM_REACHED = _VEH + "MISSION_ITEM_REACHED"
TOPIC_MISSION_CURRENT = _VEH + "MISSION_CURRENT"
TOPIC_PARAM_VALUE = _VEH + "PARAM_VALUE"
TOPIC_GPS_GLOBAL_ORIGIN = _VEH + "GPS_GLOBAL_ORIGIN"
_VEHICLE_TOPICS = ("HEARTBEAT", "STATUSTEXT", "MISSION_ITEM_REACHED", "MISSION_CURRENT",
                   "PARAM_VALUE", "GPS_GLOBAL_ORIGIN")
MISSION_MESSAGES = ("MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_ACK", "MISSION_CLEAR_ALL")
"""Mission protocol messages read from every system (uploads come from ground stations)."""
TOPIC_RE = re.compile(r"^/mavlink/(\d+)/(\d+)/([A-Z0-9_]+)$")
"""``/mavlink/<sysid>/<compid>/<MSGNAME>``: groups sysid, compid, message name."""


@dataclass(frozen=True)
class Channel:
    """Decoded messages of one channel in file order, with their log and receive times."""

    log_time_ns: np.ndarray
    publish_time_ns: np.ndarray
    messages: list


def _wanted(topic: str) -> bool:
    if topic in (TOPIC_STATE_POS, TOPIC_STATE_ATT, TOPIC_REFERENCE, TOPIC_HIL, TOPIC_NVF,
                 TOPIC_ACTUATOR_STATUS) or topic in NAV_TOPICS:
        return True
    m = TOPIC_RE.match(topic)
    if m is None:
        return False
    name = m.group(3)
    if topic.startswith(_VEH) and name in _VEHICLE_TOPICS:
        return True
    return name in MISSION_MESSAGES


def _decompress(compression: str, data: bytes, size: int) -> bytes:
    if compression == "zstd":
        import zstandard
        return zstandard.decompress(data, size)
    if compression == "lz4":
        import lz4.frame
        return lz4.frame.decompress(data)
    if compression == "":
        return data
    raise AnalysisError(f"unsupported chunk compression {compression!r}")


def _u64_at(arr: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """Little-endian uint64 values at byte ``offsets`` of the uint8 array ``arr``."""
    return arr[offsets[:, None] + np.arange(8)].copy().view("<u8").ravel().astype(np.int64)


class _IndexMismatch(Exception):
    """A chunk's message index does not describe its records (use the generic reader)."""


def _keep(payloads: list, needle: bytes | None) -> list[int] | None:
    """Indices of the payloads containing ``needle`` (None: keep all)."""
    if needle is None:
        return None
    return [i for i, p in enumerate(payloads) if needle in p]


# Byte offsets in MCAP records (mcap.dev/spec): a record is its opcode (uint8), the length
# of its body (uint64) and the body. A MessageIndex body is channel_id (uint16) and its
# (log_time, offset) uint64 pairs with their byte length (uint32) first; a Message body is
# channel_id (uint16), sequence (uint32), log_time, publish_time (uint64), data.
_LENGTH = 1
_BODY = 9
_INDEX_CHANNEL = _BODY
_INDEX_PAIRS_LENGTH = _INDEX_CHANNEL + 2
_INDEX_PAIRS = _INDEX_PAIRS_LENGTH + 4
_MESSAGE_CHANNEL = _BODY
_MESSAGE_LOG_TIME = _MESSAGE_CHANNEL + 2 + 4
_MESSAGE_PUBLISH_TIME = _MESSAGE_LOG_TIME + 8
_MESSAGE_DATA = _MESSAGE_PUBLISH_TIME + 8


def _read_indexed(f, summary, ids_: Mapping[int, str],
                  filters: Mapping[str, bytes]) -> dict[int, list]:
    """Payloads of channels ``ids_`` through the chunk message indexes.

    Only chunks holding a wanted channel are read and decompressed; the message index of
    each wanted channel gives the record offsets, so other channels' records are never
    parsed. Returns channel id -> list of (log times, publish times, joined JSON payloads).
    """
    from mcap.data_stream import ReadDataStream
    from mcap.opcode import Opcode
    from mcap.records import Chunk

    out: dict[int, list] = {cid: [] for cid in ids_}
    for ci in summary.chunk_indexes:
        hits = [cid for cid in ci.message_index_offsets if cid in ids_]
        if not hits:
            continue
        f.seek(ci.chunk_start_offset)
        buf = f.read(ci.chunk_length + ci.message_index_length)
        if len(buf) < ci.chunk_length + ci.message_index_length or buf[0] != Opcode.CHUNK:
            raise _IndexMismatch("chunk")
        chunk = Chunk.read(ReadDataStream(io.BytesIO(memoryview(buf)[_BODY:ci.chunk_length])))
        data = _decompress(chunk.compression, chunk.data, chunk.uncompressed_size)
        u8 = np.frombuffer(data, np.uint8)
        for cid in hits:
            off = ci.message_index_offsets[cid] - ci.chunk_start_offset
            if buf[off] != Opcode.MESSAGE_INDEX or int.from_bytes(
                    buf[off + _INDEX_CHANNEL:off + _INDEX_PAIRS_LENGTH], "little") != cid:
                raise _IndexMismatch("message index")
            nbytes = int.from_bytes(buf[off + _INDEX_PAIRS_LENGTH:off + _INDEX_PAIRS], "little")
            pairs = np.frombuffer(buf, "<u8", count=nbytes // 8, offset=off + _INDEX_PAIRS)
            offs = pairs[1::2].astype(np.int64)
            if offs.size == 0:
                continue
            if offs.max() + _MESSAGE_DATA > len(data) or np.any(
                    u8[offs] != int(Opcode.MESSAGE)) or np.any(
                    (u8[offs + _MESSAGE_CHANNEL].astype(np.int64)
                     | (u8[offs + _MESSAGE_CHANNEL + 1].astype(np.int64) << 8)) != cid):
                raise _IndexMismatch("message record")
            lens = _u64_at(u8, offs + _LENGTH)
            log_t = _u64_at(u8, offs + _MESSAGE_LOG_TIME)
            pub_t = _u64_at(u8, offs + _MESSAGE_PUBLISH_TIME)
            starts = (offs + _MESSAGE_DATA).tolist()
            ends = (offs + _BODY + lens).tolist()
            payloads = [data[a:b] for a, b in zip(starts, ends, strict=True)]
            keep = _keep(payloads, filters.get(ids_[cid]))
            if keep is not None:
                payloads = [payloads[i] for i in keep]
                log_t, pub_t = log_t[keep], pub_t[keep]
            if payloads:
                out[cid].append((log_t, pub_t, b",".join(payloads)))
    return out


def _read_generic(reader, topics: Sequence[str],
                  filters: Mapping[str, bytes]) -> dict[str, list]:
    """Payloads through mcap's own reader (files without chunk indexes)."""
    acc: dict[str, tuple[list, list, list]] = {t: ([], [], []) for t in topics}
    for _, channel, msg in reader.iter_messages(topics=list(topics), log_time_order=False):
        lt, pt, data = acc[channel.topic]
        lt.append(msg.log_time)
        pt.append(msg.publish_time)
        data.append(msg.data)
    out = {}
    for t, (lt, pt, data) in acc.items():
        keep = _keep(data, filters.get(t))
        lt_a, pt_a = np.asarray(lt, np.int64), np.asarray(pt, np.int64)
        if keep is not None:
            data, lt_a, pt_a = [data[i] for i in keep], lt_a[keep], pt_a[keep]
        if data:
            out[t] = [(lt_a, pt_a, b",".join(data))]
    return out


_SHRINK = MappingProxyType({TOPIC_HIL: ((b",0.0" * 14 + b"]", b"]"),
                                        (b",0.0" * 13 + b",1.0]", b",1.0]"))})
"""Byte replacements made before JSON decoding, for speed only: HIL_ACTUATOR_CONTROLS
channels 2..14 are unused and always 0.0 and channel 15 is the interface marker, 0.0 or 1.0
(:mod:`autopilot.link.hil`); dropping exactly those 14 trailing zeros (force) or the 13
zeros before a final 1.0 (actuators) leaves ``controls`` of length 2 ``[c0, c1]`` or 3
``[c0, c1, 1.0]`` (a message with other values is decoded in full, length 16): see
:func:`hil_samples`. It halves the decoding time."""


def read_channels(path: Path, wanted: Callable[[str], bool] = _wanted,
                  filters: Mapping[str, bytes]
                  | Callable[[set[str]], Mapping[str, bytes]] | None = None
                  ) -> tuple[dict[str, Channel], dict[str, dict[str, str]]]:
    """The decoded messages of the channels whose topic ``wanted`` accepts, and metadata.

    Parameters
    ----------
    path : Path
        An MCAP file written by ``auv-gcs log`` (JSON messages).
    wanted : callable
        Topic -> bool.
    filters : mapping or callable, optional
        Topic -> byte string: only messages whose JSON contains it are decoded (one
        ``in`` test per message: a cheap pre-selection, the caller still checks the decoded
        fields); or a function of the set of wanted topics in the file that returns that
        mapping.

    Returns
    -------
    channels : dict
        Topic -> :class:`Channel` (messages in file order).
    metadata : dict
        Metadata record name -> its key/value map.

    Raises
    ------
    AnalysisError
        The file is missing, not an MCAP file, has no summary section, or holds bad JSON.
    """
    from mcap.exceptions import McapError
    from mcap.reader import make_reader

    path = Path(path)
    if not path.exists():
        raise AnalysisError(f"{path}: no such file")
    if not path.is_file():
        raise AnalysisError(f"{path}: not a file")
    try:
        with open(path, "rb") as f:
            try:
                reader = make_reader(f)
            except (McapError, struct.error, EOFError, ValueError) as exc:
                raise AnalysisError(f"{path}: not an MCAP file ({type(exc).__name__}: "
                                    f"{exc})") from None
            try:
                summary = reader.get_summary()
            except (McapError, struct.error, EOFError, ValueError) as exc:
                raise AnalysisError(f"{path}: MCAP file without a readable summary section "
                                    f"({type(exc).__name__}: {exc}); if the logger was killed, "
                                    f"run `auv-gcs recover {path}` first") from None
            if summary is None:
                raise AnalysisError(f"{path}: MCAP file without a summary section (the logger "
                                    f"did not finish it?); run `auv-gcs recover {path}` first")
            ids_ = {cid: ch.topic for cid, ch in summary.channels.items() if wanted(ch.topic)}
            if callable(filters):
                filters = filters(set(ids_.values()))
            raw: dict[str, list] = {}
            try:
                if not summary.chunk_indexes:
                    raise _IndexMismatch("no chunk index")
                by_id = _read_indexed(f, summary, ids_, filters or {})
                for cid, parts in by_id.items():
                    if parts:
                        raw.setdefault(ids_[cid], []).extend(parts)
            except _IndexMismatch:
                raw = _read_generic(reader, sorted(set(ids_.values())), filters or {})
            metadata: dict[str, dict[str, str]] = {}
            for rec in reader.iter_metadata():
                metadata[rec.name] = dict(rec.metadata)
    except OSError as exc:
        raise AnalysisError(f"{path}: cannot read: {exc}") from None
    channels: dict[str, Channel] = {}
    for topic, parts in raw.items():
        joined = b",".join(p[2] for p in parts)
        for old, new in _SHRINK.get(topic, ()):
            joined = joined.replace(old, new)
        try:
            messages = json.loads(b"[" + joined + b"]")
        except ValueError as exc:
            raise AnalysisError(f"{path}: channel {topic}: messages are not JSON ({exc})") \
                from None
        channels[topic] = Channel(np.concatenate([p[0] for p in parts]),
                                  np.concatenate([p[1] for p in parts]), messages)
    return channels, metadata


# ------------------------------------------------------------------------- JSON <-> arrays

def json_number(x: float | None) -> float | None:
    """JSON-ready number: None for None, NaN or inf (the reverse of the null -> NaN of the
    arrays read here, for the summaries of the later stages)."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def _unique_by_time(t: np.ndarray) -> np.ndarray:
    """Indices of the first sample of each distinct time, in time order."""
    _, idx = np.unique(t, return_index=True)
    return idx


def _array(messages: list, keys: Sequence[str]) -> np.ndarray:
    """Fields ``keys`` of every message as a float array of shape (n, len(keys)); a null
    (NaN on the wire) becomes NaN."""
    n, k = len(messages), len(keys)
    if not messages:
        return np.empty((0, k))
    get = itemgetter(*keys) if k > 1 else (lambda m, _k=keys[0]: (m[_k],))
    try:
        flat = np.fromiter(chain.from_iterable(map(get, messages)), dtype=float, count=n * k)
    except TypeError:      # a None somewhere: the slower conversion maps it to NaN
        flat = np.array(list(map(get, messages)), dtype=float)
    return flat.reshape(n, k)


def topic_source(topic: str) -> tuple[int, int]:
    """(sysid, compid) of a ``/mavlink/...`` topic, (-1, -1) for another topic."""
    m = TOPIC_RE.match(topic)
    return (int(m.group(1)), int(m.group(2))) if m else (-1, -1)


# ------------------------------------------------------------------------- channels -> arrays

def parameters(channels: Mapping[str, Channel]) -> list[tuple[int, str, float]]:
    """(log time ns, parameter id, value) of every PARAM_VALUE of the vehicle."""
    ch = channels.get(TOPIC_PARAM_VALUE)
    if ch is None:
        return []
    return [(lt, str(m.get("param_id", "")), m.get("param_value"))
            for lt, m in zip(ch.log_time_ns.tolist(), ch.messages, strict=True)]


def param_at(params, name: str, t_ns: int) -> float | None:
    """The value in effect at ``t_ns``: the last one logged before, else the first after."""
    before = [v for lt, n, v in params if n == name and lt <= t_ns and v is not None]
    if before:
        return float(before[-1])
    after = [v for lt, n, v in params if n == name and v is not None]
    return float(after[0]) if after else None


def state_samples(channels: Mapping[str, Channel], path: Path
                  ) -> tuple[np.ndarray, np.ndarray]:
    """(time us, columns x, y, psi, u, v, r) of the sim's true state samples, time-ordered
    (its truth channels when the log has them: :func:`gcs_tools.analysis.navigation.
    state_topics`)."""
    pos_topic, att_topic, _ = state_topics(channels)
    pos = _array(channels[pos_topic].messages, ("time_boot_ms", "x", "y", "vx", "vy"))
    att = _array(channels[att_topic].messages, ("time_boot_ms", "yaw", "yawspeed"))
    ms = pos[:, 0]
    if ms.size > 1 and np.min(np.diff(ms)) < -1000:
        k = int(np.argmin(np.diff(ms)))
        raise AnalysisError(f"{path}: sim time went backwards at {ms[k] / 1000:.3f} s (the sim "
                            "restarted): the file holds more than one run; log one run per file")
    ip, ia = _unique_by_time(ms), _unique_by_time(att[:, 0])
    pos, att = pos[ip], att[ia]
    _, jp, ja = np.intersect1d(pos[:, 0], att[:, 0], assume_unique=True, return_indices=True)
    pos, att = pos[jp], att[ja]
    psi = att[:, 1]
    c, s = np.cos(psi), np.sin(psi)
    vx, vy = pos[:, 3], pos[:, 4]
    cols = np.column_stack([pos[:, 1], pos[:, 2], psi, vx * c + vy * s, -vx * s + vy * c,
                            att[:, 2]])
    return np.rint(pos[:, 0] * 1000).astype(np.int64), cols


def reference_samples(channels: Mapping[str, Channel]) -> tuple[np.ndarray, np.ndarray]:
    """(time us, columns xd, yd (m), vxd, vyd (m/s), axd, ayd (m/s^2)) of the autopilot's
    POSITION_TARGET_LOCAL_NED, first per time, time-ordered."""
    pt = _array(channels[TOPIC_REFERENCE].messages,
                ("time_boot_ms", "x", "y", "vx", "vy", "afx", "afy"))
    pt = pt[_unique_by_time(pt[:, 0])]
    return np.rint(pt[:, 0] * 1000).astype(np.int64), pt[:, 1:]


def _marker(controls: list) -> float:
    """Channel 15 of a controls array as read (shrunk to 2 or 3 entries by _SHRINK)."""
    n = len(controls)
    if n == 2:
        return 0.0
    if n == 3:
        return 1.0
    if n > hil.INTERFACE_CHANNEL:
        v = controls[hil.INTERFACE_CHANNEL]
        return float(v) if v is not None else math.nan
    return math.nan


def hil_samples(channels: Mapping[str, Channel]) -> tuple[np.ndarray, np.ndarray] | None:
    """(time us, columns ``controls[0]``, ``controls[1]``, ``mode``, interface marker) of
    the autopilot's HIL_ACTUATOR_CONTROLS, first per time, time-ordered; None without that
    channel.

    ``controls`` are normalised (:mod:`autopilot.link.hil`: forces of a force vehicle, shaft
    and rudder fractions of an actuator vehicle), ``mode`` the MAV_MODE_FLAG bits of the
    step, the marker ``controls[15]`` (0.0 force, 1.0 actuators)."""
    if TOPIC_HIL not in channels:
        return None
    h = channels[TOPIC_HIL].messages
    hrows = np.column_stack([
        _array(h, ("time_usec",))[:, 0],
        np.array([m["controls"][0] for m in h], dtype=float),
        np.array([m["controls"][1] for m in h], dtype=float),
        _array(h, ("mode",))[:, 0],
        np.array([_marker(m["controls"]) for m in h], dtype=float)]) if h \
        else np.empty((0, 5))
    hrows = hrows[_unique_by_time(hrows[:, 0])]
    return np.rint(hrows[:, 0]).astype(np.int64), hrows[:, 1:]


def actuator_samples(channels: Mapping[str, Channel]
                     ) -> tuple[np.ndarray, np.ndarray] | None:
    """(time us, columns shaft rpm, rudder deg) of the sim's ACTUATOR_OUTPUT_STATUS, first
    per time, time-ordered; reports :func:`autopilot.link.hil.decode_actuator_status`
    refuses are skipped. None without that channel (a force vehicle's run)."""
    ch = channels.get(TOPIC_ACTUATOR_STATUS)
    if ch is None:
        return None
    rows = []
    for m in ch.messages:
        got = hil.decode_actuator_status(m.get("time_usec", -1), m.get("active", 0),
                                         m.get("actuator") or [])
        if got is not None:
            rows.append((round(got[0] * 1e6), got[1], got[2]))
    a = np.array(rows, dtype=float) if rows else np.empty((0, 3))
    a = a[_unique_by_time(a[:, 0])]
    return np.rint(a[:, 0]).astype(np.int64), a[:, 1:]


def named_values(channels: Mapping[str, Channel], names: Sequence[str]
                 ) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """name -> (time us, value) of the vehicle's NAMED_VALUE_FLOAT, first per time."""
    ch = channels.get(TOPIC_NVF)
    out: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    if ch is None:
        return out
    rows: dict[str, list] = {n: [] for n in names}
    for m in ch.messages:
        lst = rows.get(m.get("name"))
        if lst is not None:
            lst.append((m["time_boot_ms"], m["value"]))
    for name, lst in rows.items():
        if lst:
            a = np.array(lst, dtype=float)
            idx = _unique_by_time(a[:, 0])
            out[name] = (np.rint(a[idx, 0] * 1000).astype(np.int64), a[idx, 1])
    return out


def decode_filters(topics: set[str]) -> dict[str, bytes]:
    """The ``filters`` of :func:`read_channels` that
    :func:`~gcs_tools.analysis.report.analyze_file` uses: with HIL controls in ``topics`` of
    a force vehicle (no actuator reports), decode only the NAMED_VALUE_FLOATs named ``s...``
    (s1, s2; the controls come from the HIL messages); else all of them (an actuator
    vehicle's forces are its tau_* NAMED_VALUE_FLOATs)."""
    if TOPIC_HIL in topics and TOPIC_ACTUATOR_STATUS not in topics:
        return {TOPIC_NVF: b'"name":"s'}
    return {}


def missing_channels(channels: Mapping[str, Channel]) -> list[str]:
    """What :func:`~gcs_tools.analysis.report.analyze_file` needs and the file lacks."""
    need = [(TOPIC_STATE_POS, "the sim's state (LOCAL_POSITION_NED, system 250/191)"),
            (TOPIC_STATE_ATT, "the sim's state (ATTITUDE, system 250/191)"),
            (TOPIC_REFERENCE, "the reference (POSITION_TARGET_LOCAL_NED, vehicle 1/1)")]
    missing = [f"{topic} ({what})" for topic, what in need
               if topic not in channels or not channels[topic].messages]
    if TOPIC_HIL not in channels:
        names = {m.get("name") for m in channels[TOPIC_NVF].messages} \
            if TOPIC_NVF in channels else set()
        if not {"tau_u", "tau_r"} <= names:
            missing.append(f"{TOPIC_HIL} or {TOPIC_NVF} tau_u/tau_r (the controls)")
    return missing



__all__ = [
    "MISSION_MESSAGES", "TOPIC_ACTUATOR_STATUS", "TOPIC_GPS_GLOBAL_ORIGIN", "TOPIC_HEARTBEAT",
    "TOPIC_HIL",
    "TOPIC_MISSION_CURRENT", "TOPIC_MISSION_ITEM_REACHED", "TOPIC_NVF", "TOPIC_PARAM_VALUE",
    "TOPIC_RE", "TOPIC_REFERENCE", "TOPIC_STATE_ATT", "TOPIC_STATE_POS", "TOPIC_STATUSTEXT",
    "AnalysisError", "Channel", "actuator_samples", "decode_filters", "hil_samples",
    "json_number",
    "missing_channels", "named_values", "param_at", "parameters", "read_channels",
    "reference_samples", "state_samples", "topic_source",
]
