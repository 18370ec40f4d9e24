"""Mission download, vehicle side [download]: read-only answers from the mission in force.

Spec and section tags as in :mod:`autopilot.mission.protocol`. MISSION_REQUEST_LIST is
answered with MISSION_COUNT and every MISSION_REQUEST_INT / MISSION_REQUEST with
seq < count with the item, from any partner, also while an upload is in progress (the old
mission is still in force) and without waiting for a final MISSION_ACK (MAVProxy sends
none). The one thing remembered: for each of the last `DOWNLOAD_PARTNERS_KEPT` partners
that asked for the list, the mission generation it was told about, so that a request
arriving after the mission was replaced gets MAV_MISSION_OPERATION_CANCELLED and no
download mixes two missions.

Used by :class:`autopilot.mission.server.MissionServer`, which filters the messages
(target ids, mission type) and owns the mission; nothing here reads a clock or a socket.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable

from pymavlink.dialects.v20 import common as mavlink2

from autopilot.mission.protocol import MISSION_TYPE_MISSION, MissionItem

DOWNLOAD_PARTNERS_KEPT = 16
"""Partners whose download start is remembered (the oldest is forgotten first)."""

Partner = tuple[int, int]
StatusText = Callable[[str, int], list]


class Downloads:
    """The download half of the mission server.

    Parameters
    ----------
    send : callable(msg) -> None
        Transmit one pymavlink message.
    statustext : callable(text, severity) -> list of messages
        Encode a STATUSTEXT (with the server's shared chunk ids).
    legacy_request_reply_int : bool
        Answer the deprecated MISSION_REQUEST with MISSION_ITEM_INT instead of MISSION_ITEM
        (:class:`autopilot.mission.server_records.MissionServerSettings`).
    """

    def __init__(self, send: Callable[[object], None], statustext: StatusText,
                 legacy_request_reply_int: bool = False) -> None:
        self._send = send
        self._statustext = statustext
        self._legacy_reply_int = legacy_request_reply_int
        self._started: OrderedDict[Partner, int] = OrderedDict()

    def start(self, partner: Partner, count: int, generation: int) -> None:
        """MISSION_REQUEST_LIST from ``partner``: remember ``generation`` and answer with
        MISSION_COUNT ``count``."""
        self._started[partner] = generation
        self._started.move_to_end(partner)
        while len(self._started) > DOWNLOAD_PARTNERS_KEPT:
            self._started.popitem(last=False)
        self._send(mavlink2.MAVLink_mission_count_message(
            partner[0], partner[1], count, MISSION_TYPE_MISSION))

    def request(self, msg, partner: Partner, mission_type: int,
                items: tuple[MissionItem, ...], current: int, generation: int) -> None:
        """Answer MISSION_REQUEST_INT / MISSION_REQUEST ``msg`` from ``items`` (generation
        ``generation``, current item ``current``).

        MISSION_ITEM_INT.current is 1 for the current item only; every other field is
        returned exactly as uploaded. A seq beyond the mission gets
        MAV_MISSION_INVALID_SEQUENCE, a request after the mission changed under the
        partner's download MAV_MISSION_OPERATION_CANCELLED (each with a STATUSTEXT).
        """
        started = self._started.get(partner)
        if started is not None and started != generation:
            del self._started[partner]
            self._warn("mission changed during download")
            self._ack(partner, mavlink2.MAV_MISSION_OPERATION_CANCELLED, mission_type)
            return
        seq = msg.seq
        if seq >= len(items):
            self._warn(f"mission item {seq} requested, mission has {len(items)}")
            self._ack(partner, mavlink2.MAV_MISSION_INVALID_SEQUENCE, mission_type)
            return
        item = items[seq]
        flag = int(seq == current)
        if msg.get_type() == "MISSION_REQUEST" and not self._legacy_reply_int:
            self._send(item.to_legacy_msg(partner[0], partner[1], seq=seq, current=flag))
        else:
            self._send(item.to_int_msg(partner[0], partner[1], seq=seq, current=flag))

    def finished(self, partner: Partner) -> None:
        """The downloader's final MISSION_ACK: forget its download."""
        self._started.pop(partner, None)

    def _warn(self, text: str) -> None:
        for m in self._statustext(text, mavlink2.MAV_SEVERITY_WARNING):
            self._send(m)

    def _ack(self, partner: Partner, result: int, mission_type: int) -> None:
        self._send(mavlink2.MAVLink_mission_ack_message(partner[0], partner[1], result,
                                                        mission_type))
