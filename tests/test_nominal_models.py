"""The nominal vehicles for the laws: fits recomputed from the truth coefficients, actuators.

The Prestero nominal remus100-prestero-2001 is derived by hand (its YAML); the Fossen nominal
is identified by auv-identify (tests/test_identify.py checks the identification), so here
only its inertia, limits and thrust map are checked against the primary source.

The coefficient tables below are copied from the primary sources (Prestero 2001 tables;
Fossen's PythonVehicleSimulator remus100.py and gnc.py), not from the YAML files; every
fitted number is recomputed here by its own route (the steady turn with scipy's root finder,
Lamb's k-factors and the cross-flow integrals by numerical quadrature) and compared with the
shipped file, which rounds to 6 significant digits (hence rtol = 2e-5 on the fitted values).
The truth forms are the simulator's (sim/vehicles): the cross-flow drag integrated over the
hull, Prestero's thrust datum on Fossen's K_T(J) line.
"""

import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq, root

from autopilot.model import ActuatorParams, load_vehicle
from autopilot.validation import ParameterError

U0 = 1.5          # cruise speed of both fits (m/s)
RTOL = 2e-5       # 6-digit rounding in the YAML

# Prestero (2001), horizontal-plane coefficients (SI, rad).
PRESTERO = dict(m=30.48, Iz=3.45, Xud=-0.93, Yvd=-35.5, Nrd=-4.88, Xuu=-1.62, Xvr=35.5,
                Yvv=-1310.0, Yrr=0.632, Yuv=-28.6, Yur=5.22, Yuudr=9.64,
                Nvv=-3.18, Nrr=-94.0, Nuv=-24.0, Nur=-2.00, Nuudr=-6.15,
                dr_max_deg=13.6, thrust_N=3.86, thrust_rpm=1500.0, thrust_speed=1.54)

# Fossen (2021) / PythonVehicleSimulator remus100.py and lib/gnc.py.
FOSSEN = dict(rho=1026.0, L=1.6, d=0.19, Cd=0.42, T_surge=20.0, T_sway=20.0, T_yaw=1.0,
              S_fin=0.00665, CL_delta=0.5, dr_max_deg=15.0, D=0.14, KT0=0.4566,
              KTmax=0.1798, Ja_max=0.6632, t=0.1, w=0.056, n_max_rpm=1525.0,
              hoerner=((0.4933, 1.2108), (0.5585, 1.0836)))


@pytest.fixture(scope="module")
def prestero():
    return load_vehicle("remus100-prestero-2001")


@pytest.fixture(scope="module")
def fossen():
    return load_vehicle("remus100-fossen-2021")


# --- Prestero ---------------------------------------------------------------------------

def prestero_sway_yaw(v, r, u, dr):
    p = PRESTERO
    y = (p["Yvv"] * v * abs(v) + p["Yrr"] * r * abs(r) + p["Yuv"] * u * v
         + (p["Yur"] - p["m"]) * u * r + p["Yuudr"] * u * u * dr)
    n = (p["Nvv"] * v * abs(v) + p["Nrr"] * r * abs(r) + p["Nuv"] * u * v + p["Nur"] * u * r
         + p["Nuudr"] * u * u * dr)
    return y, n


def steady_turn(f, dr, guess):
    sol = root(lambda x: f(x[0], x[1], U0, dr), guess, method="hybr", tol=1e-13)
    np.testing.assert_allclose(f(sol.x[0], sol.x[1], U0, dr), [0.0, 0.0], atol=1e-9)
    return sol.x


def test_prestero_turn_matches_published_radius():
    # Shared truth note: R = 6.03 m at 13.6 deg, 8.78 m at 4 deg, at any speed.
    for deg, radius in ((13.6, 6.03), (4.0, 8.78)):
        v, r = steady_turn(prestero_sway_yaw, -math.radians(deg), [0.0, 0.1])
        assert U0 / r == pytest.approx(radius, abs=0.005)


def test_prestero_fit_recomputed(prestero):
    p = PRESTERO
    v, r = steady_turn(prestero_sway_yaw, -math.radians(p["dr_max_deg"]), [0.0, 0.1])
    assert v < 0 < r      # Prestero: negative rudder turns to starboard
    np.testing.assert_allclose(
        [prestero.Xu_kg_s, prestero.Yv_kg_s, prestero.Nr_kg_m2_s],
        [p["Xuu"] * U0,                                    # secant of X_uu u|u| at u0
         p["Yuv"] * U0 + p["Yvv"] * abs(v),                # secant through the turn
         p["Nur"] * U0 + p["Nrr"] * abs(r)], rtol=RTOL)
    # Inertia taken over unchanged; the structural surge coupling equals Prestero's.
    assert (prestero.m_kg, prestero.Iz_kg_m2) == (p["m"], p["Iz"])
    assert (prestero.Xudot_kg, prestero.Yvdot_kg, prestero.Nrdot_kg_m2) == (
        p["Xud"], p["Yvd"], p["Nrd"])
    assert prestero.a23 == pytest.approx(p["m"] + p["Xvr"], rel=1e-12)


