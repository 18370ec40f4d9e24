"""Minimum-jerk spline: Flash-Hogan quintic, interpolation, C4 continuity, minimality."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from autopilot.guidance.minjerk import (
    PiecewiseQuintic,
    flash_hogan,
    hermite_coefficients,
    min_jerk_spline,
)


@pytest.mark.parametrize(("D", "T"), [(1.0, 1.0), (25.0, 12.0), (-3.5, 0.4), (200.0, 90.0)])
def test_single_segment_is_the_flash_hogan_quintic(D, T):
    s = min_jerk_spline([0.0, T], [[0.0], [D]], 0.0, 0.0, 0.0, 0.0)
    t = np.linspace(0.0, T, 1001)
    tau = t / T
    # x = D (10 s^3 - 15 s^4 + 6 s^5) and its derivatives, exact polynomials
    np.testing.assert_allclose(s.evaluate(t)[:, 0], D * (10 * tau**3 - 15 * tau**4 + 6 * tau**5),
                               rtol=0, atol=1e-12 * abs(D))
    v = s.evaluate(t, 1)[:, 0]
    a = s.evaluate(t, 2)[:, 0]
    # peak speed 1.875 D/T at the middle; peak acceleration 10/sqrt(3) D/T^2 at
    # s = 1/2 - sqrt(3)/6 (relative 1e-9: the coefficients are exact to rounding)
    a_peak = 10 / math.sqrt(3)
    assert s.evaluate(T / 2, 1)[0] == pytest.approx(1.875 * D / T, rel=1e-9)
    t_a = (0.5 - math.sqrt(3) / 6) * T
    assert s.evaluate(t_a, 2)[0] == pytest.approx(a_peak * D / T**2, rel=1e-9)
    # and they are the maxima
    assert np.max(np.abs(v)) <= 1.875 * abs(D) / T * (1 + 1e-12)
    assert np.max(np.abs(a)) <= a_peak * abs(D) / T**2 * (1 + 1e-12)
    fh = flash_hogan(D, T)
    np.testing.assert_allclose(fh.coeffs, s.coeffs, rtol=0, atol=1e-15 * max(1, abs(D)))


def test_hermite_coefficients_hit_both_ends():
    rng = np.random.default_rng(3)
    h = rng.uniform(0.1, 5, 50)
    ends = rng.normal(size=(6, 50, 2))
    c = hermite_coefficients(h, *ends)
    q = PiecewiseQuintic(np.concatenate([[0.0], np.cumsum(h)]), c)
    for d, (i0, i1) in enumerate([(0, 3), (1, 4), (2, 5)]):
        np.testing.assert_allclose(q.start_values(d), ends[i0], atol=1e-12)
        np.testing.assert_allclose(q.end_values(d), ends[i1], rtol=1e-9, atol=1e-9)


@st.composite
def knots(draw):
    """1-40 segments of 0.05-20 s; knot-to-knot mean velocities up to 5 m/s (a vehicle's
    scale: the spline is then far from pathological cancellations)."""
    n = draw(st.integers(1, 40))
    h = np.array(draw(st.lists(st.floats(0.05, 20.0), min_size=n, max_size=n)))
    v = np.array(draw(st.lists(st.tuples(st.floats(-5, 5), st.floats(-5, 5)),
                               min_size=n, max_size=n)))
    p0 = np.array(draw(st.tuples(st.floats(-1000, 1000), st.floats(-1000, 1000))))
    p = np.vstack([p0, p0 + np.cumsum(v * h[:, None], axis=0)])
    bc = draw(st.lists(st.floats(-3, 3), min_size=8, max_size=8))
    return np.concatenate([[0.0], np.cumsum(h)]), p, np.array(bc).reshape(4, 2)


@given(knots(), st.booleans())
def test_interpolates_and_is_c4_at_interior_knots(data, with_end_jerk):
    t, p, bc = data
    n = len(t) - 1
    j1 = np.array([0.05, -0.02]) if with_end_jerk and n >= 2 else None
    s = min_jerk_spline(t, p, bc[0], bc[1], bc[2], bc[3], j1)
    assert np.all(np.isfinite(s.coeffs))
    np.testing.assert_allclose(s.start_values(0), p[:-1], rtol=0, atol=1e-9)
    np.testing.assert_allclose(s.end_values(0)[-1], p[-1], rtol=0, atol=1e-6)
    np.testing.assert_allclose(s.start_values(1)[0], bc[0], atol=1e-12)
    np.testing.assert_allclose(s.start_values(2)[0], bc[1], atol=1e-12)
    # Relative to each derivative's magnitude over the trajectory (dense grid).
    grid = np.linspace(0.0, 1.0, 21)
    scale = [max(1e-3, float(np.max(np.abs(s.evaluate_segments(grid, d))))) for d in range(5)]
    np.testing.assert_allclose(s.end_values(1)[-1], bc[2], rtol=0, atol=1e-9 * scale[1])
    np.testing.assert_allclose(s.end_values(2)[-1], bc[3], rtol=0, atol=1e-9 * scale[2])
    if j1 is not None:
        np.testing.assert_allclose(s.end_values(3)[-1], j1, rtol=0, atol=1e-9 * scale[3])
    top = 4 if j1 is None else 3          # snap is continuous except at the last knot with j1
    for d in range(top + 1):
        left, right = s.end_values(d)[:-1], s.start_values(d)[1:]
        if d == 4 and j1 is not None:
            left, right = left[:-1], right[:-1]
        if left.size == 0:
            continue
        # p, v, a: shared knot values (exact); jerk and snap: the banded solve, ~1e-12
        # relative; snap, two orders more sensitive to very unequal intervals, to 1e-6
        tol = 1e-9 if d < 4 else 1e-6
        assert np.max(np.abs(left - right)) <= tol * scale[d], d


def test_minimises_integrated_squared_jerk():
    """Any other C2 trajectory through the same knots (perturbed knot velocity or
    acceleration, everything else the Hermite interpolant) has a larger jerk cost."""
    rng = np.random.default_rng(7)
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(0.5, 3.0, 8))])
    p = rng.normal(size=(9, 2)) * 10
    z = np.zeros(2)
    s = min_jerk_spline(t, p, z, z, z, z)
    J0 = s.jerk_cost()
    V = np.vstack([z, s.start_values(1)[1:], z])
    A = np.vstack([z, s.start_values(2)[1:], z])
    h = np.diff(t)
    for _ in range(50):
        k = rng.integers(1, 8)
        dV, dA = V.copy(), A.copy()
        dV[k] += rng.normal(size=2) * 1e-2
        dA[k] += rng.normal(size=2) * 1e-2
        c = hermite_coefficients(h, p[:-1], dV[:-1], dA[:-1], p[1:], dV[1:], dA[1:])
        assert PiecewiseQuintic(t, c).jerk_cost() > J0
    # the cost formula against quadrature
    tt = np.linspace(t[0], t[-1], 200001)
    j = s.evaluate(tt, 3)
    assert J0 == pytest.approx(np.trapezoid(np.sum(j * j, axis=1), tt), rel=1e-6)


def test_bad_arguments():
    with pytest.raises(ValueError, match="increasing"):
        min_jerk_spline([0.0, 1.0, 1.0], np.zeros((3, 2)), 0, 0, 0, 0)
    with pytest.raises(ValueError, match="n \\+ 1"):
        min_jerk_spline([0.0], np.zeros((1, 2)), 0, 0, 0, 0)
    with pytest.raises(ValueError, match="two segments"):
        min_jerk_spline([0.0, 1.0], np.zeros((2, 2)), 0, 0, 0, 0, j1=np.zeros(2))
