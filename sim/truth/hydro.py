"""State derivatives of the REMUS 100 truth models, horizontal plane, with actuators.

State ``(x, y, psi, u, v, r, delta, omega)``: north and east position (m), yaw (rad), body
surge and sway velocity over ground (m/s), yaw rate (rad/s), rudder angle (rad, in the
model's own sign convention) and propeller shaft speed (rad/s).

Hydrodynamics act on the velocity relative to the water, nu_r = nu - nu_c, with the
earth-fixed current (V_N, V_E) seen in the body frame as

    u_c = V_N cos(psi) + V_E sin(psi),    v_c = -V_N sin(psi) + V_E cos(psi).

Each model gives the relative acceleration nu_r' = M^-1 F(nu_r, delta, T); the ground
acceleration is nu' = nu_r' + nu_c' with nu_c' = R(psi)^T a_c + (r v_c, -r u_c), a_c the
current's earth-fixed acceleration (Fossen 2021 sec. 10.3, the relative-velocity form for an
irrotational current; exact for a neutrally buoyant body). Positions integrate the ground
velocity.

The derivatives are kernels (:mod:`autopilot.jit`): scalar floats and a coefficient tuple,
compiled with numba when it is installed; they run 16 times per 200 Hz step (RK4 x 4).
"""

from __future__ import annotations

from collections.abc import Callable
from math import cos, exp, pi, pow, sin, sqrt
from typing import Any

from autopilot.jit import floats, kernel, kernel_params
from sim.truth.params import TruthVehicle

Derivative = Callable[..., tuple[float, float, float, float, float, float, float, float]]
"""``f(psi, u, v, r, delta, omega, v_n, v_e, a_n, a_e, delta_c, omega_c) -> x'`` (8 floats).

``v_n, v_e`` (m/s) and ``a_n, a_e`` (m/s^2): the current's earth-fixed velocity and
acceleration at the stage time; ``delta_c`` (rad, model convention) and ``omega_c`` (rad/s):
the held actuator commands, already within their limits.
"""


@kernel
def crossflow_integrals(v: float, r: float, half_length: float) -> tuple[float, float]:
    """Strip-theory integrals I0 = int s|s| dx and I1 = int x s|s| dx over the hull.

    s = v + x r is the local cross-flow velocity at station x in [-l, l]: the strip-theory
    cross-flow drag of Fossen's ``crossFlowDrag`` (PythonVehicleSimulator ``gnc.py``; Fossen
    2021 ch. 6), integrated exactly rather than summed over 21 strips: as a polynomial where s
    keeps its sign, piecewise about x0 = -v/r where it changes.
    Units: m^3/s^2 and m^4/s^2.
    """
    lv = half_length
    rl = r * lv if r >= 0.0 else -r * lv
    if v >= rl or -v >= rl:
        # s keeps the sign of v over the hull: s|s| = sign(v) s^2.
        lv3 = pow(lv, 3.0)      # what lv**3 is in Python (libm pow), compiled or not
        i0 = 2.0 * lv * v * v + (2.0 / 3.0) * lv3 * r * r
        i1 = (4.0 / 3.0) * lv3 * v * r
        return (i0, i1) if v >= 0.0 else (-i0, -i1)
    x0 = -v / r
    p, q = lv - x0, lv + x0
    rr = r * (r if r >= 0.0 else -r)
    p3, q3 = p * p * p, q * q * q
    i0 = rr * (p3 - q3) / 3.0
    i1 = rr * ((p3 * p + q3 * q) / 4.0 + x0 * (p3 - q3) / 3.0)
    return i0, i1


PRESTERO, FOSSEN = 0, 1
"""Model numbers of :func:`derivative`."""


def make_derivative(truth: TruthVehicle) -> Derivative:
    """The state derivative of ``truth``: its model's kernel bound to its coefficients."""
    model, k = derivative_kernel(truth)
    fn = prestero_derivative if model == PRESTERO else fossen_derivative

    def f(psi, u, v, r, dl, w, vn, ve, an, ae, dlc, wc):
        return fn(k, psi, u, v, r, dl, w, vn, ve, an, ae, dlc, wc)

    return f


def derivative_kernel(truth: TruthVehicle) -> tuple[int, Any]:
    """``(model, coefficients)`` of :func:`derivative` for ``truth``: :data:`PRESTERO` or
    :data:`FOSSEN` and its coefficients (:func:`prestero_coefficients`,
    :func:`fossen_coefficients`), as a float array when kernels are compiled (an array
    argument costs a compiled call less than a tuple), else the tuple."""
    if truth.model == "prestero-2001":
        return PRESTERO, kernel_params(prestero_coefficients(truth))
    return FOSSEN, kernel_params(fossen_coefficients(truth))


