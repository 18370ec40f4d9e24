"""Current compensation (integral action in eq. (9)): its derivative terms, anti-windup, off.

As in tests/test_laws.py, the check is independent of the derivation: quantities are
evaluated along the nominal trajectory at t - h and t + h (state advanced by the model with
the law's tau, reference by its polynomial, eu~ by eu, the integral z by its rate g at
fixed gates) and the central differences are compared with what the law uses: ud', vd'
(eq. (15) with the integral) and, through S2 = ev' + ..., Gamma (eq. (17) with the
integral), i.e. the reaching dynamics S' = -W sat(S) the law imposes.
"""

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from autopilot.control import LawStatus, RefSample, default_config, surfaces
from autopilot.control.controller import Controller
from autopilot.control.gains import KinematicGains
from autopilot.control.laws import _z_rate, kinematics, make_law, sat
from autopilot.model import load_vehicle, state_derivative
from autopilot.validation import ParameterError
from tests.test_laws import cx_fwd, cy_fwd, near, offsets, poly_ref

P = load_vehicle("remus100-paper")
H = 1e-5
KI = 0.08


def _cfg(scheme, ki=KI, z_max=10.0):
    base = default_config(scheme)
    kin = dataclasses.replace(base.kinematics, ki=ki, z_max_m_s=z_max)
    return dataclasses.replace(base, kinematics=kin)


zs = st.tuples(st.floats(-0.4, 0.4), st.floats(-0.4, 0.4))
gates = st.sampled_from([(1.0, 1.0), (1.0, 0.0), (0.0, 1.0), (0.0, 0.0)])


def _along(cfg, ref_fn, x, eu_int, z, gate, t=0.3):
    """The law's output at t and a function giving the state, eu~ and z at t + d."""
    law = make_law(cfg, P)
    out = law(ref_fn(t), x, eu_int, 0.005, z[0], z[1], gate[0], gate[1])
    f = state_derivative(x, out.tau_u, out.tau_r, P)
    ref = ref_fn(t)
    g = _z_rate(cfg.kinematics.ki, gate[0], gate[1], math.cos(x[2]), math.sin(x[2]),
                x[0] - ref.xd, x[1] - ref.yd)

    def at(d):
        xs = tuple(a + d * b for a, b in zip(x, f, strict=True))
        return xs, eu_int + d * out.eu, (z[0] + d * g[0], z[1] + d * g[1])
    return out, at


@given(cx=cx_fwd, cy=cy_fwd, off=offsets, z=zs, gate=gates)
def test_desired_velocity_derivatives_match_finite_differences(cx, cy, off, z, gate):
    """ud', vd' of eq. (15) with the integral: the central difference of ud, vd."""
    cfg = _cfg("tsmc")
    ref_fn = poly_ref(cx, cy)
    x = near(ref_fn, off)
    out, at = _along(cfg, ref_fn, x, 0.1, z, gate)
    k = kinematics(cfg.kinematics, P, ref_fn(0.3), x, z, gate)
    vals = []
    for sgn in (-1, 1):
        xs, _, zs_ = at(sgn * H)
        vals.append(kinematics(cfg.kinematics, P, ref_fn(0.3 + sgn * H), xs, zs_, gate))
    np.testing.assert_allclose((vals[1].ud - vals[0].ud) / (2 * H), k.ud1, atol=1e-6, rtol=1e-6)
    np.testing.assert_allclose((vals[1].vd - vals[0].vd) / (2 * H), k.vd1, atol=1e-6, rtol=1e-6)
    # the law flies the same desired velocities
    assert (out.ud, out.vd) == pytest.approx((k.ud, k.vd), abs=1e-12)


@pytest.mark.parametrize("scheme", ["tsmc", "ftsmc", "ntsmc", "smc"])
@given(cx=cx_fwd, cy=cy_fwd, off=offsets, z=zs, gate=gates,
       eu_int=st.floats(0.01, 1.0))
