"""Missions to and from MAVLink items: numbers vs pymavlink, frames, refusals, round trips."""

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from pymavlink.dialects.v20 import common

from autopilot.mission import (
    GeoOrigin,
    Loiter,
    Mission,
    MissionError,
    MissionItemInt,
    SpeedChange,
    Waypoint,
    load_mission,
    mission_from_items,
    mission_to_items,
)
from autopilot.mission import constants as mc
from autopilot.model.vehicle import load_vehicle

MISSIONS = Path(__file__).resolve().parents[1] / "missions"
ORIGIN = GeoOrigin(41.5245, -70.6712)


@pytest.fixture(scope="module")
def vehicle():
    return load_vehicle("remus100-paper")


def test_constants_match_pymavlink():
    names = [n for n in dir(mc) if n.startswith(("MAV_CMD_", "MAV_FRAME_", "MAV_MISSION_",
                                                  "SPEED_TYPE_"))]
    assert len(names) > 20
    for name in names:
        assert getattr(mc, name) == getattr(common, name), name
    for table in (mc.SUPPORTED_COMMANDS, mc.OTHER_COMMAND_NAMES, mc.FRAME_NAMES):
        for number, name in table.items():
            assert getattr(common, name) == number, name


def item(seq, command, frame=mc.MAV_FRAME_LOCAL_NED, **kw):
    return MissionItemInt(seq, frame, command, **kw)


def test_local_ned_items_carry_metres_times_1e4(vehicle):
    items = [item(0, mc.MAV_CMD_NAV_WAYPOINT, x=123456, y=-7890, z=3.0, param2=2.5)]
    m = mission_from_items(items, None, vehicle)
    w = m.items[0]
    assert (w.north_m, w.east_m, w.depth_m, w.acceptance_radius_m) == (12.3456, -0.789, 3.0,
                                                                       2.5)
    back = mission_to_items(m)[0]
    assert (back.frame, back.x, back.y, back.z) == (mc.MAV_FRAME_LOCAL_NED, 123456, -7890, 3.0)


@pytest.mark.parametrize("frame", [mc.MAV_FRAME_GLOBAL_INT, mc.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                                   mc.MAV_FRAME_GLOBAL, mc.MAV_FRAME_GLOBAL_RELATIVE_ALT])
def test_global_items_convert_about_the_origin(vehicle, frame):
    # 0.001 deg north of the origin = 111.195 m; z is altitude (up), depth = -z
    items = [item(0, mc.MAV_CMD_NAV_WAYPOINT, frame, x=415255000, y=-706712000, z=-4.0)]
    w = mission_from_items(items, ORIGIN, vehicle).items[0]
    assert w.north_m == pytest.approx(111.19508, rel=1e-6)
    assert w.east_m == pytest.approx(0.0, abs=1e-6)
    assert w.depth_m == 4.0


def test_defaults_for_zero_or_nan_parameters(vehicle):
    items = [item(0, mc.MAV_CMD_NAV_WAYPOINT, x=10000, param2=0.0),
             item(1, mc.MAV_CMD_NAV_WAYPOINT, x=20000, param2=math.nan, param1=5.0,
                  param4=1.0),
             item(2, mc.MAV_CMD_NAV_LOITER_TURNS, x=300000, param1=2.0, param3=-15.0),
             item(3, mc.MAV_CMD_NAV_LOITER_UNLIM, x=600000, param3=0.0)]
    m = mission_from_items(items, None, vehicle)
    assert m.items[0].acceptance_radius_m == 2.0 and m.items[1].acceptance_radius_m == 2.0
    assert m.items[2] == Loiter(30.0, 0.0, 15.0, False, turns=2.0)
    assert m.items[3].radius_m == 20.0 and m.items[3].clockwise and m.items[3].unlimited


