"""The mission service alone: its state and what it asks of the vehicle through VehicleHooks.

Uploads, current-item changes and clears go through the real mission protocol (messages
packed and parsed with pymavlink, `wire`), against a recording vehicle.
"""

from pathlib import Path

import pytest
from lossy_relay import wire
from pymavlink.dialects.v20 import common as mav

from autopilot.geo import DEFAULT_ORIGIN_DEG
from autopilot.link.statustext import TextIds
from autopilot.mission import GeoOrigin, load_mission, mission_to_items
from autopilot.model import load_vehicle
from autopilot.vehicle.mission_service import MissionService, VehicleHooks

V = load_vehicle("remus100-paper")
ORIGIN = GeoOrigin(*DEFAULT_ORIGIN_DEG)
GCS_IDS = (255, 190)
GCS = mav.MAVLink(None, *GCS_IDS)
SQUARE = Path(__file__).resolve().parents[1] / "missions" / "square.yaml"


class Vehicle:
    """Records every hook call and every message the service sends."""

    def __init__(self, state=None):
        self.calls: list[tuple] = []
        self.sent: list = []
        self.state = state
        self.service = MissionService.default(V)
        self.service.attach(self.sent.append, VehicleHooks(
            activate_auto=lambda k: self.calls.append(("activate_auto", k)),
            standby_after_clear=lambda: self.calls.append(("standby_after_clear",)),
            statustext=lambda text, sev: self.calls.append(("statustext", text)),
            state=lambda: self.state, origin=lambda: ORIGIN), TextIds(), max_items=50)

    def gcs(self, msg, wall=0.0):
        return self.service.handle(wire(msg, *GCS_IDS), wall)

    def upload(self, items):
        """MISSION_COUNT, then each requested item; returns the MISSION_ACK result."""
        before = len(self.sent)
        self.gcs(GCS.mission_count_encode(1, 1, len(items), 0))
        for _ in range(len(items) + 1):
            reqs = [m for m in self.sent[before:] if m.get_type() == "MISSION_REQUEST_INT"]
            acks = [m for m in self.sent[before:] if m.get_type() == "MISSION_ACK"]
            if acks:
                return acks[-1].type
            before = len(self.sent)
            self.gcs(items[reqs[-1].seq].to_int_msg(1, 1))
        raise AssertionError("no MISSION_ACK")

    def of_type(self, t):
        return [m for m in self.sent if m.get_type() == t]


def square_items():
    return mission_to_items(load_mission(SQUARE, V), ORIGIN)


def test_before_attach_the_protocol_is_refused_loudly():
    s = MissionService.default(V)
    assert not s.has_mission and s.item_count == 0 and s.current == 0 and s.reached == ()
    with pytest.raises(RuntimeError, match="attach"):
        s.tick(0.0)


def test_upload_sets_the_state_and_asks_for_auto_from_item_0():
    v = Vehicle()
    assert v.upload(square_items()) == mav.MAV_MISSION_ACCEPTED
    s = v.service
    assert s.has_mission and s.item_count == 4 and s.current == 0 and s.reached == ()
    assert [w.north_m for _, w in s.mission.waypoints] == pytest.approx([60, 60, 0, 0],
                                                                        abs=0.01)
    assert v.calls == [("statustext", "mission accepted: 4 items"), ("activate_auto", 0)]


def test_executor_and_set_current():
    v = Vehicle()
    v.upload(square_items())
    s = v.service
    s.item_reached(0)
    s.executor_at(1)
    s.item_reached(1)
    s.executor_at(2)
    assert s.reached == (0, 1) and s.current == 2
    v.sent.clear()
    s.executor_moved(finished=False, active=True)
    assert v.of_type("MISSION_CURRENT")[-1].seq == 2          # the server's broadcast
    cur = s.mission_current_msg()
    assert (cur.seq, cur.total, cur.mission_state) == (2, 4, mav.MISSION_STATE_ACTIVE)
    # a ground station makes item 1 current: reached from 1 on forgotten, AUTO again from 1
    v.calls.clear()
    assert s.do_set_mission_current(1, 0) == mav.MAV_RESULT_ACCEPTED
    assert s.current == 1 and s.reached == (0,)
    assert v.calls == [("activate_auto", 1)]
    assert s.do_set_mission_current(9, 0) == mav.MAV_RESULT_FAILED
    # MISSION_START from an item
    assert s.start_from(3) and s.current == 3 and s.reached == (0,)
    assert not s.start_from(4) and s.current == 3
    s.executor_moved(finished=True, active=False)
    assert s.mission_current_msg().mission_state == mav.MISSION_STATE_COMPLETE


def test_clear_empties_the_state_and_asks_for_standby():
    v = Vehicle()
    v.upload(square_items())
    v.service.item_reached(0)
    v.calls.clear()
    v.gcs(GCS.mission_clear_all_encode(1, 1, 0))
    s = v.service
    assert not s.has_mission and s.item_count == 0 and s.reached == () and s.current == 0
    assert v.calls == [("statustext", "mission cleared"), ("standby_after_clear",)]
    assert s.mission_current_msg().mission_state == mav.MISSION_STATE_NO_MISSION


def test_an_invalid_upload_is_refused_and_changes_nothing():
    v = Vehicle(state=(0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    v.upload(square_items())
    v.calls.clear()
    items = square_items()
    bad = [items[0].replace(x=items[1].x, y=items[1].y)] + items[1:]   # two equal points
    assert v.upload(bad) == mav.MAV_MISSION_INVALID_PARAM5_X
    assert v.service.has_mission and v.service.item_count == 4
    assert v.calls == []                        # no hook: the old mission is in force


def test_plans_start_where_they_are_asked():
    v = Vehicle()
    v.upload(square_items())
    s = v.service
    x = (0.0, 0.0, 0.0, 0.5, 0.0, 0.0)
    nav = s.plan_auto(10.0, x, first_item=2)
    assert nav.current_seq == 2 and nav.sample(10.0).xd == pytest.approx(0.0, abs=1e-6)
    assert s.plan_auto(10.0, x).current_seq == 0            # from the current item
    goto = s.plan_goto(5.0, x, (30.0, 20.0))
    assert goto.target(5.0) == (30.0, 20.0)
    loiter = s.plan_loiter(5.0, x)
    circle = loiter.plan.final_loiter
    assert (circle.cn ** 2 + circle.ce ** 2) ** 0.5 == pytest.approx(s.limits.end_loiter_radius_m)
    v.gcs(GCS.mission_clear_all_encode(1, 1, 0))
    with pytest.raises(ValueError, match="no mission"):
        s.plan_auto(10.0, x)
