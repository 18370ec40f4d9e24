"""Current compensation (a current estimate in the laws' model): derivatives, anti-windup, off.

As in tests/test_laws.py, the check is independent of the derivation: the nominal model is
written here in the velocity relative to a current equal to the estimate ``c`` (eq. (2) on
``nu - R^T c``, plus the rotation and the estimate's own rate), the state, reference, eu~
and ``c`` are advanced along it to t - h and t + h, and the central differences are
compared with what the law imposes: ``ev' = v' - vd'`` of the law's model, and the reaching
dynamics S' = -W sat(S) (NTSMC: times rho) for the four schemes, which hold only if the
law's tau_u, its v'' (with the estimate's rate derivative) and Gamma are right.
"""

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from autopilot.control import LawStatus, RefSample, default_config, surfaces
from autopilot.control.allocation import Saturation
from autopilot.control.controller import Controller
from autopilot.control.gains import KinematicGains
from autopilot.control.laws import kinematics, make_law, sat
from autopilot.model import load_vehicle
from autopilot.model.dynamics import body_accelerations
from autopilot.validation import ParameterError
from tests.test_laws import cx_fwd, cy_fwd, near, offsets, poly_ref

P = load_vehicle("remus100-paper")
H = 1e-5


def _cfg(scheme, ki=0.08, kv=0.6, c_max=10.0, on=True):
    base = default_config(scheme)
    kin = dataclasses.replace(base.kinematics, compensation=on, ki=ki, kv=kv,
                              current_max_m_s=c_max)
    return dataclasses.replace(base, kinematics=kin)


def estimate_rate(cfg, ref, x, c, gate):
    """c' = R (gu, gv), gu = ki ebx unless that deepens the previous surge saturation
    su = gate[0], gv = pv (ki eby + kv ev), pv = gate[1]: written out from the definition."""
    k = cfg.kinematics
    cs, sn = math.cos(x[2]), math.sin(x[2])
    xe, ye = x[0] - ref.xd, x[1] - ref.yd
    ebx, eby = cs * xe + sn * ye, -sn * xe + cs * ye
    ev = kinematics(k, P, ref, x).ev          # vd of eq. (9): the estimate does not change it
    gu = k.ki * ebx
    if (gate[0] > 0 and gu < 0) or (gate[0] < 0 and gu > 0):
        gu = 0.0
    gv = gate[1] * (k.ki * eby + k.kv * ev)
    return (cs * gu - sn * gv, sn * gu + cs * gv), (gu, gv)


def model_in_current(x, tau_u, tau_r, c, body_rate):
    """State derivative of eq. (1)-(2) in the velocity relative to the current c (m/s,
    north-east), c changing at the body-frame rate (gu, gv)."""
    _, _, psi, u, v, r = x
    cs, sn = math.cos(psi), math.sin(psi)
    uc, vc = cs * c[0] + sn * c[1], -sn * c[0] + cs * c[1]
    ur1, vr1, r1 = body_accelerations(u - uc, v - vc, r, tau_u, tau_r, P)
    gu, gv = body_rate
    return (u * cs - v * sn, u * sn + v * cs, r, ur1 + r * vc + gu, vr1 - r * uc + gv, r1)


zs = st.tuples(st.floats(-0.4, 0.4), st.floats(-0.4, 0.4))
gates = st.tuples(st.sampled_from([-1.0, 0.0, 1.0]), st.sampled_from([0.0, 1.0]))


def _along(cfg, ref_fn, x, eu_int, c, gate, t=0.3):
    law = make_law(cfg, P)
    ref = ref_fn(t)
    out = law(ref, x, eu_int, 0.005, c[0], c[1], gate[0], gate[1])
    c1, body = estimate_rate(cfg, ref, x, c, gate)
    f = model_in_current(x, out.tau_u, out.tau_r, c, body)

    def at(d):
        xs = tuple(a + d * b for a, b in zip(x, f, strict=True))
        return xs, eu_int + d * out.eu, (c[0] + d * c1[0], c[1] + d * c1[1])
    return out, at, c1


