"""MAVLink mission microservice, ground-station side, as a sans-IO state machine.

Spec: https://mavlink.io/en/services/mission.html; section names as in
:mod:`autopilot.mission.protocol` ([upload], [download], [clear], [current], [cancel],
[timeout], [errors]).

`MissionClient` is a state machine like the vehicle's
:class:`autopilot.mission.server.MissionServer`: start an operation (``upload(items, now)``,
``download(now)``, ``clear(now)``, ``set_current(seq, now)``), feed it every decoded
message with ``handle(msg, now)``, call ``tick(now)`` for its timers, and read ``result``
once ``busy`` is False. ``now`` is seconds on a monotonic clock; nothing here reads a
clock or touches a socket. Its records (settings, phases, result) are in
:mod:`gcs_tools.mission.client_records`; :mod:`gcs_tools.mission.client` drives it over a
link and re-exports everything.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

from pymavlink.dialects.v20 import common as mavlink2

from autopilot.link.ids import GCS_COMPID, GCS_SYSID, VEHICLE_COMPID, VEHICLE_SYSID
from autopilot.link.statustext import Reassembler
from autopilot.mission.protocol import (
    MISSION_TYPE_ALL,
    MISSION_TYPE_MISSION,
    SET_CURRENT_REFUSED,
    UINT16_MAX,
    MissionItem,
    MissionRefused,
    describe_result,
    is_error_result,
    item_from_legacy,
    parse_refusal_text,
)
from gcs_tools.mission.client_records import (
    ClientPhase,
    MissionClientSettings,
    MissionResult,
    Operation,
    Progress,
)


class MissionClient:
    """Ground-station side of the mission microservice (sans-IO).

    Parameters
    ----------
    send : callable(msg) -> None
        Transmit one pymavlink message (packed with this client's ids by the caller).
    sysid, compid : int
        This ground station's ids; only messages addressed to them (or broadcast, 0) are
        used.
    target : (int, int)
        The vehicle's (system id, component id); component 0 accepts any component of that
        system. Messages from anyone else are ignored.
    settings : MissionClientSettings

    Notes
    -----
    - Upload: MISSION_COUNT is re-sent after ``default_timeout_s`` until the first request
      arrives; each requested item is sent as MISSION_ITEM_INT (also when the vehicle asks
      with the deprecated MISSION_REQUEST, as the spec's deprecation note and MAVProxy do),
      and the item of the highest request is re-sent after ``item_timeout_s``. A
      MISSION_ACK ACCEPTED before the last item was requested is stale and ignored; an
      error ACK ends the upload at any point [errors].
    - Download: MISSION_REQUEST_LIST, then MISSION_REQUEST_INT for 0..count-1 one at a time
      (re-sent after ``item_timeout_s``); an item ahead of the expected one makes the
      expected one be re-requested, an older one (duplicate) is ignored; MISSION_ACK
      ACCEPTED is sent when all are in [download]. MISSION_ITEM answers are accepted too.
    - Giving up (retries, `cancel`, a blocking deadline) during an upload or download
      sends MISSION_ACK MAV_MISSION_OPERATION_CANCELLED so the vehicle can go idle at once
      [cancel].
    - Set current uses MISSION_SET_CURRENT and waits for a MISSION_CURRENT with that seq
      (re-sent after ``default_timeout_s``); a STATUSTEXT starting with
      ``'mission set current refused'`` (this project's vehicle) fails it early [current].
    """

    def __init__(self, send: Callable[[object], None], *, sysid: int = GCS_SYSID,
                 compid: int = GCS_COMPID,
                 target: tuple[int, int] = (VEHICLE_SYSID, VEHICLE_COMPID),
                 settings: MissionClientSettings | None = None) -> None:
        self._send = send
        self.sysid = int(sysid)
        self.compid = int(compid)
        self.target = (int(target[0]), int(target[1]))
        if not 1 <= self.target[0] <= 255 or not 0 <= self.target[1] <= 255:
            raise ValueError(f"target {target}: expected (1..255, 0..255)")
        self.settings = settings if settings is not None else MissionClientSettings()
        self._phase = ClientPhase.IDLE
        self._op: Operation | None = None
        self._result: MissionResult | None = None
        self._reset_op()

    def _reset_op(self) -> None:
        self._mission_type = MISSION_TYPE_MISSION
        self._progress: Progress | None = None
        self._items: tuple[MissionItem, ...] = ()
        self._received: list[MissionItem] = []
        self._count: int | None = None
        self._max_req = -1          # upload: highest seq the vehicle has requested
        self._confirmed = 0         # items reported through progress
        self._want_seq = 0          # set current
        self._deadline = math.inf
        self._retries = 0
        self._resends = 0
        self._started = 0.0
        self._texts: list[str] = []
        self._chunks = Reassembler()
        self._refusal: tuple[int | None, str] | None = None

    # ----------------------------------------------------------------- state
    @property
    def phase(self) -> ClientPhase:
        return self._phase

    @property
    def operation(self) -> Operation | None:
        return self._op

    @property
    def busy(self) -> bool:
        return self._phase not in (ClientPhase.IDLE, ClientPhase.DONE)

    @property
    def result(self) -> MissionResult | None:
        """The outcome of the last operation, once it ended (None while busy)."""
        return self._result

    def next_deadline(self) -> float | None:
        """The earliest ``now`` at which `tick` has something to do (None when idle)."""
        if not self.busy:
            return None
        return self._deadline

    # ----------------------------------------------------------------- starting
    def _start(self, op: Operation, now: float, mission_type: int,
               progress: Progress | None) -> None:
        if self.busy:
            raise RuntimeError(f"MissionClient: {self._op.value} in progress; wait for it "
                               "or cancel() it first")
        self._reset_op()
        self._op = op
        self._result = None
        self._mission_type = mission_type
        self._progress = progress
        self._started = now

    def upload(self, items: Sequence[MissionItem], now: float, *,
               mission_type: int = MISSION_TYPE_MISSION,
               progress: Progress | None = None) -> None:
        """Start uploading ``items`` (item i is sent with seq i) [upload].

        ``progress(seq, total)`` is called once per item, in order, when the vehicle has
        confirmed it (requested the next one, or accepted the mission).
        """
        items = tuple(items)
        if len(items) > UINT16_MAX:
            raise ValueError(f"upload: {len(items)} items exceed 65535")
        for i, it in enumerate(items):
            if not isinstance(it, MissionItem):
                raise TypeError(f"upload: item {i} is {type(it).__name__}, expected "
                                "MissionItem")
        self._start(Operation.UPLOAD, now, mission_type, progress)
        self._items = tuple(it.replace(seq=i, mission_type=mission_type)
                            for i, it in enumerate(items))
        self._phase = ClientPhase.SENDING
        self._send_count(now)

    def download(self, now: float, *, mission_type: int = MISSION_TYPE_MISSION,
                 progress: Progress | None = None) -> None:
        """Start downloading the vehicle's mission [download]; ``progress(seq, total)`` is
        called as each item arrives in order."""
        self._start(Operation.DOWNLOAD, now, mission_type, progress)
        self._phase = ClientPhase.WAIT_COUNT
        self._send_request_list(now)

    def clear(self, now: float, *, mission_type: int = MISSION_TYPE_MISSION) -> None:
        """Start clearing the vehicle's mission (MISSION_CLEAR_ALL) [clear]."""
        self._start(Operation.CLEAR, now, mission_type, None)
        self._phase = ClientPhase.WAIT_ACK
        self._send_clear(now)

    def set_current(self, seq: int, now: float) -> None:
        """Start setting the current item to ``seq`` (MISSION_SET_CURRENT) [current]."""
        if not 0 <= seq <= UINT16_MAX:
            raise ValueError(f"set_current: seq {seq} outside 0..65535")
        self._start(Operation.SET_CURRENT, now, MISSION_TYPE_MISSION, None)
        self._want_seq = int(seq)
        self._phase = ClientPhase.WAIT_CURRENT
        self._send_set_current(now)

    def cancel(self, now: float, reason: str = "cancelled by the caller") -> MissionResult:
        """Stop the operation in progress (an upload/download tells the vehicle with
        MISSION_ACK MAV_MISSION_OPERATION_CANCELLED [cancel]) and return its result."""
        if not self.busy:
            if self._result is None:
                raise RuntimeError("MissionClient.cancel: nothing in progress")
            return self._result
        self._give_up(now, reason)
        assert self._result is not None
        return self._result

    # ----------------------------------------------------------------- sending
    def _tx(self, msg) -> None:
        self._send(msg)

    def _send_count(self, now: float) -> None:
        self._tx(mavlink2.MAVLink_mission_count_message(
            self.target[0], self.target[1], len(self._items), self._mission_type))
        self._deadline = now + self.settings.default_timeout_s

    def _send_item(self, seq: int, now: float) -> None:
        self._tx(self._items[seq].to_int_msg(self.target[0], self.target[1]))
        self._deadline = now + self.settings.item_timeout_s

    def _send_request_list(self, now: float) -> None:
        self._tx(mavlink2.MAVLink_mission_request_list_message(
            self.target[0], self.target[1], self._mission_type))
        self._deadline = now + self.settings.default_timeout_s

    def _send_request(self, now: float) -> None:
        self._tx(mavlink2.MAVLink_mission_request_int_message(
            self.target[0], self.target[1], len(self._received), self._mission_type))
        self._deadline = now + self.settings.item_timeout_s

    def _send_clear(self, now: float) -> None:
        self._tx(mavlink2.MAVLink_mission_clear_all_message(
            self.target[0], self.target[1], self._mission_type))
        self._deadline = now + self.settings.default_timeout_s

    def _send_set_current(self, now: float) -> None:
        self._tx(mavlink2.MAVLink_mission_set_current_message(
            self.target[0], self.target[1], self._want_seq))
        self._deadline = now + self.settings.default_timeout_s

    def _send_ack(self, result: int) -> None:
        self._tx(mavlink2.MAVLink_mission_ack_message(
            self.target[0], self.target[1], result, self._mission_type))

    # ----------------------------------------------------------------- receiving
    def _from_target(self, msg) -> bool:
        return (msg.get_srcSystem() == self.target[0]
                and self.target[1] in (0, msg.get_srcComponent()))

    def _for_me(self, msg) -> bool:
        return (msg.target_system in (0, self.sysid)
                and msg.target_component in (0, self.compid))

    def _type_matches(self, msg) -> bool:
        mtype = getattr(msg, "mission_type", MISSION_TYPE_MISSION)
        return mtype == self._mission_type or (
            self._mission_type == MISSION_TYPE_ALL and self._op is Operation.CLEAR)

    def handle(self, msg, now: float) -> bool:
        """Process one decoded message; True if it belonged to the operation in progress."""
        if not self.busy or not self._from_target(msg):
            return False
        mtype = msg.get_type()
        if mtype == "STATUSTEXT":
            self._on_statustext(msg, now)
            return True
        if mtype == "MISSION_CURRENT":
            if self._phase is ClientPhase.WAIT_CURRENT and msg.seq == self._want_seq:
                self._succeed(now, None, f"current mission item is now {msg.seq}")
                return True
            return False
        if mtype not in _MISSION_MSGS or not self._for_me(msg) or not self._type_matches(msg):
            return False
        match self._phase:
            case ClientPhase.SENDING:
                return self._handle_upload(msg, mtype, now)
            case ClientPhase.WAIT_COUNT | ClientPhase.RECEIVING:
                return self._handle_download(msg, mtype, now)
            case ClientPhase.WAIT_ACK:
                if mtype == "MISSION_ACK":
                    self._on_final_ack(msg.type, now)
                    return True
        return False

    def _handle_upload(self, msg, mtype: str, now: float) -> bool:
        n = len(self._items)
        if mtype in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            seq = msg.seq
            if seq >= n:
                return False        # nothing we could send; our timers carry on
            self._retries = 0
            if seq > self._max_req:
                self._max_req = seq
                self._report_progress(seq, n)
            self._send_item(seq, now)
            return True
        if mtype == "MISSION_ACK":
            if msg.type == mavlink2.MAV_MISSION_ACCEPTED:
                if n > 0 and self._max_req < n - 1:
                    return False    # stale: we have not sent every item yet
                self._report_progress(n, n)
            self._on_final_ack(msg.type, now)
            return True
        return False

    def _handle_download(self, msg, mtype: str, now: float) -> bool:
        if mtype == "MISSION_COUNT":
            if self._count is not None and msg.count == self._count:
                return True         # duplicate
            self._retries = 0
            self._count = msg.count
            self._received = []
            if msg.count == 0:
                self._send_ack(mavlink2.MAV_MISSION_ACCEPTED)
                self._succeed(now, mavlink2.MAV_MISSION_ACCEPTED, "the vehicle has no mission")
                return True
            self._phase = ClientPhase.RECEIVING
            self._send_request(now)
            return True
        if mtype in ("MISSION_ITEM_INT", "MISSION_ITEM") \
                and self._phase is ClientPhase.RECEIVING:
            assert self._count is not None
            self._retries = 0
            expected = len(self._received)
            if msg.seq < expected:
                return True         # duplicate
            if msg.seq > expected or msg.seq >= self._count:
                self._send_request(now)   # out of sequence: re-request the expected one
                return True
            try:
                item = (item_from_legacy(msg, nan_as_unset=True) if mtype == "MISSION_ITEM"
                        else MissionItem.from_int_msg(msg))
            except MissionRefused as refusal:   # unconvertible legacy item
                self._send_ack(refusal.result)
                self._fail(now, refusal.result, msg.seq, refusal.reason)
                return True
            self._received.append(item.replace(seq=expected))
            self._report_progress(expected, self._count)
            if len(self._received) < self._count:
                self._send_request(now)
            else:
                self._send_ack(mavlink2.MAV_MISSION_ACCEPTED)
                self._succeed(now, mavlink2.MAV_MISSION_ACCEPTED,
                              f"downloaded {self._count} items")
            return True
        if mtype == "MISSION_ACK" and is_error_result(msg.type):
            self._on_final_ack(msg.type, now)
            return True
        return False

    def _on_statustext(self, msg, now: float) -> None:
        text = self._chunks.feed((msg.get_srcSystem(), msg.get_srcComponent()), msg.text,
                                 getattr(msg, "id", 0), getattr(msg, "chunk_seq", 0), now)
        if text is None:
            return                  # more chunks follow
        self._texts.append(text)
        parsed = parse_refusal_text(text)
        if parsed is not None:
            self._refusal = parsed
        elif text.startswith("mission refused: "):
            self._refusal = (None, text[len("mission refused: "):])
        if self._phase is ClientPhase.WAIT_CURRENT and text.startswith(SET_CURRENT_REFUSED):
            self._fail(now, None, self._want_seq, f"the vehicle said: {text}")

    def _report_progress(self, upto: int, total: int) -> None:
        """Report items ``_confirmed .. upto-1`` (upload) or item ``upto`` (download)."""
        if self._progress is None:
            if self._op is Operation.UPLOAD:
                self._confirmed = max(self._confirmed, upto)
            return
        if self._op is Operation.UPLOAD:
            for seq in range(self._confirmed, upto):
                self._progress(seq, total)
            self._confirmed = max(self._confirmed, upto)
        else:
            self._progress(upto, total)

    def _on_final_ack(self, code: int, now: float) -> None:
        if code == mavlink2.MAV_MISSION_ACCEPTED:
            n = len(self._items)
            words = (f"mission accepted ({n} items)" if self._op is Operation.UPLOAD
                     else "mission cleared")
            self._succeed(now, code, words)
            return
        seq, reason = self._refusal if self._refusal is not None else (None, None)
        self._fail(now, code, seq, reason)

    # ----------------------------------------------------------------- timers
    def tick(self, now: float) -> None:
        """Re-send after a timeout; fail after ``max_retries`` silent re-sends."""
        if not self.busy or now < self._deadline:
            return
        if self._retries >= self.settings.max_retries:
            self._give_up(now, f"no answer after {self._retries} re-sends")
            return
        self._retries += 1
        self._resends += 1
        match self._phase:
            case ClientPhase.SENDING:
                if self._max_req < 0:
                    self._send_count(now)
                else:
                    self._send_item(self._max_req, now)
            case ClientPhase.WAIT_COUNT:
                self._send_request_list(now)
            case ClientPhase.RECEIVING:
                self._send_request(now)
            case ClientPhase.WAIT_ACK:
                self._send_clear(now)
            case ClientPhase.WAIT_CURRENT:
                self._send_set_current(now)

    # ----------------------------------------------------------------- endings
    def _give_up(self, now: float, why: str) -> None:
        if self._op in (Operation.UPLOAD, Operation.DOWNLOAD):
            self._send_ack(mavlink2.MAV_MISSION_OPERATION_CANCELLED)
        what = {ClientPhase.SENDING: ("MISSION_COUNT" if self._max_req < 0
                                      else f"item {self._max_req}"),
                ClientPhase.WAIT_COUNT: "MISSION_REQUEST_LIST",
                ClientPhase.RECEIVING: f"the request for item {len(self._received)}",
                ClientPhase.WAIT_ACK: "MISSION_CLEAR_ALL",
                ClientPhase.WAIT_CURRENT: f"MISSION_SET_CURRENT {self._want_seq}",
                }.get(self._phase, "?")
        t = self.target
        self._end(now, False, None, None,
                  f"{self._op.value} failed: vehicle {t[0]}/{t[1]}, waiting on {what}: {why}")

    def _succeed(self, now: float, code: int | None, words: str) -> None:
        msg = describe_result(code, None, words) if code is not None else words
        self._end(now, True, code, self._want_seq if self._op is Operation.SET_CURRENT
                  else None, msg)

    def _fail(self, now: float, code: int | None, seq: int | None,
              reason: str | None) -> None:
        if code is None:
            message = f"{self._op.value} failed: {reason}"
        else:
            message = describe_result(code, seq, reason)
        self._end(now, False, code, seq, message)

    def _end(self, now: float, ok: bool, code: int | None, seq: int | None,
             message: str) -> None:
        items = (tuple(self._received) if self._op is Operation.DOWNLOAD else self._items)
        self._result = MissionResult(
            operation=self._op, ok=ok, result=code, seq=seq, message=message,
            items=items if (ok or self._op is Operation.UPLOAD) else (),
            vehicle_text=tuple(self._texts), elapsed_s=now - self._started,
            resends=self._resends)
        self._phase = ClientPhase.DONE


_MISSION_MSGS = frozenset({
    "MISSION_COUNT", "MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ITEM_INT",
    "MISSION_ITEM", "MISSION_ACK",
})