def test_prestero_secant_model_turns_close_to_truth(prestero):
    # The fitted linear model's own steady full-rudder turn at u0 (as its YAML states):
    # 0 = Yv v + a13 u r, 0 = Nr r + a12 u v + tau_r with tau_r the rudder's full moment.
    p = prestero
    tau_r = abs(PRESTERO["Nuudr"]) * U0 ** 2 * math.radians(PRESTERO["dr_max_deg"])
    a = np.array([[p.Yv_kg_s, p.a13 * U0], [p.a12 * U0, p.Nr_kg_m2_s]])
    v, r = np.linalg.solve(a, [0.0, -tau_r])
    assert U0 / r == pytest.approx(5.12, abs=0.01)


def test_prestero_actuators(prestero):
    act = prestero.actuators
    p = PRESTERO
    assert act.rudder_max_deg == p["dr_max_deg"]
    assert act.rudder_N_delta_kg_rad == p["Nuudr"]
    assert act.reverse_allowed is False
    # Fossen's K_T(J) line, scaled to 3.86 N at 1500 rpm and 1.54 m/s, no thrust deduction.
    f = FOSSEN
    n_cal = p["thrust_rpm"] / 60
    kt = f["KT0"] + (f["KTmax"] - f["KT0"]) / f["Ja_max"] * (1 - f["w"]) * p["thrust_speed"] / (
        n_cal * f["D"])
    scale = p["thrust_N"] / (f["rho"] * f["D"] ** 4 * n_cal ** 2 * kt)
    assert (act.thrust_deduction, act.wake_fraction) == (0.0, f["w"])
    for n_rps, u in ((25.0, 1.54), (25.0, 0.0), (12.0, 1.0), (25.4, 1.5)):
        kt = f["KT0"] + (f["KTmax"] - f["KT0"]) / f["Ja_max"] * (1 - f["w"]) * u / (
            n_rps * f["D"])
        assert act.thrust_N(n_rps, u) == pytest.approx(
            scale * f["rho"] * f["D"] ** 4 * n_rps ** 2 * kt, rel=RTOL)
    # The datum balances X_uu u|u| at 1.54 m/s (shared note).
    assert math.sqrt(p["thrust_N"] / -p["Xuu"]) == pytest.approx(1.54, abs=0.005)
    # Rudder authority 0.37 / 1.46 / 3.29 N m at 0.5 / 1 / 1.5 m/s (shared note, 2 digits).
    for u, n_max in ((0.5, 0.37), (1.0, 1.46), (1.5, 3.29)):
        moment = act.rudder_moment_Nm(-act.rudder_max_rad, u)
        assert moment == pytest.approx(n_max, rel=0.015)
    # The file's speed range stays below the top speed at the shaft limit.
    top = brentq(lambda u: act.thrust_N(act.shaft_speed_max_rps, u) + p["Xuu"] * u * u,
                 0.5, 3.0)
    assert prestero.speed_max_m_s < top


# --- Fossen -----------------------------------------------------------------------------

def lamb_factors(a, b):
    """k1, k2, k' of a prolate spheroid from the ellipsoid integrals (Lamb 1932, sec. 373)."""
    alpha0 = a * b * b * quad(lambda s: 1.0 / ((a * a + s) ** 1.5 * (b * b + s)), 0, np.inf,
                              epsabs=1e-14, epsrel=1e-13)[0]
    beta0 = a * b * b * quad(lambda s: 1.0 / ((a * a + s) ** 0.5 * (b * b + s) ** 2), 0,
                             np.inf, epsabs=1e-14, epsrel=1e-13)[0]
    assert alpha0 + 2 * beta0 == pytest.approx(2.0, rel=1e-9)    # identity of the integrals
    e2 = 1 - (b / a) ** 2
    k1 = alpha0 / (2 - alpha0)
    k2 = beta0 / (2 - beta0)
    kp = e2 ** 2 * (beta0 - alpha0) / ((2 - e2) * (2 * e2 - (2 - e2) * (beta0 - alpha0)))
    return k1, k2, kp


def fossen_inertia():
    f = FOSSEN
    a, b = f["L"] / 2, f["d"] / 2
    m = 4 / 3 * math.pi * f["rho"] * a * b * b
    iz = m * (a * a + b * b) / 5
    k1, k2, kp = lamb_factors(a, b)
    return m, iz, -m * k1, -m * k2, -kp * iz