@given(cx=cx_fwd, cy=cy_fwd, off=offsets, c=zs, gate=gates)
def test_model_sway_acceleration_matches_finite_differences(cx, cy, off, c, gate):
    """ev' = v' - vd' of the law's model in the current: the central difference of ev."""
    cfg = _cfg("tsmc")
    ref_fn = poly_ref(cx, cy)
    x = near(ref_fn, off)
    out, at, _ = _along(cfg, ref_fn, x, 0.1, c, gate)
    k = kinematics(cfg.kinematics, P, ref_fn(0.3), x, c, gate)
    ev = [kinematics(cfg.kinematics, P, ref_fn(0.3 + sg * H), at(sg * H)[0], at(sg * H)[2],
                     gate).ev for sg in (-1, 1)]
    np.testing.assert_allclose((ev[1] - ev[0]) / (2 * H), k.ev1, atol=1e-6, rtol=1e-6)
    assert (out.ud, out.vd) == pytest.approx((k.ud, k.vd), abs=1e-12)


@pytest.mark.parametrize("scheme", ["tsmc", "ftsmc", "ntsmc", "smc"])
@given(cx=cx_fwd, cy=cy_fwd, off=offsets, c=zs, gate=gates, eu_int=st.floats(0.01, 1.0))
def test_law_with_compensation_imposes_reaching_dynamics(scheme, cx, cy, off, c, gate,
                                                         eu_int):
    """S1', S2' by central differences along the model in the current equal the imposed
    -W sat(S) (NTSMC: times rho)."""
    cfg = _cfg(scheme)
    ref_fn = poly_ref(cx, cy)
    x = near(ref_fn, off)
    out, at, c1 = _along(cfg, ref_fn, x, eu_int, c, gate)
    assume(out.status is LawStatus.OK)
    k = kinematics(cfg.kinematics, P, ref_fn(0.3), x, c, gate)
    cs, sn = math.cos(x[2]), math.sin(x[2])
    ur = x[3] - (cs * c[0] + sn * c[1])
    uc = cs * c[0] + sn * c[1]
    assume(abs(k.ev) > 0.01 and P.M2 * P.a13 * ur - uc + k.ud > 0.1)
    if scheme == "ntsmc":
        # |e|^(p/q) is not differentiable in the chain rule's form at e = 0 (its factor
        # |e|^(p/q - 1) vanishes there while central differences see the kink)
        assume(abs(k.eu) > 1e-3 and abs(k.ev1) > 1e-3)
    s_at = []
    for sg in (-1, 1):
        xs, es, cs_ = at(sg * H)
        s_at.append(surfaces(cfg, P, ref_fn(0.3 + sg * H), xs, es, cs_, gate))
    ds1 = (s_at[1][0] - s_at[0][0]) / (2 * H)
    ds2 = (s_at[1][1] - s_at[0][1]) / (2 * H)
    g = cfg.gains
    w1, w2 = -g.W1 * sat(out.s1, g.phi), -g.W2 * sat(out.s2, g.phi)
    if scheme == "ntsmc":
        w1 *= g.c1 * (g.p1 / g.q1) * abs(k.eu) ** (g.p1 / g.q1 - 1)
        w2 *= g.c2 * (g.p2 / g.q2) * abs(k.ev1) ** (g.p2 / g.q2 - 1)
    np.testing.assert_allclose(ds1, w1, atol=2e-6, rtol=1e-6)
    np.testing.assert_allclose(ds2, w2, atol=2e-6, rtol=1e-5)
    # the estimate advances by forward Euler at its rate
    assert (out.cx_next, out.cy_next) == pytest.approx(
        (c[0] + 0.005 * c1[0], c[1] + 0.005 * c1[1]), abs=1e-12)


