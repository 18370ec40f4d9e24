"""Sliding surfaces and control laws: TSMC, FTSMC, NTSMC and the SMC baseline.

Equations of the paper (typos a26, a16, M6 read as a23, a13, M3, as in the errata):

- TSMC: surfaces eq. (18), eq. (19); their derivatives eq. (20), eq. (21); reaching laws
  eq. (22), eq. (23); controls eq. (24) (surge) and eq. (25) (yaw).
- FTSMC: surfaces eq. (33), eq. (34); controls eq. (35), eq. (36); derivatives eq. (37),
  eq. (38).
- NTSMC: surfaces eq. (44), eq. (45); derivatives eq. (46), eq. (47); controls eq. (48),
  eq. (49); reaching ``S' = -W rho(.) sat(S)``, eq. (52), with rho of eq. (53), eq. (54)
  and the Lyapunov derivative eq. (55).
- SMC: not in the paper; FTSMC's surfaces and laws without the terminal terms.

Every law shares the desired velocities of eq. (9) and their derivatives eq. (15),
eq. (16), eq. (17), and imposes through the nominal model of eq. (2) the reaching dynamics
``S' = -W sat(S)``: eq. (22), eq. (23) with sign replaced by the boundary layer of eq. (59).
Notation: ``sig(x, a) = sign(x) |x|**a``; ``eu~`` is the integral of ``eu``.

Surge channel (relative degree one in tau_u), eq. (24), eq. (35), eq. (48)::

    tau_u = -Xu u - a23 v r + (ud' - [surge terms] - W1 sat(S1)) / M1

Sway channel (relative degree two in tau_r; see ERRATA for the derivation). ``ev''`` is
eq. (21) without its beta2 term, with ``vd'' = Gamma - ud r'`` of eq. (16); tau_r is
eq. (25), eq. (36), eq. (49)::

    ev'' = M2 (Yv v' + a13 u' r) - Gamma + (M2 a13 u + ud) M3 (Nr r + a12 u v + tau_r)
    tau_r = -Nr r - a12 u v
            + (M2 (-Yv v' - a13 u' r) + Gamma - [sway terms] - W2 sat(S2)) / (M3 (M2 a13 u + ud))

``u'`` in the sway channel is the model's surge acceleration, eq. (2), with the tau_u just
computed; ``v'`` is always the model's ``M2 (Yv v + a13 u r)``, eq. (2), from the measured
state.

Current compensation (not in the paper; ``KinematicGains.ki > 0``, off by default)
-------------------------------------------------------------------------------
Eq. (9) is proportional in the position error: in a steady current the law's model (which
predicts the sway decaying, ``v' = M2 Yv v``, where the current keeps it up) leaves a
constant error ``ev``, which the position loop can only answer with a constant position
error of about ``ev / k``. Integral action on the position error removes it. Eq. (9) becomes
::

    chx = xd' - lx tanh(kx xe / lx) - zx,    chy = yd' - ly tanh(ky ye / ly) - zy
    ud  = cos(psi) chx + sin(psi) chy,       vd  = cos(psi) chy - sin(psi) chx

with the earth-frame integral ``z = (zx, zy)`` (m/s), ``z' = g``::

    g = ki Q e,    e = (xe, ye),    Q = R diag(pu, pv) R^T,    R = [[c, -s], [s, c]]

``pu, pv`` in {0, 1} open the integration along the body x and y axes. Anti-windup: the
caller closes ``pu`` for a step after the surge command saturated and ``pv`` after the yaw
command did (the integral's component in that body direction is held), and ``g = 0`` when
a step would take ``|z|`` beyond ``z_max_m_s`` outwards (clamp). Forward Euler,
``z_next = z + dt g``, as eu~.

The derivatives the laws use change accordingly (with ``pu``, ``pv`` and the clamp fixed
over a step, they are the exact derivatives along the trajectory; tests/test_laws.py checks
them against finite differences):

- eq. (15): ``chx' = xd'' - Y1 - gx``, ``chy' = yd'' - Y2 - gy`` in ``ud'`` and ``vd'``;
- eq. (17): ``chx'' = xd''' - Y1' - gx'``, so Gamma gains ``r (c gx + s gy) + s gx' - c gy'``
  (Gamma = ``-r ud' - r (s chy' + c chx') + c chy'' - s chx''``), with
  ``g' = ki (Q' e + Q e')``, ``e'`` of eq. (4) and
  ``Q' = (pu - pv) r [[-2 c s, c^2 - s^2], [c^2 - s^2, 2 c s]]`` (``R' = r [[0, -1], [1, 0]] R``).

``ki = 0`` gives the paper's eq. (9) to the bit (``z`` is then ignored and stays 0).

A law never returns NaN or inf. When its assumptions break (non-finite input,
``ud <= ud_min``, ``M2 a13 u + ud < divisor_min``, non-finite result) it returns zero
controls with a :class:`LawStatus` other than ``OK`` and a reason; the caller reports it
with the time.
"""

