"""Actuator transport between autopilot and sim: HIL_ACTUATOR_CONTROLS channel mapping.

The common dialect's HIL_ACTUATOR_CONTROLS carries 16 normalised controls in [-1, 1].
This project uses two of them, with fixed full-scale values shared by both processes so
that no vehicle setting can make them disagree:

=======  ==========================  ======================================
channel  quantity                    scaling
=======  ==========================  ======================================
0        surge force tau_u           tau_u_N  = controls[0] * 2000 N
1        yaw moment tau_r            tau_r_Nm = controls[1] * 1000 N m
2..15    unused                      sent as 0
=======  ==========================  ======================================

Values are clipped to [-1, 1] by the sender; the simulator then applies the vehicle's own
actuator limits (``tau_u_max_N``, ``tau_r_max_Nm``). ``time_usec`` is the sim time of the
state the command answers (lockstep matches on it); ``flags`` has
HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP (1) set.
"""

from __future__ import annotations

from math import isfinite

TAU_U_FULL_SCALE_N = 2000.0
TAU_R_FULL_SCALE_NM = 1000.0
FLAG_LOCKSTEP = 1


def _clip1(x: float) -> float:
    return 1.0 if x > 1.0 else (-1.0 if x < -1.0 else x)


def encode_controls(tau_u_N: float, tau_r_Nm: float) -> list[float]:
    """Controls array for HIL_ACTUATOR_CONTROLS (non-finite input becomes 0)."""
    cu = tau_u_N / TAU_U_FULL_SCALE_N if isfinite(tau_u_N) else 0.0
    cr = tau_r_Nm / TAU_R_FULL_SCALE_NM if isfinite(tau_r_Nm) else 0.0
    return [_clip1(cu), _clip1(cr)] + [0.0] * 14


def decode_controls(controls) -> tuple[float, float, bool]:
    """(tau_u_N, tau_r_Nm, ok) from a received controls array; non-finite -> (0, 0, False)."""
    cu, cr = float(controls[0]), float(controls[1])
    if not (isfinite(cu) and isfinite(cr)):
        return 0.0, 0.0, False
    return _clip1(cu) * TAU_U_FULL_SCALE_N, _clip1(cr) * TAU_R_FULL_SCALE_NM, True


def sim_time_usec(t_s: float) -> int:
    """Sim time in whole microseconds, the lockstep key."""
    return int(round(t_s * 1e6))
