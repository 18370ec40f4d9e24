"""MAVLink mission microservice, vehicle side, as a sans-IO state machine.

Spec and section tags as in :mod:`autopilot.mission.protocol` ([upload], [download],
[current], [clear], [cancel], [timeout], [errors], [frames], [legacy]).

`MissionServer` is driven by the process loop: ``handle(msg, now)`` for every decoded
message, ``tick(now)`` regularly (every loop pass is fine; `next_deadline` says when it
matters), and a ``send(msg)`` callback that packs with the vehicle's ids and transmits.
``now`` is seconds on any monotonic clock; nothing here reads a clock, sleeps or touches a
socket. Whether a mission can be flown is not decided here: a ``validate(items)`` callback
accepts or refuses a fully received mission.

Here: the dispatch, the mission in force, uploads and clears (the transactions that
replace it) and their final answers. Apart: the settings and outcome records
(:mod:`autopilot.mission.server_records`, re-exported here), downloads
(:mod:`autopilot.mission.download`) and the current item with MISSION_CURRENT
(:mod:`autopilot.mission.current`).
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence

from pymavlink.dialects.v20 import common as mavlink2

from autopilot.link import statustext
from autopilot.link.ids import VEHICLE_COMPID, VEHICLE_SYSID
from autopilot.mission.current import CurrentItem, mission_item_reached_msg, set_current_params
from autopilot.mission.download import Downloads
from autopilot.mission.protocol import (
    MISSION_TYPE_ALL,
    MISSION_TYPE_MISSION,
    RESULT_WORDS,
    SET_CURRENT_REFUSED,
    MissionItem,
    MissionRefused,
    check_int,
    check_item,
    item_from_legacy,
    refusal_text,
    result_name,
)
from autopilot.mission.server_records import (
    FinalAnswer,
    MissionServerSettings,
    OnMission,
    PendingVerdict,
    ServerState,
    Transfer,
    TransferOutcome,
    UploadInProgress,
    Validator,
)

__all__ = [
    "MissionItem",
    "MissionRefused",
    "MissionServer",
    "MissionServerSettings",
    "OnMission",
    "PendingVerdict",
    "ServerState",
    "Transfer",
    "TransferOutcome",
    "Validator",
]

_log = logging.getLogger(__name__)


class MissionServer:
    """Vehicle side of the mission microservice (sans-IO).

    Parameters
    ----------
    send : callable(msg) -> None
        Transmit one pymavlink message (the caller packs it with the vehicle's ids).
        Replies carry the partner's (sysid, compid) as target; MISSION_CURRENT and
        STATUSTEXT are broadcasts.
    validate : callable(items) -> object
        Called with the complete mission (a tuple of `MissionItem`, seq == index,
        mission_type 0), and with an empty tuple for a clear (MISSION_CLEAR_ALL or a
        count-0 upload). Return any object to accept (it comes back in ``on_mission``);
        raise or return a `MissionRefused` to refuse with its MAV_MISSION_RESULT and seq.
        Any other exception refuses with MAV_MISSION_ERROR (logged); the old mission stays.
        Return a `PendingVerdict` to answer later with `complete_validation`.
    on_mission : callable(items, accepted) -> None
        Called after a mission replaced the old one (the MISSION_ACK has been sent):
        ``items`` as validated, ``accepted`` the validator's object; ``()`` after a clear.
    settings : MissionServerSettings
    on_current : callable(seq, reset) -> None, optional
        Called when a ground station sets the current item (MISSION_SET_CURRENT, or the
        command layer's `do_set_mission_current`); ``reset`` is MAV_CMD param2 (jump
        counters). Not called by `set_current`, which is the executor's own move.
    on_outcome : callable(TransferOutcome) -> None, optional
        Called when an upload or clear ends, however it ends (for logs).
    sysid, compid : int
        The vehicle's ids; only messages whose target_system is ``sysid`` or 0 and whose
        target_component is ``compid`` or 0 are handled.

    Notes
    -----
    Rules beyond the spec's sequence diagrams (spec sections in the module docstring):

    - One upload at a time. A MISSION_COUNT or MISSION_CLEAR_ALL from another partner while
      an upload is in progress is refused with MAV_MISSION_ERROR ("not accepting mission
      commands at all right now", what PX4 answers too) and a STATUSTEXT naming the busy
      partner; the upload in progress is not disturbed. A repeated MISSION_COUNT from the
      uploader before any item arrived is its retry (request 0 is re-sent, as PX4 does);
      once items have arrived it restarts the upload from item 0, whatever the count (a
      GCS re-sends MISSION_COUNT only while no request reached it, so this is a new
      upload, and keeping items from the old attempt could mix two missions).
      MISSION_REQUEST_LIST or MISSION_CLEAR_ALL from the uploader, or any MISSION_ACK from
      it, abandons its upload [cancel]. (MAVLink gives a transfer no id: an item of an
      earlier attempt still in flight when a restart begins cannot be told apart; the
      window is one network latency.)
    - An upload is abandoned (MISSION_ACK MAV_MISSION_OPERATION_CANCELLED to the uploader,
      old mission kept) after ``max_retries`` re-requests with nothing heard, or after
      ``stall_timeout_s`` without progress [timeout].
    - A validator may answer later (`PendingVerdict`, e.g. a trial plan made beside the
      control loop): the complete upload waits for `complete_validation`, re-sent items
      are ignored meanwhile and no timeout runs; a new MISSION_COUNT, a download, a clear
      or a MISSION_ACK from the uploader abandons it as before (the late answer is then
      dropped).
    - An item whose seq is ahead of the expected one is dropped and the expected one is
      re-requested [upload]; an older seq (a duplicate) is ignored, which avoids the
      "sorcerer's apprentice" doubling a re-request per duplicate would cause.
    - Downloads are read-only and stateless: MISSION_REQUEST_LIST is answered with
      MISSION_COUNT and every MISSION_REQUEST_INT/MISSION_REQUEST with seq < count is
      answered, from any partner, also while an upload is in progress (the old mission is
      still in force) and without a final MISSION_ACK (MAVProxy sends none). If the mission
      is replaced between a partner's MISSION_REQUEST_LIST and its next request, that
      request gets MAV_MISSION_OPERATION_CANCELLED, so no download mixes two missions.
    - MISSION_ITEM_INT.current on download is 1 for the current item only [download];
      every other field is returned exactly as uploaded. After an accepted upload the
      current item is 0.
    - The final answer to an upload or clear is re-sent, not recomputed, when the partner
      repeats itself within ``final_ack_linger_s`` because it missed it: an item of the
      finished upload, or the same clear (MISSION_CLEAR_ALL / count-0 MISSION_COUNT) with
      nothing changed since; ``on_mission`` runs once per mission change.
    - Fence and rally (MAV_MISSION_TYPE_FENCE/RALLY) are not stored: MISSION_COUNT,
      MISSION_REQUEST_LIST, MISSION_REQUEST(_INT) and MISSION_CLEAR_ALL for them get
      MAV_MISSION_UNSUPPORTED. MISSION_CLEAR_ALL with MAV_MISSION_TYPE_ALL clears the
      mission (all there is).
    """

    def __init__(self, send: Callable[[object], None], validate: Validator,
                 on_mission: OnMission, *,
                 settings: MissionServerSettings | None = None,
                 on_current: Callable[[int, bool], None] | None = None,
                 on_outcome: Callable[[TransferOutcome], None] | None = None,
                 sysid: int = VEHICLE_SYSID, compid: int = VEHICLE_COMPID,
                 text_ids: statustext.TextIds | None = None) -> None:
        self._send = send
        self._validate = validate
        self._on_mission = on_mission
        self._on_current = on_current
        self._on_outcome = on_outcome
        self.settings = settings if settings is not None else MissionServerSettings()
        self.sysid = check_int("MissionServer.sysid", sysid, 1, 255)
        self.compid = check_int("MissionServer.compid", compid, 1, 255)
        self._items: tuple[MissionItem, ...] = ()
        self._accepted: object = None
        self._generation = 0
        self._current = CurrentItem()
        self._upload: UploadInProgress | None = None
        self._final_ack: FinalAnswer | None = None
        # the sender's ids of multi-chunk STATUSTEXTs (shared with the vehicle's own texts)
        self._text_ids = text_ids if text_ids is not None else statustext.TextIds()
        self._downloads = Downloads(send, self._statustext,
                                    self.settings.legacy_request_reply_int)

    # ----------------------------------------------------------------- read-only state
    @property
    def state(self) -> ServerState:
        return ServerState.IDLE if self._upload is None else ServerState.RECEIVING

    @property
    def items(self) -> tuple[MissionItem, ...]:
        """The mission in force (as accepted; ``current`` fields as uploaded)."""
        return self._items

    @property
    def accepted(self) -> object:
        """The validator's object for the mission in force (None before any)."""
        return self._accepted

    @property
    def current_seq(self) -> int:
        return self._current.seq

    @property
    def generation(self) -> int:
        """Incremented every time the mission in force is replaced or cleared."""
        return self._generation

    @property
    def upload_partner(self) -> tuple[int, int] | None:
        return None if self._upload is None else self._upload.partner

    @property
    def validating(self) -> bool:
        """Whether a complete upload waits for its validator's answer."""
        return self._upload is not None and self._upload.pending is not None

    def next_deadline(self) -> float | None:
        """The earliest ``now`` at which `tick` has something to do (None: nothing)."""
        up = self._upload
        if up is None or up.pending is not None:
            return None
        return min(up.deadline, up.last_progress + self.settings.stall_timeout_s)

    # ----------------------------------------------------------------- driving
    def handle(self, msg, now: float) -> bool:
        """Process one decoded message; True if it was a mission message for this vehicle.

        Parameters
        ----------
        msg : pymavlink message
            Must carry its header (``get_srcSystem``), i.e. come from a parser.
        now : float
            Monotonic time in seconds.
        """
        mtype = msg.get_type()
        if mtype not in _HANDLED:
            return False
        if msg.target_system not in (0, self.sysid) \
                or msg.target_component not in (0, self.compid):
            return False
        partner = (msg.get_srcSystem(), msg.get_srcComponent())
        if partner == (self.sysid, self.compid):
            return False
        match mtype:
            case "MISSION_COUNT":
                self._on_count(msg, partner, now)
            case "MISSION_ITEM_INT" | "MISSION_ITEM":
                self._on_item(msg, partner, now)
            case "MISSION_REQUEST_LIST":
                self._on_request_list(msg, partner, now)
            case "MISSION_REQUEST_INT" | "MISSION_REQUEST":
                self._on_request(msg, partner)
            case "MISSION_ACK":
                self._on_ack(msg, partner, now)
            case "MISSION_CLEAR_ALL":
                self._on_clear_all(msg, partner, now)
            case "MISSION_SET_CURRENT":
                self._on_set_current(msg)
        return True

    def tick(self, now: float) -> None:
        """Re-request the expected item after ``item_timeout_s``; abandon the upload after
        ``max_retries`` silent re-requests or ``stall_timeout_s`` without progress."""
        up = self._upload
        if up is None or up.pending is not None:
            return                      # nothing to wait for, or the validator's answer
        if now - up.last_progress >= self.settings.stall_timeout_s:
            self._abandon(now, f"no progress for {self.settings.stall_timeout_s:g} s")
        elif now >= up.deadline:
            if up.retries >= self.settings.max_retries:
                self._abandon(now, f"no reply after {up.retries} re-requests")
            else:
                up.retries += 1
                self._request(up, now)

    def _served_type(self, msg, partner, allowed=(MISSION_TYPE_MISSION,)) -> int | None:
        """The message's mission_type if in ``allowed``; otherwise answer
        MAV_MISSION_UNSUPPORTED and return None (only plain missions are served: no fence,
        no rally)."""
        mtype = getattr(msg, "mission_type", MISSION_TYPE_MISSION)
        if mtype in allowed:
            return mtype
        self._ack(partner, mavlink2.MAV_MISSION_UNSUPPORTED, mtype)
        return None

    # ----------------------------------------------------------------- upload
    def _on_count(self, msg, partner, now: float) -> None:
        mtype = self._served_type(msg, partner)
        if mtype is None:
            return
        up = self._upload
        if up is not None and up.partner != partner:
            self._busy(partner, mtype)
            return
        if up is not None and up.count == msg.count and up.expected == 0:
            up.retries = 0          # our first request was lost: the uploader re-sent
            self._request(up, now)
            return
        if up is not None:          # same partner, upload under way: start over
            self._report(TransferOutcome(
                Transfer.UPLOAD, partner, mavlink2.MAV_MISSION_OPERATION_CANCELLED, up.count,
                up.expected, "upload restarted by the partner (new MISSION_COUNT)"))
            self._upload = None
        if msg.count > 0:
            self._final_ack = None
        if msg.count > self.settings.max_items:
            self._finish(Transfer.UPLOAD, partner, msg.count, now, MissionRefused(
                mavlink2.MAV_MISSION_NO_SPACE, None,
                f"{msg.count} items exceed the limit of {self.settings.max_items}"))
            return
        if msg.count == 0:                                     # [upload]: == clear
            fa = self._final_ack
            if fa is not None and fa.repeats_clear(partner, self._generation, now):
                for m in fa.messages:   # the GCS re-sent COUNT 0: our ACK was lost
                    self._send(m)
                return
            self._replace(Transfer.UPLOAD, partner, (), now)
            return
        self._upload = UploadInProgress(partner=partner, count=msg.count, items=[], deadline=now,
                               last_progress=now)
        self._request(self._upload, now)

    def _on_item(self, msg, partner, now: float) -> None:
        if getattr(msg, "mission_type", MISSION_TYPE_MISSION) != MISSION_TYPE_MISSION:
            return
        up = self._upload
        if up is None or up.partner != partner:
            fa = self._final_ack
            if fa is not None and fa.partner == partner and now <= fa.until \
                    and fa.cleared_generation is None:
                for m in fa.messages:   # the uploader missed our final answer
                    self._send(m)
            return
        up.retries = 0
        if up.pending is not None:
            return                      # all items in, being validated: the answer comes
        if msg.seq < up.expected:
            return                      # duplicate: already have it
        if msg.seq > up.expected or msg.seq >= up.count:
            self._request(up, now)      # out of sequence: re-request the expected item
            return
        try:
            item = (item_from_legacy(msg) if msg.get_type() == "MISSION_ITEM"
                    else MissionItem.from_int_msg(msg))
        except MissionRefused as refusal:
            self._finish(Transfer.UPLOAD, partner, up.count, now, refusal)
            return
        item = item.replace(seq=msg.seq, mission_type=MISSION_TYPE_MISSION)
        problem = check_item(item)
        if problem is not None:
            self._finish(Transfer.UPLOAD, partner, up.count, now, problem)
            return
        up.items.append(item)
        up.last_progress = now
        if up.expected < up.count:
            self._request(up, now)
            return
        items = tuple(up.items)
        self._replace(Transfer.UPLOAD, partner, items, now)

    def _request(self, up: UploadInProgress, now: float) -> None:
        self._send(mavlink2.MAVLink_mission_request_int_message(
            up.partner[0], up.partner[1], up.expected, MISSION_TYPE_MISSION))
        up.deadline = now + self.settings.item_timeout_s

    def _abandon(self, now: float, why: str) -> None:
        up = self._upload
        assert up is not None
        self._finish(Transfer.UPLOAD, up.partner, up.count, now, MissionRefused(
            mavlink2.MAV_MISSION_OPERATION_CANCELLED, up.expected,
            f"upload abandoned, {why}"), per_item_text=False)

    # ----------------------------------------------------------------- outcomes
    def _replace(self, transfer: Transfer, partner, items: tuple[MissionItem, ...],
                 now: float, mission_type: int = MISSION_TYPE_MISSION) -> None:
        """Validate ``items`` and, if accepted, make them the mission in force."""
        try:
            verdict = self._validate(items)
        except MissionRefused as refusal:
            verdict = refusal
        except Exception as exc:  # a validator bug must not kill the vehicle loop
            _log.exception("mission validator raised")
            verdict = MissionRefused(mavlink2.MAV_MISSION_ERROR, None,
                                     f"validator failed: {type(exc).__name__}")
        if isinstance(verdict, PendingVerdict):
            up = self._upload
            if up is None:          # a clear has no upload to wait in: validate at once
                verdict = MissionRefused(mavlink2.MAV_MISSION_ERROR, None,
                                         "validator deferred a clear")
            else:
                up.pending = verdict
                return
        self._conclude(transfer, partner, items, now, verdict, mission_type)

    def complete_validation(self, pending: PendingVerdict, verdict: object,
                            now: float) -> bool:
        """The answer of a validator that returned ``pending``: accept (any object) or
        refuse (a `MissionRefused`) the upload waiting for it. False, and nothing done,
        if that upload is no longer in progress (restarted, cancelled by its partner)."""
        up = self._upload
        if up is None or up.pending is not pending:
            return False
        self._conclude(Transfer.UPLOAD, up.partner, tuple(up.items), now, verdict,
                       MISSION_TYPE_MISSION)
        return True

    def _conclude(self, transfer: Transfer, partner, items: tuple[MissionItem, ...],
                  now: float, verdict: object, mission_type: int) -> None:
        count = len(items)
        if isinstance(verdict, MissionRefused):
            if verdict.seq is not None and verdict.seq >= max(count, 1):
                verdict = MissionRefused(verdict.result, None, verdict.reason)
            self._finish(transfer, partner, count, now, verdict, mission_type=mission_type)
            return
        self._upload = None
        self._items = items
        self._accepted = verdict
        self._generation += 1
        self._current.reset(len(items))
        ack = mavlink2.MAVLink_mission_ack_message(
            partner[0], partner[1], mavlink2.MAV_MISSION_ACCEPTED, mission_type)
        self._final_ack = FinalAnswer(partner, (ack,), now + self.settings.final_ack_linger_s,
                                    None if items else self._generation)
        self._send(ack)
        self._send(self.mission_current_msg())
        self._report(TransferOutcome(transfer, partner, mavlink2.MAV_MISSION_ACCEPTED, count,
                                     None, RESULT_WORDS[mavlink2.MAV_MISSION_ACCEPTED]))
        self._on_mission(items, verdict)

    def _finish(self, transfer: Transfer, partner, count: int, now: float,
                refusal: MissionRefused, *, per_item_text: bool = True,
                mission_type: int = MISSION_TYPE_MISSION) -> None:
        """End an upload/clear with an error: STATUSTEXT + MISSION_ACK; old mission kept."""
        self._upload = None
        if per_item_text:
            text = refusal_text(refusal.seq, refusal.reason)
        else:
            text = f"mission {refusal.reason}"
        msgs = (*self._statustext(text, mavlink2.MAV_SEVERITY_ERROR),
                mavlink2.MAVLink_mission_ack_message(partner[0], partner[1], refusal.result,
                                                     mission_type))
        self._final_ack = FinalAnswer(partner, msgs, now + self.settings.final_ack_linger_s)
        for m in msgs:
            self._send(m)
        self._report(TransferOutcome(transfer, partner, refusal.result, count, refusal.seq,
                                     refusal.reason))

    def _report(self, outcome: TransferOutcome) -> None:
        (_log.info if outcome.accepted else _log.warning)(
            "mission %s from %d/%d: %s", outcome.transfer.value, *outcome.partner,
            outcome.describe())
        if self._on_outcome is not None:
            self._on_outcome(outcome)

    def _busy(self, partner, mission_type: int) -> None:
        assert self._upload is not None
        other = self._upload.partner
        for m in self._statustext(f"mission busy: upload from {other[0]}/{other[1]}",
                                  mavlink2.MAV_SEVERITY_WARNING):
            self._send(m)
        self._ack(partner, mavlink2.MAV_MISSION_ERROR, mission_type)

    def _ack(self, partner, result: int, mission_type: int) -> None:
        self._send(mavlink2.MAVLink_mission_ack_message(partner[0], partner[1], result,
                                                        mission_type))

    def _statustext(self, text: str, severity: int) -> list:
        return statustext.encode(text, severity, self._text_ids)

    # ----------------------------------------------------------------- download
    def _on_request_list(self, msg, partner, now: float) -> None:
        mtype = self._served_type(msg, partner)
        if mtype is None:
            return
        up = self._upload
        if up is not None and up.partner == partner:
            self._upload = None         # the uploader gave up and now downloads
            self._report(TransferOutcome(
                Transfer.UPLOAD, partner, mavlink2.MAV_MISSION_OPERATION_CANCELLED, up.count,
                up.expected, "upload abandoned by the partner (it started a download)"))
        self._downloads.start(partner, len(self._items), self._generation)

    def _on_request(self, msg, partner) -> None:
        mtype = self._served_type(msg, partner)
        if mtype is None:
            return
        self._downloads.request(msg, partner, mtype, self._items, self._current.seq,
                                self._generation)

    def _on_ack(self, msg, partner, now: float) -> None:
        if getattr(msg, "mission_type", MISSION_TYPE_MISSION) != MISSION_TYPE_MISSION:
            return
        up = self._upload
        if up is not None and up.partner == partner:
            self._upload = None         # the uploader cancelled [cancel]
            self._report(TransferOutcome(
                Transfer.UPLOAD, partner, mavlink2.MAV_MISSION_OPERATION_CANCELLED, up.count,
                up.expected, f"upload cancelled by the partner ({result_name(msg.type)})"))
            return
        self._downloads.finished(partner)  # the downloader's final ACK [download]

    # ----------------------------------------------------------------- clear, current
    def _on_clear_all(self, msg, partner, now: float) -> None:
        mtype = self._served_type(msg, partner, (MISSION_TYPE_MISSION, MISSION_TYPE_ALL))
        if mtype is None:
            return
        up = self._upload
        if up is not None and up.partner != partner:
            self._busy(partner, mtype)
            return
        if up is not None:
            self._upload = None
            self._report(TransferOutcome(
                Transfer.UPLOAD, partner, mavlink2.MAV_MISSION_OPERATION_CANCELLED, up.count,
                up.expected, "upload abandoned by the partner (it cleared the mission)"))
        fa = self._final_ack
        if fa is not None and fa.repeats_clear(partner, self._generation, now):
            for m in fa.messages:       # a repeated clear (our ACK was lost): re-ACK
                self._send(m)
            return
        self._replace(Transfer.CLEAR, partner, (), now, mission_type=mtype)

    def _on_set_current(self, msg) -> None:
        seq = msg.seq
        if self.set_current(seq) and self._on_current is not None:
            self._on_current(seq, False)

    def set_current(self, seq: int) -> bool:
        """Make ``seq`` the current item and broadcast MISSION_CURRENT [current].

        For the executor (it moved on) and for MISSION_SET_CURRENT. Out of range (or no
        mission): nothing changes, a STATUSTEXT says why, False is returned.
        """
        n = len(self._items)
        if not 0 <= seq < n:
            for m in self._statustext(f"{SET_CURRENT_REFUSED}: seq {seq}, {n} items",
                                      mavlink2.MAV_SEVERITY_WARNING):
                self._send(m)
            return False
        self._current.seq = seq
        self._send(self.mission_current_msg())
        return True

    def do_set_mission_current(self, param1: float, param2: float = 0.0) -> int:
        """MAV_CMD_DO_SET_MISSION_CURRENT for the command layer; returns the MAV_RESULT.

        param1: item to make current, -1 for "keep the current item" (to reset only);
        param2: 1 to reset the mission (jump counters), 0 not to. Per common.xml:
        MAV_RESULT_FAILED if the item is out of range or there is no mission;
        MAV_RESULT_DENIED for a param1 that is not an integer >= -1 or a param2 other than
        0/1. On success MISSION_CURRENT is broadcast (whether or not the item changed) and
        ``on_current(seq, reset)`` is called.
        """
        wanted = set_current_params(param1, param2, self._current.seq)
        if wanted is None:
            return mavlink2.MAV_RESULT_DENIED
        seq, reset = wanted
        if not self.set_current(seq):
            return mavlink2.MAV_RESULT_FAILED
        if self._on_current is not None:
            self._on_current(seq, reset)
        return mavlink2.MAV_RESULT_ACCEPTED

    def set_mission_state(self, mission_state: int, mission_mode: int | None = None) -> None:
        """Record the executor's MISSION_STATE (and mission_mode: 0 unknown, 1 in mission
        mode, 2 suspended) for the MISSION_CURRENT messages this server builds.

        An accepted upload resets the state to MISSION_STATE_NOT_STARTED, a clear to
        MISSION_STATE_NO_MISSION (common.xml, MISSION_STATE).
        """
        self._current.set_state(mission_state, mission_mode)

    def install(self, items: Sequence[MissionItem], accepted: object = None) -> None:
        """Put a mission in force without the protocol (e.g. one loaded at start-up and
        validated by the caller). Items are re-numbered seq == index; no callback runs;
        an upload in progress is not affected (it replaces this one if it succeeds)."""
        items = tuple(it.replace(seq=i, mission_type=MISSION_TYPE_MISSION)
                      for i, it in enumerate(items))
        if len(items) > self.settings.max_items:
            raise ValueError(f"install: {len(items)} items exceed max_items "
                             f"{self.settings.max_items}")
        self._items = items
        self._accepted = accepted
        self._generation += 1
        self._current.reset(len(items))

    # ----------------------------------------------------------------- messages to stream
    def mission_current_msg(self):
        """MISSION_CURRENT (seq, total, mission_state, mission_mode), to stream at ~1 Hz.

        ``total`` is the number of items, UINT16_MAX when there is no mission (common.xml).
        """
        return self._current.message(len(self._items))

    # built in autopilot.mission.current; kept here, where the vehicle looks for it
    mission_item_reached_msg = staticmethod(mission_item_reached_msg)


_HANDLED = frozenset({
    "MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_ITEM", "MISSION_REQUEST_LIST",
    "MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK", "MISSION_CLEAR_ALL",
    "MISSION_SET_CURRENT",
})
