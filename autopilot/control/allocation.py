"""Control allocation: the laws' (tau_u, tau_r) to shaft-speed and rudder commands.

The laws (:mod:`autopilot.control.laws`) compute a surge force ``tau_u`` (N) and a yaw moment
``tau_r`` (N m) for the nominal model of paper eq. (2). A vehicle with an actuator model
(:class:`autopilot.model.actuators.ActuatorParams`) makes them with a propeller and a rudder;
:func:`allocate` inverts that model at the measured surge speed ``u`` and returns the wire
commands, what was demanded, what the commands achieve and whether either channel saturated.

Wire commands (HIL_ACTUATOR_CONTROLS ``controls[0]``, ``controls[1]``):

- ``shaft_cmd``: shaft speed as a fraction of its limit, in [-1, 1]; negative only when the
  actuator model allows reverse.
- ``rudder_cmd``: rudder angle as a fraction of its limit, in [-1, 1], signed so that a
  positive value gives a positive yaw moment (clockwise seen from above, towards starboard)
  at forward speed, whatever the vehicle's own rudder sign: ``delta = sign(N_delta)
  rudder_cmd delta_max``.

Surge. The thrust map ``T(n, u_a)`` (see :mod:`autopilot.model.actuators`) is a quadratic
``A n^2 + B n`` in n > 0 with ``A = (1 - t) Kn > 0`` and ``B = (1 - t) Ku u_a <= 0``. It falls
from 0 to ``-B^2/(4A)`` on ``0 < n < n_v = -B/(2A)`` (the propeller brakes at advance ratios
beyond zero thrust) and rises after. Allocation uses the rising branch ``[n_v, n_max]``, on
which T is continuous and increasing, so the command is a continuous monotone function of
the demand::

    n = (-B + sqrt(B^2 + 4 A tau_u)) / (2 A)        T(n_v) <= tau_u <= T(n_max)

Below ``T(n_v)``: ``n_v`` (saturated low) or, when reverse is allowed, the reverse branch
``n = -sqrt(-tau_u / A)`` down to ``-n_max``. At rest ``B = 0`` and ``n_v = 0``.

Yaw. The rudder's authority at surge speed ``u`` is ``tau_r_max = |N_delta| u^2 delta_max``;
``rudder_cmd = tau_r / tau_r_max`` clipped to [-1, 1]. The demand is compared with the
authority before any division, so ``u = 0`` (no authority) saturates the command in the
demand's direction and never divides by zero.

Saturation is explicit: each channel reports :class:`Saturation` HIGH (demand above what the
actuator can give at this speed), LOW (below) or NONE, and the achieved force is the actuator
model's at the command. :func:`conditional_integration` uses the surge flag to keep the laws'
integral eu~ from winding up. No field of the result is ever NaN or inf: a non-finite input
gives zero commands with a status other than OK and a reason, as the laws do.
"""

from __future__ import annotations

from enum import IntEnum
from math import isfinite, sqrt
from typing import NamedTuple

from autopilot.jit import kernel, kernel_params, warm
from autopilot.model.actuators import ActuatorParams


class Saturation(IntEnum):
    """Which side of the achievable range a demand fell on."""

    LOW = -1
    NONE = 0
    HIGH = 1


class AllocationStatus(IntEnum):
    """Outcome of one allocation. Anything but ``OK`` comes with zero commands."""

    OK = 0
    NONFINITE_INPUT = 1
    NONFINITE_OUTPUT = 2


class Allocation(NamedTuple):
    """Result of :func:`allocate`.

    shaft_cmd, rudder_cmd : wire commands, fractions of the limits in [-1, 1] (module doc).
    shaft_speed_rps (rev/s), rudder_angle_rad (rad, the vehicle's own sign): the same commands.
    tau_u_demand_N, tau_r_demand_Nm : what the law asked for (0 if it was not finite).
    tau_u_N, tau_r_Nm : what the commands give according to the actuator model.
    tau_u_min_N, tau_u_max_N : achievable surge force range at this speed.
    tau_r_max_Nm : rudder authority at this speed (the range is symmetric).
    surge_saturation, yaw_saturation : :class:`Saturation` of each channel.
    status, reason : :class:`AllocationStatus` and, when not OK, why.
    """

    shaft_cmd: float
    rudder_cmd: float
    shaft_speed_rps: float
    rudder_angle_rad: float
    tau_u_demand_N: float
    tau_r_demand_Nm: float
    tau_u_N: float
    tau_r_Nm: float
    tau_u_min_N: float
    tau_u_max_N: float
    tau_r_max_Nm: float
    surge_saturation: Saturation
    yaw_saturation: Saturation
    status: AllocationStatus
    reason: str


