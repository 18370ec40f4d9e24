"""Minimum-jerk trajectories through points at fixed times: the C4 quintic spline.

Among all trajectories p(t) through the points ``p_k`` at the times ``t_k`` with given
velocity and acceleration at both ends, the one that minimises the integrated squared jerk
``J = integral |p'''(t)|^2 dt`` is, by the Euler-Lagrange equation ``p^(6) = 0``, a quintic on
every segment; the natural conditions at an interior knot (where only the position is fixed)
make the jerk and the snap continuous there. So the minimum-jerk trajectory is the quintic
spline with C4 continuity at the interior knots (the fifth derivative jumps: its jump is the
multiplier of the position constraint). With no interior knot it is the quintic of Flash and
Hogan (1985): ``D (10 s^3 - 15 s^4 + 6 s^5)``, ``s = t / T``.

Solution used here: every segment is the quintic Hermite interpolant of its end values
(p, v, a), so positions, velocities and accelerations are continuous by construction; the
unknowns are (v_k, a_k) at the interior knots and the equations are jerk and snap continuity
there. Per coordinate that is a block-tridiagonal (2 x 2 blocks) system, solved as a banded
matrix (bandwidth 3 + 3) in O(n) with LAPACK's ``gbsv`` (:func:`scipy.linalg.solve_banded`),
after scaling every unknown and equation by the local knot interval so that its coefficients
are O(1), plus one step of iterative refinement. Evaluation is analytic (Horner on the
coefficients), never by finite differences.

Optionally the end jerk can be prescribed too (to join another trajectory with continuous
jerk): the snap-continuity equation at the last interior knot is replaced by the end-jerk
condition, so that knot is C3 instead of C4.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# d^k/dtau^k of tau^j: derivative coefficient factors, FACT[k][j] = j!/(j-k)!.
# One step of iterative refinement: LAPACK's banded LU (partial pivoting within the band)
# loses up to ~6 digits when adjacent intervals differ by 100x; one correction with the
# residual restores ~1e-12 relative continuity (tests/test_minjerk.py).
REFINE = 1
_FACT = np.array([[1, 1, 1, 1, 1, 1],
                  [0, 1, 2, 3, 4, 5],
                  [0, 0, 2, 6, 12, 20],
                  [0, 0, 0, 6, 24, 60],
                  [0, 0, 0, 0, 24, 120],
                  [0, 0, 0, 0, 0, 120]], dtype=float)


def hermite_coefficients(h, p0, v0, a0, p1, v1, a1) -> np.ndarray:
    """Coefficients c0..c5 of the quintic on [0, h] with the given end values.

    ``p(tau) = sum c_j tau^j`` with p, p', p'' equal to (p0, v0, a0) at 0 and (p1, v1, a1) at
    ``h``. Arguments broadcast; ``h`` has shape (n,) and the others (n, ...) . Returns an
    array of shape (n, 6, ...).
    """
    h = np.asarray(h, dtype=float)
    shape = np.broadcast(p0, p1).shape
    hh = h.reshape(h.shape + (1,) * (len(shape) - h.ndim))
    dp = np.asarray(p1, dtype=float) - p0
    c3 = (20.0 * dp - (8.0 * v1 + 12.0 * v0) * hh - (3.0 * a0 - a1) * hh ** 2) / (2.0 * hh ** 3)
    c4 = (-30.0 * dp + (14.0 * v1 + 16.0 * v0) * hh + (3.0 * a0 - 2.0 * a1) * hh ** 2) \
        / (2.0 * hh ** 4)
    c5 = (12.0 * dp - 6.0 * (v1 + v0) * hh - (a0 - a1) * hh ** 2) / (2.0 * hh ** 5)
    ones = np.ones(shape)
    return np.stack([p0 * ones, v0 * ones, 0.5 * a0 * ones, c3, c4, c5], axis=1)


@dataclass(frozen=True)
class PiecewiseQuintic:
    """A piecewise quintic trajectory in ``d`` dimensions.

    Attributes
    ----------
    times : ndarray, shape (n + 1,)
        Knot times (s), strictly increasing.
    coeffs : ndarray, shape (n, 6, d)
        ``coeffs[i, j]`` multiplies ``(t - times[i])**j`` on segment i.

    Outside ``[times[0], times[-1]]`` the first/last polynomial is extrapolated.
    """

    times: np.ndarray
    coeffs: np.ndarray

    @property
    def n_segments(self) -> int:
        return len(self.times) - 1

    def segment_index(self, t) -> np.ndarray:
        """Index of the segment holding each time (the later one at a knot)."""
        idx = np.searchsorted(self.times, t, side="right") - 1
        return np.clip(idx, 0, self.n_segments - 1)

    def evaluate(self, t, derivative: int = 0) -> np.ndarray:
        """The ``derivative``-th time derivative (0..5) at times ``t``; shape t.shape + (d,)."""
        t = np.asarray(t, dtype=float)
        idx = self.segment_index(t)
        tau = np.asarray(t - self.times[idx])
        c = self.coeffs[idx] * _FACT[derivative][None, :, None] if t.ndim else \
            self.coeffs[idx] * _FACT[derivative][:, None]
        out = np.zeros(t.shape + (self.coeffs.shape[2],))
        for j in range(5, derivative - 1, -1):
            out = out * tau[..., None] + c[..., j, :]
        return out

    def evaluate_segments(self, tau_frac: np.ndarray, derivative: int = 0) -> np.ndarray:
        """Derivative at the fractions ``tau_frac`` (shape (m,)) of every segment's length;
        returns shape (n, m, d). Used for dense limit checks."""
        h = np.diff(self.times)
        tau = h[:, None] * tau_frac[None, :]
        c = self.coeffs * _FACT[derivative][None, :, None]
        out = np.zeros((self.n_segments, len(tau_frac), self.coeffs.shape[2]))
        for j in range(5, derivative - 1, -1):
            out = out * tau[..., None] + c[:, None, j, :]
        return out

    def end_values(self, derivative: int) -> np.ndarray:
        """The derivative at the end of every segment (left limits at knots 1..n)."""
        return self.evaluate_segments(np.array([1.0]), derivative)[:, 0, :]

    def start_values(self, derivative: int) -> np.ndarray:
        """The derivative at the start of every segment (right limits at knots 0..n-1)."""
        return self.coeffs[:, derivative, :] * _FACT[derivative][derivative]

    def jerk_cost(self) -> float:
        """Integrated squared jerk ``integral |p'''|^2 dt`` over [times[0], times[-1]]."""
        h = np.diff(self.times)[:, None]
        A = 6.0 * self.coeffs[:, 3, :]
        B = 24.0 * self.coeffs[:, 4, :]
        C = 60.0 * self.coeffs[:, 5, :]
        cost = (A * A * h + A * B * h ** 2 + (B * B + 2.0 * A * C) * h ** 3 / 3.0
                + B * C * h ** 4 / 2.0 + C * C * h ** 5 / 5.0)
        return float(np.sum(cost))


def min_jerk_spline(times, points, v0, a0, v1, a1, j1=None) -> PiecewiseQuintic:
    """Minimum-jerk trajectory through ``points`` at ``times`` (the C4 quintic spline).

    Parameters
    ----------
    times : array, shape (n + 1,)
        Strictly increasing knot times (s), n >= 1.
    points : array, shape (n + 1, d)
        Positions at the knots.
    v0, a0, v1, a1 : array, shape (d,)
        Velocity and acceleration at the first and last knot.
    j1 : array, shape (d,), optional
        Jerk at the last knot. Then the last interior knot is C3 instead of C4 (needs
        n >= 2).

    Returns
    -------
    PiecewiseQuintic
        Passing exactly through every point (the Hermite form puts each knot's position in
        the coefficients), continuous in p, v, a (by construction) and in jerk and snap at
        the interior knots (to the accuracy of the banded solve).
    """
    t = np.asarray(times, dtype=float)
    p = np.asarray(points, dtype=float)
    if p.ndim == 1:
        p = p[:, None]
    n = len(t) - 1
    if n < 1 or p.shape[0] != n + 1:
        raise ValueError(f"times and points: expected n + 1 >= 2 matching rows, got "
                         f"{len(t)} and {p.shape[0]}")
    h = np.diff(t)
    if not np.all(h > 0):
        raise ValueError("times: expected strictly increasing knot times")
    d = p.shape[1]
    bc = [np.broadcast_to(np.asarray(x, dtype=float), (d,)) for x in (v0, a0, v1, a1)]
    v0_, a0_, v1_, a1_ = bc
    if j1 is not None and n < 2:
        raise ValueError("j1: an end jerk needs at least two segments")
    V = np.zeros((n + 1, d))
    A = np.zeros((n + 1, d))
    V[0], A[0], V[n], A[n] = v0_, a0_, v1_, a1_
    if n >= 2:
        Vi, Ai = _solve_interior(h, p, V, A, None if j1 is None else
                                 np.broadcast_to(np.asarray(j1, dtype=float), (d,)))
        V[1:n], A[1:n] = Vi, Ai
    coeffs = hermite_coefficients(h, p[:-1], V[:-1], A[:-1], p[1:], V[1:], A[1:])
    return PiecewiseQuintic(t, coeffs)


def _solve_interior(h, p, V, A, j1):
    """(v_k, a_k) at the interior knots 1..n-1 from jerk and snap continuity."""
    from scipy.linalg import solve_banded  # lazy: keep `import autopilot` light

    n = len(h)
    m = n - 1                                   # interior knots
    hL, hR = h[:-1], h[1:]                      # segments left/right of knot k = 1..n-1
    dpL = (p[1:n] - p[0:n - 1])                 # (m, d)
    dpR = (p[2:n + 1] - p[1:n])
    # Scale: v = v~/s, a = a~/s^2 with s the mean adjacent interval; jerk rows * s^3,
    # snap rows * s^4. Makes every coefficient O(1) whatever the time unit.
    s = 0.5 * (hL + hR)
    # Coefficients of the jerk equation J1(left) - J0(right) = 0 (already times s^3 and
    # expressed in scaled unknowns; neighbour unknowns use their own scale s_{k+-1}).
    sp = np.concatenate([[s[0]], s])[:-1]       # scale of knot k-1 (unused at k = 1)
    sn = np.concatenate([s, [s[-1]]])[1:]       # scale of knot k+1 (unused at k = n-1)
    N = 2 * m
    ab = np.zeros((7, N))
    rhs = np.zeros((N, p.shape[1]))

    def put(rows, cols, vals):
        ok = (cols >= 0) & (cols < N)
        ab[3 + rows[ok] - cols[ok], cols[ok]] = vals[ok]

    k = np.arange(m)
    rj, rs = 2 * k, 2 * k + 1
    cv_prev, ca_prev = 2 * (k - 1), 2 * (k - 1) + 1
    cv, ca = 2 * k, 2 * k + 1
    cv_next, ca_next = 2 * (k + 1), 2 * (k + 1) + 1
    s3, s4 = s ** 3, s ** 4
    # jerk row
    j_vp = -24.0 / hL ** 2 * s3 / sp
    j_ap = -3.0 / hL * s3 / sp ** 2
    j_v = (-36.0 / hL ** 2 + 36.0 / hR ** 2) * s3 / s
    j_a = (9.0 / hL + 9.0 / hR) * s3 / s ** 2
    j_vn = 24.0 / hR ** 2 * s3 / sn
    j_an = -3.0 / hR * s3 / sn ** 2
    j_rhs = (-60.0 * dpL / hL[:, None] ** 3 + 60.0 * dpR / hR[:, None] ** 3) * s3[:, None]
    # snap row
    s_vp = -168.0 / hL ** 3 * s4 / sp
    s_ap = -24.0 / hL ** 2 * s4 / sp ** 2
    s_v = (-192.0 / hL ** 3 - 192.0 / hR ** 3) * s4 / s
    s_a = (36.0 / hL ** 2 - 36.0 / hR ** 2) * s4 / s ** 2
    s_vn = -168.0 / hR ** 3 * s4 / sn
    s_an = 24.0 / hR ** 2 * s4 / sn ** 2
    s_rhs = (-360.0 * dpL / hL[:, None] ** 4 - 360.0 * dpR / hR[:, None] ** 4) * s4[:, None]
    # Known end values move to the right-hand side (unscaled: multiply by the unscaled
    # coefficient, i.e. the scaled one times the neighbour's scale power).
    j_rhs[0] -= (j_vp[0] * sp[0]) * V[0] + (j_ap[0] * sp[0] ** 2) * A[0]
    s_rhs[0] -= (s_vp[0] * sp[0]) * V[0] + (s_ap[0] * sp[0] ** 2) * A[0]
    j_rhs[-1] -= (j_vn[-1] * sn[-1]) * V[n] + (j_an[-1] * sn[-1] ** 2) * A[n]
    s_rhs[-1] -= (s_vn[-1] * sn[-1]) * V[n] + (s_an[-1] * sn[-1] ** 2) * A[n]
    if j1 is not None:
        # Replace the last snap row: J1(last segment) = j1, i.e.
        # 60 dp/h^3 - 24 v_{n-1}/h^2 - 36 v_n/h^2 - 3 a_{n-1}/h + 9 a_n/h = j1.
        hn, sl = h[-1], s[-1]
        dpn = p[n] - p[n - 1]
        s_vp[-1] = s_ap[-1] = s_vn[-1] = s_an[-1] = 0.0
        s_v[-1] = -24.0 / hn ** 2 * sl ** 3 / sl
        s_a[-1] = -3.0 / hn * sl ** 3 / sl ** 2
        s_rhs[-1] = (j1 - 60.0 * dpn / hn ** 3 + 36.0 * V[n] / hn ** 2 - 9.0 * A[n] / hn) \
            * sl ** 3
    for rows, cols, vals in ((rj, cv_prev, j_vp), (rj, ca_prev, j_ap), (rj, cv, j_v),
                             (rj, ca, j_a), (rj, cv_next, j_vn), (rj, ca_next, j_an),
                             (rs, cv_prev, s_vp), (rs, ca_prev, s_ap), (rs, cv, s_v),
                             (rs, ca, s_a), (rs, cv_next, s_vn), (rs, ca_next, s_an)):
        put(rows, cols, vals)
    rhs[rj] = j_rhs
    rhs[rs] = s_rhs
    x = solve_banded((3, 3), ab, rhs, check_finite=False)
    for _ in range(REFINE):
        r = rhs - _banded_matvec(ab, x)
        x = x + solve_banded((3, 3), ab, r, check_finite=False)
    return x[0::2] / s[:, None], x[1::2] / (s[:, None] ** 2)


def _banded_matvec(ab, x):
    """A @ x for A in solve_banded's (3, 3) storage: A[i, j] = ab[3 + i - j, j]."""
    N = ab.shape[1]
    out = np.zeros_like(x)
    for k in range(-3, 4):          # diagonal j - i = k
        if abs(k) >= N:
            continue
        row = 3 - k
        if k >= 0:
            out[:N - k] += ab[row, k:, None] * x[k:]
        else:
            out[-k:] += ab[row, :N + k, None] * x[:N + k]
    return out


def flash_hogan(distance, duration_s: float) -> PiecewiseQuintic:
    """The rest-to-rest minimum-jerk move of ``distance`` in ``duration_s`` (Flash & Hogan
    1985): ``x = D (10 s^3 - 15 s^4 + 6 s^5)``; peak speed 1.875 D/T at s = 1/2, peak
    acceleration 10/sqrt(3) D/T^2 = 5.7735 D/T^2 at s = 1/2 -+ sqrt(3)/6."""
    D = np.atleast_1d(np.asarray(distance, dtype=float))
    z = np.zeros_like(D)
    return min_jerk_spline([0.0, duration_s], np.stack([z, D]), z, z, z, z)


__all__ = ["PiecewiseQuintic", "flash_hogan", "hermite_coefficients", "min_jerk_spline"]
