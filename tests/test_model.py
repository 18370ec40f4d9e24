"""Vehicle parameters, eqs. (1)-(2) and the RK4 plant against analytic solutions."""

import math

import numpy as np
import pytest

from autopilot.model import body_accelerations, load_vehicle, state_derivative, vehicle_names
from autopilot.validation import ParameterError
from sim.disturbances import (
    ConstantDisturbance,
    PulseDisturbance,
    SinusoidalDisturbance,
    paper_disturbance,
)
from sim.force_plant import ForcePlant


@pytest.fixture(scope="module")
def paper():
    return load_vehicle("remus100-paper")


def test_shipped_vehicles():
    assert {"remus100-paper", "remus100-prestero"} <= set(vehicle_names())
    prestero = load_vehicle("remus100-prestero")
    assert prestero.Nrdot_kg_m2 == -4.88
    assert prestero.tau_u_max_N > 0 and prestero.tau_r_max_Nm > 0


def test_derived_coefficients_table1(paper):
    # Hand-computed from Table 1: m - Xudot = 31.41, m - Yvdot = 65.98, Iz - Nrdot = 38.95.
    np.testing.assert_allclose(
        [paper.M1, paper.M2, paper.M3, paper.a12, paper.a13, paper.a23],
        [1 / 31.41, 1 / 65.98, 1 / 38.95, -35.5 + 0.93, -0.93 - 30.48, 30.48 + 35.5],
        rtol=1e-12)
    assert paper.tau_u_max_N is None and paper.tau_r_max_Nm is None


def test_body_accelerations_match_eq2(paper):
    u, v, r, tu, tr = 1.2, -0.3, 0.25, 7.0, -1.5
    du, dv, dr = body_accelerations(u, v, r, tu, tr, paper)
    assert du == pytest.approx(paper.M1 * (paper.Xu_kg_s * u + paper.a23 * v * r + tu), rel=1e-14)
    assert dv == pytest.approx(paper.M2 * (paper.Yv_kg_s * v + paper.a13 * u * r), rel=1e-14)
    assert dr == pytest.approx(paper.M3 * (paper.Nr_kg_m2_s * r + paper.a12 * u * v + tr),
                               rel=1e-14)


def test_kinematics_rotate_body_velocity(paper):
    psi = math.radians(30)
    d = state_derivative((0, 0, psi, 1.0, 0.5, 0.0), 0, 0, paper)
    np.testing.assert_allclose(d[:3], [math.cos(psi) - 0.5 * math.sin(psi),
                                       math.sin(psi) + 0.5 * math.cos(psi), 0.0], atol=1e-15)


def test_rk4_surge_decay_matches_exponential(paper):
    # With v = r = 0 and tau_r = 0 the surge obeys u' = M1 (Xu u + tau): u(t) is exponential.
    plant = ForcePlant(paper)
    tau, u0, t_end = 5.0, 0.2, 10.0
    x = (0.0, 0.0, 0.0, u0, 0.0, 0.0)
    for k in range(1000):
        x = plant.step(k * 0.01, x, tau, 0.0, 0.01, 2)
    a = paper.M1 * paper.Xu_kg_s
    u_ss = -tau / paper.Xu_kg_s
    u_exact = u_ss + (u0 - u_ss) * math.exp(a * t_end)
    x_exact = u_ss * t_end + (u0 - u_ss) * (math.exp(a * t_end) - 1) / a
    # RK4 with h = 5 ms on a 0.28 1/s pole: global error ~ (a h)^4 / 120 relative.
    assert x[3] == pytest.approx(u_exact, rel=1e-10)
    assert x[0] == pytest.approx(x_exact, rel=1e-10)
    assert x[1] == 0.0 and x[2] == 0.0


def test_saturation_applies_vehicle_limits():
    v = load_vehicle("remus100-prestero")
    plant = ForcePlant(v)
    assert plant.saturate(1e3, -1e3) == (v.tau_u_max_N, -v.tau_r_max_Nm)
    assert plant.saturate(1.0, -0.5) == (1.0, -0.5)
    # Saturated and limit-valued commands give the same trajectory.
    x0 = (0.0, 0.0, 0.0, 1.0, 0.0, 0.0)
    assert plant.step(0, x0, 1e3, 1e3, 0.01, 2) == plant.step(0, x0, v.tau_u_max_N,
                                                                v.tau_r_max_Nm, 0.01, 2)


def test_disturbances_eq62_64():
    assert paper_disturbance("none")(3.0) == (0.0, 0.0)
    assert ConstantDisturbance()(7.0) == (0.15, 0.05)
    d1, d2 = SinusoidalDisturbance()(1.0)
    assert (d1, d2) == pytest.approx((0.15 * math.cos(1.0), 0.1 * math.sin(1.0)), rel=1e-15)
    p = PulseDisturbance()
    assert p(9.999) == (0.0, 0.0) and p(10.0) == (1.5, 0.1) and p(10.99) == (1.5, 0.1)
    assert p(11.0) == (0.0, 0.0)
    with pytest.raises(ParameterError, match="t_off_s"):
        PulseDisturbance(t_on_s=5.0, t_off_s=4.0)


def test_disturbance_enters_u_and_r(paper):
    base = state_derivative((0, 0, 0, 1, 0.1, 0.2), 3, 1, paper)
    dist = state_derivative((0, 0, 0, 1, 0.1, 0.2), 3, 1, paper, 0.15, 0.05)
    np.testing.assert_allclose(np.subtract(dist, base), [0, 0, 0, 0.15, 0, 0.05], atol=1e-15)


VALID = dict(name="t", m_kg=30.48, Iz_kg_m2=3.45, Xu_kg_s=-8.8, Yv_kg_s=-65.5,
             Nr_kg_m2_s=-6.7, Xudot_kg=-0.93, Yvdot_kg=-35.5, Nrdot_kg_m2=-4.88)


def _write(tmp_path, fields):
    import yaml
    path = tmp_path / "veh.yaml"
    path.write_text(yaml.safe_dump(fields))
    return path


@pytest.mark.parametrize("field,value,expected", [
    ("m_kg", -1.0, "m_kg"),
    ("Iz_kg_m2", 0.0, "Iz_kg_m2"),
    ("Xu_kg_s", 8.8, "negative damping"),
    ("Xudot_kg", 40.0, "positive total inertia"),
    ("Nr_kg_m2_s", float("nan"), "finite"),
    ("tau_u_max_N", -3.0, "tau_u_max_N"),
    ("m_kg", "heavy", "a number"),
])
def test_bad_vehicle_file_names_file_and_field(tmp_path, field, value, expected):
    path = _write(tmp_path, {**VALID, field: value})
    with pytest.raises(ParameterError) as exc:
        load_vehicle(path)
    msg = str(exc.value)
    assert str(path) in msg and field in msg and expected in msg


def test_missing_and_unknown_vehicle_fields(tmp_path):
    fields = dict(VALID)
    del fields["Yv_kg_s"]
    with pytest.raises(ParameterError, match=r"veh\.yaml: field 'Yv_kg_s': missing"):
        load_vehicle(_write(tmp_path, fields))
    with pytest.raises(ParameterError, match="field 'mass': unknown"):
        load_vehicle(_write(tmp_path, {**VALID, "mass": 3}))
    with pytest.raises(ParameterError, match="no such vehicle file"):
        load_vehicle("no-such-vehicle")
