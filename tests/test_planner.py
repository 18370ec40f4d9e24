"""Mission planner: property tests over random missions, and the feasibility cases."""

import math

import numpy as np
import pytest
import yaml
from hypothesis import given
from hypothesis import strategies as st

from autopilot.control.gains import KinematicGains
from autopilot.control.laws import kinematics
from autopilot.guidance import (
    GuidanceError,
    GuidanceLimits,
    StartState,
    load_limits,
    plan_goto,
    plan_loiter,
    plan_mission,
)
from autopilot.mission import Loiter, Mission, SpeedChange, Waypoint
from autopilot.model.vehicle import load_vehicle
from autopilot.validation import ParameterError

VEHICLE = load_vehicle("remus100-paper")
KIN = KinematicGains()          # the paper's kx = ky = 0.5, lx = ly = 2
LIMITS = GuidanceLimits.for_vehicle(VEHICLE)
GRID = np.linspace(0.0, 1.0, 41)        # 41 points per spline segment (~0.05 s apart)


def check_reference(ref, mission, start, limits=LIMITS, tail_s=None):
    """The acceptance properties of a reference; returns the dense speed/accel arrays."""
    sp = ref.spline
    assert np.all(np.isfinite(sp.coeffs)) and np.all(np.isfinite(sp.times))
    # every waypoint (but leading ones within their radius of the start: reached at t0) is
    # passed within 1e-6 m at its planned time
    leading = True
    for seq, item in enumerate(mission.items):
        plan = ref.items[seq]
        if not isinstance(item, Waypoint):
            leading = leading and isinstance(item, SpeedChange)
            continue
        if leading and math.hypot(item.north_m - start.north_m,
                                  item.east_m - start.east_m) <= item.acceptance_radius_m:
            assert plan.arrival_s == ref.t0
            continue
        leading = False
        r = ref.sample(plan.arrival_s)
        assert math.hypot(r.xd - item.north_m, r.yd - item.east_m) <= 1e-6
    # continuity of p, v, a, j at the knots, relative to each derivative's magnitude
    for d in range(4):
        dense = np.abs(sp.evaluate_segments(GRID, d))
        scale = max(1e-3, float(dense.max()))
        jump = np.abs(sp.end_values(d)[:-1] - sp.start_values(d)[1:])
        assert float(jump.max(initial=0.0)) <= 1e-9 * scale, d
    # the junction with the end loiter circle matches p, v, a, j
    end = np.array([sp.end_values(d)[-1] for d in range(4)])
    circ = ref.final_loiter.state_at(ref.junction_s)
    for d in range(4):
        assert np.max(np.abs(end[d] - circ[d])) <= 1e-9 * max(1.0, np.abs(circ[d]).max()), d
    # speed within [v_min, v_max] and |a| <= a_max densely (and on the circle)
    v = np.linalg.norm(sp.evaluate_segments(GRID, 1), axis=2)
    a = np.linalg.norm(sp.evaluate_segments(GRID, 2), axis=2)
    L = ref.final_loiter
    assert limits.speed_min_m_s <= v.min() and v.max() <= limits.speed_max_m_s
    assert a.max() <= limits.accel_max_m_s2
    assert limits.speed_min_m_s <= L.speed_m_s <= limits.speed_max_m_s
    assert L.speed_m_s ** 2 / L.radius_m <= limits.accel_max_m_s2
    if limits.jerk_max_m_s3 is not None:
        j = np.linalg.norm(sp.evaluate_segments(GRID, 3), axis=2)
        assert j.max() <= limits.jerk_max_m_s3
    return v, a


def ud_on_reference(ref, times, sideslip_rad=(0.0,)):
    """ud (eq. 9) and the yaw-law divisor with the vehicle on the reference (zero position
    error, velocity = reference velocity) at heading course + sideslip."""
    out = []
    for t in times:
        r = ref.sample(float(t))
        V = math.hypot(r.xd1, r.yd1)
        course = math.atan2(r.yd1, r.xd1)
        for beta in sideslip_rad:
            psi = course - beta          # body velocity (u, v) = V (cos b, sin b)
            x = (r.xd, r.yd, psi, V * math.cos(beta), V * math.sin(beta), 0.0)
            k = kinematics(KIN, VEHICLE, r, x)
            out.append((k.ud, VEHICLE.M2 * VEHICLE.a13 * x[3] + k.ud))
    return np.array(out)


