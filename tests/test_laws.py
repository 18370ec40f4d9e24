"""The laws impose their reaching dynamics on the nominal model; guards; failures; gains.

The check of each law is independent of its derivation: the sliding variables are
evaluated along the nominal trajectory at t - h and t + h (state advanced by the model
with the law's tau, reference by its polynomial, eu~ by eu) and the central difference is
compared with the imposed S' = -W sat(S) (NTSMC: S' = -W rho sat(S), eqs. 52-55).
"""

import math

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from autopilot.control import (
    FTSMCGains,
    LawStatus,
    NTSMCGains,
    RefSample,
    SMCGains,
    TSMCGains,
    default_config,
    load_gains,
    surfaces,
)
from autopilot.control.laws import kinematics, make_law, sat
from autopilot.model import load_vehicle, state_derivative
from autopilot.validation import ParameterError

P = load_vehicle("remus100-paper")
H = 1e-5  # central-difference step: truncation ~h^2 * S''' ~ 1e-10, rounding ~1e-16/h


def poly_ref(coef_x, coef_y):
    """Quartic reference with exact derivatives up to jerk."""
    def at(c, t):
        a0, a1, a2, a3, a4 = c
        return (a0 + a1 * t + a2 * t**2 + a3 * t**3 + a4 * t**4,
                a1 + 2 * a2 * t + 3 * a3 * t**2 + 4 * a4 * t**3,
                2 * a2 + 6 * a3 * t + 12 * a4 * t**2,
                6 * a3 + 24 * a4 * t)

    def sample(t):
        x, y = at(coef_x, t), at(coef_y, t)
        return RefSample(x[0], y[0], x[1], y[1], x[2], y[2], x[3], y[3])
    return sample


coef = st.tuples(*[st.floats(-1.0, 1.0)] * 5)
# Vehicle states near a forward-moving reference: the laws' domain (ud > 0).
cx_fwd = st.tuples(st.floats(-2, 2), st.floats(0.4, 1.5), *[st.floats(-0.3, 0.3)] * 3)
cy_fwd = st.tuples(st.floats(-2, 2), st.floats(-0.5, 0.5), *[st.floats(-0.3, 0.3)] * 3)
offsets = st.tuples(st.floats(-2, 2), st.floats(-2, 2), st.floats(-0.5, 0.5),
                    st.floats(0.3, 2.0), st.floats(-0.3, 0.3), st.floats(-0.4, 0.4))
nonzero = st.tuples(st.floats(0.01, 1.0), st.sampled_from([-1.0, 1.0])).map(
    lambda a: a[0] * a[1])
states = st.tuples(st.floats(-3, 3), st.floats(-3, 3), st.floats(-math.pi, math.pi),
                   st.floats(0.3, 2.0), st.floats(-0.3, 0.3), st.floats(-0.4, 0.4))


def near(ref_fn, off, t=0.3):
    r = ref_fn(t)
    heading = math.atan2(r.yd1, r.xd1)
    return (r.xd + off[0], r.yd + off[1], heading + off[2], off[3], off[4], off[5])


def reaching_residual(scheme, ref_fn, x, eu_int, t=0.3):
    cfg = default_config(scheme)
    law = make_law(cfg, P)
    out = law(ref_fn(t), x, eu_int, 0.005)
    if out.status is not LawStatus.OK:
        return None
    f = state_derivative(x, out.tau_u, out.tau_r, P)
    s_at = []
    for sgn in (-1, 1):
        xs = tuple(a + sgn * H * b for a, b in zip(x, f, strict=True))
        s_at.append(surfaces(cfg, P, ref_fn(t + sgn * H), xs, eu_int + sgn * H * out.eu))
    ds1 = (s_at[1][0] - s_at[0][0]) / (2 * H)
    ds2 = (s_at[1][1] - s_at[0][1]) / (2 * H)
    g = cfg.gains
    want1, want2 = -g.W1 * sat(out.s1, g.phi), -g.W2 * sat(out.s2, g.phi)
    kin = kinematics(cfg.kinematics, P, ref_fn(t), x)
    if scheme == "ntsmc":
        want1 *= g.c1 * (g.p1 / g.q1) * abs(kin.eu) ** (g.p1 / g.q1 - 1)
        want2 *= g.c2 * (g.p2 / g.q2) * abs(kin.ev1) ** (g.p2 / g.q2 - 1)
    return (ds1, ds2), (want1, want2), kin, out


