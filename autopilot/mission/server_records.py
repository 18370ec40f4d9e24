"""The records of the vehicle side of the mission microservice: its settings, its state,
how a transfer ended, and the deferred verdict a validator may return.

Spec and section tags as in :mod:`autopilot.mission.protocol`. The state machine that
takes and reports these is :class:`autopilot.mission.server.MissionServer` (which
re-exports the public ones); `UploadInProgress` and `FinalAnswer` are its own working
records, not part of its interface.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable
from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mavlink2

from autopilot.mission.item import UINT16_MAX
from autopilot.mission.protocol import MissionItem, describe_result


def _positive(name: str, value: float) -> None:
    if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
        raise ValueError(f"{name}: expected a positive finite number of seconds, got {value!r}")


@dataclass(frozen=True)
class MissionServerSettings:
    """Timeouts, retries and limits of the vehicle side (validated on construction).

    Attributes
    ----------
    item_timeout_s : float
        Wait for a requested MISSION_ITEM_INT before re-requesting it. Spec [timeout]:
        "Timeout (mission items): 250 ms".
    max_retries : int
        Re-requests of one item with nothing heard from the uploader before the upload is
        abandoned. Spec [timeout]: "Retries (max): 5". The count restarts whenever the
        uploader is heard (it is alive, so the link, not the partner, lost the message).
    stall_timeout_s : float
        Abandon an upload that has made no progress (no new item) for this long even though
        the uploader keeps talking, so that a partner stuck re-sending the wrong item cannot
        hold the vehicle forever. 9 s = 6 x the spec's default timeout of 1500 ms.
    max_items : int
        The most items a mission may have; a larger MISSION_COUNT gets
        MAV_MISSION_NO_SPACE [upload]. 1..65535 (MISSION_COUNT.count is a uint16).
    final_ack_linger_s : float
        How long the final MISSION_ACK of an upload (and its STATUSTEXT) is re-sent when the
        uploader re-sends an item, i.e. it did not hear the ACK [cancel]. The uploader's own
        retries last 6 x 250 ms, so 3 s covers them with margin.
    legacy_request_reply_int : bool
        How to answer the deprecated MISSION_REQUEST. False (default): with MISSION_ITEM, as
        the mission page says ("must also support MISSION_ITEM and MISSION_REQUEST in the
        same way") and as a GCS that only knows MISSION_ITEM needs. True: with
        MISSION_ITEM_INT, as common.xml's deprecation note of MISSION_REQUEST says.
    """

    item_timeout_s: float = 0.25
    max_retries: int = 5
    stall_timeout_s: float = 9.0
    max_items: int = 500
    final_ack_linger_s: float = 3.0
    legacy_request_reply_int: bool = False

    def __post_init__(self) -> None:
        _positive("MissionServerSettings.item_timeout_s", self.item_timeout_s)
        _positive("MissionServerSettings.stall_timeout_s", self.stall_timeout_s)
        _positive("MissionServerSettings.final_ack_linger_s", self.final_ack_linger_s)
        if isinstance(self.max_retries, bool) or not isinstance(self.max_retries, int) \
                or self.max_retries < 0:
            raise ValueError("MissionServerSettings.max_retries: expected an int >= 0, got "
                             f"{self.max_retries!r}")
        if isinstance(self.max_items, bool) or not isinstance(self.max_items, int) \
                or not 1 <= self.max_items <= UINT16_MAX:
            raise ValueError("MissionServerSettings.max_items: expected an int in 1..65535, "
                             f"got {self.max_items!r}")
        if self.stall_timeout_s <= self.item_timeout_s:
            raise ValueError("MissionServerSettings.stall_timeout_s: must exceed "
                             f"item_timeout_s ({self.item_timeout_s} s), got "
                             f"{self.stall_timeout_s}")
        if not isinstance(self.legacy_request_reply_int, bool):
            raise ValueError("MissionServerSettings.legacy_request_reply_int: expected a bool")


class ServerState(enum.Enum):
    """What the vehicle side is doing. Downloads are stateless reads and never block."""

    IDLE = "idle"
    RECEIVING = "receiving"  # an upload is in progress with one partner


class Transfer(enum.Enum):
    """The mission-changing operations a `TransferOutcome` reports."""

    UPLOAD = "upload"
    CLEAR = "clear"


@dataclass(frozen=True)
class TransferOutcome:
    """How an upload or clear ended, for logs (``on_outcome`` callback).

    Attributes
    ----------
    transfer : Transfer
    partner : tuple of int
        (system id, component id) of the ground station.
    result : int
        MAV_MISSION_RESULT sent in the final MISSION_ACK.
    count : int
        Items announced (0 for a clear).
    seq : int or None
        Offending item of a refusal, or the item being waited for when abandoned.
    reason : str
        Words for a person.
    """

    transfer: Transfer
    partner: tuple[int, int]
    result: int
    count: int
    seq: int | None
    reason: str

    @property
    def accepted(self) -> bool:
        return self.result == mavlink2.MAV_MISSION_ACCEPTED

    def describe(self) -> str:
        return describe_result(self.result, self.seq, self.reason)


@dataclass
class UploadInProgress:
    """The one upload in progress (the server's own, mutable; items received so far)."""

    partner: tuple[int, int]
    count: int
    items: list[MissionItem]
    deadline: float
    last_progress: float
    retries: int = 0
    pending: PendingVerdict | None = None   # every item in; the validator answers later

    @property
    def expected(self) -> int:
        return len(self.items)


@dataclass(frozen=True)
class FinalAnswer:
    """The last upload's or clear's final answer (the server's own), re-sent if the
    partner repeats itself."""

    partner: tuple[int, int]
    messages: tuple
    until: float
    cleared_generation: int | None = None   # set after an accepted clear

    def repeats_clear(self, partner, generation: int, now: float) -> bool:
        """True if a clear from ``partner`` now is a repeat of the accepted clear this
        answered (nothing changed since), so the answer is re-sent instead of clearing
        (and calling ``on_mission``) again."""
        return (self.cleared_generation == generation and self.partner == partner
                and now <= self.until)


class PendingVerdict:
    """What a validator returns to answer later (e.g. a trial plan made off the control
    loop): the upload stays in progress, nothing is acknowledged, until the validator's
    owner calls :meth:`autopilot.mission.server.MissionServer.complete_validation` with
    this object and the verdict. Items the uploader re-sends meanwhile are ignored (its
    answer is coming)."""

    def __init__(self, label: str = "") -> None:
        self.label = label


Validator = Callable[[tuple[MissionItem, ...]], object]
OnMission = Callable[[tuple[MissionItem, ...], object], None]
