"""Analysis of a logged SITL run (``auv-gcs analyze``): an MCAP file -> a typed result.

:func:`analyze_file` reads only the channels it needs (see below) straight from the chunk
and message indexes of the file, decodes their JSON with the standard library, and
computes the metrics of ``auv-experiment`` plus control effort, total variation and
saturation share (:mod:`experiments.metrics`). :func:`comparison_table` prints several runs
side by side; :func:`write_plots` draws them overlaid with :mod:`experiments.plots`.

What is read (file layout: :mod:`gcs_tools.mcaplog`)
----------------------------------------------------
- Vehicle state: the sim's (250/191) LOCAL_POSITION_NED and ATTITUDE, the true state at
  every sim step, paired by ``time_boot_ms``; ``u, v`` are the NED velocity rotated by the
  yaw (as the autopilot does), ``r`` is ``yawspeed``.
- Reference: the autopilot's (1/1) POSITION_TARGET_LOCAL_NED (x, y, vx, vy, afx, afy),
  matched to the state samples by sim time. A state sample without a reference sample of
  the same time (telemetry slower than the control rate, or a lost message) gets the
  reference interpolated between its two neighbours: cubic Hermite with their positions
  and velocities (the planned reference is a C4 quintic spline, so the error is
  O(h^4) of its fourth derivative), acceleration linear; never across a gap longer than
  2.5 reference periods and never extrapolated. The summary counts matched and
  interpolated samples (``reference_matched``, ``reference_interpolated``).
- Controls: HIL_ACTUATOR_CONTROLS, one per control step (``controls[0] * 2000`` N,
  ``controls[1] * 1000`` N m, :mod:`autopilot.link.hil`: float32, clipped to that full
  scale); without them NAMED_VALUE_FLOAT ``tau_u`` / ``tau_r`` (telemetry rate).
- Sliding variables: NAMED_VALUE_FLOAT ``s1`` / ``s2`` (telemetry rate, not interpolated).
- Mission: the last mission the vehicle accepted before the start (MISSION_COUNT and
  MISSION_ITEM_INT of an upload acknowledged with MAV_MISSION_ACCEPTED, or a complete
  download), converted by :func:`autopilot.mission.mission_from_items` about the
  GPS_GLOBAL_ORIGIN; MISSION_ITEM_REACHED, MISSION_CURRENT, HEARTBEAT, STATUSTEXT.
- Parameters, when a ground station read them while the logger ran (PARAM_VALUE):
  ``CTRL_SCHEME`` (the scheme; else a scheme name in the file name), ``<SCHEME>_PHI``
  (else 0.01), ``KIN_*`` (for the velocity errors of the plots; else the defaults).

Analysis window
---------------
From the start of the mission to the end of the log. The start event is the vehicle's
first HEARTBEAT in AUTO (custom_mode 3) while armed, or its STATUSTEXT 'mission started',
whichever is logged first. Its log time is the logger's sim clock (the state the vehicle
had answered, or the next one), so it is refined to the first control step flown: the first
HIL_ACTUATOR_CONTROLS whose ``mode`` has SAFETY_ARMED and AUTO_ENABLED, searched from two
steps before the event. Without controls, the event itself; without any event, the first
reference sample (with a warning). With ``end="auto"`` the window ends at the last control
step before the vehicle left armed AUTO (disarmed, LOITER ...), if it did; by default it
runs to the end of the log, with a warning (``left_auto_s``), since a disarmed tail adds
zero controls and no reference. Result times ``t_s`` are seconds from that start;
``start_sim_s`` is its sim time. Offline runs (``auv-experiment``) start at t = 0 in the
same way, so their times compare directly.

Metrics (``AnalysisResult.summary``; None where undefined)
-----------------------------------------------------------
- ``tracking_rms_m`` / ``tracking_max_m``: ``hypot(x - xd, y - yd)`` over the state
  samples with a reference; ``*_after_10s_m`` from t = 10 s on (as ``auv-experiment``).
- ``cross_track_rms_m`` / ``_max_m``: distance to the straight leg being flown, start ->
  first waypoint -> next waypoint ... The leg to waypoint k is flown from the time the
  reference passed the previous point (the closest reference sample to it on its first
  visit within the acceptance radius; a loiter's completion; the mission start) to the time
  it passes waypoint k, as the planned legs of ``auv-experiment`` are; loiters are excluded.
- ``items``: per waypoint/loiter, ``arrival_s`` (MISSION_ITEM_REACHED; it has no time field,
  and the autopilot sends its telemetry after the step's command, so its log time is the
  step it was sent at or the next one: +0/+1 control step), ``arrival_logged_s``,
  ``arrival_from_position_s`` (the autopilot's rules, :class:`autopilot.mission.
  MissionProgress`, run on the true positions from the start: exact to the step, a check,
  and the fallback when the message was lost; ``arrival_after_gap_s`` is the length of a
  gap of lost states just before such a fallback arrival, which then lies in that gap),
  ``completed_s``, ``closest_m``, ``reached``, ``reference_passage_s``. A waypoint passed
  while both its message and the states were lost (the logger drops datagrams when it
  cannot keep up) but followed by a logged arrival is ``reached`` with ``arrival_source``
  ``"lost"``, ``arrival_s`` None and ``arrival_lost_within_s`` the gap [start, end].
- ``mission_time_flown_s``: start to the completion (else the arrival) of the last item.
- ``s1_reach_s`` / ``s2_reach_s``: first sample with ``|S| <= phi``.
- Controls: ``max_abs_*``, ``effort_*`` (integral of tau^2 dt, zero-order hold),
  ``tv_*`` (sum of ``|delta tau|``), ``saturation_share_*`` (fraction of samples with
  ``|tau| >=`` the vehicle's limit; 0 without a limit), over the control samples.
- Data quality: ``state_gaps`` / ``state_missing_steps`` (lost sim states), the logger's
  ``log_seq_gaps``, ``warnings``.
"""

from __future__ import annotations

import dataclasses
import io
import json
import math
import re
import struct
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from itertools import chain
from operator import itemgetter
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from autopilot.control.gains import SCHEMES
from autopilot.guidance.planner import Leg
from autopilot.link import hil, ids
from autopilot.mission import (
    DEFAULT_ACCEPTANCE_RADIUS_M,
    GeoOrigin,
    Loiter,
    Mission,
    MissionItemInt,
    MissionProgress,
    Waypoint,
    mission_from_items,
)
from autopilot.model.vehicle import VehicleParams, load_vehicle
from autopilot.validation import ParameterError
from autopilot.vehicle.modes import Mode
from experiments import metrics

DEFAULT_VEHICLE = "remus100-paper"
DEFAULT_PHI = 0.01
"""Boundary-layer width used for the reaching times when no ``<SCHEME>_PHI`` was logged."""
SETTLE_S = 10.0
"""Tracking statistics ``*_after_10s`` start this long after the mission start (as
``auv-experiment``: the vehicle at rest catches up with the reference first)."""
WINDOW_ENDS = ("log", "auto")
"""End of the analysis window: the end of the log, or when the vehicle leaves armed AUTO."""
MAX_REF_GAP_PERIODS = 2.5
"""The reference is not interpolated across a gap longer than this many of its periods."""
ARMED = 128     # MAV_MODE_FLAG_SAFETY_ARMED
AUTO = 4        # MAV_MODE_FLAG_AUTO_ENABLED
MISSION_ACCEPTED = 0
MISSION_TYPE_MISSION = 0

_SIM = f"/mavlink/{ids.SIM_SYSID}/{ids.SIM_COMPID}/"
_VEH = f"/mavlink/{ids.VEHICLE_SYSID}/{ids.VEHICLE_COMPID}/"
TOPIC_STATE_POS = _SIM + "LOCAL_POSITION_NED"
TOPIC_STATE_ATT = _SIM + "ATTITUDE"
TOPIC_REFERENCE = _VEH + "POSITION_TARGET_LOCAL_NED"
TOPIC_HIL = _VEH + "HIL_ACTUATOR_CONTROLS"
TOPIC_NVF = _VEH + "NAMED_VALUE_FLOAT"
_VEHICLE_TOPICS = ("HEARTBEAT", "STATUSTEXT", "MISSION_ITEM_REACHED", "MISSION_CURRENT",
                   "PARAM_VALUE", "GPS_GLOBAL_ORIGIN")
