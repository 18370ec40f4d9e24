"""MAVLink mission microservice, ground-station side: upload, download, clear, set current.

Spec: https://mavlink.io/en/services/mission.html; section names as in
:mod:`autopilot.mission.protocol` ([upload], [download], [clear], [current], [cancel],
[timeout], [errors]).

`MissionClient` (:mod:`gcs_tools.mission.client_machine`) is a sans-IO state machine like
the vehicle's `MissionServer`: start an operation (``upload(items, now)``, ``download(now)``,
``clear(now)``, ``set_current(seq, now)``), feed it every decoded message with
``handle(msg, now)``, call ``tick(now)`` for its timers, and read ``result`` once ``busy``
is False. ``now`` is seconds on a monotonic clock. Its records (`MissionClientSettings`,
`MissionResult`, `Operation`, `ClientPhase`) are in :mod:`gcs_tools.mission.client_records`.

Here: the ``*_blocking`` helpers, which drive one operation over a
`autopilot.link.udp.MavUdp` endpoint (anything with ``send(msg)``, ``recv(timeout)`` and a
``mav`` with ``srcSystem``/``srcComponent``) until it ends or a deadline passes; and every
name above, re-exported, so that a ground tool imports the mission client from here.

Example
-------
>>> with MavUdp(("127.0.0.1", 14550), GCS_SYSID, GCS_COMPID) as link:   # doctest: +SKIP
...     r = upload_blocking(link, items, timeout_s=30, progress=print)
...     print(r.message)
MAV_MISSION_ACCEPTED: mission accepted (12 items)
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence

from autopilot.link.ids import VEHICLE_COMPID, VEHICLE_SYSID
from autopilot.mission.protocol import MISSION_TYPE_MISSION, MissionItem
from gcs_tools.mission.client_machine import MissionClient
from gcs_tools.mission.client_records import (
    ClientPhase,
    MissionClientSettings,
    MissionResult,
    Operation,
    Progress,
)

__all__ = [
    "ClientPhase",
    "MissionClient",
    "MissionClientSettings",
    "MissionResult",
    "Operation",
    "Progress",
    "clear_blocking",
    "download_blocking",
    "run_blocking",
    "set_current_blocking",
    "upload_blocking",
]


def run_blocking(link, client: MissionClient, start: Callable[[float], None],
                 timeout_s: float, clock: Callable[[], float] = time.monotonic,
                 poll_s: float = 0.05) -> MissionResult:
    """Drive ``client`` over ``link`` from ``start(now)`` until it ends or ``timeout_s``
    passes (then the operation is cancelled and its result says so)."""
    if not (math.isfinite(timeout_s) and timeout_s > 0):
        raise ValueError(f"timeout_s: expected a positive number of seconds, got {timeout_s}")
    now = clock()
    deadline = now + timeout_s
    start(now)
    while client.busy:
        now = clock()
        if now >= deadline:
            return client.cancel(now, f"deadline of {timeout_s:g} s passed")
        wake = min(deadline, client.next_deadline() or deadline)
        for msg in link.recv(timeout=max(0.0, min(wake - now, poll_s))):
            client.handle(msg, clock())
            if not client.busy:
                break
        client.tick(clock())
    assert client.result is not None
    return client.result


def _client_for(link, target, settings) -> MissionClient:
    return MissionClient(link.send, sysid=link.mav.srcSystem, compid=link.mav.srcComponent,
                         target=target, settings=settings)


def upload_blocking(link, items: Sequence[MissionItem],
                    target: tuple[int, int] = (VEHICLE_SYSID, VEHICLE_COMPID),
                    timeout_s: float = 60.0, progress: Progress | None = None, *,
                    mission_type: int = MISSION_TYPE_MISSION,
                    settings: MissionClientSettings | None = None) -> MissionResult:
    """Upload ``items`` to ``target`` over ``link``; see `MissionClient.upload`."""
    client = _client_for(link, target, settings)
    return run_blocking(link, client, lambda now: client.upload(
        items, now, mission_type=mission_type, progress=progress), timeout_s)


def download_blocking(link, target: tuple[int, int] = (VEHICLE_SYSID, VEHICLE_COMPID),
                      timeout_s: float = 60.0, progress: Progress | None = None, *,
                      mission_type: int = MISSION_TYPE_MISSION,
                      settings: MissionClientSettings | None = None) -> MissionResult:
    """Download the mission of ``target``; the items are in ``result.items``."""
    client = _client_for(link, target, settings)
    return run_blocking(link, client, lambda now: client.download(
        now, mission_type=mission_type, progress=progress), timeout_s)


def clear_blocking(link, target: tuple[int, int] = (VEHICLE_SYSID, VEHICLE_COMPID),
                   timeout_s: float = 15.0, *, mission_type: int = MISSION_TYPE_MISSION,
                   settings: MissionClientSettings | None = None) -> MissionResult:
    """Clear the mission of ``target`` (MISSION_CLEAR_ALL)."""
    client = _client_for(link, target, settings)
    return run_blocking(link, client, lambda now: client.clear(
        now, mission_type=mission_type), timeout_s)


def set_current_blocking(link, seq: int,
                         target: tuple[int, int] = (VEHICLE_SYSID, VEHICLE_COMPID),
                         timeout_s: float = 15.0, *,
                         settings: MissionClientSettings | None = None) -> MissionResult:
    """Make item ``seq`` current on ``target`` (MISSION_SET_CURRENT)."""
    client = _client_for(link, target, settings)
    return run_blocking(link, client, lambda now: client.set_current(seq, now), timeout_s)
