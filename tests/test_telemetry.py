"""The telemetry schedule alone: intervals in sim time, SET_MESSAGE_INTERVAL, REQUEST_MESSAGE."""

import random

import pytest
from pymavlink.dialects.v20 import common as mav

from autopilot.vehicle.telemetry import REQUESTABLE, STREAMABLE, TelemetrySchedule

ATT = mav.MAVLINK_MSG_ID_ATTITUDE
SYS = mav.MAVLINK_MSG_ID_SYS_STATUS
VERSION = mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION


def due_times(sched, msgid, times):
    return [t for t in times if msgid in sched.due(t)]


def steps(n, dt=0.005):
    return [k * dt for k in range(n)]


def test_defaults_at_the_telemetry_rate_and_1_hz_in_stream_order():
    s = TelemetrySchedule(10.0)
    first = s.due(0.0)
    assert first == list(STREAMABLE)            # everything is due at the first step, in order
    counts = {m: 1 for m in first}
    for t in steps(400)[1:]:                    # 0 .. 1.995 s at 200 Hz
        for m in s.due(t):
            counts[m] += 1
    for msgid, default in STREAMABLE.items():
        per_s = 10 if default is None else 1 / default
        assert counts[msgid] == 2 * per_s, msgid


def test_due_times_follow_the_interval_grid():
    s = TelemetrySchedule(10.0)
    got = due_times(s, ATT, steps(200))
    assert got == pytest.approx([0.1 * k for k in range(10)], abs=1e-12)


def test_set_message_interval_results_and_effect():
    s = TelemetrySchedule(10.0)
    assert s.set_message_interval(ATT, 50_000) == mav.MAV_RESULT_ACCEPTED
    assert s.interval_s(ATT) == pytest.approx(0.05)
    assert len(due_times(s, ATT, steps(200))) == 20
    assert s.set_message_interval(ATT, -1) == mav.MAV_RESULT_ACCEPTED
    assert s.interval_s(ATT) <= 0 and due_times(s, ATT, steps(200, 0.01)) == []
    assert s.set_message_interval(ATT, 0) == mav.MAV_RESULT_ACCEPTED   # back to the default
    assert s.interval_s(ATT) == pytest.approx(0.1)
    # a message that can be requested but not streamed, one that cannot, a bad interval
    assert s.set_message_interval(VERSION, 1000) == mav.MAV_RESULT_DENIED
    assert s.set_message_interval(9999, 1000) == mav.MAV_RESULT_UNSUPPORTED
    assert s.set_message_interval(ATT, float("nan")) == mav.MAV_RESULT_DENIED
    assert s.interval_s(ATT) == pytest.approx(0.1)


def test_a_changed_stream_is_due_at_once():
    s = TelemetrySchedule(10.0)
    s.due(0.0)
    assert s.due(0.05) == []
    s.set_message_interval(SYS, 200_000)
    assert s.due(0.05) == [SYS]
    # less than one interval late: it keeps the grid of t = 0 (0.2, 0.4 ...)
    assert due_times(s, SYS, [0.1, 0.15, 0.2, 0.25, 0.3]) == [0.2]


def test_a_late_stream_restarts_instead_of_bursting():
    s = TelemetrySchedule(10.0)
    s.due(0.0)
    assert ATT in s.due(5.0)                    # 49 intervals late: once, not 49 times
    assert ATT not in s.due(5.05)
    assert ATT in s.due(5.1)


def test_set_rate_restarts_every_stream():
    s = TelemetrySchedule(10.0)
    s.due(0.0)
    assert s.due(0.01) == []
    s.set_rate(10.0)                            # same rate: nothing changes
    assert s.due(0.01) == []
    s.set_rate(4.0)
    assert s.due(0.01) == list(STREAMABLE)
    assert s.interval_s(ATT) == pytest.approx(0.25)


def test_request_message_is_queued_once_for_after_the_ack():
    s = TelemetrySchedule(10.0)
    assert s.request(VERSION) == mav.MAV_RESULT_ACCEPTED
    assert s.request(mav.MAVLINK_MSG_ID_HEARTBEAT) == mav.MAV_RESULT_ACCEPTED
    assert s.request(12345) == mav.MAV_RESULT_UNSUPPORTED
    assert s.take_requested() == [VERSION, mav.MAVLINK_MSG_ID_HEARTBEAT]
    assert s.take_requested() == []
    assert set(STREAMABLE) <= REQUESTABLE


def test_heartbeat_at_1_hz_of_wall_time():
    s = TelemetrySchedule(10.0)
    walls = [0.1 * k for k in range(35)]
    assert [w for w in walls if s.heartbeat_due(w)] == pytest.approx([0.0, 1.0, 2.0, 3.0])


@pytest.mark.parametrize("seed", range(20))
@pytest.mark.slow
def test_sends_fall_on_the_first_step_of_each_interval(seed):
    """With steps shorter than the interval, the k-th send of a stream is the first step at
    or after k intervals (computed here from the step list, independently of the schedule)."""
    rng = random.Random(seed)
    s = TelemetrySchedule(rng.uniform(1.0, 50.0))
    dt = rng.choice([0.001, 0.005, 0.01, 0.02])
    for msgid in STREAMABLE:
        if rng.random() < 0.5:
            s.set_message_interval(msgid, rng.uniform(2e4, 2e6))
    times = [k * dt for k in range(2000)]
    sent: dict[int, list[float]] = {m: [] for m in STREAMABLE}
    for t in times:
        for m in s.due(t):
            sent[m].append(t)
    for m, got in sent.items():
        iv = s.interval_s(m)
        if dt >= iv:
            assert got == times, m              # due at every step
            continue
        expected = []
        k = 0
        while k * iv <= times[-1] + 1e-9:
            expected.append(next(t for t in times if t >= k * iv - 1e-9))
            k += 1
        assert got == expected, (m, iv, dt)


def test_sim_time_going_back_restarts_every_stream():
    """A sim restart: every stream is due at the first step of the new run, and keeps the
    new run's grid (not silent until the old run's time comes round again)."""
    s = TelemetrySchedule(10.0)
    for k in range(601):                        # 30 s of the old run at 20 Hz
        s.due(k * 0.05)
    assert s.due(0.0) == list(STREAMABLE)
    assert due_times(s, ATT, [0.05, 0.1, 0.15, 0.2]) == [0.1, 0.2]
    assert SYS in s.due(1.0)