_MISSION_MSGS = ("MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_ACK", "MISSION_CLEAR_ALL")
_TOPIC_RE = re.compile(r"^/mavlink/(\d+)/(\d+)/([A-Z0-9_]+)$")


class AnalysisError(ValueError):
    """A file cannot be analysed; the message names the file and what is wrong or missing."""


# ------------------------------------------------------------------------- result types

@dataclass(frozen=True)
class TrackSeries:
    """Vehicle state and reference at the sim's state samples of the analysis window.

    Attributes
    ----------
    t_s : ndarray, shape (n,)
        Time from the mission start (s).
    x_m, y_m, psi_rad, u_m_s, v_m_s, r_rad_s : ndarray, shape (n,)
        True state: north, east (m), yaw (rad), surge, sway (m/s), yaw rate (rad/s).
    xd_m, yd_m, vxd_m_s, vyd_m_s, axd_m_s2, ayd_m_s2 : ndarray, shape (n,)
        Reference position (m), velocity (m/s) and acceleration (m/s^2) in NED; NaN where
        none is available.
    ref_interpolated : ndarray of bool, shape (n,)
        True where the reference was interpolated rather than logged at that time.
    pos_error_m : ndarray, shape (n,)
        ``hypot(x - xd, y - yd)`` (m); NaN without a reference.
    cross_track_m : ndarray, shape (n,)
        Distance to the leg being flown (m); NaN outside the legs.
    """

    t_s: np.ndarray
    x_m: np.ndarray
    y_m: np.ndarray
    psi_rad: np.ndarray
    u_m_s: np.ndarray
    v_m_s: np.ndarray
    r_rad_s: np.ndarray
    xd_m: np.ndarray
    yd_m: np.ndarray
    vxd_m_s: np.ndarray
    vyd_m_s: np.ndarray
    axd_m_s2: np.ndarray
    ayd_m_s2: np.ndarray
    ref_interpolated: np.ndarray
    pos_error_m: np.ndarray
    cross_track_m: np.ndarray

    @property
    def n(self) -> int:
        return len(self.t_s)


@dataclass(frozen=True)
class ControlSeries:
    """Commanded controls of the analysis window.

    Attributes
    ----------
    t_s : ndarray
        Time from the mission start (s).
    tau_u_N, tau_r_Nm : ndarray
        Surge force (N) and yaw moment (N m) the autopilot commanded.
    source : str
        ``"HIL_ACTUATOR_CONTROLS"`` (every control step) or ``"NAMED_VALUE_FLOAT"``.
    """

    t_s: np.ndarray
    tau_u_N: np.ndarray
    tau_r_Nm: np.ndarray
    source: str


@dataclass(frozen=True)
class SlidingSeries:
    """The law's sliding variables S1, S2 (NAMED_VALUE_FLOAT, telemetry rate).

    Attributes
    ----------
    t_s : ndarray
        Time from the mission start (s), samples where both were logged.
    s1, s2 : ndarray
        Sliding variables (S1 in m/s, S2 as defined by the scheme).
    """

    t_s: np.ndarray
    s1: np.ndarray
    s2: np.ndarray


@dataclass(frozen=True)
class NavItem:
    """A mission place (waypoint or loiter) as drawn on the path plot.

    ``radius_m`` is the acceptance radius of a waypoint, the circle radius of a loiter.
    """

    seq: int
    kind: str
    north_m: float
    east_m: float
    radius_m: float


@dataclass(frozen=True)
class AnalysisResult:
    """Everything :func:`analyze_file` found in one MCAP file.

    Attributes
    ----------
    path : Path
        The file.
    label : str
        The file's stem (the row label of :func:`comparison_table`).
    scheme : str or None
        The control scheme (CTRL_SCHEME if logged, else from the file name).
    vehicle : VehicleParams
        Vehicle whose actuator limits define saturation.
    start_sim_s, end_sim_s : float
        Sim time of the mission start and of the last state sample (s).
    track, controls, sliding : TrackSeries, ControlSeries, SlidingSeries
        The time series of the window (times from the mission start).
    nav_items : tuple of NavItem
        The mission's waypoints and loiters (empty without a mission).
    kinematic_gains : dict
        ``kx, ky, lx, ly`` of the desired velocities (logged KIN_* or the defaults).
    summary : dict
        JSON-ready metrics (see the module docstring).
    """

    path: Path
    label: str
    scheme: str | None
    vehicle: VehicleParams
    start_sim_s: float
    end_sim_s: float
    track: TrackSeries
    controls: ControlSeries
    sliding: SlidingSeries
    nav_items: tuple[NavItem, ...]
    kinematic_gains: Mapping[str, float]
    summary: dict[str, Any] = field(repr=False)

    @property
    def display_name(self) -> str:
        """``label`` with the scheme, for legends: ``"run1 (tsmc)"``."""
        return f"{self.label} ({self.scheme})" if self.scheme else self.label

    def waypoint_circles(self) -> list[tuple[float, float, float]]:
        """(north, east, radius) of the mission's waypoints and loiters, for the path plot."""
        return [(it.north_m, it.east_m, it.radius_m) for it in self.nav_items]

    def columns(self) -> dict[str, np.ndarray]:
        """The track as the CSV-column arrays :mod:`experiments.plots` draws."""
        tr = self.track
        return {"t_s": tr.t_s, "x_m": tr.x_m, "y_m": tr.y_m, "psi_rad": tr.psi_rad,
                "u_m_s": tr.u_m_s, "v_m_s": tr.v_m_s, "r_rad_s": tr.r_rad_s,
                "xd_m": tr.xd_m, "yd_m": tr.yd_m}


# ------------------------------------------------------------------------- reading MCAP

@dataclass(frozen=True)
class _Channel:
    """Decoded messages of one channel in file order, with their log and receive times."""

    log_time_ns: np.ndarray
    publish_time_ns: np.ndarray
    messages: list


def _wanted(topic: str) -> bool:
    if topic in (TOPIC_STATE_POS, TOPIC_STATE_ATT, TOPIC_REFERENCE, TOPIC_HIL, TOPIC_NVF):
        return True
    m = _TOPIC_RE.match(topic)
    if m is None:
        return False
    name = m.group(3)
    if topic.startswith(_VEH) and name in _VEHICLE_TOPICS:
        return True
    return name in _MISSION_MSGS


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