@pytest.mark.parametrize("scheme", ["tsmc", "ftsmc", "ntsmc", "smc"])
@given(cx=cx_fwd, cy=cy_fwd, off=offsets, eu_int=nonzero)
def test_law_imposes_reaching_dynamics(scheme, cx, cy, off, eu_int):
    ref_fn = poly_ref(cx, cy)
    x = near(ref_fn, off)
    res = reaching_residual(scheme, ref_fn, x, eu_int)
    assume(res is not None)
    (ds1, ds2), (w1, w2), kin, out = res
    # Outside the singular guard the terminal terms are exact (guard floor 1e-3).
    assume(abs(kin.ev) > 0.01)
    # Keep the divisor well away from its guard so finite differences are well conditioned.
    assume(P.M2 * P.a13 * x[3] + kin.ud > 0.1)
    np.testing.assert_allclose(ds1, w1, atol=2e-6, rtol=1e-6)
    np.testing.assert_allclose(ds2, w2, atol=2e-6, rtol=1e-5)


@pytest.mark.parametrize("scheme", ["tsmc", "ftsmc"])
@given(cx=coef, cy=coef, x=states)
def test_guard_finite_at_zero_integral(scheme, cx, cy, x):
    out = make_law(default_config(scheme), P)(poly_ref(cx, cy)(0.0), x, 0.0, 0.005)
    assert math.isfinite(out.tau_u) and math.isfinite(out.tau_r)
    assert out.status in (LawStatus.OK, LawStatus.UD_NONPOSITIVE, LawStatus.DIVISOR_SMALL)


@pytest.mark.parametrize("scheme", ["tsmc", "ftsmc", "ntsmc", "smc"])
@given(cx=coef, cy=coef, x=states, eu_int=st.floats(-1.0, 1.0))
def test_guard_finite_at_zero_sway_error(scheme, cx, cy, x, eu_int):
    ref = poly_ref(cx, cy)(0.0)
    cfg = default_config(scheme)
    kin = kinematics(cfg.kinematics, P, ref, x)
    # Put the vehicle exactly on vd (ev = 0) and on ud (eu = 0): the singular points.
    x0 = (x[0], x[1], x[2], kin.ud, kin.vd, x[5])
    out = make_law(cfg, P)(ref, x0, eu_int, 0.005)
    assert math.isfinite(out.tau_u) and math.isfinite(out.tau_r)
    if out.status is LawStatus.OK:
        assert out.ev == pytest.approx(0.0, abs=1e-12)


def test_tsmc_guard_bounds_singular_term():
    # Off the sliding surface at eu~ = 0 the term b1 (q/p) eu |eu~|^(q/p - 1) is capped by
    # the floor: |tau_u| stays below the value computed with |eu~| = floor.
    cfg = default_config("tsmc")
    law = make_law(cfg, P)
    ref = RefSample(0, 0, 1.0, 0, 0, 0, 0, 0)
    x = (0, 0, 0, 0.5, 0, 0)
    a = law(ref, x, 0.0, 0.005).tau_u
    b = law(ref, x, cfg.guards.singular_floor, 0.005).tau_u
    assert a == pytest.approx(b, rel=1e-6)


def test_ud_nonpositive_reported():
    law = make_law(default_config("tsmc"), P)
    ref = RefSample(-10.0, 0, -1.0, 0, 0, 0, 0, 0)  # reference behind, moving away
    out = law(ref, (0, 0, 0, 0, 0, 0), 0.05, 0.005)
    assert out.status is LawStatus.UD_NONPOSITIVE
    assert (out.tau_u, out.tau_r) == (0.0, 0.0)
    assert "ud" in out.reason and out.eu_int_next == 0.05