def fossen_damping(v, r, u):
    """Sway force and yaw moment of Fossen's hull at (u, v, r), rudder excluded."""
    f = FOSSEN
    m, iz, xud, yvd, nrd = fossen_inertia()
    (x0, c0), (x1, c1) = f["hoerner"]
    cd2d = c0 + (0.5 - x0) * (c1 - c0) / (x1 - x0)      # Hoerner at B/2T = d/(2d)
    half = f["L"] / 2
    kink = [-v / r] if r != 0 and abs(v / r) < half else None   # where v + x r changes sign

    def strip(x, k):
        s = v + x * r
        return x ** k * s * abs(s)

    i0 = quad(strip, -half, half, args=(0,), points=kink, epsabs=1e-14, epsrel=1e-13)[0]
    i1 = quad(strip, -half, half, args=(1,), points=kink, epsabs=1e-14, epsrel=1e-13)[0]
    q = -0.5 * f["rho"] * f["d"] * cd2d
    fade = math.exp(-3 * math.hypot(u, v))
    return (-(m - yvd) / f["T_sway"] * fade * v + q * i0,
            -(iz - nrd) / f["T_yaw"] * r + q * i1)


def fossen_rudder_y(v, u, dr):
    f = FOSSEN
    return -0.5 * f["rho"] * (u * u + v * v) * 2 * f["S_fin"] * f["CL_delta"] * dr


def fossen_sway_yaw(v, r, u, dr):
    m = fossen_inertia()[0]
    y, n = fossen_damping(v, r, u)
    yr = fossen_rudder_y(v, u, dr)
    return y - m * u * r + yr, n + (-FOSSEN["L"] / 2) * yr


def fossen_surge_drag(u):
    f = FOSSEN
    m, _, xud, _, _ = fossen_inertia()
    return (-0.5 * f["rho"] * f["Cd"] * math.pi * (f["d"] / 2) ** 2 * u * u
            - (m - xud) / f["T_surge"] * math.exp(-3 * u) * u)


def fossen_thrust(n_rps, u):
    f = FOSSEN
    kt = f["KT0"] + (f["KTmax"] - f["KT0"]) / f["Ja_max"] * (1 - f["w"]) * u / (n_rps * f["D"])
    return (1 - f["t"]) * f["rho"] * f["D"] ** 4 * n_rps * n_rps * kt


def test_fossen_inertia_recomputed(fossen):
    m, iz, xud, yvd, nrd = fossen_inertia()
    np.testing.assert_allclose(
        [fossen.m_kg, fossen.Iz_kg_m2, fossen.Xudot_kg, fossen.Yvdot_kg, fossen.Nrdot_kg_m2],
        [m, iz, xud, yvd, nrd], rtol=RTOL)
    # Shared note: m about 31.0, Iz about 4.0, added mass -0.84 / -29.4 / -3.43.
    np.testing.assert_allclose([m, iz, xud, yvd, nrd], [31.0, 4.0, -0.84, -29.4, -3.43],
                               rtol=0.01)


def test_fossen_nominal_is_identified_from_the_shipped_truth(fossen):
    # The shipped Fossen nominal is auv-identify's output (tests/test_identify.py checks the
    # fit itself): made from today's truth file, its coupling terms its own, not the
    # inertias' (a12 = Y_vdot - X_udot = -28.6 kg would be the Munk moment Fossen removed).
    import hashlib
    from pathlib import Path

    truth = Path(__file__).resolve().parents[1] / "sim" / "vehicles" / "remus100-fossen-2021.yaml"
    ident = fossen.identification
    assert ident["plant"] == "remus100-fossen-2021"
    assert ident["plant_sha256"] == hashlib.sha256(truth.read_bytes()).hexdigest()
    m, iz, xud, yvd, nrd = fossen_inertia()
    assert fossen.a12 != pytest.approx(yvd - xud, rel=0.5)
    assert fossen.gains == "gains-remus100-fossen-2021"
    # Its full-rudder steady turn at 1.5 m/s (the linear model at constant u) against the
    # truth's from the primary source's coefficients (R = 19.35 m): the fit achieves 0.2 %.
    v, r = steady_turn(fossen_sway_yaw, math.radians(FOSSEN["dr_max_deg"]), [0.0, 0.05])
    act = fossen.actuators
    p = fossen
    a = np.array([[p.Yv_kg_s, p.a13 * U0], [p.a12 * U0, p.Nr_kg_m2_s]])
    _, r_model = np.linalg.solve(a, [0.0, -act.rudder_moment_Nm(act.rudder_max_rad, U0)])
    assert U0 / r_model == pytest.approx(U0 / r, rel=0.01)