from __future__ import annotations

from collections.abc import Callable
from enum import IntEnum
from math import copysign, cos, isfinite, sin, tanh
from typing import NamedTuple

from autopilot.control.gains import (
    ControllerConfig,
    FTSMCGains,
    KinematicGains,
    NTSMCGains,
    SMCGains,
    TSMCGains,
)
from autopilot.control.reference import RefSample
from autopilot.model.vehicle import VehicleParams

State = tuple[float, float, float, float, float, float]


class LawStatus(IntEnum):
    """Outcome of one law step. Anything but ``OK`` comes with zero controls."""

    OK = 0
    NONFINITE_INPUT = 1
    UD_NONPOSITIVE = 2
    DIVISOR_SMALL = 3
    NONFINITE_OUTPUT = 4


class LawOutput(NamedTuple):
    """Result of one law step.

    tau_u (N), tau_r (N m): controls (zero unless ``status`` is OK).
    s1, s2: sliding variables; eu, ev (m/s): velocity errors; ud, vd (m/s): desired velocities.
    eu_int_next: the integral eu~ advanced by one step (forward Euler).
    zx_next, zy_next (m/s): the current compensation's integral z advanced by one step (0
    without compensation; held when the law fails).
    """

    tau_u: float
    tau_r: float
    s1: float
    s2: float
    eu: float
    ev: float
    ud: float
    vd: float
    eu_int_next: float
    status: LawStatus
    reason: str
    zx_next: float = 0.0
    zy_next: float = 0.0


def sig(x: float, a: float) -> float:
    """``sign(x) |x|**a``: the real odd root the paper writes as ``x**(q/p)``."""
    return copysign(abs(x) ** a, x)


def sat(s: float, phi: float) -> float:
    """Boundary-layer saturation of eq. (59): ``clip(s/phi, -1, 1)``."""
    z = s / phi
    return 1.0 if z > 1.0 else (-1.0 if z < -1.0 else z)


class Kinematics(NamedTuple):
    """Desired velocities, eq. (9), and the parts of eq. (15), eq. (16) and eq. (17) that do
    not depend on tau."""

    ud: float
    vd: float
    ud1: float
    vd1: float
    eu: float
    ev: float
    v1: float
    ev1: float


def kinematics(k: KinematicGains, p: VehicleParams, ref: RefSample, x: State,
               z: tuple[float, float] = (0.0, 0.0),
               gate: tuple[float, float] = (1.0, 1.0)) -> Kinematics:
    """Desired velocities ud, vd, eq. (9), their derivatives, eq. (15), and the errors of
    eq. (5) and eq. (6); with ``k.ki > 0`` including the current compensation's integral
    ``z`` (m/s) and its rate with the body-axis gates ``gate = (pu, pv)`` (module text;
    away from the clamp).

    ``ev1 = v' - vd'`` uses the model's ``v' = M2 (Yv v + a13 u r)``, eq. (2).
    """
    zx, zy, gx, gy = _integral(k, ref, x, z, gate)
    return Kinematics(*_kin(k.kx, k.ky, k.lx, k.ly, p, ref, x, zx, zy, gx, gy)[:8])