def test_an_estimate_equal_to_the_current_removes_the_bogus_sway():
    """Crabbing at constant heading in a 0.3 m/s cross current: the ground sway is the
    current's, the relative sway 0. With the estimate equal to the current the model's v'
    is 0 (no bogus decay) and tau_r holds no Munk term; without, the law reads a sway."""
    ref = RefSample(0.0, 0.0, 1.3, 0.0, 0.0, 0.0, 0.0, 0.0)
    x = (0.0, 0.0, 0.0, 1.3, 0.3, 0.0)            # heading north, current towards east
    kin_on = kinematics(_cfg("ftsmc").kinematics, P, ref, x, (0.0, 0.3))
    kin_off = kinematics(default_config("ftsmc").kinematics, P, ref, x)
    # ev' = v' - vd'; without the estimate v' = M2 Yv v: the current read as a sway decaying
    assert kin_off.ev1 == pytest.approx(P.M2 * P.Yv_kg_s * 0.3 - kin_off.vd1, abs=1e-12)
    # with it: v' = M2 (Yv * 0 + a13 * 1.3 * 0) - r uc + kv ev (only the estimate's own rate)
    assert kin_on.vd1 == kin_off.vd1
    assert kin_on.ev1 == pytest.approx(0.6 * kin_on.ev - kin_on.vd1, abs=1e-12)


def test_off_is_the_papers_law_to_the_bit():
    ref = RefSample(1.0, 0.5, 0.5, 0.25, 0.01, -0.02, 0.001, 0.0)
    x = (0.2, 0.1, 0.3, 0.4, 0.05, -0.02)
    for scheme in ("tsmc", "ftsmc", "ntsmc", "smc"):
        paper = make_law(default_config(scheme), P)(ref, x, 0.05, 0.005)
        for cfg in (_cfg(scheme, on=False), _cfg(scheme, ki=0.0, kv=0.0)):
            off = make_law(cfg, P)(ref, x, 0.05, 0.005, 0.3, -0.2, 1.0, 0.0)
            assert off == paper and off.cx_next == off.cy_next == 0.0


@pytest.mark.parametrize("x0, su, held", [
    (1.0, 1.0, False), (1.0, -1.0, True), (-1.0, 1.0, True), (-1.0, -1.0, False),
    (1.0, 0.0, False), (-1.0, 0.0, False)])
