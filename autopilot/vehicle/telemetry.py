"""The telemetry schedule of the vehicle: which message is due when.

Streams run in sim time: a stream with interval T (s) is due at t0, t0 + T, t0 + 2T ...
(a stream late by more than one interval restarts at the current time instead of bursting
to catch up). Their intervals are the defaults of :data:`STREAMABLE` (None: the telemetry
rate of the settings) until a ground station changes them with MAV_CMD_SET_MESSAGE_INTERVAL
(common.xml: interval in microseconds; 0 = back to the default, -1 = off).
MAV_CMD_REQUEST_MESSAGE queues a message to be sent once, after the COMMAND_ACK.
HEARTBEAT goes at 1 Hz of wall time, whatever the sim's speed, so that link supervision
works. Sim time going backwards (a sim restart) restarts every stream: each is due at the
first step of the new run, not when the old run's time comes round again.

The schedule only decides; the core builds and sends the messages (it holds the state).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from pymavlink.dialects.v20 import common as mav

STREAMABLE: Mapping[int, float | None] = {
    mav.MAVLINK_MSG_ID_SYS_STATUS: 1.0,
    mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED: None,      # None: the telemetry rate
    mav.MAVLINK_MSG_ID_ATTITUDE: None,
    mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: None,
    mav.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED: None,
    mav.MAVLINK_MSG_ID_NAV_CONTROLLER_OUTPUT: None,
    mav.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT: None,
    mav.MAVLINK_MSG_ID_MISSION_CURRENT: 1.0,
    mav.MAVLINK_MSG_ID_HOME_POSITION: 1.0,
    mav.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN: 1.0,
    mav.MAVLINK_MSG_ID_ESTIMATOR_STATUS: None,        # only with --navigation ekf
}
"""Streams (message id -> default interval in s of sim time, None: the telemetry rate), in
the order they are sent when due at the same step."""

REQUESTABLE = frozenset(STREAMABLE) | {mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION,
                                       mav.MAVLINK_MSG_ID_HEARTBEAT}
"""Messages MAV_CMD_REQUEST_MESSAGE may ask for."""

HEARTBEAT_PERIOD_S = 1.0
_EPS_S = 1e-9           # a stream due at t is due at t - 1 ns (float sums of intervals)


class TelemetrySchedule:
    """Stream intervals, their next due times, and the messages requested once.

    Parameters
    ----------
    rate_hz : float
        The telemetry rate (Hz of sim time) of the streams without their own default.
    streams : mapping id -> default interval (s) or None
        The streams and their order (default :data:`STREAMABLE`).
    requestable : set of ids
        What REQUEST_MESSAGE may ask for (default :data:`REQUESTABLE`).
    """

    def __init__(self, rate_hz: float, streams: Mapping[int, float | None] = STREAMABLE,
                 requestable: frozenset[int] = REQUESTABLE) -> None:
        self.rate_hz = rate_hz
        self.streams = dict(streams)
        self.requestable = requestable | frozenset(self.streams)
        self._custom: dict[int, float] = {}       # id -> interval (s); <= 0: off
        self._next_t: dict[int, float] = {}
        self._next_due = 0.0                      # earliest next time of any stream
        self._last_t: float | None = None         # sim time of the last due() call
        self._requested: list[int] = []
        self._next_heartbeat_wall = 0.0

    # -- intervals ---------------------------------------------------------------------
    def interval_s(self, msgid: int) -> float:
        """Current interval (s of sim time) of stream ``msgid``; <= 0 means off."""
        if msgid in self._custom:
            return self._custom[msgid]
        default = self.streams[msgid]
        return default if default is not None else 1.0 / self.rate_hz

    def set_message_interval(self, msgid: int, interval_us: float) -> int:
        """MAV_CMD_SET_MESSAGE_INTERVAL (param1 message id, param2 interval in us: 0 the
        default, < 0 off); returns the MAV_RESULT. A changed stream is due at once."""
        if msgid not in self.streams:
            return mav.MAV_RESULT_DENIED if msgid in self.requestable else \
                mav.MAV_RESULT_UNSUPPORTED
        if not math.isfinite(interval_us):
            return mav.MAV_RESULT_DENIED
        if interval_us == 0:
            self._custom.pop(msgid, None)
        elif interval_us < 0:
            self._custom[msgid] = -1.0
        else:
            self._custom[msgid] = interval_us / 1e6
        self._next_t.pop(msgid, None)
        self._next_due = 0.0
        return mav.MAV_RESULT_ACCEPTED

    def restart(self) -> None:
        """Every stream due at the next step (sim time restarted)."""
        self._next_t.clear()
        self._next_due = 0.0
        self._last_t = None

    def set_rate(self, rate_hz: float) -> None:
        """A new telemetry rate: every stream restarts (due at the next step)."""
        if rate_hz != self.rate_hz:
            self.rate_hz = rate_hz
            self._next_t.clear()
            self._next_due = 0.0

    # -- what is due -------------------------------------------------------------------
    def due(self, t: float) -> list[int]:
        """The streams due at sim time ``t`` (s), in stream order; advances each of them.
        A ``t`` before the previous call's restarts the schedule first."""
        if self._last_t is not None and t < self._last_t:
            self.restart()
        self._last_t = t
        if t + _EPS_S < self._next_due:
            return []                 # nothing due: the common case at 200 Hz
        out = []
        for msgid in self.streams:
            iv = self.interval_s(msgid)
            if iv <= 0:
                continue
            nxt = self._next_t.get(msgid, 0.0)
            if t + _EPS_S >= nxt:
                self._next_t[msgid] = t + iv if t - nxt > iv else nxt + iv
                out.append(msgid)
        self._next_due = min((self._next_t.get(m, 0.0) for m in self.streams
                              if self.interval_s(m) > 0), default=0.0) if self._next_t else 0.0
        return out

    def request(self, msgid: int) -> int:
        """MAV_CMD_REQUEST_MESSAGE (param1 message id): queue it; returns the MAV_RESULT."""
        if msgid not in self.requestable:
            return mav.MAV_RESULT_UNSUPPORTED
        self._requested.append(msgid)
        return mav.MAV_RESULT_ACCEPTED

    def take_requested(self) -> list[int]:
        """The messages requested since the last call (to send after the COMMAND_ACK)."""
        out, self._requested = self._requested, []
        return out

    def heartbeat_due(self, wall: float) -> bool:
        """Whether the 1 Hz HEARTBEAT is due at wall time ``wall`` (s); if so, the next one
        is due one period later."""
        if wall >= self._next_heartbeat_wall:
            self._next_heartbeat_wall = wall + HEARTBEAT_PERIOD_S
            return True
        return False


__all__ = ["HEARTBEAT_PERIOD_S", "REQUESTABLE", "STREAMABLE", "TelemetrySchedule"]