@kernel
def derivative(model, k, psi, u, v, r, dl, w, vn, ve, an, ae, dlc, wc):
    """The state derivative of model number ``model`` (:func:`derivative_kernel`)."""
    if model == PRESTERO:
        return prestero_derivative(k, psi, u, v, r, dl, w, vn, ve, an, ae, dlc, wc)
    return fossen_derivative(k, psi, u, v, r, dl, w, vn, ve, an, ae, dlc, wc)


def rudder_yaw_moment_Nm(truth: TruthVehicle, u_r_m_s: float, delta_rad: float) -> float:
    """Yaw moment (N m) of the rudder at angle ``delta_rad`` (model convention), at relative
    surge speed ``u_r_m_s`` with no sway or yaw rate.

    Prestero: N_uudr u_r^2 delta. Fossen: x_r Y_r with Y_r = -1/2 rho u_r^2 A_r CL delta.
    """
    if truth.model == "prestero-2001":
        assert truth.prestero is not None     # TruthVehicle checks the model's section
        return truth.prestero.N_uudr_kg * u_r_m_s * u_r_m_s * delta_rad
    h = truth.fossen
    assert h is not None
    return -h.rudder_x_m * 0.5 * h.rho_kg_m3 * u_r_m_s * u_r_m_s * h.rudder_area_m2 \
        * h.rudder_cl_delta * delta_rad


def prestero_coefficients(truth: TruthVehicle) -> tuple[float, ...]:
    """The coefficient tuple of :func:`prestero_derivative` (see :class:`PresteroHydro`)."""
    h = truth.prestero
    # TruthVehicle checks on construction that the model's sections are there
    assert h is not None and truth.rudder is not None and truth.propeller is not None
    m = h.m_kg
    iu = 1.0 / (m - h.X_udot_kg)
    # Sway-yaw mass matrix [[m - Y_vdot, -Y_rdot], [-N_vdot, Iz - N_rdot]] and its inverse.
    a, b = m - h.Y_vdot_kg, -h.Y_rdot_kg_m
    c, d = -h.N_vdot_kg_m, h.Iz_kg_m2 - h.N_rdot_kg_m2
    det = a * d - b * c
    i11, i12, i21, i22 = d / det, -b / det, -c / det, a / det
    return floats(iu, i11, i12, i21, i22,
                  h.X_uu_kg_m, m + h.X_vr_kg, h.X_rr_kg_m,
                  h.Y_vv_kg_m, h.Y_rr_kg_m, h.Y_uv_kg_m, h.Y_ur_kg - m, h.Y_uudr_kg_m,
                  h.N_vv_kg, h.N_rr_kg_m2, h.N_uv_kg, h.N_ur_kg_m, h.N_uudr_kg,
                  1.0 / truth.rudder.time_constant_s, truth.rudder.rate_limit_rad_s,
                  1.0 / truth.propeller.time_constant_s,
                  truth.propeller.c_quad, truth.propeller.c_adv)


@kernel
def prestero_derivative(k, psi, u, v, r, dl, w, vn, ve, an, ae, dlc, wc):
    """Prestero (2001) horizontal-plane equations (see :class:`PresteroHydro`): the state
    derivative (8 floats) with the coefficients ``k`` of :func:`prestero_coefficients`."""
    iu, i11, i12, i21, i22 = k[0], k[1], k[2], k[3], k[4]
    xuu, xvr, xrr = k[5], k[6], k[7]
    yvv, yrr, yuv, yur, yd = k[8], k[9], k[10], k[11], k[12]
    nvv, nrr, nuv, nur, nd = k[13], k[14], k[15], k[16], k[17]
    k_rud, rate, k_prop, cq, ca = k[18], k[19], k[20], k[21], k[22]
    cp, sp = cos(psi), sin(psi)
    uc = vn * cp + ve * sp
    vc = ve * cp - vn * sp
    ur, vr = u - uc, v - vc
    thrust = (cq * w + ca * ur) * w if w > 0.0 else -cq * w * w
    avr = vr if vr >= 0.0 else -vr
    ar = r if r >= 0.0 else -r
    aur = ur if ur >= 0.0 else -ur
    uu = ur * ur
    fu = xuu * ur * aur + xvr * vr * r + xrr * r * r + thrust
    fv = yvv * vr * avr + yrr * r * ar + yuv * ur * vr + yur * ur * r + yd * uu * dl
    fr = nvv * vr * avr + nrr * r * ar + nuv * ur * vr + nur * ur * r + nd * uu * dl
    ddl = (dlc - dl) * k_rud
    if ddl > rate:
        ddl = rate
    elif ddl < -rate:
        ddl = -rate
    return (u * cp - v * sp, u * sp + v * cp, r,
            iu * fu + an * cp + ae * sp + r * vc,
            i11 * fv + i12 * fr + ae * cp - an * sp - r * uc,
            i21 * fv + i22 * fr,
            ddl, (wc - w) * k_prop)