def test_fossen_actuators(fossen):
    act = fossen.actuators
    f = FOSSEN
    # measured by auv-identify: the limits are the truth's
    assert act.rudder_max_deg == f["dr_max_deg"]
    assert act.shaft_speed_max_rpm == f["n_max_rpm"]
    assert act.reverse_allowed is False
    # Top speed at 1525 rpm: the REMUS 100's 2.5 m/s (Allen et al. 2000), within 3 %; the
    # nominal's speed range stays below it.
    n_max = f["n_max_rpm"] / 60
    top = brentq(lambda u: fossen_thrust(n_max, u) + fossen_surge_drag(u), 0.5, 5.0)
    assert top == pytest.approx(2.5, rel=0.03)
    assert fossen.speed_max_m_s <= top
    # its thrust map holds the truth's steady speed at 85 % of the shaft limit within 1 %
    n = 0.85 * n_max
    u_truth = brentq(lambda u: fossen_thrust(n, u) + fossen_surge_drag(u), 0.5, 5.0)
    u_model = brentq(lambda u: act.thrust_N(n, u) + fossen.Xu_kg_s * u, 0.5, 5.0)
    assert u_model == pytest.approx(u_truth, rel=0.01)


# --- loading ----------------------------------------------------------------------------

def test_existing_vehicles_unchanged():
    paper = load_vehicle("remus100-paper")
    assert paper.actuators is None
    assert (paper.Xu_kg_s, paper.Yv_kg_s, paper.Nr_kg_m2_s, paper.Nrdot_kg_m2) == (
        -8.8065, -65.5457, -6.7352, -35.5)
    old = load_vehicle("remus100-prestero")
    assert old.actuators is None
    assert (old.tau_u_max_N, old.tau_r_max_Nm, old.Nrdot_kg_m2) == (22.0, 3.4, -4.88)


GOOD = """\
name: test
m_kg: 30.48
Iz_kg_m2: 3.45
Xu_kg_s: -2.43
Yv_kg_s: -161.0
Nr_kg_m2_s: -26.4
Xudot_kg: -0.93
Yvdot_kg: -35.5
Nrdot_kg_m2: -4.88
"""
ACT = {"rudder_max_deg": "13.6", "rudder_N_delta_kg_rad": "-6.15",
       "shaft_speed_max_rpm": "1525", "thrust_Kn_N_s2": "0.006176"}


def write(tmp_path, actuators):
    text = GOOD
    if actuators is not None:
        text += "actuators:\n" + "".join(f"  {k}: {v}\n" for k, v in actuators.items())
    path = tmp_path / "v.yaml"
    path.write_text(text)
    return path


def test_actuators_section_loads(tmp_path):
    v = load_vehicle(write(tmp_path, ACT))
    assert v.actuators == ActuatorParams(13.6, -6.15, 1525.0, 0.006176)
    assert v.actuators.rudder_max_rad == pytest.approx(math.radians(13.6), rel=1e-15)
    assert v.actuators.shaft_speed_max_rps == pytest.approx(1525 / 60, rel=1e-15)
    assert load_vehicle(write(tmp_path, None)).actuators is None
    (tmp_path / "n.yaml").write_text(GOOD + "actuators: null\n")
    assert load_vehicle(tmp_path / "n.yaml").actuators is None


@pytest.mark.parametrize("field, value", [
    ("rudder_max_deg", "45.5"),
    ("rudder_max_deg", "0"),
    ("rudder_max_deg", ".nan"),
    ("rudder_N_delta_kg_rad", "0.0"),
    ("rudder_N_delta_kg_rad", ".inf"),
    ("rudder_time_constant_s", "-0.1"),
    ("shaft_time_constant_s", "-1"),
    ("shaft_speed_max_rpm", "-1525"),
    ("thrust_Kn_N_s2", "0"),
    ("thrust_Ku_N_s2_m", "0.5"),
    ("thrust_deduction", "1.0"),
    ("wake_fraction", "-0.1"),
    ("reverse_allowed", "1"),
    ("rudder_rate_max_deg_s", "30"),
])
def test_bad_actuator_field_refused(tmp_path, field, value):
    path = write(tmp_path, {**ACT, field: value})
    with pytest.raises(ParameterError) as exc:
        load_vehicle(path)
    msg = str(exc.value)
    assert str(path) in msg and f"actuators.{field}" in msg


def test_missing_actuator_field_and_bad_section_refused(tmp_path):
    path = write(tmp_path, {k: v for k, v in ACT.items() if k != "shaft_speed_max_rpm"})
    with pytest.raises(ParameterError, match=r"actuators\.shaft_speed_max_rpm.*missing"):
        load_vehicle(path)
    (tmp_path / "s.yaml").write_text(GOOD + "actuators: 5\n")
    with pytest.raises(ParameterError, match=r"s\.yaml.*'actuators'"):
        load_vehicle(tmp_path / "s.yaml")
