"""Appendix-A formulas against numerical integration, and the closed loop against them."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from autopilot.control.laws import sat
from autopilot.control.theory import ftsm_settling_time, reaching_time, tsm_settling_time


@pytest.mark.parametrize("s0,W", [(-0.75, 0.5), (1.3, 0.25), (-0.2, 1.4)])
def test_reaching_time_sign(s0, W):
    # S' = -W sign(S): integrate with a fine Euler step (exact for piecewise-constant rate)
    # and find the zero crossing.
    dt = 1e-5
    t, s = 0.0, s0
    while s * s0 > 0:
        s -= dt * W * np.sign(s)
        t += dt
    assert t == pytest.approx(reaching_time(s0, W), abs=2 * dt)


def test_reaching_time_boundary_layer():
    # With sat(S) (eq. 59) the surface enters |S| <= phi at (|S0| - phi) / W.
    s0, W, phi = -0.75, 0.5, 0.01
    sol = solve_ivp(lambda t, s: [-W * sat(s[0], phi)], (0, 3), [s0], max_step=1e-3,
                    events=lambda t, s: abs(s[0]) - phi, rtol=1e-10, atol=1e-12)
    assert sol.t_events[0][0] == pytest.approx((abs(s0) - phi) / W, rel=1e-6)


def _settle(rhs, x0, t_end):
    ev = lambda t, x: abs(x[0]) - 1e-12  # noqa: E731
    ev.terminal = True
    sol = solve_ivp(rhs, (0, t_end), [x0], events=ev, rtol=1e-12, atol=1e-14, method="LSODA")
    return sol.t_events[0][0]


@pytest.mark.parametrize("x0,beta,q,p", [(-0.02, 1.5, 3, 5), (0.8, 1.0, 3, 5), (2.0, 0.5, 5, 7)])
def test_lemma1_settling_time(x0, beta, q, p):
    # x1' = -beta sig(x1, q/p) reaches 0 at p/(beta (p-q)) |x1(0)|^((p-q)/p), eq. (A.4).
    rhs = lambda t, x: [-beta * np.sign(x[0]) * abs(x[0]) ** (q / p)]  # noqa: E731
    t_num = _settle(rhs, x0, 50.0)
    # The event fires at |x1| = 1e-12, the time left from there is the formula at 1e-12.
    t_left = tsm_settling_time(1e-12, beta, q, p)
    assert t_num + t_left == pytest.approx(tsm_settling_time(x0, beta, q, p), rel=1e-6)
    assert tsm_settling_time(x0, beta, q, p, t_r=1.5) == pytest.approx(
        1.5 + tsm_settling_time(x0, beta, q, p), rel=1e-15)


@pytest.mark.parametrize("x0,alpha,beta,q,p", [(-0.01, 1.0, 1.5, 3, 5), (1.5, 2.0, 0.5, 3, 5)])
def test_lemma2_settling_time(x0, alpha, beta, q, p):
    rhs = lambda t, x: [-alpha * x[0] - beta * np.sign(x[0]) * abs(x[0]) ** (q / p)]  # noqa: E731
    t_num = _settle(rhs, x0, 50.0)
    t_left = ftsm_settling_time(1e-12, alpha, beta, q, p)
    assert t_num + t_left == pytest.approx(ftsm_settling_time(x0, alpha, beta, q, p), rel=1e-6)


def test_paper_surge_settling_numbers():
    # Paper section 5: eu~(t_r) = -0.02 at t_r = 1.5 s gives t_s1 = 1.9 s (TSMC, A.4);
    # eu~(t_r) = -0.01 at 1.4 s gives 1.65 s (FTSMC, A.7). (A.4) gives 1.848 s, which the
    # paper rounds up to 1.9; (A.7) gives 1.651 s, the paper's 1.65.
    assert tsm_settling_time(-0.02, 1.5, 3, 5, 1.5) == pytest.approx(1.8485, abs=1e-4)
    assert ftsm_settling_time(-0.01, 1.0, 1.5, 3, 5, 1.4) == pytest.approx(1.65, abs=0.005)
