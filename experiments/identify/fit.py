"""Output-error least squares of the laws' nominal model on recorded manoeuvres.

The candidate model is eq. (2) (:func:`autopilot.model.dynamics.body_accelerations`, the
one implementation, here evaluated on numpy arrays of many candidates and records at once)
with the nominal actuator map (:func:`autopilot.model.actuators.forward_thrust_N`,
:func:`autopilot.model.actuators.rudder_moment`)::

    u' = M1 (Xu u + a23 v r + T),   T = Kn n^2 + Ku n max(u, 0)    (n: shaft, rev/s)
    v' = M2 (Yv v + a13 u r)
    r' = M3 (Nr r + a12 u v + N),   N = Nd u^2 delta                (delta: rudder, rad)

(force plants: T = tau_u, N = tau_r). It is simulated with the recorded inputs (the actual
shaft speed and rudder angle, linear between samples; a force plant's held commands) by
RK4 at the sample step, and the parameters minimise the weighted misfit of the simulated
states against the recorded ones over the whole records (output error; the start values
come from an equation-error regression on the records' derivatives). Surge is fitted with
the recorded sway and yaw rate as inputs; sway and yaw together with the recorded surge
speed as input (the coupled model is then simulated whole for the report).

What the data determine: only the products of each equation's inertia with its terms
(``M1 Xu, M1 a23, M1 Kn, M1 Ku``; ``M2 Yv, M2 a13``; ``M3 Nr, M3 a12, M3 Nd``), and ``M1``,
``M3`` themselves only where the input is a force. The sway equation has no input, so
``M2`` is never determined; with a rudder and a propeller neither are ``M1`` and ``M3``
(scaling an equation's inertia and all its forces together changes nothing). Those
inertias are taken from the plant file's mass properties (:class:`MassProperties`): the
gauge. The laws use only the determined products (see :mod:`autopilot.model.vehicle`), so
the gauge changes no command.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from autopilot.model.actuators import forward_thrust_N, rudder_moment
from autopilot.model.dynamics import body_accelerations
from experiments.identify.manoeuvres import DT_S, MassProperties, Record

SURGE_ACT = ("M1 Xu", "M1 a23", "M1 Kn", "M1 Ku")
SURGE_FORCE = ("M1 Xu", "M1 a23", "M1")
SWAY_YAW_ACT = ("M2 Yv", "M2 a13", "M3 Nr", "M3 a12", "M3 Nd")
SWAY_YAW_FORCE = ("M2 Yv", "M2 a13", "M3 Nr", "M3 a12", "M3")
M2A13_MIN = -0.6
"""Lower bound of the fitted M2 a13 (see :func:`_bounds`)."""
SIGMA_PSI_RAD = 0.5
"""Heading residuals are divided by this (rad); sway and yaw rate by their largest value in
the fitted records, surge speed by 1 m/s."""


class Coef:
    """Eq. (2)'s coefficients (:class:`autopilot.model.dynamics.Coefficients`), floats or
    arrays that broadcast against the states."""

    def __init__(self, M1, M2, M3, Xu, Yv, Nr, a12, a13, a23) -> None:
        self.M1, self.M2, self.M3 = M1, M2, M3
        self.Xu_kg_s, self.Yv_kg_s, self.Nr_kg_m2_s = Xu, Yv, Nr
        self.a12, self.a13, self.a23 = a12, a13, a23


@dataclass(frozen=True)
class Batch:
    """Records stacked into (K, N) arrays, padded by holding the last sample; ``w`` (K, N):
    the weight of each sample (0 in the padding); ``s``/``m``/``e``: the inputs and the
    recorded states at the start, the middle and the end of each sample step."""

    names: tuple[str, ...]
    force: bool
    rec: dict[str, np.ndarray]
    s: dict[str, np.ndarray]
    m: dict[str, np.ndarray]
    e: dict[str, np.ndarray]
    w: np.ndarray

    @property
    def shape(self) -> tuple[int, int]:
        k, n = self.w.shape
        return k, n


def make_batch(records: Sequence[Record], weights: Sequence[float], force: bool) -> Batch:
    """Stack ``records``; each record's samples weigh ``weight / sqrt(n)`` so that a long
    record does not outweigh a short one."""
    n = max(r.n for r in records)
    k = len(records)
    rec: dict[str, np.ndarray] = {}
    for key in ("u", "v", "r", "psi", "in0", "in1", "c0", "c1"):
        a = np.empty((k, n))
        for i, r in enumerate(records):
            col = getattr(r, key)
            a[i, :r.n] = col
            a[i, r.n:] = col[-1]
        rec[key] = a
    w = np.zeros((k, n))
    for i, (r, wt) in enumerate(zip(records, weights, strict=True)):
        w[i, :r.n] = wt / math.sqrt(r.n)
    s, m, e = {}, {}, {}
    for key in ("u", "v", "r"):
        s[key], e[key] = rec[key][:, :-1], rec[key][:, 1:]
        m[key] = 0.5 * (s[key] + e[key])
    for j, key in enumerate(("in0", "in1")):
        if force:       # held commands: constant over the step
            s[key] = m[key] = e[key] = rec[("c0", "c1")[j]][:, :-1]
        else:           # the actual actuators: linear between samples
            s[key], e[key] = rec[key][:, :-1], rec[key][:, 1:]
            m[key] = 0.5 * (s[key] + e[key])
    return Batch(tuple(r.name for r in records), force, rec, s, m, e, w)


# -- simulation -----------------------------------------------------------------------------

def _col(theta: np.ndarray, j: int) -> np.ndarray:
    return theta[:, j:j + 1]          # (P, 1): broadcasts against (K,) stage arrays


def surge_coef(theta: np.ndarray, gauge: MassProperties, force: bool
               ) -> tuple[Coef, np.ndarray, np.ndarray]:
    """(coefficients, Kn, Ku) of surge parameter rows ``theta`` (P, 3 or 4)."""
    m1 = _col(theta, 2) if force else 1.0 / gauge.surge_kg
    coef = Coef(m1, 1.0 / gauge.sway_kg, 1.0 / gauge.yaw_kg_m2, _col(theta, 0) / m1,
                -1.0, -1.0, 0.0, 0.0, _col(theta, 1) / m1)
    if force:
        return coef, np.zeros(1), np.zeros(1)
    return coef, _col(theta, 2) / m1, _col(theta, 3) / m1


def sway_yaw_coef(theta: np.ndarray, gauge: MassProperties, force: bool
                  ) -> tuple[Coef, np.ndarray]:
    """(coefficients, Nd) of sway-yaw parameter rows ``theta`` (P, 5)."""
    m2 = 1.0 / gauge.sway_kg
    m3 = _col(theta, 4) if force else 1.0 / gauge.yaw_kg_m2
    coef = Coef(1.0 / gauge.surge_kg, m2, m3, -1.0, _col(theta, 0) / m2,
                _col(theta, 2) / m3, _col(theta, 3) / m3, _col(theta, 1) / m2, 0.0)
    nd = np.ones(1) if force else _col(theta, 4) / m3
    return coef, nd


def simulate_surge(theta: np.ndarray, b: Batch, gauge: MassProperties) -> np.ndarray:
    """Surge speed (P, K, N) of each candidate, recorded sway and yaw rate as inputs."""
    coef, kn, ku = surge_coef(theta, gauge, b.force)
    k, n = b.shape
    h = DT_S

    def f(u, v, r, n_or_tau):
        tau = n_or_tau if b.force else forward_thrust_N(1.0, kn, ku, n_or_tau,
                                                        np.maximum(u, 0.0))
        return body_accelerations(u, v, r, tau, 0.0, coef)[0]

    u = np.repeat(b.rec["u"][None, :, 0], theta.shape[0], axis=0)
    out = np.empty((theta.shape[0], k, n))
    out[:, :, 0] = u
    s, m, e = b.s, b.m, b.e
    for i in range(n - 1):
        vm, rm, im = m["v"][:, i], m["r"][:, i], m["in0"][:, i]
        k1 = f(u, s["v"][:, i], s["r"][:, i], s["in0"][:, i])
        k2 = f(u + 0.5 * h * k1, vm, rm, im)
        k3 = f(u + 0.5 * h * k2, vm, rm, im)
        k4 = f(u + h * k3, e["v"][:, i], e["r"][:, i], e["in0"][:, i])
        u = u + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
        out[:, :, i + 1] = u
    return out


def simulate_sway_yaw(theta: np.ndarray, b: Batch, gauge: MassProperties
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sway, yaw rate and heading (each P, K, N) of each candidate, recorded surge speed
    as input."""
    coef, nd = sway_yaw_coef(theta, gauge, b.force)
    k, n = b.shape
    h = DT_S

    def f(u, v, r, d_or_tau):
        tau = d_or_tau if b.force else rudder_moment(nd, u, d_or_tau)
        _, dv, dr = body_accelerations(u, v, r, 0.0, tau, coef)
        return dv, dr

    p = theta.shape[0]
    v = np.repeat(b.rec["v"][None, :, 0], p, axis=0)
    r = np.repeat(b.rec["r"][None, :, 0], p, axis=0)
    psi = np.repeat(b.rec["psi"][None, :, 0], p, axis=0)
    vs, rs, ps = (np.empty((p, k, n)) for _ in range(3))
    vs[:, :, 0], rs[:, :, 0], ps[:, :, 0] = v, r, psi
    s, m, e = b.s, b.m, b.e
    for i in range(n - 1):
        um, im = m["u"][:, i], m["in1"][:, i]
        a1, c1 = f(s["u"][:, i], v, r, s["in1"][:, i])
        a2, c2 = f(um, v + 0.5 * h * a1, r + 0.5 * h * c1, im)
        a3, c3 = f(um, v + 0.5 * h * a2, r + 0.5 * h * c2, im)
        a4, c4 = f(e["u"][:, i], v + h * a3, r + h * c3, e["in1"][:, i])
        psi = psi + (h / 6.0) * (r + 2.0 * (r + 0.5 * h * c1) + 2.0 * (r + 0.5 * h * c2)
                                 + r + h * c3)
        v = v + (h / 6.0) * (a1 + 2.0 * (a2 + a3) + a4)
        r = r + (h / 6.0) * (c1 + 2.0 * (c2 + c3) + c4)
        vs[:, :, i + 1], rs[:, :, i + 1], ps[:, :, i + 1] = v, r, psi
    return vs, rs, ps