def test_divisor_small_reported():
    # ud small but positive while u is large: M2 a13 u + ud < divisor_min.
    law = make_law(default_config("ftsmc"), P)
    ref = RefSample(0, 0, 0.1, 0, 0, 0, 0, 0)
    out = law(ref, (0, 0, 0, 2.0, 0, 0), 0.0, 0.005)
    assert out.status is LawStatus.DIVISOR_SMALL
    assert (out.tau_u, out.tau_r) == (0.0, 0.0) and "divisor" in out.reason


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf")])
def test_nonfinite_input_reported(bad):
    law = make_law(default_config("ntsmc"), P)
    out = law(RefSample(1, 0, bad, 0, 0, 0, 0, 0), (0, 0, 0, 1, 0, 0), 0.0, 0.005)
    assert out.status is LawStatus.NONFINITE_INPUT and math.isfinite(out.tau_u + out.tau_r)
    out = law(RefSample(1, 0, 1, 0, 0, 0, 0, 0), (0, 0, bad, 1, 0, 0), 0.0, 0.005)
    assert out.status is LawStatus.NONFINITE_INPUT


def test_paper_initial_surfaces():
    # Section 5: at rest at the origin with eu~(0) = 0.05 on the line reference,
    # S1(0) = -0.75 (TSMC) and -0.70 (FTSMC) as the paper rounds them.
    ref = RefSample(1.0, 0.5, 0.5, 0.25, 0, 0, 0, 0)
    x0 = (0.0,) * 6
    s_t = surfaces(default_config("tsmc"), P, ref, x0, 0.05)
    s_f = surfaces(default_config("ftsmc"), P, ref, x0, 0.05)
    assert s_t[0] == pytest.approx(-0.75, abs=0.02)
    assert s_f[0] == pytest.approx(-0.70, abs=0.02)
    # Exact: eu(0) = -(0.5 + 2 tanh(0.25)), S1 = eu + 1.5 * 0.05^(3/5).
    eu0 = -(0.5 + 2 * math.tanh(0.25))
    assert s_t[0] == pytest.approx(eu0 + 1.5 * 0.05 ** 0.6, rel=1e-14)


@pytest.mark.parametrize("cls,changes,field", [
    (TSMCGains, {"phi": 0.0}, "phi"),
    (TSMCGains, {"phi": -0.01}, "phi"),
    (TSMCGains, {"p1": 4}, "p1"),
    (TSMCGains, {"q2": 2}, "q2"),
    (FTSMCGains, {"q1": 5, "p1": 3}, "q1"),
    (FTSMCGains, {"q1": 5, "p1": 5}, "q1"),
    (NTSMCGains, {"c1": -0.5}, "c1"),
    (NTSMCGains, {"q1": 3, "p1": 7}, "p1"),   # p/q >= 2 makes 2 - p/q negative: singular
    (SMCGains, {"W2": 0.0}, "W2"),
])
def test_bad_gains_rejected(cls, changes, field):
    with pytest.raises(ParameterError, match=field):
        cls(**changes)


def test_gains_yaml_override_and_errors(tmp_path):
    good = tmp_path / "g.yaml"
    good.write_text("tsmc: {W1: 0.8}\nkinematics: {kx: 1.0}\n")
    cfg = load_gains("tsmc", good)
    assert cfg.gains.W1 == 0.8 and cfg.gains.W2 == 0.15 and cfg.kinematics.kx == 1.0
    bad = tmp_path / "b.yaml"
    bad.write_text("tsmc: {phi: 0}\n")
    with pytest.raises(ParameterError, match=r"b\.yaml: field 'tsmc\.phi'"):
        load_gains("tsmc", bad)
    bad.write_text("tsmc: {p1: 4}\n")
    with pytest.raises(ParameterError, match=r"tsmc\.p1.*odd"):
        load_gains("tsmc", bad)
    bad.write_text("tsmc: [1, 2]\n")
    with pytest.raises(ParameterError, match="b.yaml"):
        load_gains("tsmc", bad)
    bad.write_text("tsmc: {W1: .nan}\n")
    with pytest.raises(ParameterError, match="finite"):
        load_gains("tsmc", bad)
