"""The extended Kalman filter's epoch maps: prediction, heading and position-fix updates.

State (7), NED horizontal plane, radians inside::

    x = [N, E, psi, b_h, b_g, b_u, b_v]

    N, E      position north and east of the origin (m)
    psi       heading, clockwise from north (rad; not wrapped)
    b_h       AHRS heading bias (rad):            h   = psi + b_h + n_h
    b_g       yaw-rate (gyro) bias (rad/s):       r_m = r + b_g + n_r
    b_u, b_v  DVL body-velocity bias (m/s):       w_m = (u, v) + (b_u, b_v) + n_w

Process (continuous; ``R(a)`` the rotation by ``a``, ``J = [[0, -1], [1, 0]]`` its
derivative ``dR/da = J R``)::

    psi' = r_m - b_g                     (yaw rate and DVL are the inputs)
    p'   = R(psi) (w_m - b)              p = (N, E), b = (b_u, b_v)
    b_h' = -b_h / tau_h + white          first-order Gauss-Markov, stationary sigma_h
    b_g' = white,  b' = white            random walks

Epoch map (t0 -> t1 = t0 + T). The caller integrates the raw inputs over the epoch with the
inputs held between samples (:class:`EpochInputs`)::

    phi   = int r_m dt                       D = int R(phi(t)) w_m dt
    C     = int R(phi(t)) dt = [[cc, -cs], [cs, cc]]

and the map is, to first order in the gyro bias over one epoch (``R(phi - b_g t) ~
R(phi) (I - J b_g t)`` and ``int t R(phi) w dt ~ D T / 2``)::

    psi1 = psi0 + phi - b_g T
    p1   = p0 + dp,   dp = R(psi0) (I - J b_g T / 2) (D - C b)
    b_h1 = a b_h0,    a = exp(-T / tau_h)

Its Jacobian F (the identity but for)::

    dN1/dpsi0 = -dE,  dE1/dpsi0 = dN          (d/dpsi0 R(psi0) = J R(psi0))
    dN1/db_g  = dE T/2, dE1/db_g = -dN T/2,   dpsi1/db_g = -T
    d p1 / d b = -R(psi0) C = [[-A, B], [-B, -A]],  A = c0 cc - s0 cs, B = s0 cc + c0 cs
    db_h1/db_h0 = a

and ``P1 = F P0 F^T + Q`` with ``Q = diag(q_pos, q_pos, q_psi, sigma_h^2 (1 - a^2),
q_g T, q_b T + q_x, q_b T + q_x)``; ``q_pos``, ``q_psi`` are the epoch's integrated
input-noise terms and ``q_x`` the held velocity's random walk while the DVL has no bottom
lock (:class:`EpochInputs`).

Updates (``y`` innovation, ``S`` its covariance, ``d2 = y^T S^-1 y`` the squared Mahalanobis
distance; a measurement is refused when ``d2`` exceeds the gate, and the test ratio
``sqrt(d2 / gate)`` is reported, > 1 meaning refused, as ArduPilot's EKF does)::

    heading  z = psi + b_h:    H = e_psi + e_bh,  y = wrap(z - psi - b_h),  S = H P H^T + R_h
    fix      z = (N, E):       H = [I2 0],        y = z - p,                S = P_pp + R_f I2
    K = P H^T S^-1,  x <- x + K y,  P <- P - K H P  (symmetrised)
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

N_STATES = 7
IN, IE, IPSI, IBH, IBG, IBU, IBV = range(N_STATES)
STATE_NAMES = ("north_m", "east_m", "psi_rad", "heading_bias_rad", "gyro_bias_rad_s",
               "dvl_bias_u_m_s", "dvl_bias_v_m_s")
_TWO_PI = 2.0 * math.pi


def wrap(a: float) -> float:
    """``a`` wrapped into [-pi, pi) (rad)."""
    return (a + math.pi) % _TWO_PI - math.pi


class EpochInputs(NamedTuple):
    """What one epoch integrated (the inputs of :func:`predict`, kept for replay).

    ``T`` duration (s); ``phi`` the raw gyro angle (rad); ``dn``, ``de`` the components of D
    (m); ``cc``, ``cs`` those of C (s); ``q_pos`` the position variance the input noise
    added over the epoch (m^2, each axis); ``q_psi`` the heading variance (rad^2); ``hz``
    the mean of the epoch's heading samples referred to its end by the raw gyro angle
    (rad; NaN: none), ``hr`` its variance (rad^2) and ``hdt`` the mean time from the
    samples to the end (s): the measurement fused is ``hz - b_g hdt``; ``q_b`` the variance
    (m^2/s^2) added to each DVL-bias state beyond its random walk (the held velocity's
    error while bottom lock is lost).
    """

    T: float
    phi: float
    dn: float
    de: float
    cc: float
    cs: float
    q_pos: float
    q_psi: float
    hz: float
    hr: float
    hdt: float
    q_b: float = 0.0


class NoiseModel(NamedTuple):
    """Per-epoch constants of :func:`predict`: ``tau_h`` heading-bias correlation time (s),
    ``var_h`` its stationary variance (rad^2), ``q_g`` gyro-bias PSD (rad^2/s^3), ``q_b``
    DVL-bias PSD (m^2/s^3)."""

    tau_h: float
    var_h: float
    q_g: float
    q_b: float


def displacement(psi: float, bg: float, bu: float, bv: float, tau: float, dn: float,
                 de: float, cc: float, cs: float) -> tuple[float, float]:
    """The position change ``dp`` (m, north and east) after ``tau`` s of an epoch whose
    partial sums are ``dn, de, cc, cs``, from the epoch-start heading ``psi`` and biases
    ``bg, bu, bv`` (module text)."""
    bn = dn - (cc * bu - cs * bv)
    be = de - (cs * bu + cc * bv)
    k = 0.5 * bg * tau
    bn, be = bn + k * be, be - k * bn
    c0, s0 = math.cos(psi), math.sin(psi)
    return c0 * bn - s0 * be, s0 * bn + c0 * be


def predict(x: np.ndarray, P: np.ndarray, inp: EpochInputs, noise: NoiseModel
            ) -> tuple[np.ndarray, np.ndarray]:
    """The state and covariance at the end of the epoch ``inp`` from ``(x, P)`` at its
    start (the epoch map and Jacobian of the module text). Returns new arrays."""
    n, e, psi, bh, bg, bu, bv = x.tolist()
    T = inp.T
    d_n, d_e = displacement(psi, bg, bu, bv, T, inp.dn, inp.de, inp.cc, inp.cs)
    a = math.exp(-T / noise.tau_h)
    x1 = np.array((n + d_n, e + d_e, psi + inp.phi - bg * T, a * bh, bg, bu, bv))
    c0, s0 = math.cos(psi), math.sin(psi)
    A = c0 * inp.cc - s0 * inp.cs
    B = s0 * inp.cc + c0 * inp.cs
    F = np.eye(N_STATES)
    F[IN, IPSI] = -d_e
    F[IE, IPSI] = d_n
    F[IN, IBG] = 0.5 * T * d_e
    F[IE, IBG] = -0.5 * T * d_n
    F[IPSI, IBG] = -T
    F[IBH, IBH] = a
    F[IN, IBU] = -A
    F[IN, IBV] = B
    F[IE, IBU] = -B
    F[IE, IBV] = -A
    P1 = F @ P @ F.T
    q_b = noise.q_b * T + inp.q_b
    q = (inp.q_pos, inp.q_pos, inp.q_psi, noise.var_h * (1.0 - a * a), noise.q_g * T, q_b, q_b)
    P1[np.diag_indices(N_STATES)] += q
    return x1, P1


class Update(NamedTuple):
    """Outcome of one measurement update: ``accepted``, the squared Mahalanobis distance
    ``d2`` of the innovation and the test ratio ``sqrt(d2 / gate)``."""

    accepted: bool
    d2: float
    ratio: float


def heading_update(x: np.ndarray, P: np.ndarray, z: float, r: float, gate: float) -> Update:
    """Fuse the heading measurement ``z = psi + b_h`` (rad, variance ``r`` rad^2) into
    ``(x, P)`` in place unless its innovation fails the gate."""
    y = wrap(z - float(x[IPSI]) - float(x[IBH]))
    ph = P[:, IPSI] + P[:, IBH]                 # P H^T
    s = float(ph[IPSI] + ph[IBH]) + r
    d2 = y * y / s
    ok = d2 <= gate
    if ok:
        k = ph / s
        x += k * y
        P -= np.outer(k, ph)
        _symmetrise(P)
    return Update(ok, d2, math.sqrt(d2 / gate))


def fix_update(x: np.ndarray, P: np.ndarray, zn: float, ze: float, r: float, gate: float,
               force: bool = False) -> Update:
    """Fuse the position fix ``(zn, ze)`` (m, variance ``r`` m^2 per axis) into ``(x, P)``
    in place unless its innovation fails the gate (``force``: fuse anyway)."""
    yn, ye = zn - float(x[IN]), ze - float(x[IE])
    s00, s01, s11 = float(P[IN, IN]) + r, float(P[IN, IE]), float(P[IE, IE]) + r
    det = s00 * s11 - s01 * s01
    i00, i01, i11 = s11 / det, -s01 / det, s00 / det
    d2 = yn * (i00 * yn + i01 * ye) + ye * (i01 * yn + i11 * ye)
    ok = force or d2 <= gate
    if ok:
        ph = P[:, :2]                           # P H^T (a view: copied by the product)
        k = ph @ np.array(((i00, i01), (i01, i11)))
        x += k @ np.array((yn, ye))
        P -= k @ ph.T
        _symmetrise(P)
    return Update(ok, d2, math.sqrt(d2 / gate))


def reset_position(x: np.ndarray, P: np.ndarray, zn: float, ze: float, r: float) -> None:
    """Set the position to ``(zn, ze)`` with variance ``r`` per axis and no correlation with
    the other states (in place): what a filter does when its fixes keep being refused."""
    x[IN], x[IE] = zn, ze
    P[IN, :] = 0.0
    P[IE, :] = 0.0
    P[:, IN] = 0.0
    P[:, IE] = 0.0
    P[IN, IN] = P[IE, IE] = r


def _symmetrise(P: np.ndarray) -> None:
    P += P.T
    P *= 0.5


__all__ = ["IBG", "IBH", "IBU", "IBV", "IE", "IN", "IPSI", "N_STATES", "STATE_NAMES",
           "EpochInputs", "NoiseModel", "Update", "displacement", "fix_update",
           "heading_update", "predict", "reset_position", "wrap"]