@st.composite
def random_missions(draw):
    n = draw(st.integers(2, 20))
    heading0 = draw(st.floats(-math.pi, math.pi))
    speed0 = draw(st.floats(0.0, VEHICLE.speed_max_m_s))
    start = StartState(0.0, 0.0, heading0, speed0)
    pts, p = [], (0.0, 0.0)
    for _ in range(n):
        d = draw(st.floats(5.0, 200.0))
        ang = draw(st.floats(-math.pi, math.pi))
        p = (p[0] + d * math.cos(ang), p[1] + d * math.sin(ang))
        pts.append(p)
    return Mission(tuple(Waypoint(a, b) for a, b in pts)), start


@given(random_missions())
def test_random_missions_give_feasible_references(case):
    mission, start = case
    ref = plan_mission(mission, start, LIMITS)
    check_reference(ref, mission, start)
    r0 = ref.sample(0.0)
    assert (r0.xd, r0.yd) == pytest.approx((start.north_m, start.east_m), abs=1e-9)
    # ud > 0 with the vehicle on the reference (0 and +-20 deg sideslip), every 2 s
    times = np.arange(0.0, ref.junction_s + ref.final_loiter.lap_s, 2.0)
    k = ud_on_reference(ref, times, (0.0, math.radians(20), -math.radians(20)))
    assert np.all(k[:, 0] > 0.0) and np.all(k[:, 1] > 0.02)


def test_start_at_rest_has_a_minimum_speed_along_the_heading():
    ref = plan_mission(Mission((Waypoint(0, 50),)), StartState(3, 4, 0.7, 0.0), LIMITS)
    r = ref.sample(0.0)
    lo = LIMITS.plan_speed_range[0]
    assert math.hypot(r.xd1, r.yd1) == pytest.approx(lo, rel=1e-9)
    assert math.atan2(r.yd1, r.xd1) == pytest.approx(0.7, abs=1e-12)
    assert lo >= LIMITS.speed_min_m_s + 0.05


def test_moving_start_keeps_its_speed_and_brakes_for_a_tight_first_turn():
    m = Mission((Waypoint(-20, 5), Waypoint(-20, 60)))        # behind, at full speed
    start = StartState(0, 0, 0.0, 2.4)
    ref = plan_mission(m, start, LIMITS)
    r = ref.sample(0.0)
    assert math.hypot(r.xd1, r.yd1) == pytest.approx(2.4, rel=1e-9)
    v, a = check_reference(ref, m, start)
    assert v.max() <= 2.45 + 0.01


@pytest.mark.parametrize(("name", "items", "start"), [
    ("behind", (Waypoint(-40, 0), Waypoint(-80, 30)), StartState(0, 0, 0.0, 1.5)),
    ("corner", (Waypoint(60, 0), Waypoint(60, 60), Waypoint(0, 60)), StartState(0, 0, 0.0)),
    ("hairpin", (Waypoint(60, 0), Waypoint(60, 5), Waypoint(0, 5)), StartState(0, 0, 0.0)),
    ("reversal", (Waypoint(30, 0), Waypoint(0, 0.0001), Waypoint(30, 0.0002)),
     StartState(0, 0, 0.0, 1.0)),
])
def test_corners_hairpins_and_waypoints_behind(name, items, start):
    m = Mission(items)
    ref = plan_mission(m, start, LIMITS)
    v, _ = check_reference(ref, m, start)
    assert v.min() >= LIMITS.speed_min_m_s
    k = ud_on_reference(ref, np.arange(0, ref.junction_s, 0.5))
    assert k[:, 0].min() >= LIMITS.speed_min_m_s - 1e-9


def test_sharp_turns_are_flown_slower():
    # at a 5 m hairpin the turn radius is at most 2.5 m: v <= sqrt(0.7 * 0.2 * 2.5) = 0.59
    m = Mission((Waypoint(60, 0), Waypoint(60, 5), Waypoint(0, 5)))
    ref = plan_mission(m, StartState(0, 0, 0.0, 1.5), LIMITS)
    t1 = ref.items[1].arrival_s
    r = ref.sample(t1)
    assert math.hypot(r.xd1, r.yd1) <= math.sqrt(LIMITS.normal_accel_m_s2 * 2.5) + 0.05
    r_leg = ref.sample(0.5 * (ref.items[0].arrival_s + 0))
    assert math.hypot(r_leg.xd1, r_leg.yd1) > 1.0


def test_waypoint_within_its_radius_of_the_start_is_reached_at_once():
    m = Mission((Waypoint(1.0, 0.5, 2.0), Waypoint(40, 0)))
    start = StartState(0, 0, 0.0, 0.0)
    ref = plan_mission(m, start, LIMITS, t0=5.0)
    assert ref.items[0].arrival_s == ref.items[0].complete_s == 5.0
    assert ref.items[1].arrival_s > 5.0 + 40 / LIMITS.cruise_speed_m_s
    check_reference(ref, m, start)
    # a single waypoint at the start: straight into the loiter about it
    only = Mission((Waypoint(0.5, 0.0, 2.0),))
    ref = plan_mission(only, start, LIMITS)
    assert ref.items[0].arrival_s == 0.0
    assert (ref.final_loiter.cn, ref.final_loiter.ce) == (0.5, 0.0)


