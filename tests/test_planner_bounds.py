"""Bounds of planning: the range limit of targets, loiter radii, the planning
budget (knots, duration, re-timing work), the ranges of the guidance settings, and that the
planner raises nothing but GuidanceError for any input.

Each case has a test that fails on the code before the bounds: there a 1000 km
go-to was planned (2.8 s), 1e15 m raised ArithmeticError, a 1e6 m loiter was accepted and
planned for 13-16 s, a 200 km local waypoint was accepted, GUID_ACC_MAX 0.001 and
LOIT_RADIUS_M 1e30 were accepted and the next plan failed in numpy's words.
"""

from __future__ import annotations

import math
import random
import re

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from autopilot import geo
from autopilot.guidance import (
    GuidanceError,
    GuidanceLimits,
    StartState,
    bounds,
    plan_goto,
    plan_loiter,
    plan_mission,
)
from autopilot.guidance.limits import LIMIT_RANGES
from autopilot.guidance.paths import Pose, arc_from, dubins
from autopilot.guidance.profile import (
    PathArrays,
    boundary_speeds,
    knot_count,
    make_knots,
    phases,
)
from autopilot.mission import (
    MAX_RANGE_M,
    Loiter,
    Mission,
    MissionError,
    MissionItemInt,
    SpeedChange,
    Waypoint,
    load_mission,
    mission_from_items,
    mission_from_mapping,
)
from autopilot.mission import constants as mc
from autopilot.mission.model import GeoOrigin
from autopilot.model.vehicle import load_vehicle
from autopilot.validation import ParameterError

VEHICLE = load_vehicle("remus100-paper")
LIMITS = GuidanceLimits.for_vehicle(VEHICLE)
REST = StartState(0.0, 0.0, 0.0, 0.0)
ORIGIN = GeoOrigin(41.52, -70.67)
NAN, INF = math.nan, math.inf


def _item(seq, command, x, y, frame=mc.MAV_FRAME_LOCAL_NED, p1=0.0, p2=0.0, p3=0.0):
    return MissionItemInt(seq, frame, command, int(seq == 0), 1, p1, p2, p3, 0.0, x, y, 0.0)


def _local(seq, north_m, east_m, command=mc.MAV_CMD_NAV_WAYPOINT, **kw):
    return _item(seq, command, round(north_m * 1e4), round(east_m * 1e4), **kw)


def _global(seq, north_m, east_m, command=mc.MAV_CMD_NAV_WAYPOINT, **kw):
    lat, lon = geo.ned_to_latlon(north_m, east_m, ORIGIN.lat_deg, ORIGIN.lon_deg)
    return _item(seq, command, round(lat * 1e7), round(lon * 1e7),
                 frame=mc.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, **kw)


# --------------------------------------------------------------------------- range limit

def test_the_range_limit_is_10_km_and_shared_by_model_and_planner():
    assert MAX_RANGE_M == bounds.MAX_RANGE_M == 10_000.0
    assert bounds.check_target(6000.0, -8000.0) == (6000.0, -8000.0)    # exactly 10 km


@pytest.mark.parametrize("north_m, words", [(1e6, "target 1000 km away"),
                                            (1e15, "target 1e\\+12 km away")])
def test_a_far_goto_is_refused_in_words_before_planning(north_m, words):
    with pytest.raises(GuidanceError, match=words + ": the range limit is 10 km"):
        bounds.check_target(north_m, 0.0)
    with pytest.raises(GuidanceError, match=words + ": the range limit is 10 km"):
        plan_goto((north_m, 0.0), REST, LIMITS)
    # DO_REPOSITION arrives as latitude/longitude; the vehicle converts it about its origin
    # and checks the same function
    lat, lon = geo.ned_to_latlon(north_m, 0.0, ORIGIN.lat_deg, ORIGIN.lon_deg)
    n, e = geo.latlon_to_ned(lat, lon, ORIGIN.lat_deg, ORIGIN.lon_deg)
    with pytest.raises(GuidanceError, match="range limit is 10 km"):
        bounds.check_target(n, e, "DO_REPOSITION target")


def test_a_goto_at_the_limit_is_planned():
    ref = plan_goto((0.0, 9999.0), REST, LIMITS)
    r = ref.sample(ref.items[0].arrival_s)
    assert (r.xd, r.yd) == pytest.approx((0.0, 9999.0), abs=1e-6)
    assert ref.spline.n_segments + 1 <= bounds.MAX_PLAN_KNOTS


def test_local_and_global_items_share_the_range_limit():
    wp = mc.MAV_CMD_NAV_WAYPOINT
    # 200 km in MAV_FRAME_LOCAL_NED (accepted before; the global ones stopped at 100 km)
    with pytest.raises(MissionError) as info:
        mission_from_items([_local(0, 10, 0), _local(1, 200_000.0, 0)], None, VEHICLE)
    exc = info.value
    assert (exc.index, exc.field, exc.result) == (1, "x, y", mc.MAV_MISSION_INVALID_PARAM5_X)
    assert "range limit of 10 km" in str(exc) and "200 km away" in str(exc)
    # 20 km in a global frame (within the old 100 km of the conversion)
    with pytest.raises(MissionError) as info:
        mission_from_items([_global(0, 10, 0), _global(1, 0, 20_000.0)], ORIGIN, VEHICLE)
    exc = info.value
    assert (exc.index, exc.field, exc.result) == (1, "x, y", mc.MAV_MISSION_INVALID_PARAM5_X)
    assert "range limit of 10 km" in str(exc) and "20 km away" in str(exc)
    # a loiter centre is a target too
    with pytest.raises(MissionError, match="range limit") as info:
        mission_from_items([_local(0, 0, 10_500.0, mc.MAV_CMD_NAV_LOITER_UNLIM)], None, VEHICLE)
    assert info.value.index == 0
    # 9.9 km is accepted in both frames
    for frame_item in (_local, _global):
        m = mission_from_items([frame_item(0, 9900.0, 0.0, wp)], ORIGIN, VEHICLE)
        assert math.hypot(*m.items[0].position) == pytest.approx(9900.0, abs=0.05)