# -- least squares --------------------------------------------------------------------------

@dataclass
class _Problem:
    """Residuals of a parameter row and their forward-difference Jacobian, both from one
    batched simulation (the base row and one perturbed row per parameter)."""

    batch: Batch
    gauge: MassProperties
    channel: str                   # "surge" | "sway-yaw"
    scale: dict[str, float] = field(default_factory=dict)

    def residuals(self, thetas: np.ndarray) -> np.ndarray:
        b = self.batch
        w = b.w[None]
        if self.channel == "surge":
            u = simulate_surge(thetas, b, self.gauge)
            return ((u - b.rec["u"]) * w).reshape(thetas.shape[0], -1)
        v, r, psi = simulate_sway_yaw(thetas, b, self.gauge)
        parts = [(v - b.rec["v"]) * w / self.scale["v"], (r - b.rec["r"]) * w / self.scale["r"],
                 (psi - b.rec["psi"]) * w / SIGMA_PSI_RAD]
        return np.concatenate([p.reshape(thetas.shape[0], -1) for p in parts], axis=1)

    def fun(self, theta: np.ndarray) -> np.ndarray:
        res = self.residuals(theta[None])[0]
        return np.where(np.isfinite(res), res, 1e6)

    def jac(self, theta: np.ndarray) -> np.ndarray:
        step = 1e-6 * np.maximum(np.abs(theta), 1e-3)
        rows = np.vstack([theta, theta + np.diag(step)])
        res = self.residuals(rows)
        res = np.where(np.isfinite(res), res, 1e6)
        return ((res[1:] - res[0]) / step[:, None]).T


