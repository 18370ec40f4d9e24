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

Sway channel (relative degree two in tau_r: it first appears in ``ev''``, below). ``ev''`` is
eq. (21) without its beta2 term, with ``vd'' = Gamma - ud r'`` of eq. (16); tau_r is
eq. (25), eq. (36), eq. (49)::

    ev'' = M2 (Yv v' + a13 u' r) - Gamma + (M2 a13 u + ud) M3 (Nr r + a12 u v + tau_r)
    tau_r = -Nr r - a12 u v
            + (M2 (-Yv v' - a13 u' r) + Gamma - [sway terms] - W2 sat(S2)) / (M3 (M2 a13 u + ud))

``u'`` in the sway channel is the model's surge acceleration, eq. (2), with the tau_u just
computed; ``v'`` is always the model's ``M2 (Yv v + a13 u r)``, eq. (2), from the measured
state.

Current compensation (not in the paper; ``KinematicGains.compensation``, off by default)
-----------------------------------------------------------------------------------
The vehicle measures its velocity over ground (a DVL in bottom lock); the hydrodynamics of
eq. (2) act on the velocity relative to the water. In a current the laws' model terms are
then wrong: a 0.3 m/s cross current is a 0.3 m/s sway the model reads as hydrodynamic
(``a12 u v``, ``Yv v``: about 10 N m of bogus yaw moment on a REMUS, three times its rudder),
and neither eq. (9) nor the sway surfaces have integral action to take up what remains. The
compensation estimates the earth-fixed current ``c = (cN, cE)`` (m/s) by integral action on
the position error and on the sway velocity error, and writes eq. (2) in the velocity
relative to the water, as the simulator's truth models do (irrotational current; Fossen 2021
sec. 10.3). With ``R = [[cs, -sn], [sn, cs]]`` (``cs, sn = cos psi, sin psi``), the body
position error ``(ebx, eby) = R^T (xe, ye)`` and ``ev`` of eq. (5)::

    c' = R (gu, gv),   gu = ki ebx (held, see below),   gv = pv (ki eby + kv ev)
    (uc, vc) = R^T c,  ur = u - uc,  vr = v - vc

An estimate short of the current lets the vehicle drift downstream of the reference and
sideways faster than desired, which grows the estimate in the current's direction; at rest
``c' = 0`` needs ``e = 0`` and ``ev = 0``. The ``kv`` term (integral action on ``ev``, as eu~
is on ``eu``) takes up a current within seconds of the start, the ``ki`` term the rest. The
desired velocities stay those of eq. (9) (over ground). The model's accelerations become
(``uc' = r vc + gu``, ``vc' = -r uc + gv``, and ``gv' = pv (ki (eby' - r ebx) + kv ev')``
with ``eby' = cs ye' - sn xe'``)::

    u'  = M1 (Xu ur + a23 vr r + tau_u) + r vc + gu
    v'  = M2 (Yv vr + a13 ur r) - r uc + gv
    v'' = M2 (Yv vr' + a13 ur' r) + (M2 a13 ur - uc) r' - r uc' + gv'

with ``ur' = u' - uc'``, ``vr' = v' - vc'``, ``ev' = v' - vd'`` and
``r' = M3 (Nr r + a12 ur vr + tau_r)``. The laws invert these exactly as they invert
eq. (2): ``ev1 = v' - vd'`` uses the ``v'`` above; the surge law (eq. (24), eq. (35),
eq. (48)) becomes ``tau_u = -Xu ur - a23 vr r + (ud' - [surge terms] - W1 sat(S1) - r vc -
gu) / M1``; in the yaw law (eq. (25), eq. (36), eq. (49)) ``ev'' = v'' - Gamma + ud r'``, so
its divisor becomes ``M3 (M2 a13 ur - uc + ud)`` and ::

    tau_r = -Nr r - a12 ur vr + (-M2 (Yv vr' + a13 ur' r) + r uc' - gv'
             + Gamma - [sway terms] - W2 sat(S2)) / (M3 (M2 a13 ur - uc + ud))

Gamma (eq. (17)) is unchanged; its ``x''``, ``y''`` are the accelerations over ground from
the ``u'``, ``v'`` above. With ``c = 0`` and ``c' = 0`` every term is the paper's.