def _integral(k: KinematicGains, ref: RefSample, x: State, z: tuple[float, float],
              gate: tuple[float, float]) -> tuple[float, float, float, float]:
    """(zx, zy, gx, gy) of the current compensation, unclamped; zeros when ``ki = 0``."""
    if k.ki <= 0.0:
        return 0.0, 0.0, 0.0, 0.0
    c, s = cos(x[2]), sin(x[2])
    gx, gy = _z_rate(k.ki, gate[0], gate[1], c, s, x[0] - ref[0], x[1] - ref[1])
    return z[0], z[1], gx, gy


def _z_rate(ki, pu, pv, c, s, xe, ye):
    """``g = ki Q e``, Q = R diag(pu, pv) R^T (module text: current compensation)."""
    if pu == pv:
        return ki * pu * xe, ki * pu * ye
    q11 = pu * c * c + pv * s * s
    q22 = pu * s * s + pv * c * c
    q12 = (pu - pv) * c * s
    return ki * (q11 * xe + q12 * ye), ki * (q12 * xe + q22 * ye)


def _z_rate_dot(ki, pu, pv, c, s, r, xe, ye, xe1, ye1):
    """``g' = ki (Q' e + Q e')`` (module text: current compensation)."""
    gx1, gy1 = _z_rate(ki, pu, pv, c, s, xe1, ye1)          # ki Q e'
    if pu != pv:
        d = ki * (pu - pv) * r                               # ki Q' e
        c2, s2 = c * c - s * s, 2.0 * c * s
        gx1 += d * (-s2 * xe + c2 * ye)
        gy1 += d * (c2 * xe + s2 * ye)
    return gx1, gy1


def _kin(kx, ky, lx, ly, p, ref, x, zx=0.0, zy=0.0, gx=0.0, gy=0.0):
    xp, yp, psi, u, v, r = x
    xd, yd, xd1, yd1, xd2, yd2, _, _ = ref
    c = cos(psi)
    s = sin(psi)
    xe1 = u * c - v * s - xd1                 # xe' of eq. (4) (x' of eq. (1))
    ye1 = u * s + v * c - yd1                 # ye' of eq. (4) (y' of eq. (1))
    thx = tanh(kx * (xp - xd) / lx)           # xe = x - xd, eq. (3); tanh of eq. (9)
    thy = tanh(ky * (yp - yd) / ly)           # ye = y - yd, eq. (3); tanh of eq. (9)
    # (zx, zy, gx, gy: the current compensation, 0 without it; module text)
    chx = xd1 - lx * thx - zx                 # xd' + lx tanh(-kx xe / lx), eq. (9)
    chy = yd1 - ly * thy - zy                 # yd' + ly tanh(-ky ye / ly), eq. (9)
    ud = c * chx + s * chy                    # ud, eq. (9)
    vd = c * chy - s * chx                    # vd, eq. (9)
    sx = 1.0 - thx * thx                      # sech^2 = 1 - tanh^2 of eq. (15), eq. (17)
    sy = 1.0 - thy * thy                      # sech^2 of eq. (15), eq. (17)
    Y1 = kx * xe1 * sx                        # Y1 of eq. (17)
    Y2 = ky * ye1 * sy                        # Y2 of eq. (17)
    ax = xd2 - Y1 - gx                        # xd'' - Y1 of eq. (15)
    ay = yd2 - Y2 - gy                        # yd'' - Y2 of eq. (15)
    ud1 = r * vd + c * ax + s * ay            # ud', eq. (15)
    vd1 = c * ay - s * ax - r * ud            # vd', eq. (15)
    v1 = p.M2 * (p.Yv_kg_s * v + p.a13 * u * r)   # v', eq. (2)
    eu = u - ud                               # eu, eq. (5)
    ev = v - vd                               # ev, eq. (5)
    return (ud, vd, ud1, vd1, eu, ev, v1, v1 - vd1,   # ev' = v' - vd', eq. (6)
            c, s, xe1, ye1, thx, thy, sx, sy, Y1, Y2)


