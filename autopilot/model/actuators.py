"""Nominal actuator model of a REMUS: one rudder and one propeller, as the autopilot knows them.

This is what control allocation (:mod:`autopilot.control.allocation`) inverts. It is the
autopilot's belief about the vehicle, loaded from the optional ``actuators:`` section of a
vehicle YAML; the simulator's truth models keep their own, possibly different, actuators.

Rudder (yaw moment; Prestero 2001 eq. form ``N_uudr u^2 dr``)::

    N = N_delta u^2 delta          |delta| <= rudder_max

``N_delta`` carries the vehicle's own sign convention (Prestero: N_uudr = -6.15 kg/rad, a
positive rudder angle turns to port; Fossen 2021: positive turns to starboard). The wire
command is convention-free: :func:`autopilot.control.allocation.allocate` signs it so that a
positive command gives a positive (starboard) yaw moment at forward speed.

Propeller (thrust from shaft speed ``n`` in rev/s and advance speed ``u_a``)::

    u_a = (1 - w) max(u, 0)
    T   = (1 - t) (Kn n|n| + Ku |n| u_a)     n > 0
    T   = (1 - t)  Kn n|n|                   n <= 0 (reverse: advance speed ignored)

``Kn n^2 + Ku n u_a = rho D^4 n^2 K_T(J)`` with a linear open-water curve
``K_T(J) = K_T0 + (dK_T/dJ) J``, ``J = u_a/(n D)``: ``Kn = rho D^4 K_T0`` and
``Ku = rho D^3 dK_T/dJ`` (the linearised Wageningen curve of Fossen's REMUS 100, Handbook
2021 sec. 8.4 and his PythonVehicleSimulator ``remus100.py``, reverse branch included). With
``Ku = 0`` and ``t = w = 0`` it is the plain quadratic ``T = Kn n|n|``.

The first-order lag time constants are part of the nominal model (for prediction and
telemetry); allocation ignores them: it maps a demand to a command, not to a trajectory.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from autopilot.jit import floats, kernel_params
from autopilot.validation import fail, require_finite, require_positive

RUDDER_MAX_DEG_LIMIT = 45.0


def forward_thrust_N(k, kn, ku, n_rps, u_a):
    """Forward thrust ``k n (Kn n + Ku u_a)`` (N) of the module text (n > 0), the one formula
    :meth:`ActuatorParams.thrust_N` uses; plain arithmetic, so it also takes numpy arrays
    (the identification's batched simulation, :mod:`experiments.identify.fit`).
    ``k = 1 - t``, shaft speed ``n_rps`` (rev/s), advance speed ``u_a`` (m/s)."""
    return k * n_rps * (kn * n_rps + ku * u_a)


def rudder_moment(n_delta, u_m_s, delta_rad):
    """Yaw moment ``N_delta u^2 delta`` (N m), the one formula of
    :meth:`ActuatorParams.rudder_moment_Nm`; plain arithmetic (floats or numpy arrays)."""
    return n_delta * u_m_s * u_m_s * delta_rad


@dataclass(frozen=True)
class ActuatorParams:
    """Rudder and propeller of a vehicle, as the allocation needs them.

    Parameters
    ----------
    rudder_max_deg : float
        Rudder angle limit (deg), in (0, 45]: beyond 45 deg a flat-plate rudder has stalled and
        the linear lift of the model means nothing.
    rudder_N_delta_kg_rad : float
        Yaw-moment coefficient ``N_delta`` of ``N = N_delta u^2 delta`` (N m per (m/s)^2 per
        rad, i.e. kg/rad), signed in the vehicle's own rudder convention; non-zero.
    rudder_time_constant_s : float
        First-order lag of the rudder servo (s), >= 0 (0: none).
    shaft_speed_max_rpm : float
        Shaft speed limit (rpm), > 0.
    reverse_allowed : bool
        Whether the shaft may turn backwards (a REMUS normally does not).
    thrust_Kn_N_s2 : float
        ``Kn`` (N per (rev/s)^2), > 0.
    thrust_Ku_N_s2_m : float
        ``Ku`` (N per (rev/s) per (m/s)), <= 0: thrust falls as the advance speed rises.
    thrust_deduction : float
        Thrust deduction ``t``, in [0, 1).
    wake_fraction : float
        Wake fraction ``w``, in [0, 1).
    shaft_time_constant_s : float
        First-order lag of the shaft speed (s), >= 0 (0: none).
    """

    rudder_max_deg: float
    rudder_N_delta_kg_rad: float
    shaft_speed_max_rpm: float
    thrust_Kn_N_s2: float
    thrust_Ku_N_s2_m: float = 0.0
    thrust_deduction: float = 0.0
    wake_fraction: float = 0.0
    reverse_allowed: bool = False
    rudder_time_constant_s: float = 0.0
    shaft_time_constant_s: float = 0.0
    rudder_max_rad: float = field(init=False, repr=False)
    shaft_speed_max_rps: float = field(init=False, repr=False)
    kernel_params: Any = field(init=False, repr=False, compare=False)
    """The parameters of the allocation kernel (:func:`allocation_params`), built once."""

    def __post_init__(self) -> None:
        require_positive(self, "rudder_max_deg", "shaft_speed_max_rpm", "thrust_Kn_N_s2")
        require_finite(self, "rudder_N_delta_kg_rad", "thrust_Ku_N_s2_m", "thrust_deduction",
                       "wake_fraction", "rudder_time_constant_s", "shaft_time_constant_s")
        if self.rudder_max_deg > RUDDER_MAX_DEG_LIMIT:
            fail("rudder_max_deg", f"an angle in (0, {RUDDER_MAX_DEG_LIMIT:g}] deg",
                 self.rudder_max_deg)
        if self.rudder_N_delta_kg_rad == 0:
            fail("rudder_N_delta_kg_rad", "a non-zero coefficient (a rudder that turns)", 0.0)
        if self.thrust_Ku_N_s2_m > 0:
            fail("thrust_Ku_N_s2_m", "a value <= 0 (thrust falls with advance speed)",
                 self.thrust_Ku_N_s2_m)
        for name in ("thrust_deduction", "wake_fraction"):
            if not 0.0 <= getattr(self, name) < 1.0:
                fail(name, "a fraction in [0, 1)", getattr(self, name))
        for name in ("rudder_time_constant_s", "shaft_time_constant_s"):
            if getattr(self, name) < 0:
                fail(name, "a time constant >= 0 s", getattr(self, name))
        if not isinstance(self.reverse_allowed, bool):
            fail("reverse_allowed", "true or false", self.reverse_allowed)
        object.__setattr__(self, "rudder_max_rad", math.radians(self.rudder_max_deg))
        object.__setattr__(self, "shaft_speed_max_rps", self.shaft_speed_max_rpm / 60.0)
        object.__setattr__(self, "kernel_params", kernel_params(allocation_params(self)))

    def advance_speed_m_s(self, u_m_s: float) -> float:
        """Propeller advance speed ``u_a = (1 - w) max(u, 0)`` (m/s) from the surge speed.

        Going astern is treated as zero advance (bollard pull) rather than extrapolating the
        open-water curve to negative J.
        """
        return (1.0 - self.wake_fraction) * (u_m_s if u_m_s > 0.0 else 0.0)

    def thrust_N(self, n_rps: float, u_m_s: float) -> float:
        """Thrust (N) at shaft speed ``n_rps`` (rev/s) and surge speed ``u_m_s`` (module eq.)."""
        k = 1.0 - self.thrust_deduction
        if n_rps > 0.0:
            return forward_thrust_N(k, self.thrust_Kn_N_s2, self.thrust_Ku_N_s2_m, n_rps,
                                    self.advance_speed_m_s(u_m_s))
        return k * self.thrust_Kn_N_s2 * n_rps * -n_rps if n_rps < 0.0 else 0.0

    def rudder_moment_Nm(self, delta_rad: float, u_m_s: float) -> float:
        """Yaw moment ``N_delta u^2 delta`` (N m) of rudder angle ``delta_rad`` (rad)."""
        return rudder_moment(self.rudder_N_delta_kg_rad, u_m_s, delta_rad)


def allocation_params(act: ActuatorParams) -> tuple[float, ...]:
    """``(1 - t, Kn, Ku, 1 - w, n_max (rev/s), reverse (1 or 0), N_delta, rudder_max (rad))``:
    ``act`` as the allocation kernel (:func:`autopilot.control.allocation.allocation_kernel`)
    takes it."""
    return floats(1.0 - act.thrust_deduction, act.thrust_Kn_N_s2, act.thrust_Ku_N_s2_m,
                  1.0 - act.wake_fraction, act.shaft_speed_max_rps,
                  1.0 if act.reverse_allowed else 0.0, act.rudder_N_delta_kg_rad,
                  act.rudder_max_rad)


__all__ = ["RUDDER_MAX_DEG_LIMIT", "ActuatorParams", "allocation_params", "forward_thrust_N",
           "rudder_moment"]
