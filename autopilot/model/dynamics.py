"""Horizontal-plane equations of motion of the REMUS AUV, paper eq. (1) and eq. (2).

State ``x = (x, y, psi, u, v, r)``: north and east position (m) in the earth-fixed NED frame,
yaw (rad, from north towards east), body surge and sway velocity (m/s), yaw rate (rad/s).
Inputs: surge force ``tau_u`` (N) and yaw moment ``tau_r`` (N m). This single implementation
is the controller's nominal model and the simulator's truth model.

Plain floats and tuples are used on purpose: the functions run several hundred thousand
times per simulated minute, and scalar ``math`` is several times faster than NumPy here.
:func:`body_accelerations` is plain arithmetic on its arguments, so the same function also
evaluates eq. (2) on numpy arrays of states and coefficients at once (the identification's
batched output-error simulation, :mod:`experiments.identify.fit`): it reads only the
:class:`Coefficients` of its parameter object.
"""

from __future__ import annotations

from math import cos, sin
from typing import Protocol

from autopilot.model.vehicle import VehicleParams

State = tuple[float, float, float, float, float, float]


class Coefficients(Protocol):
    """What eq. (2) reads of a model (:class:`VehicleParams` has them all)."""

    @property
    def M1(self) -> float: ...
    @property
    def M2(self) -> float: ...
    @property
    def M3(self) -> float: ...
    @property
    def Xu_kg_s(self) -> float: ...
    @property
    def Yv_kg_s(self) -> float: ...
    @property
    def Nr_kg_m2_s(self) -> float: ...
    @property
    def a12(self) -> float: ...
    @property
    def a13(self) -> float: ...
    @property
    def a23(self) -> float: ...


def body_accelerations(
    u: float, v: float, r: float, tau_u: float, tau_r: float, p: Coefficients
) -> tuple[float, float, float]:
    """Body accelerations ``(u', v', r')`` of paper eq. (2).

    u' = M1 (Xu u + a23 v r + tau_u)     eq. (2)
    v' = M2 (Yv v + a13 u r)             eq. (2)
    r' = M3 (Nr r + a12 u v + tau_r)     eq. (2)

    Units: m/s^2, m/s^2, rad/s^2.
    """
    return (
        p.M1 * (p.Xu_kg_s * u + p.a23 * v * r + tau_u),          # u', eq. (2)
        p.M2 * (p.Yv_kg_s * v + p.a13 * u * r),                  # v', eq. (2)
        p.M3 * (p.Nr_kg_m2_s * r + p.a12 * u * v + tau_r),       # r', eq. (2)
    )


def state_derivative(
    state: State,
    tau_u: float,
    tau_r: float,
    p: VehicleParams,
    d1: float = 0.0,
    d2: float = 0.0,
) -> State:
    """Time derivative of the state, paper eq. (1) and eq. (2), with the disturbances of
    eq. (61) (the cases of eq. (62), eq. (63), eq. (64) are in the simulator).

    ``d1`` (m/s^2) is added to u' and ``d2`` (rad/s^2) to r' (the paper's M6, a16, a26 in
    eq. (61) read as M3, a13, a23).
    """
    _, _, psi, u, v, r = state
    c, s = cos(psi), sin(psi)
    return (
        u * c - v * s,                                           # x', eq. (1), eq. (61)
        u * s + v * c,                                           # y', eq. (1), eq. (61)
        r,                                                       # psi', eq. (1), eq. (61)
        p.M1 * (p.Xu_kg_s * u + p.a23 * v * r + tau_u) + d1,     # u' + d1, eq. (61)
        p.M2 * (p.Yv_kg_s * v + p.a13 * u * r),                  # v', eq. (2), eq. (61)
        p.M3 * (p.Nr_kg_m2_s * r + p.a12 * u * v + tau_r) + d2,  # r' + d2, eq. (61)
    )