def _zero(tau_u: float, tau_r: float, status: AllocationStatus, reason: str) -> Allocation:
    tu = tau_u if isfinite(tau_u) else 0.0
    tr = tau_r if isfinite(tau_r) else 0.0
    return Allocation(0.0, 0.0, 0.0, 0.0, tu, tr, 0.0, 0.0, 0.0, 0.0, 0.0,
                      Saturation.NONE, Saturation.NONE, status, reason)


# The kernels take the actuator model as ``A = ActuatorParams.kernel_params``
# (autopilot.model.actuators.allocation_params): (1 - t, Kn, Ku, 1 - w, n_max, reverse,
# N_delta, rudder_max).

@kernel
def _thrust(A, n, u):
    """:meth:`ActuatorParams.thrust_N` on the kernel parameters (same operations)."""
    if n > 0.0:
        return A[0] * n * (A[1] * n + A[2] * (A[3] * (u if u > 0.0 else 0.0)))
    return A[0] * A[1] * n * -n if n < 0.0 else 0.0


@kernel
def _branch(A, u):
    """``(A, B, n_lo, n_hi)``: the thrust quadratic and the rising branch ``[n_lo, n_hi]``.

    If the advance speed is so high that T falls over the whole forward range
    (``n_v >= n_max``, far beyond a REMUS's speed) the branch shrinks to ``n = 0``, ``T = 0``.
    """
    a = A[0] * A[1]
    b = A[0] * A[2] * (A[3] * (u if u > 0.0 else 0.0))
    n_v = -b / (2.0 * a) if b < 0.0 else 0.0
    if n_v < A[4]:
        return a, b, n_v, A[4]
    return a, b, 0.0, 0.0


@kernel
def _range(A, u):
    """``(T_min, T_max)`` of :func:`thrust_range_N` on the kernel parameters."""
    _, _, n_lo, n_hi = _branch(A, u)
    t_max = _thrust(A, n_hi, u)
    if A[5] != 0.0:
        return _thrust(A, -A[4], u), t_max
    return _thrust(A, n_lo, u), t_max


def thrust_range_N(act: ActuatorParams, u_m_s: float) -> tuple[float, float]:
    """Achievable thrust ``(T_min, T_max)`` (N) at surge speed ``u_m_s`` (module doc).

    ``T_max = T(n_max)``; ``T_min`` is ``T(n_v)`` (braking on the rising branch's low end),
    or ``T(-n_max)`` when reverse is allowed.
    """
    return _range(act.kernel_params, float(u_m_s))


@kernel
def _shaft(A, tau_u, u):
    """Shaft speed (rev/s) for the thrust ``tau_u`` (N) at surge speed ``u``, and saturation
    (-1, 0, 1: :class:`Saturation`)."""
    a, b, n_lo, n_hi = _branch(A, u)
    if tau_u > _thrust(A, n_hi, u):
        return n_hi, 1
    if tau_u >= _thrust(A, n_lo, u):
        disc = b * b + 4.0 * a * tau_u
        n = (-b + sqrt(disc if disc > 0.0 else 0.0)) / (2.0 * a)
        # Rounding can leave n a hair outside the branch.
        return min(max(n, n_lo), n_hi), 0
    n_max = A[4]
    if A[5] == 0.0:
        return n_lo, -1
    if tau_u < _thrust(A, -n_max, u):
        return -n_max, -1
    return max(-sqrt(-tau_u / a), -n_max), 0


@kernel
def allocation_kernel(A, tau_u_N, tau_r_Nm, u_m_s):
    """The arithmetic of :func:`allocate` on plain numbers: the fields of
    :class:`Allocation` up to the flags, then the saturations (-1, 0, 1) and the
    :class:`AllocationStatus` number (on anything but OK the caller makes zero commands)."""
    if not (isfinite(tau_u_N) and isfinite(tau_r_Nm) and isfinite(u_m_s)):
        return (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0, 0, 1)
    n, sat_u = _shaft(A, tau_u_N, u_m_s)
    t_min, t_max = _range(A, u_m_s)
    shaft_cmd = n / A[4]
    tau_u = _thrust(A, n, u_m_s)
    n_delta, d_max = A[6], A[7]
    authority = abs(n_delta) * u_m_s * u_m_s * d_max
    if tau_r_Nm > authority:
        rudder_cmd, sat_r = 1.0, 1
    elif tau_r_Nm < -authority:
        rudder_cmd, sat_r = -1.0, -1
    else:
        # |tau_r| <= authority here, so authority == 0 only with tau_r == 0.
        rudder_cmd = tau_r_Nm / authority if authority > 0.0 else 0.0
        sat_r = 0
    sign = 1.0 if n_delta > 0 else -1.0
    delta = sign * rudder_cmd * d_max
    tau_r = n_delta * u_m_s * u_m_s * delta          # ActuatorParams.rudder_moment_Nm
    # (one sum: NaN or inf in any term makes it non-finite)
    status = 0 if isfinite(shaft_cmd + rudder_cmd + n + delta + tau_u + tau_r + t_min + t_max
                           + authority) else 2
    return (shaft_cmd, rudder_cmd, n, delta, tau_u_N, tau_r_Nm, tau_u, tau_r, t_min, t_max,
            authority, sat_u, sat_r, status)