def _read_indexed(f, summary, ids_: Mapping[int, str],
                  filters: Mapping[str, bytes]) -> dict[int, list]:
    """Payloads of channels ``ids_`` through the chunk message indexes.

    Only chunks holding a wanted channel are read and decompressed; the message index of
    each wanted channel gives the record offsets, so other channels' records are never
    parsed. Returns channel id -> list of (log times, publish times, joined JSON payloads).
    """
    from mcap.data_stream import ReadDataStream
    from mcap.records import Chunk

    out: dict[int, list] = {cid: [] for cid in ids_}
    for ci in summary.chunk_indexes:
        hits = [cid for cid in ci.message_index_offsets if cid in ids_]
        if not hits:
            continue
        f.seek(ci.chunk_start_offset)
        buf = f.read(ci.chunk_length + ci.message_index_length)
        if len(buf) < ci.chunk_length + ci.message_index_length or buf[0] != 0x06:
            raise _IndexMismatch("chunk")
        chunk = Chunk.read(ReadDataStream(io.BytesIO(memoryview(buf)[9:ci.chunk_length])))
        data = _decompress(chunk.compression, chunk.data, chunk.uncompressed_size)
        u8 = np.frombuffer(data, np.uint8)
        for cid in hits:
            off = ci.message_index_offsets[cid] - ci.chunk_start_offset
            if buf[off] != 0x07 or int.from_bytes(buf[off + 9:off + 11], "little") != cid:
                raise _IndexMismatch("message index")
            nbytes = int.from_bytes(buf[off + 11:off + 15], "little")
            pairs = np.frombuffer(buf, "<u8", count=nbytes // 8, offset=off + 15)
            offs = pairs[1::2].astype(np.int64)
            if offs.size == 0:
                continue
            if offs.max() + 31 > len(data) or np.any(u8[offs] != 0x05) or np.any(
                    (u8[offs + 9].astype(np.int64) | (u8[offs + 10].astype(np.int64) << 8))
                    != cid):
                raise _IndexMismatch("message record")
            lens = _u64_at(u8, offs + 1)
            log_t = _u64_at(u8, offs + 15)
            pub_t = _u64_at(u8, offs + 23)
            starts = (offs + 31).tolist()
            ends = (offs + 9 + lens).tolist()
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


_SHRINK = MappingProxyType({TOPIC_HIL: (b",0.0" * 14 + b"]", b"]")})
"""Byte replacements made before JSON decoding, for speed only: HIL_ACTUATOR_CONTROLS
channels 2..15 are unused and always 0.0 (:mod:`autopilot.link.hil`); dropping a run of
exactly those 14 trailing zeros leaves ``controls[0]`` and ``controls[1]`` as they were
(a message with other values is decoded in full) and halves the decoding time."""


def read_channels(path: Path, wanted: Callable[[str], bool] = _wanted,
                  filters: Mapping[str, bytes]
                  | Callable[[set[str]], Mapping[str, bytes]] | None = None
                  ) -> tuple[dict[str, _Channel], dict[str, dict[str, str]]]:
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
        Topic -> :class:`_Channel` (messages in file order).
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
    channels: dict[str, _Channel] = {}
    for topic, parts in raw.items():
        joined = b",".join(p[2] for p in parts)
        if topic in _SHRINK:
            joined = joined.replace(*_SHRINK[topic])
        try:
            messages = json.loads(b"[" + joined + b"]")
        except ValueError as exc:
            raise AnalysisError(f"{path}: channel {topic}: messages are not JSON ({exc})") \
                from None
        channels[topic] = _Channel(np.concatenate([p[0] for p in parts]),
                                   np.concatenate([p[1] for p in parts]), messages)
    return channels, metadata


# ------------------------------------------------------------------------- helpers

def _num(x: float | None) -> float | None:
    """JSON-ready number: None for None, NaN or inf."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def _rate_hz(t_s: np.ndarray) -> float | None:
    if len(t_s) < 2:
        return None
    d = float(np.median(np.diff(t_s)))
    return 1.0 / d if d > 0 else None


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


def _hermite(t: np.ndarray, t0, t1, p0, p1, v0, v1) -> tuple[np.ndarray, np.ndarray]:
    """Cubic Hermite value and derivative at ``t`` between (t0, p0, v0) and (t1, p1, v1)."""
    h = t1 - t0
    s = (t - t0) / h
    s2, s3 = s * s, s * s * s
    p = ((2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * h * v0
         + (-2 * s3 + 3 * s2) * p1 + (s3 - s2) * h * v1)
    v = ((6 * s2 - 6 * s) / h * p0 + (3 * s2 - 4 * s + 1) * v0
         + (-6 * s2 + 6 * s) / h * p1 + (3 * s2 - 2 * s) * v1)
    return p, v


def match_reference(t_state_us: np.ndarray, t_ref_us: np.ndarray, ref: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray]:
    """The reference at the state times: logged where the times match, else interpolated.

    Parameters
    ----------
    t_state_us : ndarray of int, shape (n,)
        State sample times (us).
    t_ref_us : ndarray of int, shape (m,)
        Reference sample times (us), strictly increasing.
    ref : ndarray, shape (m, 6)
        Columns xd, yd (m), vxd, vyd (m/s), axd, ayd (m/s^2).

    Returns
    -------
    values : ndarray, shape (n, 6)
        NaN where neither a sample of the same time nor two neighbours close enough
        (:data:`MAX_REF_GAP_PERIODS`) exist.
    interpolated : ndarray of bool, shape (n,)
    """
    n, m = len(t_state_us), len(t_ref_us)
    out = np.full((n, 6), np.nan)
    interp = np.zeros(n, dtype=bool)
    if m == 0 or n == 0:
        return out, interp
    i = np.searchsorted(t_ref_us, t_state_us)
    ic = np.minimum(i, m - 1)
    exact = t_ref_us[ic] == t_state_us
    out[exact] = ref[ic[exact]]
    if m >= 2:
        period = float(np.median(np.diff(t_ref_us)))
        cand = ~exact & (i > 0) & (i < m)
        i1 = i[cand]
        i0 = i1 - 1
        ok = (t_ref_us[i1] - t_ref_us[i0]) <= MAX_REF_GAP_PERIODS * period
        rows = np.flatnonzero(cand)[ok]
        i0, i1 = i0[ok], i1[ok]
        if rows.size:
            t = t_state_us[rows] * 1e-6
            t0, t1 = t_ref_us[i0] * 1e-6, t_ref_us[i1] * 1e-6
            for c_p, c_v in ((0, 2), (1, 3)):
                p, v = _hermite(t, t0, t1, ref[i0, c_p], ref[i1, c_p], ref[i0, c_v],
                                ref[i1, c_v])
                out[rows, c_p] = p
                out[rows, c_v] = v
            w = (t - t0) / (t1 - t0)
            for c in (4, 5):
                out[rows, c] = (1 - w) * ref[i0, c] + w * ref[i1, c]
            interp[rows] = True
    return out, interp


def _source(topic: str) -> tuple[int, int]:
    m = _TOPIC_RE.match(topic)
    return (int(m.group(1)), int(m.group(2))) if m else (-1, -1)


# ------------------------------------------------------------------------- events

@dataclass(frozen=True)
class _Start:
    t_us: int
    source: str


def _first_event_ns(channels: Mapping[str, _Channel]) -> tuple[int | None, str]:
    """Log time of the first AUTO+armed HEARTBEAT or 'mission started' text, and which."""
    best: tuple[int, str] | None = None
    hb = channels.get(_VEH + "HEARTBEAT")
    if hb is not None:
        for lt, m in zip(hb.log_time_ns.tolist(), hb.messages, strict=True):
            if m.get("custom_mode") == int(Mode.AUTO) and (m.get("base_mode") or 0) & ARMED:
                best = (lt, "HEARTBEAT in AUTO, armed")
                break
    st = channels.get(_VEH + "STATUSTEXT")
    if st is not None:
        for lt, m in zip(st.log_time_ns.tolist(), st.messages, strict=True):
            if str(m.get("text", "")).startswith("mission started"):
                if best is None or lt < best[0]:
                    best = (lt, "STATUSTEXT 'mission started'")
                break
    return (best[0], best[1]) if best else (None, "")


def _mission_start(channels, hil_t_us: np.ndarray, hil_mode: np.ndarray, step_us: int,
                   ref_t_us: np.ndarray, warnings: list[str]) -> _Start:
    event_ns, what = _first_event_ns(channels)
    flying = (hil_mode.astype(np.int64) & (ARMED | AUTO)) == (ARMED | AUTO)
    if event_ns is not None:
        event_us = event_ns // 1000
        if hil_t_us.size:
            cand = np.flatnonzero(flying & (hil_t_us >= event_us - 2 * step_us))
            if cand.size:
                return _Start(int(hil_t_us[cand[0]]),
                              f"first armed AUTO control step after the {what}")
        return _Start(int(event_us), what)
    if hil_t_us.size and flying.any():
        warnings.append("no AUTO HEARTBEAT or 'mission started' text in the log: the mission "
                        "start is the first armed AUTO control step")
        return _Start(int(hil_t_us[np.flatnonzero(flying)[0]]), "first armed AUTO control step")
    warnings.append("no mission start in the log (no AUTO HEARTBEAT, 'mission started' text "
                    "or armed AUTO control step): analysing from the first reference sample")
    return _Start(int(ref_t_us[0]), "first reference sample")


def _params(channels) -> list[tuple[int, str, float]]:
    """(log time ns, parameter id, value) of every PARAM_VALUE of the vehicle."""
    ch = channels.get(_VEH + "PARAM_VALUE")
    if ch is None:
        return []
    return [(lt, str(m.get("param_id", "")), m.get("param_value"))
            for lt, m in zip(ch.log_time_ns.tolist(), ch.messages, strict=True)]


def _param_at(params, name: str, t_ns: int) -> float | None:
    """The value in effect at ``t_ns``: the last one logged before, else the first after."""
    before = [v for lt, n, v in params if n == name and lt <= t_ns and v is not None]
    if before:
        return float(before[-1])
    after = [v for lt, n, v in params if n == name and v is not None]
    return float(after[0]) if after else None


def scheme_from_name(stem: str) -> str | None:
    """A scheme name that is a word of ``stem`` (``square_ftsmc_200hz`` -> ``ftsmc``)."""
    words = set(re.split(r"[^a-z0-9]+", stem.lower()))
    for s in SCHEMES:
        if s in words:
            return s
    return None


def _mission_items(channels, t_limit_ns: int, warnings: list[str]) -> list[dict] | None:
    """MISSION_ITEM_INT fields of the mission the vehicle held at ``t_limit_ns``.

    Uploads (MISSION_COUNT + MISSION_ITEM_INT from a ground station, then the vehicle's
    MISSION_ACK accepted), clears (MISSION_CLEAR_ALL + accepted ACK) and complete downloads
    (count and items sent by the vehicle) are replayed in receive order.
    """
    veh = (ids.VEHICLE_SYSID, ids.VEHICLE_COMPID)
    events = []
    for topic, ch in channels.items():
        m = _TOPIC_RE.match(topic)
        if m is None or m.group(3) not in _MISSION_MSGS:
            continue
        src = _source(topic)
        for lt, pt, msg in zip(ch.log_time_ns.tolist(), ch.publish_time_ns.tolist(),
                               ch.messages, strict=True):
            if (msg.get("mission_type") or 0) == MISSION_TYPE_MISSION:
                events.append((lt, pt, m.group(3), src, msg))
    events.sort(key=itemgetter(0, 1))
    pending: dict[tuple[int, int], tuple[str, int, dict]] = {}
    held: list[dict] | None = None
    later = 0
    for lt, _, name, src, msg in events:
        accepted: list[dict] | None = None
        if src == veh:
            if name == "MISSION_COUNT":
                pending[veh] = ("download", int(msg["count"]), {})
            elif name == "MISSION_ITEM_INT" and veh in pending:
                kind, count, items = pending[veh]
                items[int(msg["seq"])] = msg
                if len(items) == count:
                    accepted = [items[k] for k in range(count)]
                    del pending[veh]
            elif name == "MISSION_ACK" and msg.get("type") == MISSION_ACCEPTED:
                target = (msg.get("target_system"), msg.get("target_component"))
                op = pending.pop(target, None)
                if op is not None and op[0] == "clear":
                    accepted = []
                elif op is not None and op[0] == "upload" and len(op[2]) == op[1]:
                    accepted = [op[2][k] for k in range(op[1])]
        elif msg.get("target_system", 0) in (0, ids.VEHICLE_SYSID):
            if name == "MISSION_COUNT":
                pending[src] = ("upload", int(msg["count"]), {})
            elif name == "MISSION_ITEM_INT" and src in pending and pending[src][0] == "upload":
                pending[src][2][int(msg["seq"])] = msg
            elif name == "MISSION_CLEAR_ALL":
                pending[src] = ("clear", 0, {})
        if accepted is not None:
            if lt <= t_limit_ns:
                held = accepted
            else:
                later += 1
    if later:
        warnings.append(f"{later} mission change(s) after the start ignored: the analysis uses "
                        "the mission held at the start")
    return held


def _to_mission(items: list[dict], channels, vehicle: VehicleParams, warnings: list[str]
                ) -> Mission | None:
    origin = None
    ch = channels.get(_VEH + "GPS_GLOBAL_ORIGIN")
    if ch is not None and ch.messages:
        m = ch.messages[-1]
        try:
            origin = GeoOrigin(m["latitude"] / 1e7, m["longitude"] / 1e7)
        except (KeyError, TypeError, ValueError):
            origin = None
    fields = ("seq", "frame", "command", "current", "autocontinue", "x", "y", "mission_type")
    floats = ("param1", "param2", "param3", "param4", "z")
    try:
        conv = [MissionItemInt(**{k: int(it.get(k) or 0) for k in fields},
                               **{k: (math.nan if it.get(k) is None else float(it[k]))
                                  for k in floats}) for it in items]
        return mission_from_items(conv, origin, vehicle)
    except (ParameterError, ValueError, TypeError) as exc:
        warnings.append(f"the logged mission cannot be read ({exc}): no mission metrics")
        return None


# ------------------------------------------------------------------------- mission metrics

def _scan(start: int, n: int, test: Callable[[int, int], np.ndarray]) -> int:
    """First index ``>= start`` where ``test(i, j)`` (a boolean array for ``[i, j)``) holds,
    or -1; blocks grow geometrically, so the cost is proportional to the distance scanned."""
    i, block = start, 4096
    while i < n:
        j = min(n, i + block)
        hit = np.flatnonzero(test(i, j))
        if hit.size:
            return i + int(hit[0])
        i, block = j, min(2 * block, 1 << 20)
    return -1


def _within(x: np.ndarray, y: np.ndarray, north: float, east: float, radius: float
            ) -> Callable[[int, int], np.ndarray]:
    """Block test ``distance to (north, east) <= radius`` (NaN positions: never)."""
    r2 = radius * radius
    return lambda i, j: (x[i:j] - north) ** 2 + (y[i:j] - east) ** 2 <= r2


def _reference_passages(mission: Mission, first_item: int, tr_t, xd, yd
                        ) -> dict[int, float]:
    """Time the reference passes each waypoint: its closest sample on the first visit
    within the acceptance radius after the previous waypoint's passage; ``inf`` for the
    first waypoint not passed before the data ends (its leg lasts to the end)."""
    out: dict[int, float] = {}
    start, n = 0, len(tr_t)
    for seq in range(first_item, len(mission.items)):
        item = mission.items[seq]
        if not isinstance(item, Waypoint):
            continue
        inside = _within(xd, yd, item.north_m, item.east_m, item.acceptance_radius_m)
        i0 = _scan(start, n, inside)
        if i0 < 0:
            out[seq] = math.inf      # not passed by the end of the data: still being flown
            break
        i1 = _scan(i0, n, lambda i, j, f=inside: ~f(i, j))
        i1 = n if i1 < 0 else i1
        k = i0 + int(np.argmin(np.hypot(xd[i0:i1] - item.north_m, yd[i0:i1] - item.east_m)))
        out[seq] = float(tr_t[k])
        start = k
    return out


def _legs(mission: Mission, first_item: int, passages: Mapping[int, float],
          completed: Mapping[int, float], t, xd, yd) -> list[Leg]:
    """Straight legs between consecutive places with their flying windows (s)."""
    legs: list[Leg] = []
    finite = np.flatnonzero(np.isfinite(xd))
    if finite.size == 0:
        return legs
    prev: tuple[float, float, float] | None = (float(xd[finite[0]]), float(yd[finite[0]]),
                                               float(t[finite[0]]))
    for seq in range(first_item, len(mission.items)):
        item = mission.items[seq]
        if isinstance(item, Waypoint):
            if seq not in passages or prev is None:
                break
            legs.append(Leg(seq, prev[0], prev[1], item.north_m, item.east_m, prev[2],
                            passages[seq]))
            if not math.isfinite(passages[seq]):
                break
            prev = (item.north_m, item.east_m, passages[seq])
        elif isinstance(item, Loiter):
            done = completed.get(seq)
            if done is None:
                break
            k = int(np.searchsorted(t, done))
            k = min(k, len(t) - 1)
            if not math.isfinite(xd[k]):
                break
            prev = (float(xd[k]), float(yd[k]), done)
    return legs


def arrivals_from_positions(mission: Mission, first_item: int, t_s: np.ndarray,
                            x_m: np.ndarray, y_m: np.ndarray
                            ) -> tuple[dict[int, float], dict[int, float]]:
    """When each item was reached and completed, by the autopilot's own rules.

    :class:`autopilot.mission.MissionProgress` (loiter acceptance 2 m, as the autopilot) is
    updated with the positions from ``first_item`` on, exactly as the autopilot does at
    every control step, except that while a waypoint is current the samples before the
    first one within its radius are skipped (an update changes nothing there).

    Parameters
    ----------
    mission : Mission
    first_item : int
        Seq of the item current at the first sample.
    t_s, x_m, y_m : ndarray, shape (n,)
        Sample times (s) and positions north, east (m).

    Returns
    -------
    reached, completed : dict
        seq -> time (s) of the arrival and of the completion.
    """
    progress = MissionProgress(mission, first_item,
                               loiter_acceptance_m=DEFAULT_ACCEPTANCE_RADIUS_M)
    tl, xl, yl = t_s.tolist(), x_m.tolist(), y_m.tolist()
    i, n = 0, len(tl)
    while i < n and not progress.finished:
        item = mission.items[progress.current]
        if isinstance(item, Waypoint):
            # radius widened by 1e-9: rounding of the squared test never skips the sample
            # that the tracker's own hypot test accepts
            i = _scan(i, n, _within(x_m, y_m, item.north_m, item.east_m,
                                    item.acceptance_radius_m * (1 + 1e-9) + 1e-12))
            if i < 0:
                break
        progress.update(tl[i], xl[i], yl[i])
        i += 1
    return progress.reached_times, progress.completed_times


def _arrivals_resynced(mission: Mission, first_item: int, t: np.ndarray, x: np.ndarray,
                       y: np.ndarray, logged: Mapping[int, float]
                       ) -> tuple[dict[int, float], dict[int, float], dict[int, tuple]]:
    """:func:`arrivals_from_positions`, resumed past arrivals that fell in lost data.

    When the vehicle passed a waypoint's circle during a gap of lost states the tracker
    stops there. If that waypoint's MISSION_ITEM_REACHED was logged, tracking resumes from
    the next item at its time; if not but a later item's was, the waypoint was reached in
    lost data (the autopilot never skips an item): it is reported ``lost`` with the gap
    (start, end in s) in which the vehicle came closest to it, and tracking resumes after
    that gap. Returns (reached, completed, lost).
    """
    items = mission.items
    nav = [s for s in range(first_item, len(items)) if isinstance(items[s], Waypoint | Loiter)]
    reached: dict[int, float] = {}
    completed: dict[int, float] = {}
    lost: dict[int, tuple[float, float]] = {}
    seq0, i0 = first_item, 0
    while seq0 < len(items) and i0 < len(t):
        r, c = arrivals_from_positions(mission, seq0, t[i0:], x[i0:], y[i0:])
        reached.update(r)
        completed.update(c)
        pending = [s for s in nav if s >= seq0 and s not in reached]
        if not pending or not isinstance(items[pending[0]], Waypoint):
            break
        k = pending[0]
        if k in logged:
            resume = logged[k]
        else:
            later = [logged[s] for s in logged if s > k]
            if not later:
                break
            known = [v for v in reached.values() if v <= min(later)]
            lo_t, hi_t = (max(known) if known else t[i0]), min(later)
            d = np.hypot(x - items[k].north_m, y - items[k].east_m)
            dt = np.diff(t)
            step = float(np.median(dt))
            gaps = np.flatnonzero((dt > 1.5 * step) & (t[:-1] >= lo_t) & (t[1:] <= hi_t))
            if gaps.size == 0:
                break
            g = int(gaps[np.argmin(np.minimum(d[gaps], d[gaps + 1]))])
            lost[k] = (float(t[g]), float(t[g + 1]))
            resume = float(t[g + 1])
        seq0, i0 = k + 1, int(np.searchsorted(t, resume))
    return reached, completed, lost


def _first_item(channels, start_ns: int, mission: Mission) -> int:
    """Seq of the item flown first: the vehicle's first MISSION_CURRENT from the start on
    (sent at 1 Hz and at every change), else 0."""
    ch = channels.get(_VEH + "MISSION_CURRENT")
    first = 0
    if ch is not None:
        after = np.flatnonzero(ch.log_time_ns >= start_ns)
        if after.size:
            first = int(ch.messages[after[0]].get("seq", 0))
    return first if 0 <= first < len(mission.items) else 0


def _mission_metrics(mission: Mission, channels, start_ns: int, end_ns: int,
                     tr: TrackSeries) -> tuple[dict[str, Any], list[Leg], list[NavItem]]:
    first = _first_item(channels, start_ns, mission)
    t, x, y = tr.t_s, tr.x_m, tr.y_m
    logged: dict[int, float] = {}
    ch = channels.get(_VEH + "MISSION_ITEM_REACHED")
    if ch is not None:
        for lt, m in zip(ch.log_time_ns.tolist(), ch.messages, strict=True):
            if start_ns <= lt <= end_ns:
                logged.setdefault(int(m.get("seq", -1)), (lt - start_ns) / 1e9)
    computed, completed, lost = _arrivals_resynced(mission, first, t, x, y, logged)
    passages = _reference_passages(mission, first, t, tr.xd_m, tr.yd_m)
    step = float(np.median(np.diff(t))) if len(t) > 1 else math.inf

    def gap_before(t_arr: float | None) -> float | None:
        if t_arr is None:
            return None
        i = int(np.searchsorted(t, t_arr - 1e-9))
        if 0 < i < len(t) and t[i] - t[i - 1] > 1.5 * step:
            return float(t[i] - t[i - 1])
        return None

    items, nav = [], []
    for seq, item in enumerate(mission.items):
        if not isinstance(item, Waypoint | Loiter):
            continue
        if isinstance(item, Loiter):
            d = np.abs(np.hypot(x - item.north_m, y - item.east_m) - item.radius_m)
            radius, circle = DEFAULT_ACCEPTANCE_RADIUS_M, item.radius_m
        else:
            d = np.sqrt(np.min((x - item.north_m) ** 2 + (y - item.east_m) ** 2)) \
                if len(x) else np.empty(0)
            radius = circle = item.acceptance_radius_m
        nav.append(NavItem(seq, item.kind, item.north_m, item.east_m, circle))
        if seq < first:
            continue
        a_log, a_pos = logged.get(seq), computed.get(seq)
        arrival = a_log if a_log is not None else a_pos
        items.append({
            "seq": seq, "kind": item.kind, "north_m": item.north_m, "east_m": item.east_m,
            "acceptance_radius_m": radius,
            "arrival_s": _num(arrival),
            "arrival_source": ("MISSION_ITEM_REACHED" if a_log is not None
                               else "positions" if a_pos is not None
                               else "lost" if seq in lost else None),
            "arrival_logged_s": _num(a_log), "arrival_from_position_s": _num(a_pos),
            "arrival_after_gap_s": gap_before(a_pos) if a_log is None else None,
            "arrival_lost_within_s": list(lost[seq]) if seq in lost else None,
            "completed_s": _num(completed.get(seq) if isinstance(item, Loiter) else arrival),
            "reference_passage_s": _num(passages.get(seq)),
            "closest_m": _num(float(np.min(d))) if np.size(d) else None,
            "reached": arrival is not None or seq in lost})
    legs = _legs(mission, first, passages, completed, t, tr.xd_m, tr.yd_m)
    last = items[-1] if items else None
    flown = None
    if last is not None and last["reached"]:
        flown = last["completed_s"] if last["completed_s"] is not None else last["arrival_s"]
    texts = channels.get(_VEH + "STATUSTEXT")
    complete_s = None
    if texts is not None:
        for lt, m in zip(texts.log_time_ns.tolist(), texts.messages, strict=True):
            if lt >= start_ns and str(m.get("text", "")).startswith("mission complete"):
                complete_s = (lt - start_ns) / 1e9
                break
    out = {
        "first_item": first,
        "items": items,
        "all_reached": bool(items) and all(it["reached"] for it in items),
        "mission_time_flown_s": _num(flown),
        "mission_complete_s": _num(complete_s),
        "arrival_logged_vs_position_max_s": _num(max(
            (abs(logged[s] - computed[s]) for s in logged if s in computed), default=None)),
    }
    return out, legs, nav


# ------------------------------------------------------------------------- analysis

def _state(channels, path: Path) -> tuple[np.ndarray, np.ndarray]:
    """(time us, columns x, y, psi, u, v, r) of the sim's state samples, time-ordered."""
    pos = _array(channels[TOPIC_STATE_POS].messages, ("time_boot_ms", "x", "y", "vx", "vy"))
    att = _array(channels[TOPIC_STATE_ATT].messages, ("time_boot_ms", "yaw", "yawspeed"))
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


def _named_values(channels, names: Sequence[str]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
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
    """The ``filters`` of :func:`read_channels` that :func:`analyze_file` uses: with HIL
    controls in ``topics``, decode only the NAMED_VALUE_FLOATs named ``s...`` (s1, s2; the
    autopilot's others are tau_u, tau_r); without, all of them."""
    return {TOPIC_NVF: b'"name":"s'} if TOPIC_HIL in topics else {}


def _missing(channels) -> list[str]:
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


def _gaps(t_us: np.ndarray) -> tuple[int, int, float]:
    """(number of gaps, missing steps, step s) of a sample time series."""
    if t_us.size < 2:
        return 0, 0, math.nan
    d = np.diff(t_us)
    step = float(np.median(d))
    big = d > 1.5 * step
    return int(big.sum()), int(np.sum(np.rint(d[big] / step) - 1)), step * 1e-6


def analyze_file(path: str | Path, vehicle: VehicleParams | str | Path | None = None,
                 end: str = "log") -> AnalysisResult:
    """Analyse one MCAP log of a SITL run (see the module docstring for the definitions).

    Parameters
    ----------
    path : str or Path
        MCAP file written by ``auv-gcs log``.
    vehicle : VehicleParams, str or Path, optional
        Vehicle (object, shipped name or YAML path) whose ``tau_u_max_N`` /
        ``tau_r_max_Nm`` define saturation; default ``remus100-paper`` (no limits).
    end : {"log", "auto"}
        End of the window: the end of the log (default), or the last control step before
        the vehicle left armed AUTO (disarmed, another mode), if it did.

    Returns
    -------
    AnalysisResult

    Raises
    ------
    AnalysisError
        Missing file, not an MCAP file, or the needed channels are missing (the message
        names the file and the channels); a vehicle that cannot be loaded.
    """
    path = Path(path)
    if end not in WINDOW_ENDS:
        raise AnalysisError(f"end: expected one of {list(WINDOW_ENDS)}, got {end!r}")
    if not isinstance(vehicle, VehicleParams):
        try:
            vehicle = load_vehicle(vehicle if vehicle is not None else DEFAULT_VEHICLE)
        except ParameterError as exc:
            raise AnalysisError(f"vehicle: {exc}") from None
    channels, metadata = read_channels(path, filters=decode_filters)
    missing = _missing(channels)
    if missing:
        raise AnalysisError(f"{path}: cannot analyse, missing " + "; ".join(missing))
    warnings: list[str] = []

    # state, controls, reference ------------------------------------------------------
    st_us, st = _state(channels, path)
    if st_us.size < 2:
        raise AnalysisError(f"{path}: fewer than two sim state samples")
    step_us = int(np.median(np.diff(st_us)))
    if TOPIC_HIL in channels:
        h = channels[TOPIC_HIL].messages
        hrows = np.column_stack([
            _array(h, ("time_usec",))[:, 0],
            np.array([m["controls"][0] for m in h], dtype=float),
            np.array([m["controls"][1] for m in h], dtype=float),
            _array(h, ("mode",))[:, 0]]) if h else np.empty((0, 4))
        hrows = hrows[_unique_by_time(hrows[:, 0])]
        hil_t_us = np.rint(hrows[:, 0]).astype(np.int64)
        hil_mode = hrows[:, 3]
    else:
        hrows = None
        hil_t_us, hil_mode = np.empty(0, np.int64), np.empty(0)
    pt = _array(channels[TOPIC_REFERENCE].messages,
                ("time_boot_ms", "x", "y", "vx", "vy", "afx", "afy"))
    pt = pt[_unique_by_time(pt[:, 0])]
    pt_us = np.rint(pt[:, 0] * 1000).astype(np.int64)

    start = _mission_start(channels, hil_t_us, hil_mode, step_us, pt_us, warnings)
    start_us = start.t_us
    start_ns = start_us * 1000
    win = st_us >= start_us
    if win.sum() < 2:
        raise AnalysisError(f"{path}: fewer than two sim state samples after the mission "
                            f"start at {start_us / 1e6:.3f} s")
    flying = (hil_mode.astype(np.int64) & (ARMED | AUTO)) == (ARMED | AUTO)
    left = np.flatnonzero((hil_t_us >= start_us) & ~flying)
    left_us = int(hil_t_us[left[0]]) if left.size else None
    if end == "auto" and left_us is not None:
        win &= st_us < left_us
        if win.sum() < 2:
            raise AnalysisError(f"{path}: fewer than two sim state samples in armed AUTO")
    st_us, st = st_us[win], st[win]
    end_us = int(st_us[-1])
    end_ns = end_us * 1000
    t = (st_us - start_us) * 1e-6
    pt_win = (pt_us >= start_us) & (pt_us <= end_us)
    ref, interp = match_reference(st_us, pt_us[pt_win], pt[pt_win, 1:])
    if not np.isfinite(ref[:, 0]).any():
        raise AnalysisError(f"{path}: no reference sample (POSITION_TARGET_LOCAL_NED) after "
                            f"the mission start at {start_us / 1e6:.3f} s")
    pe = metrics.position_error(st[:, 0], st[:, 1], ref[:, 0], ref[:, 1])

    # controls ------------------------------------------------------------------------
    if hrows is not None:
        cw = (hil_t_us >= start_us) & (hil_t_us <= end_us)
        controls = ControlSeries((hil_t_us[cw] - start_us) * 1e-6,
                                 hrows[cw, 1] * hil.TAU_U_FULL_SCALE_N,
                                 hrows[cw, 2] * hil.TAU_R_FULL_SCALE_NM, "HIL_ACTUATOR_CONTROLS")
    else:
        nv = _named_values(channels, ("tau_u", "tau_r"))
        tu, vu = nv["tau_u"]
        tr_, vr = nv["tau_r"]
        common, iu, ir = np.intersect1d(tu, tr_, assume_unique=True, return_indices=True)
        cw = (common >= start_us) & (common <= end_us)
        controls = ControlSeries((common[cw] - start_us) * 1e-6, vu[iu][cw], vr[ir][cw],
                                 "NAMED_VALUE_FLOAT")
    nv = _named_values(channels, ("s1", "s2"))
    if "s1" in nv and "s2" in nv:
        common, i1, i2 = np.intersect1d(nv["s1"][0], nv["s2"][0], assume_unique=True,
                                        return_indices=True)
        sw = (common >= start_us) & (common <= end_us)
        sliding = SlidingSeries((common[sw] - start_us) * 1e-6, nv["s1"][1][i1][sw],
                                nv["s2"][1][i2][sw])
    else:
        warnings.append("no NAMED_VALUE_FLOAT s1/s2 in the log: no reaching times")
        sliding = SlidingSeries(np.empty(0), np.empty(0), np.empty(0))

    # parameters, scheme --------------------------------------------------------------
    params = _params(channels)
    scheme, scheme_source = None, None
    code = _param_at(params, "CTRL_SCHEME", start_ns)
    if code is not None and 0 <= int(code) < len(SCHEMES):
        scheme, scheme_source = SCHEMES[int(code)], "CTRL_SCHEME"
        values = {v for lt, n, v in params if n == "CTRL_SCHEME" and start_ns <= lt <= end_ns}
        if len(values | {code}) > 1:
            warnings.append("CTRL_SCHEME changed during the window: the scheme is the one at "
                            "the start")
    else:
        scheme = scheme_from_name(path.stem)
        scheme_source = "file name" if scheme else None
    phi, phi_source = DEFAULT_PHI, "default"
    if scheme is not None:
        v = _param_at(params, f"{scheme.upper()}_PHI", start_ns)
        if v is not None and v > 0:
            phi, phi_source = v, f"{scheme.upper()}_PHI"
    kin = {}
    for k, default in (("kx", 0.5), ("ky", 0.5), ("lx", 2.0), ("ly", 2.0)):
        v = _param_at(params, f"KIN_{k.upper()}", start_ns)
        kin[k] = v if v is not None else default

    # mission -------------------------------------------------------------------------
    track = TrackSeries(t, st[:, 0], st[:, 1], st[:, 2], st[:, 3], st[:, 4], st[:, 5],
                        ref[:, 0], ref[:, 1], ref[:, 2], ref[:, 3], ref[:, 4], ref[:, 5],
                        interp, pe, np.full(len(t), np.nan))
    mission_summary: dict[str, Any] = {"first_item": None, "items": [], "all_reached": False,
                                       "mission_time_flown_s": None, "mission_complete_s": None,
                                       "arrival_logged_vs_position_max_s": None}
    nav: list[NavItem] = []
    mission = None
    raw_items = _mission_items(channels, start_ns, warnings)
    if raw_items:
        mission = _to_mission(raw_items, channels, vehicle, warnings)
    elif raw_items is None:
        warnings.append("no accepted mission upload in the log: no arrival or cross-track "
                        "metrics")
    if mission is not None:
        mission_summary, legs, nav = _mission_metrics(mission, channels, start_ns, end_ns,
                                                      track)
        xt = np.full(len(t), np.nan)
        for leg in legs:
            m = (t >= leg.t_start_s) & (t < leg.t_end_s)
            if np.any(m):
                xt[m] = leg.cross_track(track.x_m[m], track.y_m[m])
        track = dataclasses.replace(track, cross_track_m=xt)
    xt_f = track.cross_track_m[np.isfinite(track.cross_track_m)]

    # summary -------------------------------------------------------------------------
    has_ref = np.isfinite(pe)
    late = has_ref & (t >= SETTLE_S)
    gaps, lost, _ = _gaps(st_us)
    if gaps:
        warnings.append(f"{lost} sim state steps missing in {gaps} gaps (lost by the logger?)")
    if left_us is not None and end == "log":
        warnings.append(f"the vehicle left armed AUTO at {(left_us - start_us) * 1e-6:.3f} s "
                        "(window kept to the end of the log; end='auto' stops there)")
    stats = metadata.get("auv-gcs.log.stats", {})
    cu, cr = controls.tau_u_N, controls.tau_r_Nm
    ct = controls.t_s
    summary: dict[str, Any] = {
        "file": str(path),
        "label": path.stem,
        "scheme": scheme,
        "scheme_source": scheme_source,
        "vehicle": vehicle.name,
        "tau_u_max_N": vehicle.tau_u_max_N,
        "tau_r_max_Nm": vehicle.tau_r_max_Nm,
        "phi": phi,
        "phi_source": phi_source,
        "start_sim_s": start_us * 1e-6,
        "start_source": start.source,
        "end_sim_s": end_us * 1e-6,
        "end_rule": end,
        "left_auto_s": _num((left_us - start_us) * 1e-6) if left_us is not None else None,
        "duration_s": (end_us - start_us) * 1e-6,
        "state_samples": int(len(t)),
        "state_rate_hz": _num(_rate_hz(t)),
        "state_gaps": gaps,
        "state_missing_steps": lost,
        "reference_rate_hz": _num(_rate_hz(pt_us[pt_win] * 1e-6)),
        "reference_matched": int(np.sum(has_ref & ~interp)),
        "reference_interpolated": int(np.sum(has_ref & interp)),
        "reference_missing": int(np.sum(~has_ref)),
        "reference_method": ("logged at every state sample" if not np.any(interp) else
                             "cubic Hermite interpolation (positions, velocities) between the "
                             "logged samples where none has the state's time"),
        "controls_source": controls.source,
        "controls_rate_hz": _num(_rate_hz(ct)),
        "sliding_rate_hz": _num(_rate_hz(sliding.t_s)),
        "tracking_rms_m": _num(metrics.rms(pe[has_ref])),
        "tracking_max_m": _num(metrics.max_abs(pe[has_ref])),
        "tracking_rms_after_10s_m": _num(metrics.rms(pe[late])),
        "tracking_max_after_10s_m": _num(metrics.max_abs(pe[late])),
        "cross_track_rms_m": _num(metrics.rms(xt_f)),
        "cross_track_max_m": _num(metrics.max_abs(xt_f)),
        "cross_track_samples": int(xt_f.size),
        **mission_summary,
        "s1_reach_s": metrics.first_time_within(sliding.t_s, sliding.s1, phi),
        "s2_reach_s": metrics.first_time_within(sliding.t_s, sliding.s2, phi),
        "max_abs_tau_u_N": _num(metrics.max_abs(cu)),
        "max_abs_tau_r_Nm": _num(metrics.max_abs(cr)),
        "effort_tau_u_N2s": metrics.control_effort(ct, cu),
        "effort_tau_r_N2m2s": metrics.control_effort(ct, cr),
        "tv_tau_u_N": metrics.total_variation(cu),
        "tv_tau_r_Nm": metrics.total_variation(cr),
        "saturation_share_tau_u": metrics.saturation_share(cu, vehicle.tau_u_max_N),
        "saturation_share_tau_r": metrics.saturation_share(cr, vehicle.tau_r_max_Nm),
        "log_messages": int(stats["messages"]) if "messages" in stats else None,
        "log_seq_gaps": int(stats["seq_gaps"]) if "seq_gaps" in stats else None,
        "warnings": warnings,
    }
    return AnalysisResult(path=path, label=path.stem, scheme=scheme, vehicle=vehicle,
                          start_sim_s=start_us * 1e-6, end_sim_s=end_us * 1e-6, track=track,
                          controls=controls, sliding=sliding, nav_items=tuple(nav),
                          kinematic_gains=kin, summary=summary)


def analyze_files(paths: Iterable[str | Path], vehicle: VehicleParams | str | None = None,
                  end: str = "log") -> list[AnalysisResult]:
    """:func:`analyze_file` of each path (the vehicle loaded once)."""
    if not isinstance(vehicle, VehicleParams):
        try:
            vehicle = load_vehicle(vehicle if vehicle is not None else DEFAULT_VEHICLE)
        except ParameterError as exc:
            raise AnalysisError(f"vehicle: {exc}") from None
    return [analyze_file(p, vehicle, end) for p in paths]


# ------------------------------------------------------------------------- reports

def _fmt(v: Any, spec: str = ".3g") -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return format(v, spec)
    return str(v)


TABLE_COLUMNS: tuple[tuple[str, Callable[[dict], str]], ...] = (
    ("run", lambda s: s["label"]),
    ("scheme", lambda s: _fmt(s["scheme"])),
    ("reached", lambda s: f"{sum(1 for it in s['items'] if it['reached'])}/{len(s['items'])}"
     if s["items"] else "-"),
    ("mission time (s)", lambda s: _fmt(s["mission_time_flown_s"], ".2f")),
    ("tracking RMS / max (m)",
     lambda s: f"{_fmt(s['tracking_rms_m'])} / {_fmt(s['tracking_max_m'])}"),
    ("after 10 s RMS / max (m)",
     lambda s: f"{_fmt(s['tracking_rms_after_10s_m'])} / {_fmt(s['tracking_max_after_10s_m'])}"),
    ("cross-track RMS / max (m)",
     lambda s: f"{_fmt(s['cross_track_rms_m'])} / {_fmt(s['cross_track_max_m'])}"),
    ("S1 / S2 reach (s)", lambda s: f"{_fmt(s['s1_reach_s'])} / {_fmt(s['s2_reach_s'])}"),
    ("effort u (N^2 s) / r (N^2 m^2 s)",
     lambda s: f"{_fmt(s['effort_tau_u_N2s'])} / {_fmt(s['effort_tau_r_N2m2s'])}"),
    ("TV u (N) / r (N m)", lambda s: f"{_fmt(s['tv_tau_u_N'])} / {_fmt(s['tv_tau_r_Nm'])}"),
    ("saturated u / r (%)", lambda s: f"{100 * s['saturation_share_tau_u']:.1f} / "
                                      f"{100 * s['saturation_share_tau_r']:.1f}"),
)
"""(header, cell of a summary) of each column of :func:`comparison_table`."""


def comparison_table(results: Sequence[AnalysisResult]) -> str:
    """One Markdown table row per run (label = file stem) with the headline metrics."""
    rows = [[head for head, _ in TABLE_COLUMNS]]
    rows += [[cell(r.summary) for _, cell in TABLE_COLUMNS] for r in results]
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    lines = ["| " + " | ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)) + " |"
             for row in rows]
    lines.insert(1, "|" + "|".join("-" * (w + 2) for w in widths) + "|")
    return "\n".join(lines)


def format_report(result: AnalysisResult) -> str:
    """A multi-line text report of one run: the windows, every item, the metrics."""
    s = result.summary
    lines = [f"{s['file']}: {_fmt(s['scheme'])} (scheme from {_fmt(s['scheme_source'])}), "
             f"vehicle {s['vehicle']}",
             f"  window: sim {s['start_sim_s']:.3f} s ({s['start_source']}) to "
             f"{s['end_sim_s']:.3f} s, {s['duration_s']:.2f} s, {s['state_samples']} states at "
             f"{_fmt(s['state_rate_hz'], '.0f')} Hz",
             f"  reference {_fmt(s['reference_rate_hz'], '.0f')} Hz: {s['reference_matched']} "
             f"samples matched, {s['reference_interpolated']} interpolated, "
             f"{s['reference_missing']} without; controls from {s['controls_source']} at "
             f"{_fmt(s['controls_rate_hz'], '.0f')} Hz; S1/S2 at "
             f"{_fmt(s['sliding_rate_hz'], '.0f')} Hz, phi {s['phi']:g} ({s['phi_source']})"]
    for it in s["items"]:
        arr = _fmt(it["arrival_s"], ".3f")
        lines.append(f"  item {it['seq']:3d} {it['kind']:8s} reached {arr:>9s} s "
                     f"({_fmt(it['arrival_source'])}; from positions "
                     f"{_fmt(it['arrival_from_position_s'], '.3f')} s)  closest "
                     f"{_fmt(it['closest_m'], '.3f')} m (radius {it['acceptance_radius_m']:g})")
    for key in ("all_reached", "mission_time_flown_s", "tracking_rms_m", "tracking_max_m",
                "tracking_rms_after_10s_m", "tracking_max_after_10s_m", "cross_track_rms_m",
                "cross_track_max_m", "s1_reach_s", "s2_reach_s", "max_abs_tau_u_N",
                "max_abs_tau_r_Nm", "effort_tau_u_N2s", "effort_tau_r_N2m2s", "tv_tau_u_N",
                "tv_tau_r_Nm", "saturation_share_tau_u", "saturation_share_tau_r"):
        lines.append(f"  {key:26s} {_fmt(s.get(key), '.4g')}")
    for w in s["warnings"]:
        lines.append(f"  warning: {w}")
    return "\n".join(lines)


# ------------------------------------------------------------------------- plots

MAX_PLOT_POINTS = 20_000
"""Series longer than this are decimated (every k-th sample) for the figures."""


def _every(n: int) -> int:
    return max(1, math.ceil(n / MAX_PLOT_POINTS))


def velocity_errors(result: AnalysisResult, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Surge and sway velocity errors ``eu = u - ud``, ``ev = v - vd`` (m/s) at the state
    samples of times ``t_s`` (desired velocities of eq. (9) with the logged or default KIN_*
    gains, :func:`autopilot.control.laws.kinematics`); NaN without a state or reference."""
    from autopilot.control.gains import KinematicGains
    from autopilot.control.laws import kinematics
    from autopilot.control.reference import RefSample

    tr = result.track
    k = KinematicGains(**result.kinematic_gains)
    idx = np.searchsorted(tr.t_s, t_s - 1e-9)
    eu = np.full(len(t_s), np.nan)
    ev = np.full(len(t_s), np.nan)
    for j, i in enumerate(idx.tolist()):
        if i >= tr.n or abs(tr.t_s[i] - t_s[j]) > 1e-6 or not math.isfinite(tr.xd_m[i]):
            continue
        ref = RefSample(tr.xd_m[i], tr.yd_m[i], tr.vxd_m_s[i], tr.vyd_m_s[i], tr.axd_m_s2[i],
                        tr.ayd_m_s2[i], 0.0, 0.0)
        x = (tr.x_m[i], tr.y_m[i], tr.psi_rad[i], tr.u_m_s[i], tr.v_m_s[i], tr.r_rad_s[i])
        kk = kinematics(k, result.vehicle, ref, x)
        eu[j], ev[j] = kk.eu, kk.ev
    return eu, ev


def write_plots(results: Sequence[AnalysisResult], out_dir: str | Path,
                prefix: str | None = None) -> list[Path]:
    """Figures of the runs overlaid, as PNG files in ``out_dir``.

    ``PREFIX_path.png`` (paths, the first run's reference, waypoints with acceptance
    circles), ``_states``, ``_position_errors`` (x - xd, y - yd), ``_controls`` (with the
    vehicle's limits dotted) and ``_sliding`` (eu, ev, S1, S2) against time. ``prefix``
    defaults to the file stem of a single run, ``comparison`` for several.

    Returns
    -------
    list of Path
        The files written.
    """
    from experiments import plots

    if not results:
        return []
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    prefix = prefix or (results[0].label if len(results) == 1 else "comparison")
    tracks, ctrls, slides = [], [], []
    for r in results:
        name = r.display_name
        k = _every(r.track.n)
        tracks.append((name, {key: v[::k] for key, v in r.columns().items()}))
        k = _every(len(r.controls.t_s))
        ctrls.append((name, {"t_s": r.controls.t_s[::k], "tau_u_N": r.controls.tau_u_N[::k],
                             "tau_r_Nm": r.controls.tau_r_Nm[::k]}))
        k = _every(len(r.sliding.t_s))
        ts = r.sliding.t_s[::k]
        eu, ev = velocity_errors(r, ts)
        slides.append((name, {"t_s": ts, "eu_m_s": eu, "ev_m_s": ev, "s1": r.sliding.s1[::k],
                              "s2": r.sliding.s2[::k]}))
    title = results[0].display_name if len(results) == 1 else f"{len(results)} runs"
    veh = results[0].vehicle
    return [
        plots.plot_path(tracks, out / f"{prefix}_path.png", f"{title}: path",
                        results[0].waypoint_circles()),
        plots.plot_states(tracks, out / f"{prefix}_states.png", f"{title}: states"),
        plots.plot_position_errors(tracks, out / f"{prefix}_position_errors.png",
                                   f"{title}: position errors"),
        plots.plot_controls(ctrls, out / f"{prefix}_controls.png", f"{title}: controls",
                            veh.tau_u_max_N, veh.tau_r_max_Nm),
        plots.plot_velocity_errors(slides, out / f"{prefix}_sliding.png",
                                   f"{title}: velocity errors, sliding variables"),
    ]


__all__ = [
    "AnalysisError", "AnalysisResult", "ControlSeries", "NavItem", "SlidingSeries",
    "TrackSeries", "analyze_file", "analyze_files", "arrivals_from_positions",
    "comparison_table", "decode_filters", "format_report", "match_reference", "read_channels",
    "scheme_from_name", "velocity_errors", "write_plots",
]
