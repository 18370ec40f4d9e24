"""Ocean current: drift of an unpowered vehicle, Gauss-Markov statistics and seeding."""

import math

import numpy as np
import pytest

from sim.truth import (
    ActuatorPlant,
    ConstantCurrent,
    CurrentParams,
    GaussMarkovCurrent,
    load_truth,
    make_current,
    truth_names,
)


def run(plant, x, duration_s, dt=0.05):
    t = 0.0
    while t < duration_s - 1e-9:
        x = plant.step(t, x, 0.0, 0.0, dt, 4)
        t += dt
    return x


def ground_velocity_ned(x):
    c, s = math.cos(x[2]), math.sin(x[2])
    return np.array([x[3] * c - x[4] * s, x[3] * s + x[4] * c])


def test_current_direction_convention():
    # 0.3 m/s flowing towards the east (90 deg from north, clockwise).
    cur = ConstantCurrent(0.3, 90.0)
    np.testing.assert_allclose(cur.at(12.0), (0.0, 0.3, 0.0, 0.0), atol=1e-15)


@pytest.mark.parametrize("name", ["remus100-prestero-2001", "remus100-fossen-2021"])
def test_vehicle_moving_with_the_water_stays_with_it(name):
    # Ground velocity equal to the current: no relative flow, no force, no yaw; the
    # position advances at the current's velocity exactly.
    speed, direction = 0.4, 200.0
    plant = ActuatorPlant(load_truth(name), ConstantCurrent(speed, direction))
    psi = math.radians(35.0)
    beta = math.radians(direction)
    u_c, v_c = speed * math.cos(beta - psi), speed * math.sin(beta - psi)
    x = run(plant, plant.initial_state((0, 0, psi, u_c, v_c, 0)), 100.0)
    np.testing.assert_allclose(x[:2], 100.0 * speed * np.array([math.cos(beta), math.sin(beta)]),
                               rtol=1e-9)
    np.testing.assert_allclose(x[2:6], (psi, u_c, v_c, 0.0), atol=1e-9)


@pytest.mark.parametrize("name", ["remus100-prestero-2001", "remus100-fossen-2021"])
def test_unpowered_vehicle_aligned_with_current_follows_quadratic_drag_law(name):
    # Nose into the flow direction, at rest: the relative velocity is pure surge
    # u_r(0) = -V_c; by symmetry v_r = r = 0 stay, and for Prestero
    # (m - X_udot) u_r' = X_uu u_r|u_r|, so u_r(t) = u_r0 / (1 + |X_uu u_r0| t / (m - X_udot)).
    speed, direction = 0.3, 60.0
    plant = ActuatorPlant(load_truth(name), ConstantCurrent(speed, direction))
    psi = math.radians(direction)
    x = run(plant, plant.initial_state((0, 0, psi, 0, 0, 0)), 200.0)
    assert x[4] == pytest.approx(0.0, abs=1e-12) and x[5] == pytest.approx(0.0, abs=1e-12)
    assert x[2] == pytest.approx(psi, abs=1e-12)
    u_r = x[3] - speed
    if name == "remus100-prestero-2001":
        expected = -speed / (1 + 1.62 * speed * 200.0 / (30.48 + 0.93))
        assert u_r == pytest.approx(expected, rel=1e-6)
    else:
        # Fossen's linear damping (time constant about 20 s) ends the approach: 10 time constants.
        assert abs(u_r) < 1e-3 * speed


@pytest.mark.parametrize("direction", [0.0, 135.0, 290.0])
@pytest.mark.parametrize("name", ["remus100-prestero-2001", "remus100-fossen-2021"])
def test_unpowered_vehicle_drifts_with_the_current(name, direction):
    # At rest, heading north, in a current from any direction: no thrust, rudder centred.
    # The vehicle ends moving over ground at the current's speed and direction.
    speed = 0.35
    plant = ActuatorPlant(load_truth(name), ConstantCurrent(speed, direction))
    duration = 3000.0 if name == "remus100-prestero-2001" else 600.0
    x = run(plant, plant.initial_state((0, 0, 0, 0, 0, 0)), duration, dt=0.1)
    vel = ground_velocity_ned(x)
    current = speed * np.array([math.cos(math.radians(direction)),
                                math.sin(math.radians(direction))])
    # Prestero has quadratic drag only in surge: the relative speed decays like 1/t
    # (about m / (|X_uu| t) = 0.006 m/s after 3000 s); Fossen's linear damping is exponential.
    tol = 0.01 if name == "remus100-prestero-2001" else 1e-6
    np.testing.assert_allclose(vel, current, atol=tol)
    assert abs(x[5]) < 1e-3


def test_plant_uses_the_relative_velocity_for_thrust_and_drag():
    # Straight run at a held shaft speed into a head current: the speed through the water is
    # the still-water steady speed; the speed over ground is that minus the current.
    truth = load_truth("remus100-fossen-2021")
    still = ActuatorPlant(truth)
    head = ActuatorPlant(truth, ConstantCurrent(0.3, 180.0))
    x = run_powered(head, head.initial_state((0, 0, 0, 1.0, 0, 0)), 1000.0, 300.0)
    assert x[3] == pytest.approx(still.steady_speed_m_s(1000.0) - 0.3, rel=1e-6)


def run_powered(plant, x, rpm, duration_s, dt=0.05):
    t = 0.0
    while t < duration_s - 1e-9:
        x = plant.step(t, x, rpm / 1525.0, 0.0, dt, 4)
        t += dt
    return x


