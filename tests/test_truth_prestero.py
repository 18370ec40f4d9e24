"""Prestero (2001) truth model against facts computed here from his coefficient table."""

import math
import random

import numpy as np
import pytest
from scipy.optimize import brentq, fsolve

from sim.truth import ActuatorPlant, load_truth, rudder_yaw_moment_Nm

# Prestero 2001, horizontal-plane coefficients as in the shared vehicle note (typed here,
# not read from the vehicle file, so that a wrong file fails these tests).
M_KG, IZ = 30.48, 3.45
X_UDOT, Y_VDOT, N_RDOT, Y_RDOT = -0.93, -35.5, -4.88, 1.93
X_UU = -1.62
Y_VV, Y_RR, Y_UV, Y_UR, Y_UUDR = -1310.0, 0.632, -28.6, 5.22, 9.64
N_VV, N_RR, N_UV, N_UR, N_UUDR = -3.18, -94.0, -24.0, -2.00, -6.15
LIMIT_DEG = 13.6
MAX_RPM = 1525.0
DT, SUBSTEPS = 0.01, 4


@pytest.fixture(scope="module")
def plant():
    return ActuatorPlant(load_truth("remus100-prestero-2001"))


def steady_turn(u: float, delta_rad: float) -> tuple[float, float]:
    """Steady sway and yaw rate (v, r) at surge speed u with the rudder held: the roots of
    Prestero's sway and yaw equations with v' = r' = 0."""
    def residual(z):
        v, r = z
        return [Y_VV * v * abs(v) + Y_RR * r * abs(r) + Y_UV * u * v + (Y_UR - M_KG) * u * r
                + Y_UUDR * u * u * delta_rad,
                N_VV * v * abs(v) + N_RR * r * abs(r) + N_UV * u * v + N_UR * u * r
                + N_UUDR * u * u * delta_rad]
    v, r = fsolve(residual, [0.0, -0.1 * math.copysign(1.0, delta_rad)], xtol=1e-13)
    assert np.allclose(residual((v, r)), 0.0, atol=1e-10)
    return v, r


def fit_circle(xs: np.ndarray, ys: np.ndarray) -> float:
    """Radius of the least-squares circle through the points (algebraic fit)."""
    a = np.column_stack([xs, ys, np.ones_like(xs)])
    b = xs * xs + ys * ys
    (cx2, cy2, c), *_ = np.linalg.lstsq(a, b, rcond=None)
    cx, cy = cx2 / 2, cy2 / 2
    return math.sqrt(c + cx * cx + cy * cy)


def test_note_turn_radius_is_speed_independent():
    # The note: R = u/r = 6.03 m at 13.6 deg and 8.78 m at 4 deg, at any speed.
    for deg, radius in ((13.6, 6.03), (4.0, 8.78)):
        for u in (0.8, 1.54):
            _, r = steady_turn(u, math.radians(deg))
            assert abs(u / r) == pytest.approx(radius, abs=0.005)


@pytest.mark.parametrize("rudder_deg", [LIMIT_DEG, 4.0])
@pytest.mark.parametrize("rpm", [900.0, 1500.0])
def test_steady_turn_radius_matches_solved_equations(plant, rudder_deg, rpm):
    # Rudder held to starboard at two angles and two shaft speeds; after 150 s the turn is
    # steady (sway/yaw settle in seconds, surge in ~10 s; the radius does not depend on the
    # speed the propeller reaches). Compare u/r and the fitted path radius with the roots of
    # the steady sway/yaw equations at the simulated surge speed.
    x = plant.initial_state((0, 0, 0, 1.0, 0, 0), shaft_rpm=rpm)
    cmd = rudder_deg / LIMIT_DEG
    t, xs, ys = 0.0, [], []
    while t < 150.0 - 1e-9:
        x = plant.step(t, x, rpm / MAX_RPM, cmd, DT, SUBSTEPS)
        t += DT
        if t > 120.0:
            xs.append(x[0])
            ys.append(x[1])
    u, v, r = x[3], x[4], x[5]
    assert r > 0  # positive command turns to starboard
    assert plant.rudder_deg(x) == pytest.approx(rudder_deg, rel=1e-9)
    v_ss, r_ss = steady_turn(u, -math.radians(rudder_deg))  # his sign: delta_r = -angle
    # RK4 at 2.5 ms and 150 s of settling leave errors far below these tolerances.
    assert r == pytest.approx(r_ss, rel=1e-6)
    assert v == pytest.approx(v_ss, rel=1e-6)
    assert u / r == pytest.approx(u / r_ss, rel=1e-6)
    radius_path = math.hypot(u, v_ss) / abs(r_ss)
    assert fit_circle(np.array(xs), np.array(ys)) == pytest.approx(radius_path, rel=1e-4)


