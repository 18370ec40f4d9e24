"""Progress tracker: waypoints in order within their radius, loiter turns and time."""

import math

import pytest

from autopilot.mission import (
    ItemReached,
    Loiter,
    Mission,
    MissionProgress,
    SpeedChange,
    Waypoint,
    advance,
    start_progress,
)


def test_waypoints_are_reached_in_order_within_their_radius():
    m = Mission((Waypoint(10, 0, 1.0), SpeedChange(1.0), Waypoint(10, 10, 2.0)))
    p = MissionProgress(m)
    assert p.update(0.0, 0.0, 10.0) == ()          # at waypoint 2 first: not yet (order)
    assert p.current == 0
    assert p.update(1.0, 8.9, 0.0) == ()           # 1.1 m away, radius 1
    assert p.update(2.0, 9.1, 0.2) == (ItemReached(0, 2.0),)
    assert p.current == 2                          # the speed item completed silently
    assert p.update(3.0, 10.0, 8.1) == (ItemReached(2, 3.0),)
    assert p.finished and p.current is None
    assert p.reached_times == {0: 2.0, 2: 3.0}
    assert p.completed_times == {0: 2.0, 1: 2.0, 2: 3.0}


def test_waypoints_at_the_start_are_reached_at_the_first_update():
    m = Mission((Waypoint(0.5, 0, 2.0), Waypoint(1.5, 0, 2.0), Waypoint(50, 0, 2.0)))
    state, events = advance(m, start_progress(m), 0.0, 0.0, 0.0)
    assert events == (ItemReached(0, 0.0), ItemReached(1, 0.0)) and state.current == 2


def test_loiter_turns_count_the_angle_swept_in_its_direction():
    R = 10.0
    m = Mission((Loiter(0, 0, R, clockwise=True, turns=1.5), Waypoint(100, 0)))
    p = MissionProgress(m, loiter_acceptance_m=1.0)
    assert p.update(0.0, 0.0, 0.0) == ()                       # at the centre: not on it
    events = []
    n = 400
    for k in range(n + 1):                                     # two turns clockwise
        phi = 4 * math.pi * k / n
        events += p.update(1.0 + k, R * math.cos(phi), R * math.sin(phi))
        if k == int(0.74 * n):
            assert p.current == 0                              # 1.48 turns: not complete
    assert events == [ItemReached(0, 1.0)]
    done = p.completed_times[0]
    assert done - 1.0 == pytest.approx(0.75 * n, abs=1.0)      # after 1.5 turns
    # the other way round does not count
    q = MissionProgress(m, loiter_acceptance_m=1.0)
    for k in range(n + 1):
        phi = -4 * math.pi * k / n
        q.update(float(k), R * math.cos(phi), R * math.sin(phi))
    assert q.current == 0 and 0 in q.reached_times


def test_loiter_time_and_unlimited_loiter():
    m = Mission((Loiter(0, 0, 5.0, False, time_s=30.0), Loiter(50, 0, 5.0)))
    p = MissionProgress(m)
    p.update(0.0, 5.5, 0.0)                                    # within 2 m of the circle
    assert p.reached_times == {0: 0.0}
    p.update(29.9, 0.0, 5.0)
    assert p.current == 0
    p.update(30.0, 0.0, 5.0)
    assert p.current == 1
    for k in range(1000):
        p.update(31.0 + k, 50 + 5 * math.cos(k * 0.1), 5 * math.sin(k * 0.1))
    assert p.current == 1 and 1 in p.reached_times and not p.finished


def test_first_item_and_bad_arguments():
    m = Mission((Waypoint(0, 0), Waypoint(50, 0)))
    p = MissionProgress(m, first_item=1)
    assert p.update(0.0, 0.0, 0.0) == ()
    with pytest.raises(ValueError):
        MissionProgress(m, first_item=5)
    with pytest.raises(ValueError):
        MissionProgress(m, loiter_acceptance_m=0.0)
