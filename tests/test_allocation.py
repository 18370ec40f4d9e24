"""Control allocation: inversion of the actuator model, saturation, signs, guards, anti-windup.

Forces are recomputed here from the actuator model's equations (thrust quadratic, rudder
moment N_delta u^2 delta) written out in the test, not through the code under test.
"""

import math
from dataclasses import replace

import numpy as np
import pytest

from autopilot.control.allocation import (
    Allocation,
    AllocationStatus,
    Saturation,
    allocate,
    conditional_integration,
    thrust_range_N,
)
from autopilot.model import ActuatorParams, load_vehicle

NOMINAL = ("remus100-prestero-2001", "remus100-fossen-2021")
# A reversing vehicle with an advance-speed term, to reach every branch.
REVERSING = ActuatorParams(rudder_max_deg=20.0, rudder_N_delta_kg_rad=3.0,
                           shaft_speed_max_rpm=1200.0, thrust_Kn_N_s2=0.2,
                           thrust_Ku_N_s2_m=-1.0, thrust_deduction=0.1, wake_fraction=0.05,
                           reverse_allowed=True)


def actuators(name):
    return REVERSING if name == "reversing" else load_vehicle(name).actuators


ALL = (*NOMINAL, "reversing")


def thrust(act, n, u):
    """T(n, u) written out: (1 - t)(Kn n|n| + Ku |n| u_a) forward, (1 - t) Kn n|n| reverse."""
    ua = (1 - act.wake_fraction) * max(u, 0.0)
    ku = act.thrust_Ku_N_s2_m if n > 0 else 0.0
    return (1 - act.thrust_deduction) * (act.thrust_Kn_N_s2 * n * abs(n) + ku * abs(n) * ua)


def thrust_bounds(act, u):
    """Analytic range: T(n_max) and the vertex -B^2/(4A) (or T(-n_max) with reverse)."""
    k = 1 - act.thrust_deduction
    a = k * act.thrust_Kn_N_s2
    b = k * act.thrust_Ku_N_s2_m * (1 - act.wake_fraction) * max(u, 0.0)
    n_max = act.shaft_speed_max_rpm / 60
    hi = a * n_max ** 2 + b * n_max
    lo = -a * n_max ** 2 if act.reverse_allowed else -b * b / (4 * a)
    return lo, hi


def moment(act, rudder_cmd, u):
    """Yaw moment of a wire rudder command: delta = sign(N_delta) cmd delta_max."""
    delta = math.copysign(1.0, act.rudder_N_delta_kg_rad) * rudder_cmd * math.radians(
        act.rudder_max_deg)
    return act.rudder_N_delta_kg_rad * u * u * delta


def assert_finite(out: Allocation):
    assert all(math.isfinite(x) for x in out[:11]), out
    assert -1.0 <= out.shaft_cmd <= 1.0 and -1.0 <= out.rudder_cmd <= 1.0


@pytest.mark.parametrize("name", ALL)
def test_round_trip_inside_authority(name):
    act = actuators(name)
    rng = np.random.default_rng(11)
    n_max = act.shaft_speed_max_rpm / 60
    for _ in range(3000):
        u = rng.uniform(0.0, 2.5)
        lo, hi = thrust_bounds(act, u)
        tau_u = rng.uniform(lo, hi)
        authority = abs(act.rudder_N_delta_kg_rad) * u * u * math.radians(act.rudder_max_deg)
        tau_r = rng.uniform(-authority, authority)
        out = allocate(act, tau_u, tau_r, u)
        assert out.status == AllocationStatus.OK
        assert out.surge_saturation == Saturation.NONE
        assert out.yaw_saturation == Saturation.NONE
        assert_finite(out)
        # The commands, pushed through the model by the test, give the demands back.
        # Near the vertex of the thrust quadratic dT/dn -> 0, so compare forces, not n.
        assert thrust(act, out.shaft_cmd * n_max, u) == pytest.approx(tau_u, abs=1e-9)
        assert moment(act, out.rudder_cmd, u) == pytest.approx(tau_r, abs=1e-12)
        assert (out.tau_u_N, out.tau_r_Nm) == pytest.approx((tau_u, tau_r), abs=1e-9)
        assert (out.tau_u_min_N, out.tau_u_max_N) == pytest.approx((lo, hi), rel=1e-12,
                                                                   abs=1e-12)
        assert out.tau_r_max_Nm == pytest.approx(authority, rel=1e-12)
        if not act.reverse_allowed:
            assert out.shaft_cmd >= 0.0