def test_the_model_and_files_name_item_and_field(tmp_path):
    with pytest.raises(MissionError) as info:
        Mission((Waypoint(10, 0), SpeedChange(1.0), Loiter(0, 12_000.0, 20.0)))
    assert (info.value.index, info.value.field) == (2, "north_m, east_m")
    assert str(info.value).startswith("item 2 (loiter): field 'north_m, east_m': expected a "
                                      "position within the range limit of 10 km")
    path = tmp_path / "far.yaml"
    path.write_text(yaml.safe_dump({"items": [{"waypoint": {"north_m": 5, "east_m": 0}},
                                              {"waypoint": {"north_m": 2e5, "east_m": 0}}]}))
    with pytest.raises(MissionError, match="far.yaml: item 1 \\(waypoint\\).*range limit"):
        load_mission(path, VEHICLE)
    lat, lon = geo.ned_to_latlon(15_000.0, 0.0, ORIGIN.lat_deg, ORIGIN.lon_deg)
    data = {"origin": {"lat_deg": ORIGIN.lat_deg, "lon_deg": ORIGIN.lon_deg},
            "items": [{"waypoint": {"lat_deg": lat, "lon_deg": lon}}]}
    with pytest.raises(MissionError) as info:
        mission_from_mapping(data, VEHICLE)
    assert (info.value.index, info.value.field) == (0, "lat_deg, lon_deg")
    assert "15 km away" in str(info.value)


def test_loiter_mode_holds_beyond_the_range_limit_but_not_about_a_far_centre():
    # a vehicle at the edge of the area: the hold circle through it is not a target
    start = StartState(0.0, 10_010.0, math.pi / 2, 1.5)
    ref = plan_loiter(start, LIMITS)
    assert math.hypot(ref.final_loiter.cn, ref.final_loiter.ce) > MAX_RANGE_M
    with pytest.raises(GuidanceError, match="loiter centre 10.02 km away"):
        plan_loiter(start, LIMITS, centre=(0.0, 10_020.0))
    with pytest.raises(GuidanceError, match="vehicle position 1000 km from the origin"):
        plan_loiter(StartState(1e6, 0.0, 0.0, 1.0), LIMITS)


# --------------------------------------------------------------------------- loiter radius

@pytest.mark.parametrize("radius_m", [1e6, 1e7, 1.0, 1e30])
def test_a_loiter_radius_outside_2_to_500_m_is_refused(radius_m):
    # the mission model (a LOITER_UNLIM item, MAVLink param3, and a file's radius_m)
    with pytest.raises(MissionError) as info:
        mission_from_items([_local(0, 50, 0, mc.MAV_CMD_NAV_LOITER_UNLIM, p3=radius_m)],
                           None, VEHICLE)
    assert (info.value.index, info.value.field, info.value.result) == \
        (0, "param3", mc.MAV_MISSION_INVALID_PARAM3)
    assert "2..500 m" in str(info.value)
    with pytest.raises(MissionError, match="radius_m.*2..500 m"):
        Loiter(50.0, 0.0, radius_m)
    # the planner: LOITER mode and a loiter that bypassed the model
    words = f"radius {radius_m:g} m: expected 2..500 m"
    with pytest.raises(GuidanceError, match=re.escape("loiter " + words)):
        plan_loiter(REST, LIMITS, radius_m=radius_m)
    bad = Loiter(50.0, 0.0, 20.0)
    object.__setattr__(bad, "radius_m", radius_m)      # a loiter that bypassed the model
    with pytest.raises(GuidanceError, match=re.escape("item 0 (loiter) " + words)):
        plan_mission(Mission((bad,)), REST, LIMITS)


def test_the_radius_range_ends_are_planned():
    for radius_m in (2.0, 500.0):
        ref = plan_mission(Mission((Loiter(60.0, 0.0, radius_m),)), REST, LIMITS)
        assert ref.final_loiter.radius_m == radius_m


# --------------------------------------------------------------------------- budget

def test_a_long_loiter_is_refused_before_its_geometry():
    # 1000 turns of 20 m: at least 21 h; 1e6 s: 278 h (the lower bound, no allocation)
    for loiter in (Loiter(100, 0, 20.0, turns=1e3), Loiter(100, 0, 20.0, time_s=1e6),
                   Loiter(100, 0, 20.0, turns=1e300), Loiter(100, 0, 20.0, time_s=1e308)):
        with pytest.raises(GuidanceError, match="takes at least .* h from here.*at most 12 h"):
            plan_mission(Mission((loiter, Waypoint(0, 0))), REST, LIMITS)


