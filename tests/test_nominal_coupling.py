"""A nominal's own coupling coefficients (a12, a13, a23), its cruise speed and smallest turn
in guidance, and the allocation at the speed through the water.

The coupling terms enter eq. (2) and the laws as separate numbers; a file that gives them is
flown with them, a file that does not gets them from the inertias exactly as before.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from autopilot.control.actuated import ControlPath
from autopilot.control.allocation import allocate
from autopilot.control.controller import Controller
from autopilot.control.gains import load_gains, resolve_gains
from autopilot.control.laws import make_law
from autopilot.control.supervisor import LawSupervisor, SupervisorSettings
from autopilot.guidance import GuidanceLimits
from autopilot.guidance.analytic import paper_reference
from autopilot.model.dynamics import body_accelerations
from autopilot.model.vehicle import load_vehicle
from autopilot.validation import ParameterError

PAPER = load_vehicle("remus100-paper")


def test_absent_coupling_follows_from_the_inertias_bit_for_bit():
    p = PAPER
    assert (p.a12_kg, p.a13_kg, p.a23_kg) == (None, None, None)
    assert p.a12 == p.Yvdot_kg - p.Xudot_kg
    assert p.a13 == p.Xudot_kg - p.m_kg
    assert p.a23 == p.m_kg - p.Yvdot_kg


def test_given_coupling_is_used_in_eq_2():
    q = PAPER.replace(a12_kg=0.0, a13_kg=-p_m(), a23_kg=p_m())
    assert (q.a12, q.a13, q.a23) == (0.0, -PAPER.m_kg, PAPER.m_kg)
    # M1, M2, M3 and the damping are the inertias' as before
    assert (q.M1, q.M2, q.M3) == (PAPER.M1, PAPER.M2, PAPER.M3)
    rng = np.random.default_rng(7)
    for _ in range(200):
        u, v, r, tu, tr = rng.uniform(-2, 2, 5)
        du, dv, dr = body_accelerations(u, v, r, tu, tr, q)
        assert du == pytest.approx(q.M1 * (q.Xu_kg_s * u + q.m_kg * v * r + tu), rel=1e-12)
        assert dv == pytest.approx(q.M2 * (q.Yv_kg_s * v - q.m_kg * u * r), rel=1e-12)
        assert dr == pytest.approx(q.M3 * (q.Nr_kg_m2_s * r + tr), rel=1e-12)


def p_m() -> float:
    return PAPER.m_kg


def test_the_laws_feed_forward_the_given_coupling():
    """tau_r = -Nr r - a12 u v + ... and tau_u = -Xu u - a23 v r + ...: a change of a12
    moves tau_r by exactly -da12 u v, of a23 tau_u by -da23 v r (eqs. (24), (25))."""
    cfg = load_gains("tsmc")
    ref = paper_reference("line").sample(3.0)
    rng = np.random.default_rng(3)
    base = make_law(cfg, PAPER)
    d12 = make_law(cfg, PAPER.replace(a12_kg=PAPER.a12 + 5.0))
    d23 = make_law(cfg, PAPER.replace(a23_kg=PAPER.a23 - 7.0))
    for _ in range(100):
        x = (1.0 + rng.normal(0, 0.3), 0.5 + rng.normal(0, 0.3), rng.normal(0.4, 0.1),
             rng.uniform(0.4, 0.8), rng.normal(0, 0.05), rng.normal(0, 0.05))
        a, b, c = base(ref, x, 0.05, 0.005), d12(ref, x, 0.05, 0.005), d23(ref, x, 0.05, 0.005)
        u, v, r = x[3], x[4], x[5]
        assert b.tau_r - a.tau_r == pytest.approx(-5.0 * u * v, rel=1e-6, abs=1e-10)
        assert c.tau_u - a.tau_u == pytest.approx(7.0 * v * r, rel=1e-6, abs=1e-10)


@pytest.mark.parametrize("field, value", [("a12_kg", ".nan"), ("a13_kg", ".inf"),
                                          ("a23_kg", "'x'"), ("cruise_speed_m_s", "3.0"),
                                          ("gains", "''")])
def test_bad_nominal_field_refused(tmp_path, field, value):
    text = (f"name: t\nm_kg: 30\nIz_kg_m2: 3\nXu_kg_s: -2\nYv_kg_s: -60\nNr_kg_m2_s: -6\n"
            f"Xudot_kg: -1\nYvdot_kg: -30\nNrdot_kg_m2: -4\n{field}: {value}\n")
    path = tmp_path / "v.yaml"
    path.write_text(text)
    with pytest.raises(ParameterError, match=field):
        load_vehicle(path)


def test_guidance_cruises_at_the_nominal_speed_and_loiters_no_tighter_than_it_turns():
    v = PAPER.replace(cruise_speed_m_s=1.2, turn_radius_min_m=31.2)
    lim = GuidanceLimits.for_vehicle(v)
    assert lim.cruise_speed_m_s == 1.2
    assert lim.end_loiter_radius_m == 32.0
    # unchanged for a vehicle without them, and an explicit choice wins
    assert GuidanceLimits.for_vehicle(PAPER).cruise_speed_m_s == 1.5
    assert GuidanceLimits.for_vehicle(PAPER).end_loiter_radius_m == 20.0
    assert GuidanceLimits.for_vehicle(v, end_loiter_radius_m=40.0).end_loiter_radius_m == 40.0


def _path_and_law(compensation: bool):
    veh = load_vehicle("remus100-prestero-2001")
    cfg = load_gains("ftsmc", resolve_gains(veh))
    cfg = dataclasses.replace(cfg, kinematics=dataclasses.replace(cfg.kinematics,
                                                                  compensation=compensation))
    law = Controller(cfg, veh, paper_reference("line"), 200.0)
    return veh, ControlPath(veh, LawSupervisor(SupervisorSettings(), veh)), law


@pytest.mark.parametrize("current", [(0.1, 0.05), (-0.12, 0.08), (0.05, -0.15)])
def test_allocation_at_the_water_speed_the_laws_estimate(current):
    """With current compensation the commands are the allocation at u - uc, uc the current
    estimate the law step used along the body x axis (rudder and thrust authority go with
    the water's speed past the hull); without it, at the measured u."""
    veh, path, law = _path_and_law(True)
    ref = law.reference.sample(0.5)
    psi = math.atan2(ref.yd1, ref.xd1)
    x = (ref.xd + 0.02, ref.yd - 0.03, psi, 0.56, 0.005, 0.002)
    law.current = current               # north, east (m/s)
    cmd = path.step(law, 0.5, x)
    assert cmd.step is not None and cmd.step.law.status.name == "OK"
    uc = math.cos(psi) * current[0] + math.sin(psi) * current[1]
    water = allocate(veh.actuators, cmd.tau_u_dem_N, cmd.tau_r_dem_Nm, x[3] - uc)
    ground = allocate(veh.actuators, cmd.tau_u_dem_N, cmd.tau_r_dem_Nm, x[3])
    assert (cmd.c0, cmd.c1) == (water.shaft_cmd, water.rudder_cmd)
    assert water.shaft_cmd != ground.shaft_cmd and abs(water.shaft_cmd) < 1.0
    # the speed is the one the law step assumed: u minus the estimate before the step
    assert law.water_surge_m_s(x) == pytest.approx(x[3] - uc, rel=1e-15)
    # the rudder's authority goes with (u_r / u)^2
    assert water.tau_r_max_Nm / ground.tau_r_max_Nm == pytest.approx(
        ((x[3] - uc) / x[3]) ** 2, rel=1e-12)
    _, path, law = _path_and_law(False)
    law.current = current               # ignored without compensation
    cmd = path.step(law, 0.5, x)
    ground = allocate(veh.actuators, cmd.tau_u_dem_N, cmd.tau_r_dem_Nm, x[3])
    assert (cmd.c0, cmd.c1) == (ground.shaft_cmd, ground.rudder_cmd)
    assert law.water_surge_m_s(x) == x[3]