REFUSALS = [
    (item(0, 21), "command", mc.MAV_MISSION_UNSUPPORTED, "MAV_CMD_NAV_LAND"),
    (item(0, 177), "command", mc.MAV_MISSION_UNSUPPORTED, "MAV_CMD_DO_JUMP"),
    (item(0, 31337), "command", mc.MAV_MISSION_UNSUPPORTED, "MAV_CMD 31337"),
    (item(0, 16, frame=mc.MAV_FRAME_GLOBAL_INT), "frame", mc.MAV_MISSION_UNSUPPORTED_FRAME,
     "origin"),
    (item(0, 16, frame=8), "frame", mc.MAV_MISSION_UNSUPPORTED_FRAME, "MAV_FRAME_BODY_NED"),
    (item(0, 16, param2=-1.0), "param2", mc.MAV_MISSION_INVALID_PARAM2, "acceptance"),
    (item(0, 16, param3=5.0), "param3", mc.MAV_MISSION_INVALID_PARAM3, "pass through"),
    (item(0, 16, z=math.inf), "z", mc.MAV_MISSION_INVALID_PARAM7, "finite"),
    (item(0, 18, param1=0.0), "param1", mc.MAV_MISSION_INVALID_PARAM1, "turns"),
    (item(0, 19, param1=math.nan), "param1", mc.MAV_MISSION_INVALID_PARAM1, "time"),
    (item(0, 18, param1=1.0, param3=math.inf), "param3", mc.MAV_MISSION_INVALID_PARAM3,
     "radius"),
    (item(0, 178, param2=-1.0), "param2", mc.MAV_MISSION_INVALID_PARAM2, "no change"),
    (item(0, 178, param2=9.0), "param2", mc.MAV_MISSION_INVALID_PARAM2, "[0.2, 2.5]"),
    (item(0, 16, autocontinue=0), "autocontinue", mc.MAV_MISSION_INVALID, "1"),
    (item(0, 16, mission_type=1), "mission_type", mc.MAV_MISSION_UNSUPPORTED, "MISSION"),
    (item(3, 16), "seq", mc.MAV_MISSION_INVALID_SEQUENCE, "0"),
]


@pytest.mark.parametrize(("it", "field", "result", "words"), REFUSALS)
def test_refusals_carry_seq_field_and_mission_result(vehicle, it, field, result, words):
    with pytest.raises(MissionError) as info:
        mission_from_items([it], None, vehicle)
    err = info.value
    assert (err.index, err.field, err.result) == (0, field, result)
    assert words in str(err)


def test_unsupported_command_is_named_with_its_number(vehicle):
    with pytest.raises(MissionError) as info:
        mission_from_items([item(0, 16, x=10000), item(1, 21)], None, vehicle)
    assert info.value.index == 1 and info.value.kind == "MAV_CMD_NAV_LAND"
    assert "got 'MAV_CMD_NAV_LAND (21)'" in str(info.value)


def test_identical_waypoints_from_items_are_refused(vehicle):
    with pytest.raises(MissionError) as info:
        mission_from_items([item(0, 16, x=10000), item(1, 16, x=10000)], None, vehicle)
    assert info.value.index == 1 and info.value.field == "x, y"
    assert info.value.result == mc.MAV_MISSION_INVALID_PARAM5_X


def _pack_unpack(it: MissionItemInt) -> MissionItemInt:
    """Through pymavlink's encoder and parser (float32 on the wire)."""
    mav = common.MAVLink(None, srcSystem=255, srcComponent=190)
    msg = mav.mission_item_int_encode(1, 1, **it.as_dict())
    buf = msg.pack(mav)
    parsed = common.MAVLink(None).parse_char(buf)
    return MissionItemInt.from_message(parsed)


def _assert_same_mission(a: Mission, b: Mission, pos_tol: float) -> None:
    assert len(a.items) == len(b.items)
    for x, y in zip(a.items, b.items, strict=True):
        assert type(x) is type(y)
        if isinstance(x, SpeedChange):
            assert x.speed_m_s == pytest.approx(y.speed_m_s, rel=1e-7)
            continue
        assert math.hypot(x.north_m - y.north_m, x.east_m - y.east_m) <= pos_tol
        assert x.depth_m == pytest.approx(y.depth_m, abs=1e-6)
        if isinstance(x, Waypoint):
            assert x.acceptance_radius_m == pytest.approx(y.acceptance_radius_m, rel=1e-7)
        else:
            assert (x.clockwise, x.unlimited) == (y.clockwise, y.unlimited)
            assert x.radius_m == pytest.approx(y.radius_m, rel=1e-7)
            for f in ("turns", "time_s"):
                assert (getattr(x, f) is None) == (getattr(y, f) is None)
                if getattr(x, f) is not None:
                    assert getattr(x, f) == pytest.approx(getattr(y, f), rel=1e-7)