def _derivative(a: np.ndarray) -> np.ndarray:
    return np.gradient(a, DT_S)


def equation_error(records: Sequence[Record], weights: Sequence[float], force: bool,
                   channel: str, gauge: MassProperties) -> np.ndarray:
    """Start values: least squares of each equation on the records' derivatives
    (central differences), e.g. ``v' = (M2 Yv) v + (M2 a13) u r``."""
    rows_u, rows_v, rows_r, yu, yv, yr, ws = [], [], [], [], [], [], []
    for rec, wt in zip(records, weights, strict=True):
        if wt <= 0:
            continue
        u, v, r, n, d = rec.u, rec.v, rec.r, rec.in0, rec.in1
        ww = np.full(rec.n, wt / math.sqrt(rec.n))
        if force:
            rows_u.append(np.column_stack([u, v * r, n]))
            rows_r.append(np.column_stack([r, u * v, d]))
        else:
            rows_u.append(np.column_stack([u, v * r, n * n, n * np.maximum(u, 0.0)]))
            rows_r.append(np.column_stack([r, u * v, u * u * d]))
        rows_v.append(np.column_stack([v, u * r]))
        yu.append(_derivative(u))
        yv.append(_derivative(v))
        yr.append(_derivative(r))
        ws.append(ww)
    w = np.concatenate(ws)[:, None]

    def solve(rows, y):
        a = np.vstack(rows) * w
        return np.linalg.lstsq(a, np.concatenate(y) * w[:, 0], rcond=None)[0]

    if channel == "surge":
        return solve(rows_u, yu)
    return np.concatenate([solve(rows_v, yv), solve(rows_r, yr)])