def fossen_coefficients(truth: TruthVehicle) -> tuple[float, ...]:
    """The coefficient tuple of :func:`fossen_derivative` (see :class:`FossenHydro`)."""
    h = truth.fossen
    assert h is not None and truth.rudder is not None and truth.propeller is not None
    m = h.m_kg
    m11, m22, m66 = m + h.A11_kg, m + h.A22_kg, h.Iz_kg_m2 + h.A66_kg_m2
    b = 0.5 * h.diameter_m
    return floats(m, 1.0 / m11, 1.0 / m22, 1.0 / m66,
                  m11 / h.T_surge_s, m22 / h.T_sway_s, m66 / h.T_yaw_s,
                  h.damping_decay_s_m,
                  0.5 * h.rho_kg_m3 * h.cd_surge * pi * b * b,
                  0.5 * h.rho_kg_m3 * h.rudder_area_m2 * h.rudder_cl_delta,
                  h.rudder_x_m,
                  0.5 * h.rho_kg_m3 * h.diameter_m * h.crossflow_cd_2d,
                  0.5 * h.length_m,
                  1.0 / truth.rudder.time_constant_s, truth.rudder.rate_limit_rad_s,
                  1.0 / truth.propeller.time_constant_s,
                  truth.propeller.c_quad, truth.propeller.c_adv)


@kernel
def fossen_derivative(k, psi, u, v, r, dl, w, vn, ve, an, ae, dlc, wc):
    """Fossen (2021) REMUS 100 in surge, sway and yaw (see :class:`FossenHydro`): the state
    derivative (8 floats) with the coefficients ``k`` of :func:`fossen_coefficients`.

    M nu_r' = tau_prop + tau_rudder + tau_drag + tau_crossflow - C_RB(nu_r) nu_r - D nu_r,
    M = diag(m + A11, m + A22, Iz + A66); the added-mass Coriolis terms of these three
    degrees of freedom are zero in his code (the Munk moment is removed there).
    """
    m, im11, im22, im66, d11, d22, d66 = k[0], k[1], k[2], k[3], k[4], k[5], k[6]
    decay, kx, kr, xr, kcf, half = k[7], k[8], k[9], k[10], k[11], k[12]
    k_rud, rate, k_prop, cq, ca = k[13], k[14], k[15], k[16], k[17]
    cp, sp = cos(psi), sin(psi)
    uc = vn * cp + ve * sp
    vc = ve * cp - vn * sp
    ur, vr = u - uc, v - vc
    u2 = ur * ur + vr * vr
    ua = sqrt(u2)
    fade = exp(-decay * ua)
    thrust = (cq * w + ca * ur) * w if w > 0.0 else -cq * w * w
    lift = kr * u2 * dl
    i0, i1 = crossflow_integrals(vr, r, half)
    fx = thrust - lift * dl - kx * ua * ur - d11 * fade * ur + m * r * vr
    fy = -lift - kcf * i0 - d22 * fade * vr - m * r * ur
    fn = -xr * lift - kcf * i1 - d66 * r
    ddl = (dlc - dl) * k_rud
    if ddl > rate:
        ddl = rate
    elif ddl < -rate:
        ddl = -rate
    return (u * cp - v * sp, u * sp + v * cp, r,
            im11 * fx + an * cp + ae * sp + r * vc,
            im22 * fy + ae * cp - an * sp - r * uc,
            im66 * fn,
            ddl, (wc - w) * k_prop)


__all__ = ["FOSSEN", "PRESTERO", "Derivative", "crossflow_integrals", "derivative",
           "derivative_kernel", "fossen_coefficients",
           "fossen_derivative", "make_derivative", "prestero_coefficients",
           "prestero_derivative", "rudder_yaw_moment_Nm"]