def prestero_thrust(rpm: float, u: float) -> float:
    """Thrust (N) of the documented map: Fossen's linear K_T(J) line (D = 0.14 m, w = 0.056)
    scaled so that T(1500 rpm, 1.54 m/s) = 3.86 N (Prestero's datum)."""
    def shape(rpm_, u_):
        n = rpm_ / 60.0
        j = 0.944 * u_ / (0.14 * n)
        return 1026.0 * 0.14**4 * n * n * (0.4566 + (0.1798 - 0.4566) / 0.6632 * j)
    return 3.86 / shape(1500.0, 1.54) * shape(rpm, u)


@pytest.mark.parametrize("rpm", [600.0, 1200.0, 1500.0])
def test_steady_speed_against_shaft_speed(plant, rpm):
    # Thrust = drag: -X_uu u^2 = T(n, u), solved here with brentq.
    u_ss = brentq(lambda u: prestero_thrust(rpm, u) + X_UU * u * u, 1e-6, 5.0, xtol=1e-14)
    x = plant.initial_state((0, 0, 0, 0.2, 0, 0))
    t = 0.0
    while t < 600.0 - 1e-9:
        x = plant.step(t, x, rpm / MAX_RPM, 0.0, 0.05, 4)
        t += 0.05
    assert x[3] == pytest.approx(u_ss, rel=1e-6)
    assert plant.shaft_rpm(x) == pytest.approx(rpm, rel=1e-9)
    assert x[4] == 0.0 and x[5] == 0.0
    assert plant.steady_speed_m_s(rpm) == pytest.approx(u_ss, rel=1e-9)
    assert plant.trim_shaft_rpm(u_ss) == pytest.approx(rpm, rel=1e-9)


def test_thrust_datum(plant):
    # Prestero's 3.86 N at 1500 rpm and 1.54 m/s; it balances his drag near 1.54 m/s.
    prop = plant.truth.propeller
    assert prop.thrust_N(1500.0 * 2 * math.pi / 60, 1.54) == pytest.approx(3.86, rel=1e-12)
    assert prop.thrust_N(900.0 * 2 * math.pi / 60, 0.7) == pytest.approx(
        prestero_thrust(900.0, 0.7), rel=1e-9)
    assert plant.steady_speed_m_s(1500.0) == pytest.approx(1.54, abs=0.005)


def test_yaw_authority_matches_note():
    # The note: at most 0.37 / 1.46 / 3.29 N m at 0.5 / 1.0 / 1.5 m/s at the 13.6 deg limit.
    truth = load_truth("remus100-prestero-2001")
    for u, n_max in ((0.5, 0.37), (1.0, 1.46), (1.5, 3.29)):
        moment = rudder_yaw_moment_Nm(truth, u, -math.radians(LIMIT_DEG))
        assert moment == pytest.approx(n_max, abs=0.006)
        assert moment == pytest.approx(-N_UUDR * u * u * math.radians(LIMIT_DEG), rel=1e-12)


def kinetic_energy(x) -> float:
    """1/2 nu^T M nu with Prestero's rigid-body + added-mass matrix (Y_rdot = N_vdot)."""
    u, v, r = x[3], x[4], x[5]
    return 0.5 * ((M_KG - X_UDOT) * u * u + (M_KG - Y_VDOT) * v * v
                  + (IZ - N_RDOT) * r * r - 2.0 * Y_RDOT * v * r)


def test_kinetic_energy_never_increases_without_thrust(plant):
    # No thrust, rudder centred, still water: every term of Prestero's model does
    # non-positive work for forward motion, so 1/2 nu^T M nu must not grow at any step.
    rng = random.Random(20010601)
    for _ in range(40):
        x = plant.initial_state((0.0, 0.0, rng.uniform(-math.pi, math.pi), rng.uniform(0.0, 2.5),
                                 rng.uniform(-0.5, 0.5), rng.uniform(-1.0, 1.0)))
        e0 = e = kinetic_energy(x)
        t = 0.0
        for _ in range(1500):
            x = plant.step(t, x, 0.0, 0.0, 0.02, 4)
            t += 0.02
            e_next = kinetic_energy(x)
            assert e_next <= e * (1 + 1e-12) + 1e-15
            e = e_next
        assert e < 0.9 * e0  # and it did decay (30 s; quadratic drag only in surge)
