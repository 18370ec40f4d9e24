"""Fossen (2021) REMUS 100 truth model (surge, sway, yaw) against facts computed here."""

import math
import random

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq

from sim.truth import (
    ActuatorPlant,
    crossflow_integrals,
    load_truth,
    make_derivative,
    rudder_yaw_moment_Nm,
)

RHO, L, D = 1026.0, 1.6, 0.19
MAX_RPM = 1525.0


@pytest.fixture(scope="module")
def truth():
    return load_truth("remus100-fossen-2021")


@pytest.fixture(scope="module")
def plant(truth):
    return ActuatorPlant(truth)


def test_spheroid_mass_and_added_mass_match_note(truth):
    # The note: m about 31.0 kg, Iz about 4.0 kg m^2, X_udot -0.84, Y_vdot -29.4, N_rdot -3.43.
    h = truth.fossen
    a, b = L / 2, D / 2
    assert h.m_kg == pytest.approx(4 / 3 * math.pi * RHO * a * b * b, rel=1e-12)
    np.testing.assert_allclose([h.m_kg, h.Iz_kg_m2], [31.0, 4.0], atol=0.05)
    np.testing.assert_allclose([h.A11_kg, h.A22_kg, h.A66_kg_m2], [0.84, 29.4, 3.43], atol=0.05)


@pytest.mark.parametrize("v,r", [(0.3, 0.0), (-0.2, 0.1), (0.05, 0.4), (0.0, -0.5),
                                 (-0.4, -0.2), (0.12, -0.15), (0.0, 0.0)])
def test_crossflow_integrals_match_quadrature(v, r):
    half = L / 2
    x0 = -v / r if r else None
    pts = [x0] if x0 is not None and -half < x0 < half else None

    def s(x):
        return (v + x * r) * abs(v + x * r)

    i0 = quad(s, -half, half, points=pts, epsabs=1e-14)[0]
    i1 = quad(lambda x: x * s(x), -half, half, points=pts, epsabs=1e-14)[0]
    np.testing.assert_allclose(crossflow_integrals(v, r, half), (i0, i1), rtol=1e-10,
                               atol=1e-14)


def fossen_thrust(rpm: float, u: float) -> float:
    """remus100.py thrust into surge: (1 - t) rho D^4 (KT_0 n^2 + slope (V_a / D) n)."""
    n, dp = rpm / 60.0, 0.14
    slope = (0.1798 - 0.4566) / 0.6632
    return 0.9 * RHO * dp**4 * (0.4566 * n * n + slope * (0.944 * u / dp) * n)


def fossen_drag(truth, u: float) -> float:
    """Axial drag 1/2 rho Cd pi b^2 u^2 plus the faded linear damping (m + A11)/T1 e^-3u u."""
    h = truth.fossen
    return 0.5 * RHO * 0.42 * math.pi * (D / 2) ** 2 * u * u \
        + (h.m_kg + h.A11_kg) / 20.0 * math.exp(-3.0 * u) * u


@pytest.mark.parametrize("rpm", [500.0, 1000.0, 1525.0])
def test_steady_speed_against_shaft_speed(plant, truth, rpm):
    u_ss = brentq(lambda u: fossen_thrust(rpm, u) - fossen_drag(truth, u), 1e-6, 6.0,
                  xtol=1e-14)
    x = plant.initial_state((0, 0, 0.3, 0.5, 0, 0))
    t = 0.0
    while t < 300.0 - 1e-9:
        x = plant.step(t, x, rpm / MAX_RPM, 0.0, 0.05, 4)
        t += 0.05
    assert x[3] == pytest.approx(u_ss, rel=1e-6)
    assert plant.steady_speed_m_s(rpm) == pytest.approx(u_ss, rel=1e-9)


def test_top_speed_near_allen(plant):
    # Allen et al. 2000 / remus100.py: 2.5 m/s at 1525 rpm (his model reaches it within 3 %).
    assert plant.steady_speed_m_s(MAX_RPM) == pytest.approx(2.5, rel=0.03)


def test_rudder_sign_and_authority(plant, truth):
    # remus100.py: N = x_r Y_r, Y_r = -1/2 rho U^2 A_r CL delta, x_r = -0.8 m: positive
    # delta gives a positive yaw moment, so the wire command keeps its sign.
    assert plant.rudder_sign == 1.0
    lim = math.radians(15.0)
    for u in (0.5, 1.0, 1.5):
        expected = 0.8 * 0.5 * RHO * u * u * 2 * 0.00665 * 0.5 * lim
        assert rudder_yaw_moment_Nm(truth, u, lim) == pytest.approx(expected, rel=1e-12)
    x = plant.initial_state((0, 0, 0, 1.5, 0, 0), shaft_rpm=1000.0)
    t = 0.0
    for _ in range(400):
        x = plant.step(t, x, 1000.0 / MAX_RPM, 0.5, 0.01, 4)
        t += 0.01
    assert x[5] > 0.05  # turning to starboard


def test_rudder_moment_is_what_the_derivative_applies(plant, truth):
    # The yaw acceleration difference between rudder at +limit and centred, times
    # (Iz + A66), is the rudder moment (no sway-yaw mass coupling in his M).
    f = make_derivative(truth)
    h = truth.fossen
    lim = math.radians(15.0)

    def rdot(delta):
        # psi, u, v, r, delta, omega, current (v_n, v_e, a_n, a_e), commands
        return f(0.2, 1.2, 0.0, 0.0, delta, 100.0, 0.0, 0.0, 0.0, 0.0, 0.0, 100.0)[5]

    moment = (rdot(lim) - rdot(0.0)) * (h.Iz_kg_m2 + h.A66_kg_m2)
    assert moment == pytest.approx(rudder_yaw_moment_Nm(truth, 1.2, lim), rel=1e-12)


def test_kinetic_energy_never_increases_without_thrust(plant, truth):
    # CRB does no work, the added-mass Coriolis terms are zero, drag, cross-flow drag and
    # linear damping only dissipate: with no thrust and the rudder centred the kinetic
    # energy 1/2 nu^T M nu cannot grow, for any sign of u.
    h = truth.fossen
    m11, m22, m66 = h.m_kg + h.A11_kg, h.m_kg + h.A22_kg, h.Iz_kg_m2 + h.A66_kg_m2

    def energy(x):
        return 0.5 * (m11 * x[3] ** 2 + m22 * x[4] ** 2 + m66 * x[5] ** 2)
    rng = random.Random(2021)
    for _ in range(40):
        x = plant.initial_state((0.0, 0.0, rng.uniform(-math.pi, math.pi), rng.uniform(-1, 2.5),
                                 rng.uniform(-0.5, 0.5), rng.uniform(-1.0, 1.0)))
        e0 = e = energy(x)
        t = 0.0
        for _ in range(1000):
            x = plant.step(t, x, 0.0, 0.0, 0.02, 4)
            t += 0.02
            e_next = energy(x)
            assert e_next <= e * (1 + 1e-12) + 1e-15
            e = e_next
        assert e < 0.5 * e0