@pytest.mark.parametrize("name", ALL)
def test_saturates_outside_authority(name):
    act = actuators(name)
    rng = np.random.default_rng(12)
    n_max = act.shaft_speed_max_rpm / 60
    for _ in range(1000):
        u = rng.uniform(0.05, 2.5)
        lo, hi = thrust_bounds(act, u)
        authority = abs(act.rudder_N_delta_kg_rad) * u * u * math.radians(act.rudder_max_deg)
        excess = rng.uniform(1e-6, 100.0)
        out = allocate(act, hi + excess, authority + excess, u)
        assert (out.shaft_cmd, out.rudder_cmd) == (1.0, 1.0)
        assert out.surge_saturation == out.yaw_saturation == Saturation.HIGH
        assert (out.tau_u_N, out.tau_r_Nm) == pytest.approx((hi, authority), rel=1e-12)
        assert (out.tau_u_demand_N, out.tau_r_demand_Nm) == (hi + excess, authority + excess)
        out = allocate(act, lo - excess, -authority - excess, u)
        assert out.surge_saturation == out.yaw_saturation == Saturation.LOW
        assert out.rudder_cmd == -1.0
        assert out.tau_r_Nm == pytest.approx(-authority, rel=1e-12)
        assert out.tau_u_N == pytest.approx(lo, rel=1e-9, abs=1e-12)
        assert thrust(act, out.shaft_cmd * n_max, u) == pytest.approx(lo, rel=1e-9, abs=1e-12)
        if act.reverse_allowed:
            assert out.shaft_cmd == -1.0
        else:     # the vertex n_v = -B/(2A) = -Ku u_a/(2 Kn), where braking is strongest
            n_v = -act.thrust_Ku_N_s2_m * (1 - act.wake_fraction) * u / (2 * act.thrust_Kn_N_s2)
            assert out.shaft_speed_rps == pytest.approx(n_v, rel=1e-12, abs=1e-15)
        assert out.status == AllocationStatus.OK
        assert_finite(out)


@pytest.mark.parametrize("name", NOMINAL)
def test_positive_rudder_command_gives_positive_moment(name):
    act = actuators(name)
    for u in (0.3, 1.0, 2.0):
        out = allocate(act, 1.0, 0.5 * act.rudder_moment_Nm(act.rudder_max_rad, u) * (
            1 if act.rudder_N_delta_kg_rad > 0 else -1), u)
        assert out.rudder_cmd == pytest.approx(0.5, rel=1e-12)
        # The angle in the vehicle's own convention makes a positive moment with its N_delta.
        assert act.rudder_N_delta_kg_rad * u * u * out.rudder_angle_rad > 0
        assert out.tau_r_Nm > 0
    # Prestero's positive rudder angle turns to port (N_uudr < 0): a positive command is a
    # negative angle there; Fossen's is positive.
    expected = {"remus100-prestero-2001": -1.0, "remus100-fossen-2021": 1.0}[name]
    assert math.copysign(1.0, allocate(act, 0.0, 0.1, 1.5).rudder_angle_rad) == expected


@pytest.mark.parametrize("name", ALL)
def test_zero_speed_has_no_rudder_authority(name):
    act = actuators(name)
    for u in (0.0, -0.0, 1e-170):        # 1e-170**2 underflows to 0
        for tau_r, cmd, sat in ((2.0, 1.0, Saturation.HIGH), (-1e-9, -1.0, Saturation.LOW),
                                (0.0, 0.0, Saturation.NONE)):
            out = allocate(act, 1.0, tau_r, u)
            assert (out.rudder_cmd, out.yaw_saturation) == (cmd, sat)
            assert out.tau_r_Nm == 0.0 and out.tau_r_max_Nm == 0.0
            assert out.status == AllocationStatus.OK
            assert_finite(out)
        # At rest the propeller works at bollard pull: T = (1 - t) Kn n^2.
        n = math.sqrt(1.0 / ((1 - act.thrust_deduction) * act.thrust_Kn_N_s2))
        assert allocate(act, 1.0, 0.0, 0.0).shaft_speed_rps == pytest.approx(n, rel=1e-12)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("where", range(3))
def test_nonfinite_input_gives_zero_commands(bad, where):
    act = actuators("remus100-fossen-2021")
    args = [5.0, 0.5, 1.2]
    args[where] = bad
    out = allocate(act, *args)
    assert out.status == AllocationStatus.NONFINITE_INPUT and out.reason
    assert (out.shaft_cmd, out.rudder_cmd, out.tau_u_N, out.tau_r_Nm) == (0.0, 0.0, 0.0, 0.0)
    assert_finite(out)


@pytest.mark.parametrize("name", ALL)
def test_never_nan_over_extreme_inputs(name):
    act = actuators(name)
    rng = np.random.default_rng(13)
    for _ in range(3000):
        tau_u, tau_r, u = (rng.choice([-1, 1]) * 10.0 ** rng.uniform(-300, 300)
                           for _ in range(3))
        out = allocate(act, tau_u, tau_r, u)
        assert_finite(out)
        assert out.status in (AllocationStatus.OK, AllocationStatus.NONFINITE_OUTPUT)
        if not act.reverse_allowed:
            assert out.shaft_cmd >= 0.0


