"""The records of the ground-station side of the mission microservice: the operations and
phases of :class:`gcs_tools.mission.client_machine.MissionClient`, its settings and the
result of an operation (all re-exported by :mod:`gcs_tools.mission.client`).

Spec section tags as in :mod:`autopilot.mission.protocol`.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable
from dataclasses import dataclass

from autopilot.mission.protocol import MissionItem, result_name

Progress = Callable[[int, int], None]
"""``progress(seq, total)``: item ``seq`` (0-based) of ``total`` is done."""


class Operation(enum.Enum):
    """The operations a `MissionClient` runs, one at a time."""

    UPLOAD = "upload"
    DOWNLOAD = "download"
    CLEAR = "clear"
    SET_CURRENT = "set current"


class ClientPhase(enum.Enum):
    """Where the client is in its operation."""

    IDLE = "idle"                    # nothing started yet
    SENDING = "sending"              # upload: MISSION_COUNT sent, answering requests
    WAIT_COUNT = "wait count"        # download: MISSION_REQUEST_LIST sent
    RECEIVING = "receiving"          # download: requesting items one by one
    WAIT_ACK = "wait ack"            # clear: MISSION_CLEAR_ALL sent
    WAIT_CURRENT = "wait current"    # set current: MISSION_SET_CURRENT sent
    DONE = "done"                    # ``result`` holds the outcome


@dataclass(frozen=True)
class MissionClientSettings:
    """Timeouts and retries of the ground-station side (validated on construction).

    Attributes
    ----------
    default_timeout_s : float
        Wait for the answer to MISSION_COUNT, MISSION_REQUEST_LIST, MISSION_CLEAR_ALL and
        MISSION_SET_CURRENT before re-sending it. Spec [timeout]: "Timeout (default):
        1500 ms".
    item_timeout_s : float
        Wait for the next request (upload) or the requested item (download) before
        re-sending the last item / request. Spec [timeout]: "Timeout (mission items):
        250 ms".
    max_retries : int
        Re-sends with nothing heard from the vehicle before the operation fails. Spec
        [timeout]: "Retries (max): 5". The count restarts whenever the vehicle is heard.
        (There is no overall time limit here; the ``*_blocking`` helpers take one.)
    """

    default_timeout_s: float = 1.5
    item_timeout_s: float = 0.25
    max_retries: int = 5

    def __post_init__(self) -> None:
        for name in ("default_timeout_s", "item_timeout_s"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ValueError(f"MissionClientSettings.{name}: expected a positive finite "
                                 f"number of seconds, got {value!r}")
        if isinstance(self.max_retries, bool) or not isinstance(self.max_retries, int) \
                or self.max_retries < 0:
            raise ValueError("MissionClientSettings.max_retries: expected an int >= 0, got "
                             f"{self.max_retries!r}")


@dataclass(frozen=True)
class MissionResult:
    """How a client operation ended.

    Attributes
    ----------
    operation : Operation
    ok : bool
        True if the vehicle accepted (upload, clear), all items arrived (download) or the
        vehicle reported the new current item (set current).
    result : int or None
        MAV_MISSION_RESULT of the vehicle's MISSION_ACK (the one we sent for a download);
        None when no ACK decided it (timeout, cancel, set current).
    seq : int or None
        The item the vehicle blamed (from its ``mission item <seq>: ...`` STATUSTEXT), or
        for a set-current the requested item.
    message : str
        One line for a person, e.g.
        ``'MAV_MISSION_INVALID_PARAM5_X: item 3: x/latitude is invalid (NaN or inf)'``.
    items : tuple of MissionItem
        Download: the mission as received (seq == index). Upload: the items sent.
    vehicle_text : tuple of str
        STATUSTEXT the vehicle sent during the operation.
    elapsed_s : float
        From start to end, seconds.
    resends : int
        Messages re-sent after a timeout.
    """

    operation: Operation
    ok: bool
    result: int | None
    seq: int | None
    message: str
    items: tuple[MissionItem, ...] = ()
    vehicle_text: tuple[str, ...] = ()
    elapsed_s: float = 0.0
    resends: int = 0

    @property
    def result_name(self) -> str | None:
        return None if self.result is None else result_name(self.result)

    def __str__(self) -> str:
        return self.message