def test_gauss_markov_statistics():
    # Exact discretisation: stationary mean mu and sigma, lag-1 autocorrelation
    # phi = exp(-h / tau). 200000 samples with tau = 20 s give ~5000 independent ones:
    # the mean is within 0.05 sigma, the std within 5 %, phi within 0.005 (several standard
    # errors each). Bounds far away (10 sigma) so that clipping plays no part.
    p = CurrentParams(speed_m_s=0.5, direction_deg=30.0, speed_sigma_m_s=0.05,
                      direction_sigma_deg=4.0, speed_tau_s=20.0, direction_tau_s=40.0,
                      bound_sigmas=10.0, sample_period_s=1.0, seed=7)
    speeds, dirs = GaussMarkovCurrent(p).samples(200_000)
    s, d = np.array(speeds), np.degrees(np.array(dirs))
    for x, mu, sigma, tau in ((s, 0.5, 0.05, 20.0), (d, 30.0, 4.0, 40.0)):
        assert x.mean() == pytest.approx(mu, abs=0.05 * sigma)
        assert x.std() == pytest.approx(sigma, rel=0.05)
        dev = x - x.mean()
        phi = float(dev[1:] @ dev[:-1] / (dev @ dev))
        assert phi == pytest.approx(math.exp(-1.0 / tau), abs=0.005)


def test_gauss_markov_seeding_bounds_and_interpolation():
    p = CurrentParams(speed_m_s=0.2, direction_deg=-45.0, speed_sigma_m_s=0.1,
                      direction_sigma_deg=20.0, speed_tau_s=5.0, direction_tau_s=5.0,
                      bound_sigmas=1.0, sample_period_s=0.5, seed=3)
    a, b = GaussMarkovCurrent(p), GaussMarkovCurrent(p)
    # Same seed: the same current, whatever order of queries.
    b.at(400.0)
    for t in (0.0, 0.25, 3.7, 120.1, 399.99):
        assert a.at(t) == b.at(t)
    other = GaussMarkovCurrent(CurrentParams(**{**p.__dict__, "seed": 4}))
    assert other.samples(50) != a.samples(50)
    speeds, dirs = a.samples(2000)
    assert min(speeds) >= 0.1 - 1e-15 and max(speeds) <= 0.3 + 1e-15
    assert min(dirs) >= math.radians(-65.0) - 1e-12 and max(dirs) <= math.radians(-25.0) + 1e-12
    assert speeds[0] == 0.2 and dirs[0] == math.radians(-45.0)
    # At sample times the velocity is the sample; in between linear, with the slope returned
    # as the acceleration.
    k = 37
    vn, ve, an, ae = a.at(k * 0.5)
    assert vn == pytest.approx(speeds[k] * math.cos(dirs[k]), abs=1e-15)
    assert ve == pytest.approx(speeds[k] * math.sin(dirs[k]), abs=1e-15)
    vn1, ve1, _, _ = a.at(k * 0.5 + 0.2)
    assert vn1 == pytest.approx(vn + 0.2 * an, abs=1e-12)
    assert ve1 == pytest.approx(ve + 0.2 * ae, abs=1e-12)


def test_make_current_kinds():
    assert isinstance(make_current(None), ConstantCurrent)
    assert isinstance(make_current(CurrentParams(0.3, 10.0)), ConstantCurrent)
    assert isinstance(make_current(CurrentParams(0.3, 10.0, speed_sigma_m_s=0.01)),
                      GaussMarkovCurrent)


def test_varying_current_run_is_reproducible():
    # Two plants with one seed give the same trajectory: the current depends on t only.
    p = CurrentParams(0.3, 90.0, speed_sigma_m_s=0.05, direction_sigma_deg=10.0,
                      speed_tau_s=30.0, direction_tau_s=30.0, seed=11)
    for name in truth_names():
        truth = load_truth(name)
        runs = []
        for _ in range(2):
            plant = ActuatorPlant(truth, make_current(p))
            runs.append(run_powered(plant, plant.initial_state((0, 0, 0, 1.0, 0, 0)), 1200.0,
                                    60.0))
        assert runs[0] == runs[1]


class _ConstantButVarying:
    """A constant current that says it varies: the plant takes its per-stage RK4 path."""

    varying = True

    def __init__(self, current) -> None:
        self._c = current

    def at(self, t: float) -> tuple[float, float, float, float]:
        return self._c.at(t)


def test_the_per_stage_rk4_equals_the_constant_current_kernel():
    # ActuatorPlant's two paths through rk4_step (all substeps in one compiled call for a
    # constant current, one call a substep with the stage currents for a varying one) give
    # the same bits on a constant current
    cur = make_current(CurrentParams(0.3, 70.0))
    for name in truth_names():
        truth = load_truth(name)
        fixed = ActuatorPlant(truth, cur)
        staged = ActuatorPlant(truth, _ConstantButVarying(cur))
        xa = xb = fixed.initial_state((0, 0, 0.3, 1.2, 0.05, 0.01), 900.0)
        for k in range(400):
            cmd = (0.7 + 0.2 * math.sin(0.01 * k), 0.5 * math.sin(0.03 * k))
            xa = fixed.step(0.005 * k, xa, *cmd, 0.005, 4)
            xb = staged.step(0.005 * k, xb, *cmd, 0.005, 4)
        assert xa == xb, name