def test_end_loiter_defaults_and_settings():
    m = Mission((Waypoint(50, 0),))
    ref = plan_mission(m, StartState(0, 0, 0, 0), LIMITS)
    L = ref.final_loiter
    assert (L.cn, L.ce, L.radius_m, L.direction) == (50, 0, 20.0, 1)
    assert L.speed_m_s == pytest.approx(1.5)
    # on the circle from its start on, and the circle after the junction
    tt = np.linspace(ref.final_loiter_start_s, ref.junction_s + 300, 500)
    p = ref.sample_array(tt)
    np.testing.assert_allclose(np.hypot(p[:, 0] - 50, p[:, 1]), 20.0, atol=0.03)
    slow = LIMITS.replace(end_loiter_radius_m=8.0, end_loiter_speed_m_s=0.8,
                          end_loiter_clockwise=False)
    ref = plan_mission(m, StartState(0, 0, 0, 0), slow)
    L = ref.final_loiter
    assert (L.radius_m, L.direction, L.speed_m_s) == (8.0, -1, 0.8)
    # a circle too tight for the cruise speed is flown slower: v^2/R <= 0.7 a_max
    tight = LIMITS.replace(end_loiter_radius_m=5.0)
    L = plan_mission(m, StartState(0, 0, 0, 0), tight).final_loiter
    assert L.speed_m_s == pytest.approx(math.sqrt(0.14 * 5.0))


def test_loiter_items_turns_time_and_unlimited():
    m = Mission((Waypoint(40, 0), Loiter(70, 0, 15.0, True, turns=2.0), SpeedChange(1.0),
                 Waypoint(70, 50), Loiter(30, 50, 12.0, False, time_s=100.0),
                 Loiter(0, 20, 10.0, True)))
    start = StartState(0, 0, 0, 0)
    ref = plan_mission(m, start, LIMITS)
    check_reference(ref, m, start)
    turns = ref.items[1]
    tt = np.linspace(turns.arrival_s, turns.complete_s, 2000)
    p = ref.sample_array(tt)
    # within 3 cm of the circle (the spline smooths the curvature steps at entry and exit)
    np.testing.assert_allclose(np.hypot(p[:, 0] - 70, p[:, 1]), 15.0, atol=0.03)
    ang = np.unwrap(np.arctan2(p[:, 1], p[:, 0] - 70))
    assert ang[-1] - ang[0] == pytest.approx(4 * math.pi, abs=0.01)    # two turns, clockwise
    timed = ref.items[4]
    assert timed.complete_s - timed.arrival_s == pytest.approx(100.0, rel=0.02)
    assert ref.items[2].arrival_s == turns.complete_s                   # speed item takes effect
    v = np.linalg.norm(ref.sample_array(np.linspace(turns.complete_s + 30,
                                                    ref.items[3].arrival_s - 5, 50), 1),
                       axis=1)
    assert v.max() <= 1.0 + 0.01
    L = ref.final_loiter
    assert (L.cn, L.ce, L.radius_m, L.direction) == (0, 20, 10.0, 1)
    assert ref.active_item(0.0) == 0
    assert ref.active_item(0.5 * (turns.arrival_s + turns.complete_s)) == 1
    assert ref.active_item(ref.junction_s + 100) == 5


def test_first_item_resumes_with_the_speed_in_effect():
    m = Mission((Waypoint(40, 0), SpeedChange(0.8), Waypoint(80, 0), Waypoint(120, 0)))
    ref = plan_mission(m, StartState(40, 0, 0.0, 0.8), LIMITS, t0=100.0, first_item=2)
    assert ref.items[0].arrival_s is None and ref.items[1].arrival_s is None
    assert ref.items[2].arrival_s == pytest.approx(100 + 40 / 0.8, rel=0.01)
    assert ref.legs[0].seq == 2 and ref.legs[0].from_n == 40