Anti-windup (the caller passes the saturation of the previous step's command): along the
body x axis, conditional integration as for eu~: with the surge command saturated high
(``su = 1``) a step with ``gu < 0`` is held (``gu = 0``: a smaller ``uc`` would raise the
demand further), with it saturated low (``su = -1``) one with ``gu > 0``; a vehicle behind a
reference it cannot catch up with is not a current. Along the body y axis ``pv`` in {0, 1}
closes the integration for a step after the yaw command saturated. A step that would take
``|c|`` beyond ``current_max_m_s`` outwards holds (``c' = 0``, and ``gv' = 0`` with it).
With these decisions fixed over a step
these are the exact derivatives along the nominal trajectory in a current equal to the
estimate (tests/test_compensation.py checks the reaching dynamics by finite differences).
Forward Euler, ``c_next = c + dt c'``, as eu~. Off (or ``ki = kv = 0``) gives the paper's
laws to the bit (the estimate is ignored and stays 0).

A law never returns NaN or inf. When its assumptions break (non-finite input,
``ud <= ud_min``, ``M2 a13 u + ud < divisor_min``, non-finite result) it returns zero
controls with a :class:`LawStatus` other than ``OK`` and a reason; the caller reports it
with the time.
"""

from __future__ import annotations

from enum import IntEnum
from math import copysign, cos, isfinite, sin, tanh
from typing import NamedTuple, Protocol

from autopilot.control.gains import (
    ControllerConfig,
    FTSMCGains,
    KinematicGains,
    NTSMCGains,
    SMCGains,
    TSMCGains,
)
from autopilot.control.reference import RefSample
from autopilot.jit import floats, kernel, kernel_params, warm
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
    cx_next, cy_next (m/s): the current estimate (north, east) advanced by one step (0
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
    cx_next: float = 0.0
    cy_next: float = 0.0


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
               current: tuple[float, float] = (0.0, 0.0),
               gate: tuple[float, float] = (0.0, 1.0)) -> Kinematics:
    """Desired velocities ud, vd, eq. (9), their derivatives, eq. (15), and the errors of
    eq. (5) and eq. (6).

    ``ev1 = v' - vd'`` uses the model's ``v' = M2 (Yv v + a13 u r)``, eq. (2); with current
    compensation (``k.compensation``) the ``v'`` of the module text, with the estimate
    ``current`` (m/s, north and east) and the gates ``gate = (su, pv)``.
    """
    kk = _kin(k.kx, k.ky, k.lx, k.ly, p.M2, p.Yv_kg_s, p.a13, ref, x)
    if not (k.compensation and (k.ki > 0.0 or k.kv > 0.0)):
        return Kinematics(kk[0], kk[1], kk[2], kk[3], kk[4], kk[5], kk[6], kk[7])
    uc, vc, ur, vr, gu, gv, _, _ = _current(k.ki, k.kv, current[0], current[1], gate[0],
                                            gate[1], kk[8], kk[9], x, ref, kk[5])
    v1 = p.M2 * (p.Yv_kg_s * vr + p.a13 * ur * x[5]) - x[5] * uc + gv
    return Kinematics(kk[0], kk[1], kk[2], kk[3], kk[4], kk[5], v1, v1 - kk[3])


@kernel
def _current(ki, kv, cx, cy, su, pv, c, s, x, ref, ev):
    """Current terms of the module text: body current (uc, vc), relative velocity (ur, vr),
    body components (gu, gv) of the estimate's rate and the body position error (ebx, eby).
    ``su``: the previous surge saturation (-1, 0, 1), ``pv``: the body-y gate (0, 1)."""
    xe, ye = x[0] - ref[0], x[1] - ref[1]
    ebx = c * xe + s * ye
    eby = c * ye - s * xe
    uc = c * cx + s * cy
    vc = c * cy - s * cx
    gu = ki * ebx
    if su * gu < 0.0:           # would deepen the surge saturation: held
        gu = 0.0
    return uc, vc, x[3] - uc, x[4] - vc, gu, pv * (ki * eby + kv * ev), ebx, eby


@kernel
def _kin(kx, ky, lx, ly, M2, Yv, a13, ref, x):
    xp, yp, psi, u, v, r = x
    xd, yd, xd1, yd1, xd2, yd2, _, _ = ref
    c = cos(psi)
    s = sin(psi)
    xe1 = u * c - v * s - xd1                 # xe' of eq. (4) (x' of eq. (1))
    ye1 = u * s + v * c - yd1                 # ye' of eq. (4) (y' of eq. (1))
    thx = tanh(kx * (xp - xd) / lx)           # xe = x - xd, eq. (3); tanh of eq. (9)
    thy = tanh(ky * (yp - yd) / ly)           # ye = y - yd, eq. (3); tanh of eq. (9)
    chx = xd1 - lx * thx                      # xd' + lx tanh(-kx xe / lx), eq. (9)
    chy = yd1 - ly * thy                      # yd' + ly tanh(-ky ye / ly), eq. (9)
    ud = c * chx + s * chy                    # ud, eq. (9)
    vd = c * chy - s * chx                    # vd, eq. (9)
    sx = 1.0 - thx * thx                      # sech^2 = 1 - tanh^2 of eq. (15), eq. (17)
    sy = 1.0 - thy * thy                      # sech^2 of eq. (15), eq. (17)
    Y1 = kx * xe1 * sx                        # Y1 of eq. (17)
    Y2 = ky * ye1 * sy                        # Y2 of eq. (17)
    ax = xd2 - Y1                             # xd'' - Y1 of eq. (15)
    ay = yd2 - Y2                             # yd'' - Y2 of eq. (15)
    ud1 = r * vd + c * ax + s * ay            # ud', eq. (15)
    vd1 = c * ay - s * ax - r * ud            # vd', eq. (15)
    v1 = M2 * (Yv * v + a13 * u * r)          # v', eq. (2)
    eu = u - ud                               # eu, eq. (5)
    ev = v - vd                               # ev, eq. (5)
    return (ud, vd, ud1, vd1, eu, ev, v1, v1 - vd1,   # ev' = v' - vd', eq. (6)
            c, s, xe1, ye1, thx, thy, sx, sy, Y1, Y2)


@kernel
def _gamma(kx, ky, lx, ly, ref, x, u1, v1, ud1, c, s, xe1, ye1, thx, thy, sx, sy, Y1, Y2):
    """Gamma of eq. (17) (the reference jerk in its first two terms, corrected from the paper:
    docs/paper.md, deviations), the part of ``vd'' = Gamma - ud r'``, eq. (16), that does not
    depend on tau_r."""
    _, _, _, u, v, r = x
    _, _, _, _, xd2, yd2, xd3, yd3 = ref
    xdd = u1 * c - v1 * s - (u * s + v * c) * r   # x'': eq. (1) differentiated, u', v' of (2)
    ydd = u1 * s + v1 * c + (u * c - v * s) * r   # y'': eq. (1) differentiated
    Y1d = kx * sx * (xdd - xd2 - 2.0 * (kx / lx) * thx * xe1 * xe1)   # Y1' (Y1 of eq. (17))
    Y2d = ky * sy * (ydd - yd2 - 2.0 * (ky / ly) * thy * ye1 * ye1)   # Y2' (Y2 of eq. (17))
    return (-xd3 * s + yd3 * c - xd2 * r * c - yd2 * r * s - ud1 * r   # Gamma, eq. (17)
            + Y1 * r * c + Y2 * r * s + Y1d * s - Y2d * c)


def surfaces(cfg: ControllerConfig, p: VehicleParams, ref: RefSample, x: State,
             eu_int: float, current: tuple[float, float] = (0.0, 0.0),
             gate: tuple[float, float] = (0.0, 1.0)) -> tuple[float, float]:
    """Sliding variables (S1, S2) of ``cfg.scheme`` at one state: TSMC eq. (18), eq. (19);
    FTSMC eq. (33), eq. (34); NTSMC eq. (44), eq. (45); or the linear SMC surfaces.
    ``current``, ``gate``: the current compensation's estimate and gates (see
    :func:`kinematics`)."""
    kk = kinematics(cfg.kinematics, p, ref, x, current, gate)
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


class LawFn(Protocol):
    """A compiled law step (see :func:`make_law`)."""

    def __call__(self, ref: RefSample, x: State, eu_int: float, dt: float, cx: float = 0.0,
                 cy: float = 0.0, su: float = 0.0, pv: float = 1.0, /) -> LawOutput: ...


SCHEME_TERMINAL, SCHEME_NONSINGULAR, SCHEME_LINEAR = 0, 1, 2
"""Scheme numbers of :func:`law_kernel`: TSMC and FTSMC, NTSMC, SMC."""

_STATUSES = tuple(LawStatus)


def law_params(cfg: ControllerConfig, p: VehicleParams) -> tuple[float, ...]:
    """The parameter tuple of :func:`law_kernel`: ``cfg``'s gains and guards and the nominal
    model ``p``, flattened once (indices in :func:`law_kernel`)."""
    g = cfg.gains
    k = cfg.kinematics
    comp = k.compensation and (k.ki > 0.0 or k.kv > 0.0)
    if isinstance(g, TSMCGains | FTSMCGains):
        scheme = SCHEME_TERMINAL
        al1 = g.alpha1 if isinstance(g, FTSMCGains) else 0.0
        al2 = g.alpha2 if isinstance(g, FTSMCGains) else 0.0
        gains = (al1, al2, g.beta1, g.beta2, g.q1 / g.p1, g.q2 / g.p2, 0.0, 0.0)
    elif isinstance(g, NTSMCGains):
        scheme = SCHEME_NONSINGULAR
        r1, r2 = g.p1 / g.q1, g.p2 / g.q2          # p/q in (1, 2), eq. (44), eq. (45)
        gains = (g.c1, g.c2, r1, r2,
                 (g.q1 / g.p1) / g.c1, (g.q2 / g.p2) / g.c2,   # (q/p)/c of eq. (48), (49)
                 2.0 - r1, 2.0 - r2)                # 2 - p/q of eq. (48), eq. (49)
    else:
        scheme = SCHEME_LINEAR
        gains = (g.lambda1, g.lambda2, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    return floats(1.0 if comp else 0.0, scheme, k.kx, k.ky, k.lx, k.ly, k.ki, k.kv,
                  k.current_max_m_s ** 2, cfg.guards.singular_floor,
                  cfg.guards.divisor_min_m_s, cfg.guards.ud_min_m_s,
                  p.M1, p.M2, p.M3, p.Xu_kg_s, p.Yv_kg_s, p.Nr_kg_m2_s, p.a12, p.a13, p.a23,
                  g.phi, g.W1, g.W2, *gains)


@kernel
def law_kernel(P, ref, x, eu_int, dt, cx, cy, su, pv):
    """One law step on plain numbers: the body of :func:`make_law`'s ``step``.

    ``P``: :func:`law_params`. Returns ``(tau_u, tau_r, s1, s2, eu, ev, ud, vd, eu_int_next,
    status, cx_next, cy_next, aux1, aux2)``: the fields of :class:`LawOutput` but the
    reason, ``status`` the :class:`LawStatus` number, and what the reason quotes (the
    yaw-law divisor and 0 for DIVISOR_SMALL; tau_u and tau_r for NONFINITE_OUTPUT).
    """
    comp = P[0] != 0.0
    scheme = P[1]
    kx, ky, lx, ly, ki, kv, cmax2 = P[2], P[3], P[4], P[5], P[6], P[7], P[8]
    floor, div_min, ud_min = P[9], P[10], P[11]
    M1, M2, M3, Xu, Yv, Nr = P[12], P[13], P[14], P[15], P[16], P[17]
    a12, a13, a23 = P[18], P[19], P[20]
    phi, W1, W2 = P[21], P[22], P[23]
    if not comp:
        cx = cy = 0.0
    if not isfinite(x[0] + x[1] + x[2] + x[3] + x[4] + x[5] + eu_int + cx + cy
                    + ref[0] + ref[1] + ref[2] + ref[3] + ref[4] + ref[5] + ref[6] + ref[7]):
        return (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, eu_int, 1,
                cx if isfinite(cx) else 0.0, cy if isfinite(cy) else 0.0, 0.0, 0.0)
    (ud, vd, ud1, vd1, eu, ev, v1, ev1,
     c, s, xe1, ye1, thx, thy, sx, sy, Y1, Y2) = _kin(kx, ky, lx, ly, M2, Yv, a13, ref, x)
    u, v, r = x[3], x[4], x[5]
    cxn, cyn = cx, cy
    uc = vc = ur = vr = gu = gv = ebx = 0.0
    held = False
    if comp:    # current compensation (module text)
        uc, vc, ur, vr, gu, gv, ebx, eby = _current(ki, kv, cx, cy, su, pv, c, s, x, ref, ev)
        cxn, cyn = cx + dt * (c * gu - s * gv), cy + dt * (s * gu + c * gv)
        n2 = cxn * cxn + cyn * cyn
        held = n2 > cmax2 and n2 > cx * cx + cy * cy  # clamp: hold at |c| <= current_max
        if held:
            gu = gv = 0.0
            cxn, cyn = cx, cy
        v1 = M2 * (Yv * vr + a13 * ur * r) - r * uc + gv      # v' over ground
        ev1 = v1 - vd1
    if scheme == SCHEME_TERMINAL:
        al1, al2, b1, b2, ga1, ga2 = P[24], P[25], P[26], P[27], P[28], P[29]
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
    elif scheme == SCHEME_NONSINGULAR:
        c1, c2, r1, r2, k1, k2, e1, e2 = P[24], P[25], P[26], P[27], P[28], P[29], P[30], P[31]
        s1 = eu_int + c1 * copysign(abs(eu) ** r1, eu)      # NTSMC S1, eq. (44)
        s2 = ev + c2 * copysign(abs(ev1) ** r2, ev1)        # NTSMC S2, eq. (45)
        surge = k1 * copysign(abs(eu) ** e1, eu)            # (q1/p1)/c1 term, eq. (48)
        sway = k2 * copysign(abs(ev1) ** e2, ev1)           # (q2/p2)/c2 term, eq. (49)
    else:
        lam1, lam2 = P[24], P[25]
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
    if comp:
        tau_u = -Xu * ur - a23 * vr * r + (ud1 - surge - W1 * sat1 - r * vc - gu) / M1
    else:
        tau_u = -Xu * u - a23 * v * r + (ud1 - surge - W1 * sat1) / M1
    if ud <= ud_min:
        return (0.0, 0.0, s1, s2, eu, ev, ud, vd, eu_int, 2, cx, cy, 0.0, 0.0)
    if comp:
        den = M2 * a13 * ur - uc + ud     # the yaw law's divisor with the current
    else:
        den = M2 * a13 * u + ud    # the divisor of eq. (25), eq. (36), eq. (49) without M3
    if den < div_min:
        return (0.0, 0.0, s1, s2, eu, ev, ud, vd, eu_int, 3, cx, cy, den, 0.0)
    if comp:
        ur1 = M1 * (Xu * ur + a23 * vr * r + tau_u)      # ur'
        uc1 = r * vc + gu                                # uc'
        u1 = ur1 + uc1                                   # u' over ground
        vr1 = M2 * (Yv * vr + a13 * ur * r)              # vr'
        gv1 = 0.0 if held else pv * (ki * (c * ye1 - s * xe1 - r * ebx) + kv * ev1)
        gam = _gamma(kx, ky, lx, ly, ref, x, u1, v1, ud1, c, s, xe1, ye1, thx, thy, sx,
                     sy, Y1, Y2)                         # Gamma, eq. (17)
        tau_r = -Nr * r - a12 * ur * vr + (
            -M2 * (Yv * vr1 + a13 * ur1 * r) + r * uc1 - gv1
            + gam - sway - W2 * sat2) / (M3 * den)
    else:
        u1 = M1 * (Xu * u + a23 * v * r + tau_u)    # u' of eq. (2) with this tau_u
        gam = _gamma(kx, ky, lx, ly, ref, x, u1, v1, ud1, c, s, xe1, ye1, thx, thy, sx,
                     sy, Y1, Y2)                    # Gamma, eq. (17)
        # tau_r: TSMC eq. (25), FTSMC eq. (36), NTSMC eq. (49)
        tau_r = -Nr * r - a12 * u * v + (M2 * (-Yv * v1 - a13 * u1 * r) + gam - sway
                                         - W2 * sat2) / (M3 * den)
    if not isfinite(tau_u + tau_r):
        return (0.0, 0.0, s1, s2, eu, ev, ud, vd, eu_int, 4, cx, cy, tau_u, tau_r)
    # eu~ of eq. (18) advanced by forward Euler
    return (tau_u, tau_r, s1, s2, eu, ev, ud, vd, eu_int + dt * eu, 0, cxn, cyn, 0.0, 0.0)


# the types the loop passes (parameters all 1: no division by zero)
warm(law_kernel, kernel_params((1.0,) * 32), (0.0,) * 8, (0.0,) * 6, 0.0, 0.005, 0.0, 0.0,
     0.0, 1.0)


def make_law(cfg: ControllerConfig, p: VehicleParams) -> LawFn:
    """Compile ``cfg`` and the nominal model ``p`` into a fast step function.

    The returned ``step(ref, state, eu_int, dt, cx=0, cy=0, su=0, pv=1) -> LawOutput`` is
    pure: same inputs, same output; its only state is the integral ``eu_int`` passed in and
    returned advanced, and with current compensation (``cfg.kinematics.compensation``) the
    current estimate ``(cx, cy)`` with its anti-windup gates ``su, pv`` (module text);
    without, those are ignored. The arithmetic is :func:`law_kernel`'s (compiled when numba
    is installed, :mod:`autopilot.jit`).
    """
    P = kernel_params(law_params(cfg, p))
    ud_min = cfg.guards.ud_min_m_s
    div_min = cfg.guards.divisor_min_m_s
    statuses = _STATUSES
    fn = law_kernel
    comp = P[0] != 0.0               # law_params: the compensation flies

    def step(ref: RefSample, x: State, eu_int: float, dt: float, cx: float = 0.0,
             cy: float = 0.0, su: float = 0.0, pv: float = 1.0) -> LawOutput:
        # plain tuples: a compiled call types a tuple of floats far faster than a NamedTuple
        o = fn(P, tuple(ref), x if type(x) is tuple else tuple(x), float(eu_int), dt, cx, cy,
               su, pv)
        code = o[9]
        if code == 0:
            return LawOutput(o[0], o[1], o[2], o[3], o[4], o[5], o[6], o[7], o[8],
                             LawStatus.OK, "", o[10], o[11])
        if code == 1:
            reason = "non-finite state or reference input"
        elif code == 2:
            reason = (f"desired surge ud = {o[6]:.4g} m/s <= {ud_min:g} m/s "
                      "(the laws assume the vehicle moves forward)")
        elif code == 3 and comp:
            uc = cos(x[2]) * cx + sin(x[2]) * cy
            reason = (f"yaw-law divisor M2 a13 ur - uc + ud = {o[12]:.4g} m/s < {div_min:g} "
                      f"m/s (u = {x[3]:.4g} m/s, current estimate along the body x axis uc = "
                      f"{uc:.4g} m/s, ur = u - uc, ud = {o[6]:.4g} m/s)")
        elif code == 3:
            reason = (f"yaw-law divisor M2 a13 u + ud = {o[12]:.4g} m/s < {div_min:g} m/s "
                      f"(u = {x[3]:.4g} m/s, ud = {o[6]:.4g} m/s)")
        else:
            reason = f"non-finite control (tau_u = {o[12]}, tau_r = {o[13]})"
        return LawOutput(o[0], o[1], o[2], o[3], o[4], o[5], o[6], o[7], o[8],
                         statuses[code], reason, o[10], o[11])

    return step


def law_step(cfg: ControllerConfig, p: VehicleParams, ref: RefSample, x: State,
             eu_int: float, dt: float, current: tuple[float, float] = (0.0, 0.0),
             gate: tuple[float, float] = (0.0, 1.0)) -> LawOutput:
    """One step of ``cfg.scheme`` (convenience form of :func:`make_law`, slower)."""
    return make_law(cfg, p)(ref, x, eu_int, dt, current[0], current[1], gate[0], gate[1])