@dataclass(frozen=True)
class ChannelFit:
    """The fitted parameters of one channel (names: :data:`SURGE_ACT` ...), the start
    values, the cost and the number of function evaluations."""

    names: tuple[str, ...]
    theta: np.ndarray
    start: np.ndarray
    cost: float
    nfev: int
    status: int


def _bounds(names: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Bounds of the parameters: damping < 0, Kn, N_delta (wire sign), M1, M3 > 0, Ku <= 0,
    and ``M2A13_MIN <= M2 a13 <= 0``: the yaw laws divide by ``M3 (M2 a13 u + ud)``, which
    must stay positive near ``ud = u`` (with -0.6 it is at least 0.4 ud there). Unbounded,
    the fit takes a13 for what eq. (2)'s sway cannot hold (the rudder's sway force, the
    cross-flow drag): -1.26 on Prestero's truth, -0.89 on Fossen's."""
    lo = np.full(len(names), -np.inf)
    hi = np.full(len(names), np.inf)
    for j, name in enumerate(names):
        if name in ("M1 Xu", "M2 Yv", "M3 Nr", "M1 Ku"):
            hi[j] = -1e-9 if name != "M1 Ku" else 0.0       # damping < 0; thrust falls
        elif name in ("M1 Kn", "M3 Nd", "M1", "M3"):
            lo[j] = 1e-9
        elif name == "M2 a13":
            lo[j], hi[j] = M2A13_MIN, 0.0
    return lo, hi


def fit_channel(records: Sequence[Record], weights: Sequence[float], force: bool,
                channel: str, gauge: MassProperties) -> ChannelFit:
    """Output-error least squares (``scipy.optimize.least_squares``, trust region) of one
    channel on ``records`` weighted by ``weights`` (0: not fitted)."""
    use = [(r, w) for r, w in zip(records, weights, strict=True) if w > 0]
    recs, wts = [r for r, _ in use], [w for _, w in use]
    names = (SURGE_FORCE if force else SURGE_ACT) if channel == "surge" else \
        (SWAY_YAW_FORCE if force else SWAY_YAW_ACT)
    start = equation_error(recs, wts, force, channel, gauge)
    lo, hi = _bounds(names)
    # strictly inside the bounds (a start value of the wrong sign starts near the bound)
    x0 = np.where(start >= hi, hi - 1e-6, np.where(start <= lo, lo + 1e-6, start))
    batch = make_batch(recs, wts, force)
    scale = {"v": max(float(np.max(np.abs(batch.rec["v"]))), 1e-3),
             "r": max(float(np.max(np.abs(batch.rec["r"]))), 1e-3)}
    prob = _Problem(batch, gauge, channel, scale)
    sol = least_squares(prob.fun, x0, jac=prob.jac, bounds=(lo, hi), method="trf",
                        x_scale="jac", xtol=1e-10, ftol=1e-10, gtol=1e-10, max_nfev=60)
    return ChannelFit(names, sol.x, start, float(sol.cost), int(sol.nfev), int(sol.status))


def first_order_lag(records: Sequence[Record], command_scale: float, channel: str) -> float:
    """Time constant (s) of a first-order lag from the command (``c0`` or ``c1`` times
    ``command_scale``) to the actual actuator (``in0`` rev/s or ``in1`` rad), by least
    squares over the records (commands held over each sample)."""
    c = [getattr(r, "c0" if channel == "shaft" else "c1") * command_scale for r in records]
    a = [getattr(r, "in0" if channel == "shaft" else "in1") for r in records]

    def res(x):
        tau = x[0]
        out = []
        for ci, ai in zip(c, a, strict=True):
            k = math.exp(-DT_S / tau)
            y = np.empty_like(ai)
            y[0] = ai[0]
            for i in range(len(ai) - 1):
                y[i + 1] = ci[i] + (y[i] - ci[i]) * k
            out.append((y - ai) / math.sqrt(len(ai)))
        return np.concatenate(out)

    return float(least_squares(res, [0.3], bounds=([1e-3], [20.0])).x[0])


__all__ = [
    "SURGE_ACT",
    "SURGE_FORCE",
    "SWAY_YAW_ACT",
    "SWAY_YAW_FORCE",
    "Batch",
    "ChannelFit",
    "Coef",
    "equation_error",
    "first_order_lag",
    "fit_channel",
    "make_batch",
    "simulate_surge",
    "simulate_sway_yaw",
    "surge_coef",
    "sway_yaw_coef",
]