def _gamma(kx, ky, lx, ly, ref, x, u1, v1, ud1, c, s, xe1, ye1, thx, thy, sx, sy, Y1, Y2):
    """Gamma of eq. (17) (reference jerk in its first two terms, see ERRATA), the part of
    ``vd'' = Gamma - ud r'``, eq. (16), that does not depend on tau_r."""
    _, _, _, u, v, r = x
    _, _, _, _, xd2, yd2, xd3, yd3 = ref
    xdd = u1 * c - v1 * s - (u * s + v * c) * r   # x'': eq. (1) differentiated, u', v' of (2)
    ydd = u1 * s + v1 * c + (u * c - v * s) * r   # y'': eq. (1) differentiated
    Y1d = kx * sx * (xdd - xd2 - 2.0 * (kx / lx) * thx * xe1 * xe1)   # Y1' (Y1 of eq. (17))
    Y2d = ky * sy * (ydd - yd2 - 2.0 * (ky / ly) * thy * ye1 * ye1)   # Y2' (Y2 of eq. (17))
    return (-xd3 * s + yd3 * c - xd2 * r * c - yd2 * r * s - ud1 * r   # Gamma, eq. (17)
            + Y1 * r * c + Y2 * r * s + Y1d * s - Y2d * c)


def surfaces(cfg: ControllerConfig, p: VehicleParams, ref: RefSample, x: State,
             eu_int: float, z: tuple[float, float] = (0.0, 0.0),
             gate: tuple[float, float] = (1.0, 1.0)) -> tuple[float, float]:
    """Sliding variables (S1, S2) of ``cfg.scheme`` at one state: TSMC eq. (18), eq. (19);
    FTSMC eq. (33), eq. (34); NTSMC eq. (44), eq. (45); or the linear SMC surfaces.
    ``z``, ``gate``: the current compensation's integral and body-axis gates (see
    :func:`kinematics`)."""
    k = cfg.kinematics
    zx, zy, gx, gy = _integral(k, ref, x, z, gate)
    kk = _kin(k.kx, k.ky, k.lx, k.ly, p, ref, x, zx, zy, gx, gy)
    eu, ev, ev1 = kk[4], kk[5], kk[7]
    g = cfg.gains
    if isinstance(g, TSMCGains):
        # S1 of eq. (18), S2 of eq. (19)
        return eu + g.beta1 * sig(eu_int, g.q1 / g.p1), ev1 + g.beta2 * sig(ev, g.q2 / g.p2)
    if isinstance(g, FTSMCGains):
        return (eu + g.alpha1 * eu_int + g.beta1 * sig(eu_int, g.q1 / g.p1),   # eq. (33)
                ev1 + g.alpha2 * ev + g.beta2 * sig(ev, g.q2 / g.p2))          # eq. (34)
    if isinstance(g, NTSMCGains):
        # S1 of eq. (44), S2 of eq. (45)
        return eu_int + g.c1 * sig(eu, g.p1 / g.q1), ev + g.c2 * sig(ev1, g.p2 / g.q2)
    assert isinstance(g, SMCGains)
    return eu + g.lambda1 * eu_int, ev1 + g.lambda2 * ev    # linear; not in the paper


LawFn = Callable[[RefSample, State, float, float], LawOutput]