def test_loiter_and_guided_modes():
    start = StartState(10, -5, 1.0, 1.2)
    ref = plan_loiter(start, LIMITS)
    L = ref.final_loiter
    # the circle passes through the vehicle, tangent to its yaw
    assert math.hypot(10 - L.cn, -5 - L.ce) == pytest.approx(L.radius_m)
    m = Mission((Loiter(L.cn, L.ce, L.radius_m, True),))
    check_reference(ref, m, start)
    ref = plan_loiter(start, LIMITS, centre=(10, -5), radius_m=12.0, clockwise=False)
    assert (ref.final_loiter.cn, ref.final_loiter.radius_m, ref.final_loiter.direction) == \
        (10, 12.0, -1)
    ref = plan_goto((-60, 40), start, LIMITS, t0=3.0)
    r = ref.sample(ref.items[0].arrival_s)
    assert (r.xd, r.yd) == pytest.approx((-60, 40), abs=1e-6)
    assert (ref.final_loiter.cn, ref.final_loiter.ce) == (-60, 40)


def test_retiming_enforces_a_jerk_limit():
    m = Mission((Waypoint(60, 0), Waypoint(60, 60), Waypoint(0, 60)))
    start = StartState(0, 0, 0, 1.5)
    free = plan_mission(m, start, LIMITS)
    j = np.linalg.norm(free.spline.evaluate_segments(GRID, 3), axis=2).max()
    limited = LIMITS.replace(jerk_max_m_s3=0.5 * j)
    ref = plan_mission(m, start, limited)
    assert ref.iterations > 1
    check_reference(ref, m, start, limited)
    assert ref.mission_time_s > free.mission_time_s


def test_infeasible_requests_say_why():
    # 0.25^2 / (0.7 * 0.02) = 4.46 m (a 0.3 m circle is refused by the mission model)
    with pytest.raises(GuidanceError, match="radius 3 m is too tight.*>= 4.46"):
        plan_mission(Mission((Loiter(10, 0, 3.0),)), StartState(0, 0, 0),
                     LIMITS.replace(accel_max_m_s2=0.02))
    with pytest.raises(GuidanceError, match=r"\|jerk\|.*limit"):
        plan_mission(Mission((Waypoint(30, 0), Waypoint(30, 30))), StartState(0, 0, 0, 2.0),
                     LIMITS.replace(jerk_max_m_s3=1e-4, max_iterations=3))
    with pytest.raises(GuidanceError, match="no waypoint or loiter"):
        plan_mission(Mission((SpeedChange(1.0),)), StartState(0, 0, 0), LIMITS)
    with pytest.raises(GuidanceError, match="speed_m_s"):
        StartState(0, 0, 0, -1.0)


def test_sample_matches_the_vectorised_evaluation_and_its_derivatives():
    m = Mission((Waypoint(30, 10), Waypoint(0, 40)))
    ref = plan_mission(m, StartState(0, 0, 2.0, 0.5), LIMITS)
    t = np.linspace(-1.0, ref.junction_s + 50, 3001)
    got = np.array([ref.sample(float(x)) for x in t])
    for d in range(4):
        np.testing.assert_allclose(got[:, 2 * d:2 * d + 2], ref.sample_array(t, d),
                                   rtol=1e-12, atol=1e-9)
    # analytic derivatives are consistent with the positions (central differences as a check)
    h = 1e-3
    for d in range(3):
        fwd = ref.sample_array(t + h, d)
        bwd = ref.sample_array(t - h, d)
        np.testing.assert_allclose((fwd - bwd) / (2 * h), ref.sample_array(t, d + 1),
                                   atol=1e-5)


def test_limits_validation_and_yaml(tmp_path):
    assert LIMITS.speed_min_m_s == VEHICLE.speed_min_m_s
    assert LIMITS.plan_speed_range == (0.25, 2.45)
    with pytest.raises(ParameterError, match="cruise_speed_m_s"):
        GuidanceLimits.for_vehicle(VEHICLE, cruise_speed_m_s=3.0)
    with pytest.raises(ParameterError, match="speed_min_m_s.*vehicle"):
        GuidanceLimits.for_vehicle(VEHICLE, speed_min_m_s=0.1)
    with pytest.raises(ParameterError, match="accel_max_m_s2"):
        GuidanceLimits.for_vehicle(VEHICLE, accel_max_m_s2=float("nan"))
    with pytest.raises(ParameterError, match="normal_share"):
        GuidanceLimits.for_vehicle(VEHICLE, normal_share=1.5)
    path = tmp_path / "g.yaml"
    path.write_text(yaml.safe_dump({"cruise_speed_m_s": 1.0, "end_loiter_radius_m": 30.0}))
    lim = load_limits(VEHICLE, path)
    assert (lim.cruise_speed_m_s, lim.end_loiter_radius_m, lim.speed_max_m_s) == (1.0, 30.0,
                                                                                   2.5)
    path.write_text(yaml.safe_dump({"max_accel": 1.0}))
    with pytest.raises(ParameterError, match=r"g\.yaml: field 'max_accel'"):
        load_limits(VEHICLE, path)