def test_reverse_disallowed_and_allowed():
    fwd = actuators("remus100-fossen-2021")
    rev = replace(fwd, reverse_allowed=True)
    u = 1.5
    lo_fwd, _ = thrust_range_N(fwd, u)
    lo_rev, _ = thrust_range_N(rev, u)
    # Without reverse the propeller brakes down to the vertex of its quadratic; with it,
    # down to (1 - t) Kn n_max^2 astern.
    assert lo_fwd == pytest.approx(thrust_bounds(fwd, u)[0], rel=1e-12) and lo_fwd < 0
    assert lo_rev == pytest.approx(-((1 - fwd.thrust_deduction) * fwd.thrust_Kn_N_s2
                                     * (fwd.shaft_speed_max_rpm / 60) ** 2), rel=1e-12)
    out = allocate(fwd, -20.0, 0.0, u)
    assert out.shaft_cmd > 0 and out.surge_saturation == Saturation.LOW
    out = allocate(rev, -20.0, 0.0, u)
    assert out.shaft_cmd < 0 and out.surge_saturation == Saturation.NONE
    assert thrust(rev, out.shaft_speed_rps, u) == pytest.approx(-20.0, rel=1e-12)
    # At rest there is no braking branch: a negative demand stops the shaft.
    prestero = actuators("remus100-prestero-2001")
    out = allocate(prestero, -1.0, 0.0, 0.0)
    assert (out.shaft_cmd, out.tau_u_N, out.surge_saturation) == (0.0, 0.0, Saturation.LOW)


@pytest.mark.parametrize("name", NOMINAL)
def test_shaft_command_monotone_in_demand(name):
    # On the rising branch the map demand -> command is continuous and non-decreasing.
    act = actuators(name)
    for u in (0.0, 0.8, 1.5, 2.4):
        lo, hi = thrust_bounds(act, u)
        demands = np.linspace(lo - 5.0, hi + 5.0, 4001)
        cmds = np.array([allocate(act, t, 0.0, u).shaft_cmd for t in demands])
        assert np.all(np.diff(cmds) >= 0.0)
        # Largest jump between neighbouring demands stays small (no branch switch).
        assert np.max(np.diff(cmds)) < 0.05


# --- anti-windup ------------------------------------------------------------------------

@pytest.mark.parametrize("sat, step, held", [
    (Saturation.HIGH, -0.01, True),     # too slow at full thrust: eu~ would fall, demand rise
    (Saturation.HIGH, 0.01, False),     # integrating lowers the demand: back out of saturation
    (Saturation.LOW, 0.01, True),
    (Saturation.LOW, -0.01, False),
    (Saturation.NONE, 0.01, False),
    (Saturation.NONE, -0.01, False),
])
def test_conditional_integration(sat, step, held):
    eu_int = 0.3
    assert conditional_integration(eu_int, eu_int + step, sat) == (
        eu_int if held else eu_int + step)


def test_conditional_integration_nonfinite_proposal_held():
    assert conditional_integration(0.2, math.nan, Saturation.NONE) == 0.2
    assert conditional_integration(0.2, math.inf, Saturation.LOW) == 0.2


def test_integral_does_not_wind_up_while_propeller_saturated():
    # A vehicle commanded far above its top speed: the law asks for more thrust than the
    # propeller has, eu < 0 throughout; with conditional integration eu~ stays put.
    from autopilot.control import default_config
    from autopilot.control.laws import make_law

    vehicle = load_vehicle("remus100-prestero-2001")
    act = vehicle.actuators
    law = make_law(default_config("tsmc"), vehicle)
    eu_int, plain = 0.05, 0.05
    state = (0.0, 0.0, 0.0, 1.0, 0.0, 0.0)
    ref = (0.0, 0.0, 3.0, 0.0, 0.0, 0.0, 0.0, 0.0)    # 3 m/s north, twice the top speed
    for _ in range(200):
        out = law(ref, state, eu_int, 0.01)
        alloc = allocate(act, out.tau_u, out.tau_r, state[3])
        assert out.status == 0 and out.eu < 0
        assert alloc.surge_saturation == Saturation.HIGH
        eu_int = conditional_integration(eu_int, out.eu_int_next, alloc.surge_saturation)
        plain = law(ref, state, plain, 0.01).eu_int_next
    assert eu_int == 0.05
    assert plain == pytest.approx(0.05 + 200 * 0.01 * (1.0 - 3.0))   # without: 2 s of eu