def make_law(cfg: ControllerConfig, p: VehicleParams) -> LawFn:
    """Compile ``cfg`` and the nominal model ``p`` into a fast step function.

    The returned ``step(ref, state, eu_int, dt, zx=0, zy=0, pu=1, pv=1) -> LawOutput`` is
    pure: same inputs, same output; its only state is the integral ``eu_int`` passed in and
    returned advanced, and with current compensation (``cfg.kinematics.ki > 0``) the integral
    ``(zx, zy)`` with its body-axis gates ``pu, pv`` (module text); without, those are
    ignored.
    """
    g = cfg.gains
    kx, ky, lx, ly = cfg.kinematics.kx, cfg.kinematics.ky, cfg.kinematics.lx, cfg.kinematics.ly
    ki, zmax2 = cfg.kinematics.ki, cfg.kinematics.z_max_m_s ** 2
    comp = ki > 0.0
    floor = cfg.guards.singular_floor
    div_min = cfg.guards.divisor_min_m_s
    ud_min = cfg.guards.ud_min_m_s
    M1, M2, M3 = p.M1, p.M2, p.M3
    Xu, Yv, Nr = p.Xu_kg_s, p.Yv_kg_s, p.Nr_kg_m2_s
    a12, a13, a23 = p.a12, p.a13, p.a23
    phi = g.phi
    W1, W2 = g.W1, g.W2
    if isinstance(g, TSMCGains | FTSMCGains):
        scheme = 0
        al1 = g.alpha1 if isinstance(g, FTSMCGains) else 0.0
        al2 = g.alpha2 if isinstance(g, FTSMCGains) else 0.0
        b1, b2 = g.beta1, g.beta2
        ga1, ga2 = g.q1 / g.p1, g.q2 / g.p2
    elif isinstance(g, NTSMCGains):
        scheme = 1
        c1, c2 = g.c1, g.c2
        r1, r2 = g.p1 / g.q1, g.p2 / g.q2          # p/q in (1, 2), eq. (44), eq. (45)
        k1, k2 = (g.q1 / g.p1) / c1, (g.q2 / g.p2) / c2   # (q/p)/c of eq. (48), eq. (49)
        e1, e2 = 2.0 - r1, 2.0 - r2                # 2 - p/q of eq. (48), eq. (49)
    else:
        scheme = 2
        lam1, lam2 = g.lambda1, g.lambda2

    def step(ref: RefSample, x: State, eu_int: float, dt: float, zx: float = 0.0,
             zy: float = 0.0, pu: float = 1.0, pv: float = 1.0) -> LawOutput:
        if not comp:
            zx = zy = 0.0
        if not isfinite(x[0] + x[1] + x[2] + x[3] + x[4] + x[5] + eu_int + zx + zy
                        + ref[0] + ref[1] + ref[2] + ref[3] + ref[4] + ref[5] + ref[6] + ref[7]):
            return LawOutput(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, eu_int,
                             LawStatus.NONFINITE_INPUT, "non-finite state or reference input",
                             zx if isfinite(zx) else 0.0, zy if isfinite(zy) else 0.0)
        if comp:
            cz, sz = cos(x[2]), sin(x[2])
            xe, ye = x[0] - ref[0], x[1] - ref[1]
            gx, gy = _z_rate(ki, pu, pv, cz, sz, xe, ye)
            zxn, zyn = zx + dt * gx, zy + dt * gy
            n2 = zxn * zxn + zyn * zyn
            if n2 > zmax2 and n2 > zx * zx + zy * zy:    # clamp: hold at |z| <= z_max
                gx = gy = 0.0
                zxn, zyn = zx, zy
            (ud, vd, ud1, vd1, eu, ev, v1, ev1, c, s, xe1, ye1, thx, thy, sx, sy, Y1,
             Y2) = _kin(kx, ky, lx, ly, p, ref, x, zx, zy, gx, gy)
        else:
            (ud, vd, ud1, vd1, eu, ev, v1, ev1,
             c, s, xe1, ye1, thx, thy, sx, sy, Y1, Y2) = _kin(kx, ky, lx, ly, p, ref, x)
            zxn = zyn = 0.0
        u, v, r = x[3], x[4], x[5]
        if scheme == 0:
            # TSMC/FTSMC: |x|**(gamma-1) is singular at 0; the base is floored (Guards).
            aeu = abs(eu_int)
            aev = abs(ev)
            # S1: TSMC eq. (18), FTSMC eq. (33) (al1 = 0 for TSMC)
            s1 = eu + al1 * eu_int + b1 * copysign(aeu ** ga1, eu_int)
            # S2: TSMC eq. (19), FTSMC eq. (34) (al2 = 0 for TSMC)
            s2 = ev1 + al2 * ev + b2 * copysign(aev ** ga2, ev)
            # alpha1 eu + beta1 (q1/p1) eu |eu~|^(q1/p1 - 1): TSMC eq. (24), FTSMC eq. (35)
            surge = al1 * eu + b1 * ga1 * eu * (aeu if aeu > floor else floor) ** (ga1 - 1.0)
            # alpha2 ev' + beta2 (q2/p2) ev' |ev|^(q2/p2 - 1): TSMC eq. (25), FTSMC eq. (36)
            sway = al2 * ev1 + b2 * ga2 * ev1 * (aev if aev > floor else floor) ** (ga2 - 1.0)
        elif scheme == 1:
            s1 = eu_int + c1 * copysign(abs(eu) ** r1, eu)      # NTSMC S1, eq. (44)
            s2 = ev + c2 * copysign(abs(ev1) ** r2, ev1)        # NTSMC S2, eq. (45)
            surge = k1 * copysign(abs(eu) ** e1, eu)            # (q1/p1)/c1 term, eq. (48)
            sway = k2 * copysign(abs(ev1) ** e2, ev1)           # (q2/p2)/c2 term, eq. (49)
        else:
            # SMC baseline (not in the paper): FTSMC without its terminal (beta) terms
            s1 = eu + lam1 * eu_int                             # as eq. (33), beta1 = 0
            s2 = ev1 + lam2 * ev                                # as eq. (34), beta2 = 0
            surge = lam1 * eu                                   # as eq. (35), beta1 = 0
            sway = lam2 * ev1                                   # as eq. (36), beta2 = 0
        # sat(S) of eq. (59) in place of sign(S) in eq. (22), eq. (23)
        z1 = s1 / phi
        z2 = s2 / phi
        sat1 = 1.0 if z1 > 1.0 else (-1.0 if z1 < -1.0 else z1)   # sat(S1), eq. (59)
        sat2 = 1.0 if z2 > 1.0 else (-1.0 if z2 < -1.0 else z2)   # sat(S2), eq. (59)
        # tau_u: TSMC eq. (24), FTSMC eq. (35), NTSMC eq. (48)
        tau_u = -Xu * u - a23 * v * r + (ud1 - surge - W1 * sat1) / M1
        if ud <= ud_min:
            return LawOutput(0.0, 0.0, s1, s2, eu, ev, ud, vd, eu_int, LawStatus.UD_NONPOSITIVE,
                             f"desired surge ud = {ud:.4g} m/s <= {ud_min:g} m/s "
                             "(the laws assume the vehicle moves forward)", zx, zy)
        den = M2 * a13 * u + ud    # the divisor of eq. (25), eq. (36), eq. (49) without M3
        if den < div_min:
            return LawOutput(0.0, 0.0, s1, s2, eu, ev, ud, vd, eu_int, LawStatus.DIVISOR_SMALL,
                             f"yaw-law divisor M2 a13 u + ud = {den:.4g} m/s < {div_min:g} m/s "
                             f"(u = {u:.4g} m/s, ud = {ud:.4g} m/s)", zx, zy)
        u1 = M1 * (Xu * u + a23 * v * r + tau_u)    # u' of eq. (2) with this tau_u
        gam = _gamma(kx, ky, lx, ly, ref, x, u1, v1, ud1, c, s, xe1, ye1, thx, thy, sx, sy,
                     Y1, Y2)                        # Gamma, eq. (17)
        if comp:    # Gamma's terms of the current compensation (module text)
            gx1, gy1 = _z_rate_dot(ki, pu, pv, cz, sz, r, xe, ye, xe1, ye1)
            gam += r * (c * gx + s * gy) + s * gx1 - c * gy1
        # tau_r: TSMC eq. (25), FTSMC eq. (36), NTSMC eq. (49)
        tau_r = -Nr * r - a12 * u * v + (M2 * (-Yv * v1 - a13 * u1 * r) + gam - sway
                                         - W2 * sat2) / (M3 * den)
        if not isfinite(tau_u + tau_r):
            return LawOutput(0.0, 0.0, s1, s2, eu, ev, ud, vd, eu_int,
                             LawStatus.NONFINITE_OUTPUT,
                             f"non-finite control (tau_u = {tau_u}, tau_r = {tau_r})", zx, zy)
        # eu~ of eq. (18) advanced by forward Euler
        return LawOutput(tau_u, tau_r, s1, s2, eu, ev, ud, vd, eu_int + dt * eu,
                         LawStatus.OK, "", zxn, zyn)

    return step


def law_step(cfg: ControllerConfig, p: VehicleParams, ref: RefSample, x: State,
             eu_int: float, dt: float, z: tuple[float, float] = (0.0, 0.0),
             gate: tuple[float, float] = (1.0, 1.0)) -> LawOutput:
    """One step of ``cfg.scheme`` (convenience form of :func:`make_law`, slower)."""
    return make_law(cfg, p)(ref, x, eu_int, dt, z[0], z[1], gate[0], gate[1])