def test_surge_gate_holds_only_steps_that_deepen_the_saturation(x0, su, held):
    """Ahead of the reference (xe > 0, heading north) the estimate's body-x rate is > 0:
    held after a low saturation, taken after a high one; behind, the reverse."""
    cfg = _cfg("tsmc", ki=0.1, kv=0.5)
    ref = RefSample(0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    x = (x0, 0.0, 0.0, 1.0, 0.0, 0.0)
    out = make_law(cfg, P)(ref, x, 0.05, 1.0, 0.0, 0.0, su, 1.0)
    assert out.status is LawStatus.OK
    assert (out.cx_next == 0.0) == held
    if not held:
        assert out.cx_next == pytest.approx(0.1 * x0)            # dt = 1 s: one step


def test_yaw_gate_closes_the_body_y_axis():
    cfg = _cfg("tsmc", ki=0.1, kv=0.5)
    ref = RefSample(0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    x = (0.3, -1.1, 0.7, 1.0, 0.2, 0.0)
    for pv in (0.0, 1.0):
        (_, _), (gu, gv) = estimate_rate(cfg, ref, x, (0.0, 0.0), (0.0, pv))
        out = make_law(cfg, P)(ref, x, 0.05, 1.0, 0.0, 0.0, 0.0, pv)
        cs, sn = math.cos(x[2]), math.sin(x[2])
        body = (cs * out.cx_next + sn * out.cy_next, -sn * out.cx_next + cs * out.cy_next)
        assert body == pytest.approx((gu, gv), abs=1e-12)       # dt = 1 s: one step
        assert (gv == 0.0) == (pv == 0.0) and gu != 0.0


def test_clamp_holds_outward_and_lets_inward():
    cfg = _cfg("tsmc", ki=1.0, kv=0.0, c_max=0.2)
    law = make_law(cfg, P)
    ref = RefSample(0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    x_north = (1.0, 0.0, 0.0, 0.5, 0.0, 0.0)          # xe > 0: c grows in +x
    out = law(ref, x_north, 0.05, 0.005, 0.2, 0.0)
    assert out.status is LawStatus.OK
    assert (out.cx_next, out.cy_next) == (0.2, 0.0)   # at the bound, outward: held
    x_south = (-1.0, 0.0, 0.0, 0.5, 0.0, 0.0)
    assert law(ref, x_south, 0.05, 0.005, 0.2, 0.0).cx_next == pytest.approx(0.2 - 0.005)
    assert law(ref, x_north, 0.05, 0.005, 0.1, 0.0).cx_next == pytest.approx(0.1 + 0.005)


def test_controller_closes_the_gate_of_a_saturated_channel_and_holds_in_fallback():
    class North:
        def sample(self, t):
            return RefSample(t, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0)

    ctl = Controller(_cfg("tsmc"), P, North(), 200.0)
    x = (-1.0, 2.0, 0.0, 1.0, 0.0, 0.0)
    ctl.update(0.0, x)
    c1 = ctl.current
    assert c1 != (0.0, 0.0)
    ctl.limit_integral(Saturation.NONE, Saturation.HIGH)
    assert ctl.gate == (0.0, 0.0)
    ctl.update(0.005, x)                 # heading north: body y = east, closed
    assert ctl.current[1] == c1[1] and ctl.current[0] != c1[0]
    ctl.hold_integrals()
    assert ctl.current == c1
    ctl.limit_integral(Saturation.LOW, Saturation.NONE)
    assert ctl.gate == (-1.0, 1.0)


@pytest.mark.parametrize("changes, field", [({"ki": -0.1}, "ki"), ({"kv": math.nan}, "kv"),
                                            ({"current_max_m_s": 0.0}, "current_max_m_s"),
                                            ({"compensation": 1}, "compensation")])
def test_bad_compensation_gains_refused(changes, field):
    with pytest.raises(ParameterError, match=field):
        KinematicGains(**changes)


def test_the_compensation_is_a_vehicle_parameter():
    """KIN_CUR_COMP switches the current compensation of every law (0 the paper's laws);
    KIN_CUR_KI/KV set its gains; values outside their ranges are refused."""
    from autopilot.vehicle.parameters import ParamTable, build_specs
    from autopilot.vehicle.settings import AutopilotSettings
    s = AutopilotSettings()
    table = ParamTable(build_specs(s))
    assert table.get(s, "KIN_CUR_COMP") == 0.0
    on, err = table.set(s, "KIN_CUR_COMP", 1.0)
    assert err is None
    assert all(c.kinematics.compensation is True for c in on.laws.values())
    for pid, bad in (("KIN_CUR_COMP", 0.5), ("KIN_CUR_COMP", 2.0), ("KIN_CUR_KI", -0.1),
                     ("KIN_CUR_KV", 6.0)):
        same, err = table.set(on, pid, bad)
        assert same is on and err is not None, (pid, bad)
    tuned, err = table.set(on, "KIN_CUR_KV", 1.5)
    assert err is None and {c.kinematics.kv for c in tuned.laws.values()} == {1.5}
    off, err = table.set(tuned, "KIN_CUR_COMP", 0.0)
    assert err is None and not any(c.kinematics.compensation for c in off.laws.values())


def test_divisor_small_with_compensation_names_the_water_speed():
    # with the compensation the divisor is M2 a13 ur - uc + ud (module text): the reason
    # gives the value the law compared and the terms it came from
    cfg = _cfg("tsmc")
    law = make_law(cfg, P)
    ref = RefSample(0, 0, 0.1, 0, 0, 0, 0, 0)
    x = (0.0, 0.0, 0.5, 2.0, 0.0, 0.0)
    cx, cy = -0.2, 0.1
    out = law(ref, x, 0.0, 0.005, cx, cy)
    assert out.status is LawStatus.DIVISOR_SMALL
    uc = math.cos(0.5) * cx + math.sin(0.5) * cy
    den = P.M2 * P.a13 * (2.0 - uc) - uc + out.ud
    assert f"M2 a13 ur - uc + ud = {den:.4g} m/s" in out.reason
    assert f"uc = {uc:.4g} m/s" in out.reason and "u = 2 m/s" in out.reason
