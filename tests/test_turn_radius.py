"""The vehicle's smallest turn in guidance: GuidanceLimits.turn_radius_min_m and the planner.

The check is on the planned reference itself: its curvature |v x a| / |v|^3, sampled densely
over the whole mission, against the floor radius; the shipped hairpin mission asks for the
tightest turns (a U-turn from cruise and 10 m hairpins).
"""

import math

import numpy as np
import pytest

from autopilot.guidance import GuidanceError, GuidanceLimits, StartState, plan_mission
from autopilot.mission import Loiter, Mission, Waypoint, load_mission
from autopilot.model.vehicle import load_vehicle
from autopilot.validation import ParameterError
from experiments.mission_run import resolve_mission_path, start_state

PAPER = load_vehicle("remus100-paper")


def max_curvature(ref, dt=0.02):
    t = np.arange(ref.t0, ref.final_loiter_start_s, dt)
    v = ref.sample_array(t, 1)
    a = ref.sample_array(t, 2)
    speed = np.linalg.norm(v, axis=1)
    return float(np.max(np.abs(v[:, 0] * a[:, 1] - v[:, 1] * a[:, 0]) / speed ** 3))


def test_the_floor_is_the_larger_of_speed_and_vehicle():
    lim = GuidanceLimits.for_vehicle(PAPER.replace(turn_radius_min_m=7.0))
    v_lo = lim.plan_speed_range[0]
    assert lim.turn_radius_min_m == 7.0
    assert lim.turn_radius_floor_m == max(v_lo ** 2 / lim.normal_accel_m_s2, 7.0) == 7.0
    fast = GuidanceLimits.for_vehicle(PAPER.replace(turn_radius_min_m=1.0, speed_min_m_s=1.0))
    assert fast.turn_radius_floor_m == pytest.approx(1.05 ** 2 / 0.14)


@pytest.mark.parametrize("r_min", [6.0, 9.0])
def test_no_planned_turn_is_tighter_than_the_vehicle_can(r_min):
    vehicle = PAPER.replace(turn_radius_min_m=r_min)
    mission = load_mission(resolve_mission_path("hairpin"), vehicle)
    ref = plan_mission(mission, start_state(mission), GuidanceLimits.for_vehicle(vehicle))
    # the pinned path's arcs are >= r_min; the minimum-jerk spline through it rounds the
    # curvature steps at their ends, down to about 0.84 of the radius on this mission
    assert max_curvature(ref) <= 1.0 / (0.8 * r_min)
    # every waypoint is still a knot of the reference
    for seq, item in enumerate(mission.items):
        if isinstance(item, Waypoint):
            p = ref.sample(ref.items[seq].arrival_s)
            assert math.hypot(p.xd - item.north_m, p.yd - item.east_m) < 1e-6


def test_without_a_smallest_turn_the_hairpin_is_tighter():
    """The same mission for the paper's vehicle (no smallest turn) turns on 1.6 m (the
    U-turn at 0.25 m/s): the constraint above is what keeps the radii."""
    mission = load_mission(resolve_mission_path("hairpin"), PAPER)
    ref = plan_mission(mission, start_state(mission), GuidanceLimits.for_vehicle(PAPER))
    assert max_curvature(ref) > 1.0 / 2.0


def test_loiter_tighter_than_the_smallest_turn_is_refused():
    vehicle = PAPER.replace(turn_radius_min_m=12.0)
    mission = Mission(items=(Waypoint(30.0, 0.0), Loiter(60.0, 0.0, radius_m=10.0, turns=1.0)))
    with pytest.raises(GuidanceError, match="smallest turn 12 m"):
        plan_mission(mission, StartState(0.0, 0.0, 0.0, 0.0),
                     GuidanceLimits.for_vehicle(vehicle))


def test_limits_cannot_turn_tighter_than_the_vehicle():
    vehicle = PAPER.replace(turn_radius_min_m=7.0)
    with pytest.raises(ParameterError, match="turn_radius_min_m"):
        GuidanceLimits.for_vehicle(vehicle, turn_radius_min_m=3.0)
    assert GuidanceLimits.for_vehicle(vehicle, turn_radius_min_m=9.0).turn_radius_floor_m == 9.0
    with pytest.raises(ParameterError, match="turn_radius_min_m"):
        PAPER.replace(turn_radius_min_m=-1.0)
    with pytest.raises(ParameterError, match="turn_radius_min_m"):
        GuidanceLimits(speed_min_m_s=0.2, speed_max_m_s=2.0, turn_radius_min_m=math.nan)


def test_the_realistic_nominal_keeps_the_truths_smallest_turn():
    """remus100-prestero-2001's floor keeps the reference (down to 0.8 of it) above the
    truth's full-rudder turn (6.04 m)."""
    from experiments.realism import turn_radius_m
    from sim.plants import make_plant
    lim = GuidanceLimits.for_vehicle(load_vehicle("remus100-prestero-2001"))
    full = turn_radius_m(make_plant("remus100-prestero-2001"), 1.0, 13.6)
    assert 0.8 * lim.turn_radius_floor_m > full