warm(allocation_kernel, kernel_params((1.0,) * 8), 1.0, 0.1, 1.0)   # the loop's types

_SATURATION = (Saturation.NONE, Saturation.HIGH, Saturation.LOW)   # indexed by -1, 0, 1


def allocate(act: ActuatorParams, tau_u_N: float, tau_r_Nm: float, u_m_s: float) -> Allocation:
    """Shaft and rudder commands that make ``(tau_u_N, tau_r_Nm)`` at surge speed ``u_m_s``.

    Parameters
    ----------
    act : ActuatorParams
        The nominal actuator model.
    tau_u_N, tau_r_Nm : float
        Demanded surge force (N) and yaw moment (N m), e.g. a law's output.
    u_m_s : float
        Measured surge speed (m/s); the advance speed and the rudder's dynamic pressure
        follow from it (module doc).

    Returns
    -------
    Allocation
        Commands, demanded and achieved forces, achievable ranges and saturation flags.
        Inside the achievable ranges the achieved forces equal the demands (up to rounding);
        outside, the command is the limit on the demand's side. The arithmetic is
        :func:`allocation_kernel`'s (compiled when numba is installed).
    """
    # Plain floats: numpy scalars would warn on overflow instead of giving inf.
    tau_u_N, tau_r_Nm, u_m_s = float(tau_u_N), float(tau_r_Nm), float(u_m_s)
    o = allocation_kernel(act.kernel_params, tau_u_N, tau_r_Nm, u_m_s)
    status = o[13]
    if status == 0:
        return Allocation(o[0], o[1], o[2], o[3], o[4], o[5], o[6], o[7], o[8], o[9], o[10],
                          _SATURATION[o[11]], _SATURATION[o[12]], AllocationStatus.OK, "")
    if status == 1:
        return _zero(tau_u_N, tau_r_Nm, AllocationStatus.NONFINITE_INPUT,
                     f"non-finite input (tau_u = {tau_u_N}, tau_r = {tau_r_Nm}, u = {u_m_s})")
    return _zero(tau_u_N, tau_r_Nm, AllocationStatus.NONFINITE_OUTPUT,
                 f"non-finite allocation at u = {u_m_s} m/s (speed out of range)")


def conditional_integration(eu_int: float, eu_int_next: float, surge: Saturation) -> float:
    """The integral eu~ for the next step, held while integrating would deepen saturation.

    Conditional integration (anti-windup) for the surge integral of the laws, eqs. (18),
    (33), (44) and the SMC baseline: in every scheme the surface S1 increases with eu~
    (``b1 sig(eu~, q/p)``, ``a1 eu~``, ``eu~``, ``lambda1 eu~``) and ``tau_u`` contains
    ``-W1 sat(S1) / M1``, through which a growing eu~ lowers the demand and a shrinking one
    raises it.
    While the propeller saturates HIGH (demand above the achievable maximum, the vehicle too
    slow, eu < 0) a step that lowers eu~ would only push the demand further out of reach;
    likewise a step that raises eu~ while saturated LOW. Those steps are skipped; a step that
    leads back out of saturation, and every step when not saturated, is taken.

    Parameters
    ----------
    eu_int : float
        eu~ now (m).
    eu_int_next : float
        The law's proposal for the next step (``LawOutput.eu_int_next``, forward Euler).
    surge : Saturation
        ``Allocation.surge_saturation`` of the command made from this law step.

    Returns
    -------
    float
        ``eu_int`` (held) or ``eu_int_next``; ``eu_int`` too if the proposal is not finite.
    """
    step = eu_int_next - eu_int
    if not isfinite(step):
        return eu_int
    if (surge == Saturation.HIGH and step < 0.0) or (surge == Saturation.LOW and step > 0.0):
        return eu_int
    return eu_int_next


__all__ = [
    "Allocation",
    "AllocationStatus",
    "Saturation",
    "allocate",
    "conditional_integration",
    "thrust_range_N",
]