@pytest.mark.parametrize("name", ["survey", "square", "hairpin", "loiter", "line"])
@pytest.mark.parametrize("frame", ["local", "global"])
def test_round_trip_yaml_items_mission(vehicle, name, frame):
    m = load_mission(MISSIONS / f"{name}.yaml", vehicle)
    origin = ORIGIN if frame == "global" else None
    items = [_pack_unpack(it) for it in mission_to_items(m, origin)]
    assert [it.seq for it in items] == list(range(len(m.items)))
    back = mission_from_items(items, origin, vehicle)
    # degE7 resolves 1.1 cm of latitude; metres * 1e4 resolves 0.1 mm
    _assert_same_mission(m, back, 0.012 if origin else 1e-4)


def test_mission_to_items_layout():
    m = Mission((SpeedChange(1.2), Waypoint(10, 20, 3.0), Loiter(0, 0, 15.0, False, time_s=60.0),
                 SpeedChange(None), Loiter(5, 5, 12.0, True, turns=2.5), Loiter(9, 9, 20.0)))
    its = mission_to_items(m)
    assert [it.command for it in its] == [178, 16, 19, 178, 18, 17]
    assert its[0].current == 1 and all(it.current == 0 for it in its[1:])
    assert (its[0].param1, its[0].param2) == (mc.SPEED_TYPE_GROUNDSPEED, 1.2)
    assert its[3].param2 == mc.SPEED_DEFAULT
    assert its[2].param3 == -15.0 and its[2].param1 == 60.0
    assert its[4].param3 == 12.0 and its[4].param1 == 2.5
    assert its[1].param2 == 3.0
    with pytest.raises(MissionError, match="frame"):
        mission_to_items(m, None, frame=mc.MAV_FRAME_GLOBAL_INT)


def test_one_item_type_for_model_and_protocol():
    from autopilot.mission import protocol as mission_protocol
    assert mission_protocol.MissionItem is MissionItemInt
    # The model's items go to the protocol as they are, and the pymavlink round trip keeps them.
    its = mission_to_items(load_mission(MISSIONS / "square.yaml", load_vehicle("remus100-paper")))
    for it in its:
        assert mission_protocol.MissionItem.from_int_msg(it.to_int_msg(1, 1)) == it


def test_item_checks_name_the_item_and_field():
    it = MissionItemInt(np.uint16(2), np.int64(1), 16, x=np.int32(-5), param2=np.float32(0.5))
    assert (it.seq, it.frame, it.x, it.param2) == (2, 1, -5, 0.5)
    assert all(type(getattr(it, f)) is int for f in ("seq", "frame", "x"))
    assert type(it.param2) is float
    with pytest.raises(MissionError) as info:
        MissionItemInt(4, 1, 16, y=2**31)
    assert (info.value.index, info.value.field, info.value.result) == (4, "y",
                                                                       mc.MAV_MISSION_INVALID)
    with pytest.raises(MissionError) as info:
        MissionItemInt(4, 1, 16, x=1.5)
    assert isinstance(info.value, TypeError) and info.value.field == "x"
    with pytest.raises(MissionError) as info:
        MissionItemInt(70000, 1, 16)
    assert info.value.index is None and info.value.field == "seq"


def test_mission_package_imports_no_pymavlink():
    code = ("import sys, autopilot.mission; "
            "sys.exit(any(m.startswith('pymavlink') for m in sys.modules))")
    assert subprocess.run([sys.executable, "-c", code], check=False).returncode == 0
