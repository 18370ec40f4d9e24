"""Stage 3 of ``auv-gcs analyze``: the mission window, the mission flown and its arrivals.

The analysis window
-------------------
From the start of the mission to the end of the log. The start event is the vehicle's
first HEARTBEAT in AUTO (custom_mode :attr:`Mode.AUTO <autopilot.vehicle.modes.Mode>`)
while armed, or its STATUSTEXT 'mission started', whichever is logged first. Its log time is
the logger's sim clock (the state the vehicle had answered, or the next one), so it is
refined to the first control step flown: the first HIL_ACTUATOR_CONTROLS whose ``mode`` has
MAV_MODE_FLAG_SAFETY_ARMED and MAV_MODE_FLAG_AUTO_ENABLED, searched from two steps before
the event (:func:`mission_start`). Without controls, the event itself; without any event,
the first reference sample (with a warning). With ``end="auto"`` the window ends at the last
control step before the vehicle left armed AUTO (disarmed, LOITER ...,
:func:`left_auto_us`), if it did; by default it runs to the end of the log, with a warning
(``left_auto_s``), since a disarmed tail adds zero controls and no reference. Result times
``t_s`` are seconds from that start; ``start_sim_s`` is its sim time. Offline runs
(``auv-experiment``) start at t = 0 in the same way, so their times compare directly.

The mission and its arrivals (:func:`mission_metrics`)
------------------------------------------------------
- The mission is the last one the vehicle accepted before the start (MISSION_COUNT and
  MISSION_ITEM_INT of an upload acknowledged with MAV_MISSION_ACCEPTED, or a complete
  download), converted by :func:`autopilot.mission.mission_from_items` about the
  GPS_GLOBAL_ORIGIN.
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
- Cross-track distance: to the straight leg being flown, start -> first waypoint -> next
  waypoint ... The leg to waypoint k is flown from the time the reference passed the
  previous point (the closest reference sample to it on its first visit within the
  acceptance radius; a loiter's completion; the mission start) to the time it passes
  waypoint k, as the planned legs of ``auv-experiment`` are; loiters are excluded.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from operator import itemgetter
from typing import Any, NamedTuple

import numpy as np
from pymavlink.dialects.v20 import common as mavlink2

from autopilot.guidance.mission_reference import Leg
from autopilot.link import ids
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
from autopilot.mission import constants as mc
from autopilot.mission.mavlink import DEG_E7
from autopilot.model.vehicle import VehicleParams
from autopilot.validation import ParameterError
from autopilot.vehicle.modes import Mode
from gcs_tools.analysis.reader import (
    MISSION_MESSAGES,
    TOPIC_GPS_GLOBAL_ORIGIN,
    TOPIC_HEARTBEAT,
    TOPIC_MISSION_CURRENT,
    TOPIC_MISSION_ITEM_REACHED,
    TOPIC_RE,
    TOPIC_STATUSTEXT,
    Channel,
    json_number,
    topic_source,
)

ARMED_AUTO = mavlink2.MAV_MODE_FLAG_SAFETY_ARMED | mavlink2.MAV_MODE_FLAG_AUTO_ENABLED
"""MAV_MODE_FLAG bits that HIL_ACTUATOR_CONTROLS ``mode`` has at a step flown armed in AUTO."""
BROADCAST_SYSID = 0
"""``target_system`` 0: addressed to every system."""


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


# ------------------------------------------------------------------------- window

@dataclass(frozen=True)
class MissionStart:
    """The mission start: sim time (us) and what it was found from."""

    t_us: int
    source: str


def armed_auto(mode: np.ndarray) -> np.ndarray:
    """Boolean mask: the HIL_ACTUATOR_CONTROLS ``mode`` values of steps flown armed in AUTO."""
    return (mode.astype(np.int64) & ARMED_AUTO) == ARMED_AUTO


def _first_event_ns(channels: Mapping[str, Channel]) -> tuple[int | None, str]:
    """Log time of the first AUTO+armed HEARTBEAT or 'mission started' text, and which."""
    best: tuple[int, str] | None = None
    hb = channels.get(TOPIC_HEARTBEAT)
    if hb is not None:
        for lt, m in zip(hb.log_time_ns.tolist(), hb.messages, strict=True):
            if m.get("custom_mode") == int(Mode.AUTO) and (
                    (m.get("base_mode") or 0) & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED):
                best = (lt, "HEARTBEAT in AUTO, armed")
                break
    st = channels.get(TOPIC_STATUSTEXT)
    if st is not None:
        for lt, m in zip(st.log_time_ns.tolist(), st.messages, strict=True):
            if str(m.get("text", "")).startswith("mission started"):
                if best is None or lt < best[0]:
                    best = (lt, "STATUSTEXT 'mission started'")
                break
    return (best[0], best[1]) if best else (None, "")


def mission_start(channels: Mapping[str, Channel], hil_t_us: np.ndarray, hil_mode: np.ndarray,
                  step_us: int, ref_t_us: np.ndarray, warnings: list[str]) -> MissionStart:
    """The mission start (see the module docstring); appends a warning when it is not found
    from a start event.

    Parameters
    ----------
    channels : mapping
        Topic -> :class:`~gcs_tools.analysis.reader.Channel`.
    hil_t_us, hil_mode : ndarray
        Times (us) and ``mode`` of the HIL_ACTUATOR_CONTROLS (empty without them).
    step_us : int
        The sim step (us).
    ref_t_us : ndarray
        Reference sample times (us), the last resort.
    warnings : list of str
    """
    event_ns, what = _first_event_ns(channels)
    flying = armed_auto(hil_mode)
    if event_ns is not None:
        event_us = event_ns // 1000
        if hil_t_us.size:
            cand = np.flatnonzero(flying & (hil_t_us >= event_us - 2 * step_us))
            if cand.size:
                return MissionStart(int(hil_t_us[cand[0]]),
                                    f"first armed AUTO control step after the {what}")
        return MissionStart(int(event_us), what)
    if hil_t_us.size and flying.any():
        warnings.append("no AUTO HEARTBEAT or 'mission started' text in the log: the mission "
                        "start is the first armed AUTO control step")
        return MissionStart(int(hil_t_us[np.flatnonzero(flying)[0]]),
                            "first armed AUTO control step")
    warnings.append("no mission start in the log (no AUTO HEARTBEAT, 'mission started' text "
                    "or armed AUTO control step): analysing from the first reference sample")
    return MissionStart(int(ref_t_us[0]), "first reference sample")


def left_auto_us(hil_t_us: np.ndarray, hil_mode: np.ndarray, start_us: int) -> int | None:
    """Sim time (us) of the first control step from ``start_us`` on that was not flown armed
    in AUTO (disarmed, another mode), or None."""
    left = np.flatnonzero((hil_t_us >= start_us) & ~armed_auto(hil_mode))
    return int(hil_t_us[left[0]]) if left.size else None


# ------------------------------------------------------------------------- the mission

def _mission_items(channels, t_limit_ns: int, warnings: list[str]) -> list[dict] | None:
    """MISSION_ITEM_INT fields of the mission the vehicle held at ``t_limit_ns``.

    Uploads (MISSION_COUNT + MISSION_ITEM_INT from a ground station, then the vehicle's
    MISSION_ACK accepted), clears (MISSION_CLEAR_ALL + accepted ACK) and complete downloads
    (count and items sent by the vehicle) are replayed in receive order.
    """
    veh = (ids.VEHICLE_SYSID, ids.VEHICLE_COMPID)
    events = []
    for topic, ch in channels.items():
        m = TOPIC_RE.match(topic)
        if m is None or m.group(3) not in MISSION_MESSAGES:
            continue
        src = topic_source(topic)
        for lt, pt, msg in zip(ch.log_time_ns.tolist(), ch.publish_time_ns.tolist(),
                               ch.messages, strict=True):
            if (msg.get("mission_type") or mc.MAV_MISSION_TYPE_MISSION) \
                    == mc.MAV_MISSION_TYPE_MISSION:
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
            elif name == "MISSION_ACK" and msg.get("type") == mc.MAV_MISSION_ACCEPTED:
                target = (msg.get("target_system"), msg.get("target_component"))
                op = pending.pop(target, None)
                if op is not None and op[0] == "clear":
                    accepted = []
                elif op is not None and op[0] == "upload" and len(op[2]) == op[1]:
                    accepted = [op[2][k] for k in range(op[1])]
        elif msg.get("target_system", BROADCAST_SYSID) in (BROADCAST_SYSID, ids.VEHICLE_SYSID):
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
    ch = channels.get(TOPIC_GPS_GLOBAL_ORIGIN)
    if ch is not None and ch.messages:
        m = ch.messages[-1]
        try:
            origin = GeoOrigin(m["latitude"] / DEG_E7, m["longitude"] / DEG_E7)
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


class _Place(NamedTuple):
    """Where the next leg starts (m, local NED) and when it is left (s)."""

    north_m: float
    east_m: float
    t_s: float


def _legs(mission: Mission, first_item: int, passages: Mapping[int, float],
          completed: Mapping[int, float], t, xd, yd) -> list[Leg]:
    """Straight legs between consecutive places with their flying windows (s)."""
    legs: list[Leg] = []
    finite = np.flatnonzero(np.isfinite(xd))
    if finite.size == 0:
        return legs
    prev: _Place | None = _Place(float(xd[finite[0]]), float(yd[finite[0]]),
                                 float(t[finite[0]]))
    for seq in range(first_item, len(mission.items)):
        item = mission.items[seq]
        if isinstance(item, Waypoint):
            if seq not in passages or prev is None:
                break
            legs.append(Leg(seq=seq, from_n=prev.north_m, from_e=prev.east_m,
                            to_n=item.north_m, to_e=item.east_m, t_start_s=prev.t_s,
                            t_end_s=passages[seq]))
            if not math.isfinite(passages[seq]):
                break
            prev = _Place(item.north_m, item.east_m, passages[seq])
        elif isinstance(item, Loiter):
            done = completed.get(seq)
            if done is None:
                break
            k = int(np.searchsorted(t, done))
            k = min(k, len(t) - 1)
            if not math.isfinite(xd[k]):
                break
            prev = _Place(float(xd[k]), float(yd[k]), done)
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
    ch = channels.get(TOPIC_MISSION_CURRENT)
    first = 0
    if ch is not None:
        after = np.flatnonzero(ch.log_time_ns >= start_ns)
        if after.size:
            first = int(ch.messages[after[0]].get("seq", 0))
    return first if 0 <= first < len(mission.items) else 0


def _mission_metrics(mission: Mission, channels, start_ns: int, end_ns: int, t: np.ndarray,
                     x: np.ndarray, y: np.ndarray, xd: np.ndarray, yd: np.ndarray
                     ) -> tuple[dict[str, Any], list[Leg], list[NavItem]]:
    """The mission part of the summary, the legs flown and the places of ``mission``."""
    first = _first_item(channels, start_ns, mission)
    logged: dict[int, float] = {}
    ch = channels.get(TOPIC_MISSION_ITEM_REACHED)
    if ch is not None:
        for lt, m in zip(ch.log_time_ns.tolist(), ch.messages, strict=True):
            if start_ns <= lt <= end_ns:
                logged.setdefault(int(m.get("seq", -1)), (lt - start_ns) / 1e9)
    computed, completed, lost = _arrivals_resynced(mission, first, t, x, y, logged)
    passages = _reference_passages(mission, first, t, xd, yd)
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
            "arrival_s": json_number(arrival),
            "arrival_source": ("MISSION_ITEM_REACHED" if a_log is not None
                               else "positions" if a_pos is not None
                               else "lost" if seq in lost else None),
            "arrival_logged_s": json_number(a_log),
            "arrival_from_position_s": json_number(a_pos),
            "arrival_after_gap_s": gap_before(a_pos) if a_log is None else None,
            "arrival_lost_within_s": list(lost[seq]) if seq in lost else None,
            "completed_s": json_number(completed.get(seq) if isinstance(item, Loiter)
                                       else arrival),
            "reference_passage_s": json_number(passages.get(seq)),
            "closest_m": json_number(float(np.min(d))) if np.size(d) else None,
            "reached": arrival is not None or seq in lost})
    legs = _legs(mission, first, passages, completed, t, xd, yd)
    last = items[-1] if items else None
    flown = None
    if last is not None and last["reached"]:
        flown = last["completed_s"] if last["completed_s"] is not None else last["arrival_s"]
    texts = channels.get(TOPIC_STATUSTEXT)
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
        "mission_time_flown_s": json_number(flown),
        "mission_complete_s": json_number(complete_s),
        "arrival_logged_vs_position_max_s": json_number(max(
            (abs(logged[s] - computed[s]) for s in logged if s in computed), default=None)),
    }
    return out, legs, nav


def mission_metrics(channels: Mapping[str, Channel], start_ns: int, end_ns: int,
                    vehicle: VehicleParams, t: np.ndarray, x: np.ndarray, y: np.ndarray,
                    xd: np.ndarray, yd: np.ndarray, warnings: list[str]
                    ) -> tuple[dict[str, Any], np.ndarray, list[NavItem]]:
    """Arrivals and cross-track distance of the mission held at the start (module docstring).

    Parameters
    ----------
    channels : mapping
        Topic -> :class:`~gcs_tools.analysis.reader.Channel`.
    start_ns, end_ns : int
        The analysis window (log time, ns).
    vehicle : VehicleParams
        For the conversion of the logged mission items.
    t, x, y, xd, yd : ndarray, shape (n,)
        State sample times from the start (s), true and reference positions north, east (m;
        NaN where no reference).
    warnings : list of str
        Appended to when the mission is missing, unreadable or changed after the start.

    Returns
    -------
    summary : dict
        ``first_item``, ``items``, ``all_reached``, ``mission_time_flown_s``,
        ``mission_complete_s``, ``arrival_logged_vs_position_max_s`` (None / empty without a
        mission).
    cross_track_m : ndarray, shape (n,)
        Distance to the leg being flown (m); NaN outside the legs.
    nav_items : list of NavItem
        The mission's waypoints and loiters.
    """
    summary: dict[str, Any] = {"first_item": None, "items": [], "all_reached": False,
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
    xt = np.full(len(t), np.nan)
    if mission is not None:
        summary, legs, nav = _mission_metrics(mission, channels, start_ns, end_ns, t, x, y,
                                              xd, yd)
        for leg in legs:
            m = (t >= leg.t_start_s) & (t < leg.t_end_s)
            if np.any(m):
                xt[m] = leg.cross_track(x[m], y[m])
    return summary, xt, nav


__all__ = [
    "ARMED_AUTO", "BROADCAST_SYSID", "MissionStart", "NavItem", "armed_auto",
    "arrivals_from_positions", "left_auto_us", "mission_metrics", "mission_start",
]