def test_law_with_compensation_imposes_reaching_dynamics(scheme, cx, cy, off, z, gate, eu_int):
    """S1' and S2' by central differences equal -W sat(S) (NTSMC: times rho): Gamma with the
    integral's terms is vd'' (S2 holds ev' = v' - vd')."""
    cfg = _cfg(scheme)
    ref_fn = poly_ref(cx, cy)
    x = near(ref_fn, off)
    out, at = _along(cfg, ref_fn, x, eu_int, z, gate)
    assume(out.status is LawStatus.OK)
    k = kinematics(cfg.kinematics, P, ref_fn(0.3), x, z, gate)
    assume(abs(k.ev) > 0.01 and P.M2 * P.a13 * x[3] + k.ud > 0.1)
    s_at = []
    for sgn in (-1, 1):
        xs, es, zs_ = at(sgn * H)
        s_at.append(surfaces(cfg, P, ref_fn(0.3 + sgn * H), xs, es, zs_, gate))
    ds1 = (s_at[1][0] - s_at[0][0]) / (2 * H)
    ds2 = (s_at[1][1] - s_at[0][1]) / (2 * H)
    g = cfg.gains
    w1, w2 = -g.W1 * sat(out.s1, g.phi), -g.W2 * sat(out.s2, g.phi)
    if scheme == "ntsmc":
        w1 *= g.c1 * (g.p1 / g.q1) * abs(k.eu) ** (g.p1 / g.q1 - 1)
        w2 *= g.c2 * (g.p2 / g.q2) * abs(k.ev1) ** (g.p2 / g.q2 - 1)
    np.testing.assert_allclose(ds1, w1, atol=2e-6, rtol=1e-6)
    np.testing.assert_allclose(ds2, w2, atol=2e-6, rtol=1e-5)
    # the integral advances by forward Euler at the rate g
    _, _, z_h = at(0.005)
    assert (out.zx_next, out.zy_next) == pytest.approx(z_h, abs=1e-12)


def test_gates_close_the_body_axes():
    """pu = 0: no integration along the body x axis (the error's component along it); pv = 0
    likewise along y; both closed: none."""
    psi = 0.7
    c, s = math.cos(psi), math.sin(psi)
    e = (0.3, -1.1)
    for pu, pv in ((1.0, 0.0), (0.0, 1.0)):
        gx, gy = _z_rate(0.1, pu, pv, c, s, *e)
        body_x, body_y = c * gx + s * gy, -s * gx + c * gy
        ex, ey = c * e[0] + s * e[1], -s * e[0] + c * e[1]
        assert body_x == pytest.approx(0.1 * pu * ex, abs=1e-15)
        assert body_y == pytest.approx(0.1 * pv * ey, abs=1e-15)
    assert _z_rate(0.1, 0.0, 0.0, c, s, *e) == (0.0, 0.0)


def test_without_compensation_the_law_is_the_papers_to_the_bit():
    """ki = 0 (the default): the integral and gates passed in are ignored."""
    ref = RefSample(1.0, 0.5, 0.5, 0.25, 0.01, -0.02, 0.001, 0.0)
    x = (0.2, 0.1, 0.3, 0.4, 0.05, -0.02)
    for scheme in ("tsmc", "ftsmc", "ntsmc", "smc"):
        paper = make_law(default_config(scheme), P)(ref, x, 0.05, 0.005)
        off = make_law(_cfg(scheme, ki=0.0), P)(ref, x, 0.05, 0.005, 0.3, -0.2, 0.0, 1.0)
        assert off == paper and off.zx_next == off.zy_next == 0.0


def test_clamp_holds_outward_and_lets_inward():
    cfg = _cfg("tsmc", ki=1.0, z_max=0.2)
    law = make_law(cfg, P)
    ref = RefSample(0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    x_north = (1.0, 0.0, 0.0, 0.5, 0.0, 0.0)          # xe > 0: z grows in +x
    out = law(ref, x_north, 0.05, 0.005, 0.2, 0.0)
    assert out.status is LawStatus.OK
    assert (out.zx_next, out.zy_next) == (0.2, 0.0)   # at the bound, outward: held
    x_south = (-1.0, 0.0, 0.0, 0.5, 0.0, 0.0)
    out = law(ref, x_south, 0.05, 0.005, 0.2, 0.0)
    assert out.zx_next == pytest.approx(0.2 - 0.005)  # inward: integrates
    out = law(ref, x_north, 0.05, 0.005, 0.1, 0.0)
    assert out.zx_next == pytest.approx(0.1 + 0.005)  # inside: integrates


def test_controller_closes_the_gate_of_a_saturated_channel_and_holds_in_fallback():
    from autopilot.control.allocation import Saturation

    class Still:
        def sample(self, t):
            return RefSample(t, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0)

    ctl = Controller(_cfg("tsmc"), P, Still(), 200.0)
    x = (-1.0, 2.0, 0.0, 1.0, 0.0, 0.0)
    ctl.update(0.0, x)
    z1 = ctl.z
    assert z1 != (0.0, 0.0)
    ctl.limit_integral(Saturation.NONE, Saturation.HIGH)
    assert ctl.gate == (1.0, 0.0)
    ctl.update(0.005, x)                 # heading north: body y = east, closed
    assert ctl.z[1] == z1[1] and ctl.z[0] != z1[0]
    ctl.hold_integrals()
    assert ctl.z == z1
    ctl.limit_integral(Saturation.LOW, Saturation.NONE)
    assert ctl.gate == (0.0, 1.0)


@pytest.mark.parametrize("changes, field", [({"ki": -0.1}, "ki"), ({"ki": math.nan}, "ki"),
                                            ({"z_max_m_s": 0.0}, "z_max_m_s")])
def test_bad_compensation_gains_refused(changes, field):
    with pytest.raises(ParameterError, match=field):
        KinematicGains(**changes)
