"""Mission model: validation errors (item, field, expectation), YAML files, shipped missions."""

import math
from pathlib import Path

import pytest
import yaml

from autopilot import geo
from autopilot.mission import (
    GeoOrigin,
    Loiter,
    Mission,
    MissionError,
    SpeedChange,
    StartPose,
    Waypoint,
    load_mission,
    mission_from_mapping,
    mission_to_mapping,
)
from autopilot.mission import constants as mc
from autopilot.model.vehicle import load_vehicle

MISSIONS = Path(__file__).resolve().parents[1] / "missions"
SHIPPED = ("survey", "square", "hairpin", "loiter", "line")


@pytest.fixture(scope="module")
def vehicle():
    return load_vehicle("remus100-paper")


def wp(n, e, **kw):
    return {"waypoint": {"north_m": n, "east_m": e, **kw}}


# (items, file entry number, field, words of the expectation, MAV_MISSION_RESULT)
BAD = [
    ([{"land": {"north_m": 1, "east_m": 2}}], 0, "type", "unknown item", mc.MAV_MISSION_INVALID),
    ([wp(1, 2), {"waypoint": {"north_m": 1}}], 1, "east_m", "missing", mc.MAV_MISSION_INVALID),
    ([wp(1, float("nan"))], 0, "east_m", "finite", mc.MAV_MISSION_INVALID),
    ([wp(float("inf"), 1)], 0, "north_m", "finite", mc.MAV_MISSION_INVALID),
    ([wp(1, 2, acceptance_radius_m=0.0)], 0, "acceptance_radius_m", "> 0",
     mc.MAV_MISSION_INVALID_PARAM2),
    ([wp(1, 2, acceptance_radius_m=-3)], 0, "acceptance_radius_m", "> 0",
     mc.MAV_MISSION_INVALID_PARAM2),
    ([wp(0, 5), {"loiter": {"north_m": 1, "east_m": 2, "radius_m": 0}}], 1, "radius_m", "> 0",
     mc.MAV_MISSION_INVALID_PARAM3),
    ([{"speed": {"speed_m_s": 3.0}}, wp(1, 2)], 0, "speed_m_s", "[0.2, 2.5]",
     mc.MAV_MISSION_INVALID_PARAM2),
    ([wp(5, 5), wp(1, 2, speed_m_s=0.1)], 1, "speed_m_s", "[0.2, 2.5]",
     mc.MAV_MISSION_INVALID_PARAM2),
    ([wp(1, 2), {"speed": {"speed_m_s": 1.0}}, wp(1, 2)], 2, "north_m, east_m",
     "different from the previous waypoint", mc.MAV_MISSION_INVALID_PARAM5_X),
    ([wp(1, 2, colour="red")], 0, "colour", "unknown field", mc.MAV_MISSION_INVALID),
    ([wp(1, 2), {"loiter": {"north_m": 1, "east_m": 2, "turns": 1, "time_s": 5}}], 1,
     "turns", "not both", mc.MAV_MISSION_INVALID_PARAM1),
    ([wp(1, 2), {"loiter": {"north_m": 1, "east_m": 2, "turns": -1}}], 1, "turns", "> 0",
     mc.MAV_MISSION_INVALID_PARAM1),
    ([{"loiter": {"north_m": 1, "east_m": 2, "direction": "widdershins"}}], 0, "direction",
     "clockwise", mc.MAV_MISSION_INVALID),
    ([{"loiter": {"north_m": 1, "east_m": 2}}, wp(5, 5)], 1, "command",
     "no item after an unlimited loiter", mc.MAV_MISSION_INVALID),
    ([{"waypoint": {"lat_deg": 41.5, "lon_deg": -70.6}}], 0, "lat_deg", "origin",
     mc.MAV_MISSION_INVALID),
    ([{"waypoint": {"north_m": "ten", "east_m": 1}}], 0, "north_m", "a number",
     mc.MAV_MISSION_INVALID),
]


@pytest.mark.parametrize(("items", "index", "field", "words", "result"), BAD)
def test_bad_missions_name_item_field_and_expectation(vehicle, items, index, field, words,
                                                      result):
    with pytest.raises(MissionError) as info:
        mission_from_mapping({"items": items}, vehicle)
    err = info.value
    assert (err.index, err.field, err.result) == (index, field, result)
    assert words in err.expected
    assert str(err).startswith(f"item {index}") and f"field '{field}'" in str(err)


def test_file_errors_name_the_file(tmp_path, vehicle):
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump({"items": [wp(0, 0), wp(1, 2, acceptance_radius_m=-1)]}))
    with pytest.raises(MissionError, match=r"bad\.yaml: item 1 \(waypoint\): field "
                                           r"'acceptance_radius_m': expected a value > 0"):
        load_mission(path, vehicle)
    path.write_text("items: [1, 2")
    with pytest.raises(Exception, match="bad.yaml"):
        load_mission(path, vehicle)