def test_the_knot_budget_is_checked_before_the_knots_are_made():
    # 1700 turns of a 2 m circle: 11.2 h (within the duration) but 2 pi / 0.4 = 16 knots a
    # turn, 26 700 in all
    m = Mission((Loiter(30.0, 0.0, 2.0, turns=1700.0), Waypoint(0, 0)))
    with pytest.raises(GuidanceError, match=r"needs \d+ knots: at most 25000"):
        plan_mission(m, REST, LIMITS)


def test_the_duration_budget_counts_the_planned_speed():
    # 45 km of legs: 5.1 h at the highest planned speed (the lower bound passes), 25 h at
    # a 0.5 m/s cruise
    m = Mission((Waypoint(9000, 0), Waypoint(-9000, 0), Waypoint(9000, 0)))
    with pytest.raises(GuidanceError, match=r"the plan lasts 2\d(\.\d)? h: at most 12 h"):
        plan_mission(m, REST, LIMITS.replace(cruise_speed_m_s=0.5))
    assert plan_mission(m, REST, LIMITS).mission_time_s < bounds.MAX_PLAN_DURATION_S


def test_too_many_items_are_refused():
    items = tuple(Waypoint(float(k % 50), float(k // 50)) for k in range(1001))
    with pytest.raises(GuidanceError, match="1001 navigation items.*at most 1000"):
        plan_mission(Mission(items), REST, LIMITS)
    loiters = tuple(Loiter(30.0 * (k % 20), 30.0 * (k // 20), 5.0, turns=0.5)
                    for k in range(201))
    with pytest.raises(GuidanceError, match="201 loiters.*at most 200"):
        plan_mission(Mission(loiters), REST, LIMITS)


def test_the_work_budget_bounds_the_retiming_passes(monkeypatch):
    # a jerk limit that needs a second pass (as in test_planner), with a work budget of
    # 1.9 passes: refused in the second, before its knots are made
    m = Mission((Waypoint(60, 0), Waypoint(60, 60), Waypoint(0, 60)))
    start = StartState(0, 0, 0, 1.5)
    free = plan_mission(m, start, LIMITS)
    j = np.linalg.norm(free.spline.evaluate_segments(np.linspace(0, 1, 41), 3), axis=2).max()
    limited = LIMITS.replace(jerk_max_m_s3=0.5 * j)
    assert plan_mission(m, start, limited).iterations > 1
    budget = int(1.9 * (free.spline.n_segments + 1))
    monkeypatch.setattr(bounds, "MAX_PLAN_KNOT_WORK", budget)
    assert plan_mission(m, start, LIMITS).iterations == 1
    with pytest.raises(GuidanceError, match=f"re-timing needs more than {budget} knots"):
        plan_mission(m, start, limited)


def test_the_geometry_budget_bounds_the_rebuilds(monkeypatch):
    m = Mission((Waypoint(60, 0), Waypoint(60, 60), Waypoint(0, 60)))
    start = StartState(0, 0, 0, 1.5)
    free = plan_mission(m, start, LIMITS)
    j = np.linalg.norm(free.spline.evaluate_segments(np.linspace(0, 1, 41), 3), axis=2).max()
    limited = LIMITS.replace(jerk_max_m_s3=0.5 * j)
    # 3 waypoints + 16 for the end loiter's entry: one build
    monkeypatch.setattr(bounds, "MAX_PLAN_GEOMETRY_WORK", 19)
    assert plan_mission(m, start, LIMITS).iterations == 1
    with pytest.raises(GuidanceError, match="rebuilt too often \\(2 times, 19 units each"):
        plan_mission(m, start, limited)


def test_knot_count_bounds_make_knots():
    segs = dubins(Pose(0, 0, 0), Pose(-30, 40, 2.0), 15.0, 15.0)
    segs.append(arc_from(segs[-1].end, 10.0, 1, 7.0))
    arrays = PathArrays.from_segments(segs)
    caps = np.array([1.5 if s.curvature == 0 else 1.1 for s in segs])
    accs = np.full(len(segs), 0.1)
    ph = phases(arrays.length, caps, accs, boundary_speeds(arrays.length, caps, accs, 0.3,
                                                           1.1))
    required = np.zeros(len(segs) + 1, dtype=bool)
    for dt, dphi in ((2.0, 0.4), (0.5, 0.1), (10.0, 1.5)):
        n = knot_count(arrays, ph, dt, dphi)
        assert len(make_knots(arrays, ph, dt, dphi, required, dt_min=0.0).t) == n
        assert len(make_knots(arrays, ph, dt, dphi, required, dt_min=0.5 * dt).t) <= n


# --------------------------------------------------------------------------- settings

def test_guidance_settings_have_documented_ranges():
    from autopilot.vehicle.mission_service import GUIDANCE_PARAMS
    for pid, field in GUIDANCE_PARAMS.items():
        lo, hi, unit, words = LIMIT_RANGES[field]
        assert lo < hi and unit and words, pid
    assert LIMIT_RANGES["accel_max_m_s2"][:2] == (0.02, 2.0)
    assert LIMIT_RANGES["end_loiter_radius_m"][:2] == (2.0, 500.0)


@pytest.mark.parametrize("field, value", [("accel_max_m_s2", 0.001),
                                          ("end_loiter_radius_m", 1e30),
                                          ("end_loiter_radius_m", 1.0),
                                          ("accel_max_m_s2", 3.0),
                                          ("cruise_speed_m_s", 0.3),
                                          ("knot_interval_s", 0.01),
                                          ("max_iterations", 1000)])
def test_a_setting_outside_its_range_is_refused(field, value):
    lo, hi, _, _ = LIMIT_RANGES[field]
    with pytest.raises(ParameterError, match=f"'{field}': expected {lo:g}..{hi:g}"):
        LIMITS.replace(**{field: value})


def test_guid_acc_max_and_loit_radius_m_sets_are_refused_by_the_parameter_table():
    from autopilot.vehicle.mission_service import GUIDANCE_PARAMS
    from autopilot.vehicle.parameters import ParamTable, build_specs
    from autopilot.vehicle.settings import AutopilotSettings
    s = AutopilotSettings(guidance=LIMITS)
    table = ParamTable(build_specs(s, GUIDANCE_PARAMS))
    for pid, value, words in (("GUID_ACC_MAX", 0.001, "0.02..2 m/s"),
                              ("LOIT_RADIUS_M", 1e30, "2..500 m")):
        new, err = table.set(s, pid, value)
        assert new is s and err is not None and words in err, err
    new, err = table.set(s, "GUID_ACC_MAX", 0.02)
    assert err is None
    ref = plan_mission(Mission((Waypoint(100, 0), Waypoint(100, 100))), REST, new.guidance)
    assert ref.final_loiter.radius_m == 20.0


def test_the_end_loiter_must_be_flyable_with_the_limits():
    # at 0.02 m/s^2 the tightest circle at 0.25 m/s is 0.25^2 / 0.014 = 4.46 m
    with pytest.raises(ParameterError, match="end_loiter_radius_m.*>= 4.46 m"):
        LIMITS.replace(accel_max_m_s2=0.02, end_loiter_radius_m=3.0)
    LIMITS.replace(accel_max_m_s2=0.02, end_loiter_radius_m=4.5)


def test_inputs_that_bypassed_validation_still_give_a_guidance_error():
    bad = LIMITS.replace()
    object.__setattr__(bad, "end_loiter_radius_m", 1e30)
    with pytest.raises(GuidanceError, match="end loiter radius 1e\\+30 m"):
        plan_goto((100.0, 0.0), REST, bad)
    speed = SpeedChange(1.0)
    object.__setattr__(speed, "speed_m_s", NAN)
    with pytest.raises(GuidanceError):
        plan_mission(Mission((speed, Waypoint(100.0, 0.0))), REST, LIMITS)


def test_a_yaw_of_many_turns_is_wrapped():
    # a heading of many turns is flown as that heading (to rounding: 1e6 rad carries
    # 1e-10 rad); beyond 2^53 rad a yaw has no direction left, but it still plans
    for yaw in (700.0, -1e6, 1e17, -1e300):
        start = StartState(0.0, 0.0, yaw, 1.0)
        assert abs(start.yaw_rad) <= math.pi
        ref = plan_goto((100.0, 50.0), start, LIMITS)
        r = ref.sample(ref.t0)
        assert math.hypot(r.xd1, r.yd1) == pytest.approx(1.0)
        if abs(yaw) < 1e7:
            assert (r.xd1, r.yd1) == pytest.approx((math.cos(yaw), math.sin(yaw)), abs=1e-8)


# --------------------------------------------------------------------------- NaN / inf

@pytest.mark.parametrize("bad", [NAN, INF, -INF])
def test_non_finite_inputs_give_a_guidance_error(bad):
    m = Mission((Waypoint(50, 0),))
    calls = [
        lambda: plan_goto((bad, 0.0), REST, LIMITS),
        lambda: plan_goto((0.0, bad), REST, LIMITS),
        lambda: plan_goto((50.0, 0.0), REST, LIMITS, acceptance_radius_m=bad),
        lambda: plan_goto((50.0, 0.0), REST, LIMITS, t0=bad),
        lambda: plan_mission(m, REST, LIMITS, t0=bad),
        lambda: plan_mission(m, REST, LIMITS, first_item=bad),
        lambda: plan_loiter(REST, LIMITS, radius_m=bad),
        lambda: plan_loiter(REST, LIMITS, centre=(bad, 0.0)),
        lambda: plan_loiter(REST, LIMITS, t0=bad),
        lambda: StartState(bad, 0.0, 0.0),
        lambda: StartState(0.0, 0.0, bad),
        lambda: StartState(0.0, 0.0, 0.0, bad),
    ]
    for call in calls:
        with pytest.raises(GuidanceError):
            call()
    for field in LIMIT_RANGES:
        with pytest.raises(ParameterError, match=field):
            LIMITS.replace(**{field: bad})
    for item in (lambda: Waypoint(bad, 0.0), lambda: Loiter(0.0, 0.0, bad),
                 lambda: Loiter(0.0, 0.0, 20.0, turns=bad), lambda: SpeedChange(bad)):
        with pytest.raises(MissionError):
            item()


def test_odd_call_arguments_give_a_guidance_error():
    m = Mission((Waypoint(50, 0),))
    for call in (lambda: plan_mission(m, REST, LIMITS, first_item=0.5),
                 lambda: plan_mission(m, REST, LIMITS, first_item=True),
                 lambda: plan_mission(m, REST, LIMITS, t0=1e12),
                 lambda: plan_goto((1.0,), REST, LIMITS),
                 lambda: plan_goto((50.0, 0.0), REST, LIMITS, acceptance_radius_m=-1.0),
                 lambda: plan_loiter(REST, LIMITS, clockwise=1),
                 lambda: plan_mission("mission", REST, LIMITS)):
        with pytest.raises(GuidanceError):
            call()


# --------------------------------------------------------------------------- properties



def mostly(usual, unusual, n_usual: int = 4):
    """``usual`` values n_usual times as often as ``unusual`` ones."""
    return st.sampled_from([True] * n_usual + [False]).flatmap(
        lambda ok: usual if ok else unusual)


EXTREME = [0.0, 1e-9, -1e-9, 1.0, -1.0, 9999.0, -9999.0, 1e4, 10_000.5, 2e5, -1e15, 1e300,
           NAN, INF, -INF]
coordinate = mostly(st.floats(-7000, 7000),
                    st.one_of(st.sampled_from(EXTREME), st.floats(-12_000, 12_000)))
radius = mostly(st.floats(2.0, 500.0),
                st.sampled_from([0.0, 1.0, 2.0, 4.0, 500.0, 501.0, 1e6, 1e7, 1e30, NAN]))
positive = mostly(st.floats(0.01, 50.0),
                  st.sampled_from([1e-9, 0.01, 1.0, 1e3, 1e5, 1e300, INF, NAN, -1.0]))


@st.composite
def extreme_limits(draw):
    """Limits anywhere in their documented ranges (ends included)."""
    def pick(field, lo=None, hi=None):
        a, b = LIMIT_RANGES[field][:2]
        a, b = max(a, lo) if lo is not None else a, min(b, hi) if hi is not None else b
        return draw(st.one_of(st.sampled_from([a, b]), st.floats(a, b)))
    speed_min = pick("speed_min_m_s", VEHICLE.speed_min_m_s, 1.0)
    speed_max = pick("speed_max_m_s", 1.5, VEHICLE.speed_max_m_s)
    fields = {"speed_min_m_s": speed_min, "speed_max_m_s": speed_max,
              "cruise_speed_m_s": pick("cruise_speed_m_s", speed_min, speed_max),
              "accel_max_m_s2": pick("accel_max_m_s2"),
              "normal_share": pick("normal_share", 0.2),
              "tangential_share": pick("tangential_share", 0.2),
              "end_loiter_radius_m": pick("end_loiter_radius_m"),
              "max_iterations": draw(st.integers(1, 20))}
    try:
        return GuidanceLimits.for_vehicle(VEHICLE, **fields)
    except ParameterError:
        return LIMITS       # e.g. an end loiter too tight for these limits


@st.composite
def extreme_missions(draw):
    items = []
    for _ in range(draw(st.integers(1, 5))):
        kind = draw(st.sampled_from(["waypoint", "waypoint", "loiter", "speed"]))
        try:
            if kind == "speed":
                items.append(SpeedChange(draw(st.one_of(st.none(), positive))))
            elif kind == "waypoint":
                items.append(Waypoint(draw(coordinate), draw(coordinate), draw(positive)))
            else:
                how = draw(st.sampled_from(["turns", "time", "turns", "time", "unlimited"]))
                items.append(Loiter(draw(coordinate), draw(coordinate), draw(radius),
                                    draw(st.booleans()),
                                    draw(positive) if how == "turns" else None,
                                    draw(positive) if how == "time" else None))
        except MissionError:
            continue        # refused by the model, in words
    try:
        return Mission(tuple(items))
    except MissionError:
        return None


start_position = mostly(st.floats(-7000, 7000),
                        st.sampled_from([0.0, 10_000.0, 15_000.0, -20_001.0, 2e5, 1e300]))
start_state = st.builds(StartState, start_position, start_position,
                        mostly(st.floats(-10.0, 10.0), st.sampled_from([1e9, -1e17, 1e300])),
                        mostly(st.floats(0.0, 3.0), st.sampled_from([0.0, 2.5, 100.0])))
start_time = mostly(st.one_of(st.just(0.0), st.floats(-1e9, 1e9)),
                    st.sampled_from([1e9, -1e9, 1e12, NAN, INF]))


def check_budget(ref) -> None:
    """The budget of :mod:`autopilot.guidance.bounds` holds for an accepted plan."""
    assert np.all(np.isfinite(ref.spline.coeffs)) and np.all(np.isfinite(ref.spline.times))
    assert ref.spline.n_segments + 1 <= bounds.MAX_PLAN_KNOTS
    assert ref.junction_s - ref.t0 <= bounds.MAX_PLAN_DURATION_S + 1e-6
    for t in (ref.t0, 0.5 * (ref.t0 + ref.junction_s), ref.junction_s + 10.0):
        assert all(math.isfinite(v) for v in ref.sample(t))


GRID = np.linspace(0.0, 1.0, 41)        # 41 points per spline segment


def check_limits(ref, limits) -> None:
    """Speed within [speed_min, speed_max], |acceleration| <= accel_max (and |jerk| <=
    jerk_max when set) on a grid 4x denser than the planner's own check, and on the final
    circle. No margin: the planner checks against the limits less 0.1 % (speed) and 0.5 %
    (acceleration, jerk), which covers the gaps between its grid points (held on 1 500
    seeded extreme cases of the strategies below when this test was written)."""
    sp = ref.spline
    v = np.linalg.norm(sp.evaluate_segments(GRID, 1), axis=2)
    a = np.linalg.norm(sp.evaluate_segments(GRID, 2), axis=2)
    assert limits.speed_min_m_s <= v.min() and v.max() <= limits.speed_max_m_s
    assert a.max() <= limits.accel_max_m_s2
    if limits.jerk_max_m_s3 is not None:
        assert np.linalg.norm(sp.evaluate_segments(GRID, 3), axis=2).max() <= \
            limits.jerk_max_m_s3
    L = ref.final_loiter
    assert limits.speed_min_m_s <= L.speed_m_s <= limits.speed_max_m_s
    assert L.speed_m_s ** 2 / L.radius_m <= limits.accel_max_m_s2


# Why the planner may refuse inputs that are within every input bound: the planning budget
# (duration, knots, work) and infeasibility (a loiter too tight for the lowest speed or the
# vehicle's smallest turn, limits still exceeded after the re-timing passes).
BUDGET_REFUSALS = (r"the mission takes at least \S+ h from here .* a plan lasts at most 12 h",
                   r"the plan lasts \S+ h: at most 12 h",
                   r"the plan needs \d+ knots: at most 25000",
                   r"re-timing needs more than 75000 knots of work in all",
                   r"the path was rebuilt too often")
FEASIBILITY_REFUSALS = (r"\(loiter\): radius \S+ m is too tight: at the lowest planned speed",
                        r"end loiter: radius \S+ m is too tight",
                        r"radius \S+ m is tighter than the vehicle's smallest turn",
                        r"^no feasible reference after \d+ re-timing passes .* worst "
                        r"remaining: (speed|\|acceleration\||\|jerk\||speed below) ",
                        r"^cannot brake from the start speed")
PLAN_REFUSALS = BUDGET_REFUSALS + FEASIBILITY_REFUSALS


def assert_plan_refusal(exc: GuidanceError) -> None:
    """A refusal of inputs within the input bounds says one of the reasons above (not, e.g.,
    "planning failed numerically")."""
    assert any(re.search(words, str(exc)) for words in PLAN_REFUSALS), str(exc)


def _finite_within(north, east, range_m: float) -> bool:
    return math.isfinite(north) and math.isfinite(east) and math.hypot(north, east) <= range_m


def start_refusal(start: StartState) -> str | None:
    """The refusal of a start beyond 20 km (checked first by every mode), else None."""
    if math.hypot(start.north_m, start.east_m) > bounds.MAX_START_RANGE_M:
        return r"^vehicle position \S+ km from the origin: plans start within 20 km"
    return None


def mission_input_refusal(mission, start, t0, first_item) -> str | None:
    """The words (a regex) ``plan_mission`` must refuse these inputs with, from the input
    bound it checks first, or None when every input bound holds. (Mission items are within
    the range limit and 2..500 m by the mission model.)"""
    if (words := start_refusal(start)) is not None:
        return words
    if not math.isfinite(t0):
        return r"^t0: expected a finite number"
    if abs(t0) > bounds.MAX_T0_S:
        return r"^t0 \S+ s: expected \|t0\| <= 1e\+09 s"
    if not 0 <= first_item < max(1, len(mission.items)):
        return rf"^first_item: expected 0\.\.{len(mission.items) - 1}, got {first_item}"
    if all(isinstance(item, SpeedChange) for item in mission.items[first_item:]):
        return rf"^mission has no waypoint or loiter from item {first_item} on"
    return None


def mode_input_refusal(mode, north, east, start, r) -> str | None:
    """The words GUIDED (``plan_goto`` to (north, east)) or LOITER (``plan_loiter`` about
    it, radius ``r``) must refuse these inputs with, or None when every input bound holds."""
    what = "target" if mode == "goto" else "loiter centre"
    target = None
    for name, value in (("north_m", north), ("east_m", east)):
        if target is None and not math.isfinite(value):
            target = rf"^{what} {name}: expected a finite number"
    if target is None and not _finite_within(north, east, MAX_RANGE_M):
        target = rf"^{what} \S+ km away: the range limit is 10 km"
    start_words = start_refusal(start)
    if mode == "goto":              # the target first, then the start
        return target or start_words
    if start_words is not None:     # the start, the radius, then the centre
        return start_words
    if r is not None and not math.isfinite(r):
        return r"^loiter radius: expected a finite number"
    if r is not None and not 2.0 <= r <= 500.0:
        return r"^loiter radius \S+ m: expected 2\.\.500 m"
    return target


@settings(max_examples=100)
@given(extreme_missions(), start_state, extreme_limits(),
       start_time, mostly(st.just(0), st.integers(0, 5), 2))
@pytest.mark.slow
def test_any_mission_is_planned_within_the_budget_or_refused_saying_why(
        mission, start, limits, t0, first_item):
    if mission is None:
        return
    words = mission_input_refusal(mission, start, t0, first_item)
    try:
        ref = plan_mission(mission, start, limits, t0=t0, first_item=first_item)
    except GuidanceError as exc:
        if words is not None:
            assert re.search(words, str(exc)), (words, str(exc))
        else:
            assert_plan_refusal(exc)
        return
    assert words is None, f"planned, but expected a refusal: {words}"
    check_budget(ref)
    check_limits(ref, limits)


@settings(max_examples=100)
@given(coordinate, coordinate, start_state, extreme_limits(), st.sampled_from(["goto",
                                                                               "loiter"]),
       st.one_of(st.none(), radius))
@pytest.mark.slow
def test_any_goto_or_loiter_is_planned_within_the_budget_or_refused_saying_why(
        north, east, start, limits, mode, r):
    words = mode_input_refusal(mode, north, east, start, r)
    try:
        if mode == "goto":
            ref = plan_goto((north, east), start, limits)
        else:
            ref = plan_loiter(start, limits, centre=(north, east), radius_m=r)
    except GuidanceError as exc:
        if words is not None:
            assert re.search(words, str(exc)), (words, str(exc))
        else:
            assert_plan_refusal(exc)
        return
    assert words is None, f"planned, but expected a refusal: {words}"
    check_budget(ref)
    check_limits(ref, limits)
    if mode == "goto":
        assert math.hypot(north, east) <= MAX_RANGE_M
        r_end = ref.sample(ref.items[0].arrival_s)
        assert math.hypot(r_end.xd - north, r_end.yd - east) <= 1e-6
    else:
        L = ref.final_loiter
        assert (L.cn, L.ce) == (north, east)
        assert L.radius_m == (limits.end_loiter_radius_m if r is None else r)


# --------------------------------------------------------------------------- ordinary cases

def ordinary_mission(rng: random.Random, jerk_limited: bool):
    """A mission well inside every bound: 1-8 items, each waypoint or loiter 5-1000 m
    from the previous one (hairpins, loops behind the vehicle and long legs), loiters of
    10-200 m for 0.25-3 turns, 10-300 s or unlimited, speed items within the range; the
    vehicle within 1 km of the origin at 0-2.5 m/s; limits with the vehicle's speed range,
    a cruise of 0.5-2.5 m/s, accel_max 0.1-0.5 m/s^2, and (``jerk_limited``) jerk_max
    0.01-0.1 m/s^3, which needs re-timing passes."""
    items = []
    n, e = rng.uniform(-1000, 1000), rng.uniform(-1000, 1000)
    for _ in range(rng.randint(1, 8)):
        kind = rng.choice(["waypoint", "waypoint", "waypoint", "loiter", "speed"])
        step, heading = rng.uniform(5.0, 1000.0), rng.uniform(-math.pi, math.pi)
        n, e = n + step * math.cos(heading), e + step * math.sin(heading)
        if kind == "speed":
            items.append(SpeedChange(rng.choice([None, rng.uniform(0.5, 2.5)])))
        elif kind == "waypoint":
            items.append(Waypoint(n, e, rng.uniform(0.5, 10.0)))
        else:
            how = rng.choice(["turns", "time", "unlimited"])
            items.append(Loiter(n, e, rng.uniform(10.0, 200.0), rng.random() < 0.5,
                                rng.uniform(0.25, 3.0) if how == "turns" else None,
                                rng.uniform(10.0, 300.0) if how == "time" else None))
            if how == "unlimited":
                break                   # nothing may follow an unlimited loiter
    if all(isinstance(item, SpeedChange) for item in items):
        items.append(Waypoint(n, e))
    start = StartState(rng.uniform(-1000, 1000), rng.uniform(-1000, 1000),
                       rng.uniform(-math.pi, math.pi), rng.uniform(0.0, 2.5))
    fields = {"cruise_speed_m_s": rng.uniform(0.5, 2.5),
              "accel_max_m_s2": rng.uniform(0.1, 0.5)}
    if jerk_limited:
        fields["jerk_max_m_s3"] = rng.uniform(0.01, 0.1)
    return Mission(tuple(items)), start, LIMITS.replace(**fields), rng.uniform(0.0, 1e6)


def check_waypoints(ref, mission, start) -> None:
    """Every waypoint is passed within 1e-6 m at its planned time (leading ones within
    their acceptance radius of the start: reached at t0)."""
    leading = True
    for seq, item in enumerate(mission.items):
        if not isinstance(item, Waypoint):
            leading = leading and isinstance(item, SpeedChange)
            continue
        plan = ref.items[seq]
        if leading and math.hypot(item.north_m - start.north_m,
                                  item.east_m - start.east_m) <= item.acceptance_radius_m:
            assert plan.arrival_s == ref.t0
            continue
        leading = False
        r = ref.sample(plan.arrival_s)
        assert math.hypot(r.xd - item.north_m, r.yd - item.east_m) <= 1e-6


@pytest.mark.parametrize(("jerk_limited", "n_cases", "at_least"), [
    # Measured when written: 1 400 cases on four seeds, every one planned in one pass.
    (False, 120, 120),
    # With a jerk limit the re-timing passes (2-8 here) do not always get there within
    # max_iterations = 12: 130 of 150 planned on another seed (87 %), 35 of 40 on this one
    # (31 of them in more than one pass).
    (True, 40, 30),
])
@pytest.mark.slow
def test_ordinary_missions_are_planned_within_the_limits(jerk_limited, n_cases, at_least):
    """The property tests above pass whatever share the planner refuses; this one fails if
    it refuses missions it should plan: seeded cases well inside every bound."""
    rng = random.Random(20_26 + jerk_limited)
    planned, retimed = 0, 0
    for _ in range(n_cases):
        mission, start, limits, t0 = ordinary_mission(rng, jerk_limited)
        try:
            ref = plan_mission(mission, start, limits, t0=t0)
        except GuidanceError as exc:
            assert_plan_refusal(exc)
            assert jerk_limited and str(exc).startswith("no feasible reference after 12 ")
            continue
        planned += 1
        retimed += ref.iterations > 1
        check_budget(ref)
        check_limits(ref, limits)
        check_waypoints(ref, mission, start)
        r0 = ref.sample(t0)
        assert (r0.xd, r0.yd) == pytest.approx((start.north_m, start.east_m), abs=1e-6)
    assert planned >= at_least, f"{planned} of {n_cases} planned"
    if jerk_limited:
        assert retimed >= planned // 2      # the jerk limit did need re-timing passes


def test_ordinary_gotos_and_loiters_are_planned():
    """GUIDED to any point up to 8 km from the origin and LOITER (through the vehicle or
    about a centre within 500 m, radius default or 10-200 m): every one planned (200 of
    200 on another seed when written), on the target and within the limits."""
    rng = random.Random(7)
    for _ in range(60):
        start = StartState(rng.uniform(-1000, 1000), rng.uniform(-1000, 1000),
                           rng.uniform(-math.pi, math.pi), rng.uniform(0.0, 2.5))
        limits = LIMITS.replace(cruise_speed_m_s=rng.uniform(0.5, 2.5),
                                accel_max_m_s2=rng.uniform(0.1, 0.5))
        if rng.random() < 0.5:
            d, bearing = rng.uniform(0.0, 8000.0), rng.uniform(-math.pi, math.pi)
            target = (d * math.cos(bearing), d * math.sin(bearing))
            ref = plan_goto(target, start, limits, t0=rng.uniform(0.0, 1e6))
            r = ref.sample(ref.items[0].arrival_s)
            assert math.hypot(r.xd - target[0], r.yd - target[1]) <= 1e-6
        else:
            centre = None if rng.random() < 0.5 else (start.north_m + rng.uniform(-500, 500),
                                                      start.east_m + rng.uniform(-500, 500))
            radius_m = rng.choice([None, rng.uniform(10.0, 200.0)])
            ref = plan_loiter(start, limits, centre=centre, radius_m=radius_m)
            L = ref.final_loiter
            assert L.radius_m == (limits.end_loiter_radius_m if radius_m is None else radius_m)
            if centre is None:          # through the vehicle
                assert math.hypot(start.north_m - L.cn, start.east_m - L.ce) == \
                    pytest.approx(L.radius_m, rel=1e-12)
            else:
                assert (L.cn, L.ce) == centre
        check_budget(ref)
        check_limits(ref, limits)


def beyond(bound: str, rng: random.Random, case):
    """The call of an ordinary ``case`` with the input ``bound`` exceeded (by 0.1 % to
    100x), and the words its refusal must say: (function, args, kwargs, words)."""
    mission, start, limits, _ = case
    far = rng.uniform(1.001, 100.0)
    bearing = rng.uniform(-math.pi, math.pi)
    away = (math.cos(bearing) * far * MAX_RANGE_M, math.sin(bearing) * far * MAX_RANGE_M)
    if bound == "far start":
        s = StartState(2.0 * away[0], 2.0 * away[1], 0.0)
        return plan_mission, (mission, s, limits), {}, "^vehicle position .* within 20 km"
    if bound == "t0":
        t0 = rng.choice([NAN, INF, -INF, far * 1e9, -far * 1e9])
        return plan_mission, (mission, start, limits), {"t0": t0}, "^t0"
    if bound == "first item":
        k = len(mission.items) + rng.randint(0, 3)
        return plan_mission, (mission, start, limits), {"first_item": k}, \
            re.escape(f"first_item: expected 0..{len(mission.items) - 1}, got {k}")
    if bound == "far goto":
        return plan_goto, (away, start, limits), {}, "^target .* km away: the range limit"
    if bound == "far loiter centre":
        return plan_loiter, (start, limits), {"centre": away}, \
            "^loiter centre .* km away: the range limit"
    if bound == "loiter radius":
        r = rng.choice([rng.uniform(0.0, 1.99), rng.uniform(500.01, 1e6)])
        return plan_loiter, (start, limits), {"radius_m": r}, \
            r"^loiter radius \S+ m: expected 2\.\.500 m"
    assert bound == "duration"
    long = Mission((Loiter(0.0, 0.0, 20.0, time_s=far * bounds.MAX_PLAN_DURATION_S),
                    *mission.items))
    return plan_mission, (long, start, limits), {}, "^the mission takes at least .* 12 h"


@pytest.mark.parametrize("bound", ["far start", "t0", "first item", "far goto",
                                   "far loiter centre", "loiter radius", "duration"])
def test_each_input_bound_refuses_ordinary_cases_in_its_words(bound):
    """An ordinary (plannable) case with one input beyond its bound is refused, saying
    which bound."""
    rng = random.Random(bound)
    for _ in range(5):
        case = ordinary_mission(rng, jerk_limited=False)
        mission, start, limits, t0 = case
        assert plan_mission(mission, start, limits, t0=t0).iterations == 1
        function, args, kwargs, words = beyond(bound, rng, case)
        with pytest.raises(GuidanceError, match=words):
            function(*args, **kwargs)