def test_top_level_errors(vehicle):
    with pytest.raises(MissionError, match="'items'"):
        mission_from_mapping({"name": "x"}, vehicle)
    with pytest.raises(MissionError, match="'waypoints'.*unknown"):
        mission_from_mapping({"waypoints": []}, vehicle)
    with pytest.raises(MissionError, match="non-empty list"):
        mission_from_mapping({"items": []}, vehicle)
    with pytest.raises(MissionError, match="start.speed_m_s"):
        mission_from_mapping({"start": {"speed_m_s": -1}, "items": [wp(1, 1)]}, vehicle)
    with pytest.raises(MissionError, match="origin.lat_deg"):
        mission_from_mapping({"origin": {"lat_deg": 95, "lon_deg": 0}, "items": [wp(1, 1)]},
                             vehicle)


def test_dataclasses_validate_on_construction():
    with pytest.raises(MissionError, match="acceptance_radius_m"):
        Waypoint(0.0, 0.0, 0.0)
    with pytest.raises(MissionError, match="radius_m"):
        Loiter(0.0, 0.0, -5.0)
    with pytest.raises(MissionError, match="speed_m_s"):
        SpeedChange(float("nan"))
    with pytest.raises(MissionError) as info:
        Mission((Waypoint(0, 0), Waypoint(0, 0.0005)))
    assert info.value.index == 1
    with pytest.raises(MissionError, match="type"):
        Mission((Waypoint(0, 0), "land"))  # type: ignore[arg-type]
    # a loiter at a waypoint's position is not a duplicate waypoint
    assert len(Mission((Waypoint(0, 0), Loiter(0, 0, 10.0, turns=1.0)))) == 2


def test_waypoint_speed_is_a_speed_item_before_it(vehicle):
    m = mission_from_mapping({"items": [wp(10, 0), wp(20, 0, speed_m_s=1.0), wp(30, 0)]},
                             vehicle)
    assert [type(i).__name__ for i in m.items] == \
        ["Waypoint", "SpeedChange", "Waypoint", "Waypoint"]
    assert m.items[1].speed_m_s == 1.0
    m2 = mission_from_mapping({"items": [{"speed": {"speed_m_s": "default"}}, wp(1, 1)]},
                              vehicle)
    assert m2.items[0].speed_m_s is None


def test_lat_lon_positions_are_converted_about_the_origin(vehicle):
    o = GeoOrigin(41.5245, -70.6712)
    lat, lon = geo.ned_to_latlon(80.0, -60.0, o.lat_deg, o.lon_deg)
    m = mission_from_mapping({"origin": {"lat_deg": o.lat_deg, "lon_deg": o.lon_deg},
                              "items": [{"waypoint": {"lat_deg": lat, "lon_deg": lon}}]},
                             vehicle)
    # inverse of the same projection: exact to rounding
    assert m.items[0].north_m == pytest.approx(80.0, abs=1e-6)
    assert m.items[0].east_m == pytest.approx(-60.0, abs=1e-6)
    # 1 deg of latitude is R pi / 180 = 111.195 km on the mean-radius sphere
    n, e = geo.latlon_to_ned(o.lat_deg + 1e-3, o.lon_deg, o.lat_deg, o.lon_deg)
    assert n == pytest.approx(111.19508, rel=1e-6) and e == 0.0
    # east scale shrinks with cos(lat0); longitude differences wrap across 180 deg
    _, e = geo.latlon_to_ned(60.0, 179.9995, 60.0, -179.9995)
    assert e == pytest.approx(-2 * 0.0005 * math.pi / 180 * geo.EARTH_RADIUS_M * 0.5,
                              rel=1e-9)


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_missions_load(vehicle, name):
    m = load_mission(MISSIONS / f"{name}.yaml", vehicle)
    assert m.name == name and m.nav_indices
    assert isinstance(m.start, StartPose)
    # mapping round trip: the dumped file loads to the same mission
    again = mission_from_mapping(yaml.safe_load(yaml.safe_dump(mission_to_mapping(m))), vehicle)
    assert again.items == m.items and again.start == m.start and again.origin == m.origin


def test_survey_has_six_long_legs(vehicle):
    m = load_mission(MISSIONS / "survey.yaml", vehicle)
    pts = [(m.start.north_m, m.start.east_m)] + [(w.north_m, w.east_m) for _, w in m.waypoints]
    legs = [math.dist(a, b) for a, b in zip(pts, pts[1:], strict=False)]
    assert sum(1 for d in legs if 50 <= d <= 100) >= 6


def test_hairpin_first_waypoint_is_behind_the_start(vehicle):
    m = load_mission(MISSIONS / "hairpin.yaml", vehicle)
    s, w = m.start, m.items[0]
    ahead = (w.north_m - s.north_m) * math.cos(s.yaw_rad) + \
        (w.east_m - s.east_m) * math.sin(s.yaw_rad)
    assert ahead < 0 and s.speed_m_s > 0
