"""Safe fallback law used when a sliding-mode law reports an assumption failure.

A model-based heading and speed controller that needs no ``ud > 0`` and has no singular
terms: it points the vehicle at the reference position (or along the reference velocity
when within ``capture_m``) and holds a modest forward speed, so the vehicle keeps moving
forward and the sliding-mode law can take over again once its assumptions hold.

    r'_des = -wn^2 wrap(psi - psi_d) - 2 zeta wn r
    tau_r  = r'_des / M3 - Nr r - a12 u v                  (inverts eq. (2), yaw)
    tau_u  = k_u (u_d - u) / M1 - Xu u - a23 v r          (inverts eq. (2), surge)
"""

from __future__ import annotations

from dataclasses import dataclass
from math import atan2, hypot, pi

from autopilot.control.reference import RefSample
from autopilot.model.vehicle import VehicleParams
from autopilot.validation import require_positive


@dataclass(frozen=True)
class FallbackGains:
    """Gains of the fallback: speed (m/s), heading natural frequency (rad/s) and damping,
    surge speed-loop gain (1/s), capture distance (m)."""

    speed_m_s: float = 0.5
    wn_rad_s: float = 0.6
    zeta: float = 1.0
    k_u: float = 0.5
    capture_m: float = 1.0

    def __post_init__(self) -> None:
        require_positive(self, "speed_m_s", "wn_rad_s", "zeta", "k_u", "capture_m")


def _wrap(a: float) -> float:
    return (a + pi) % (2.0 * pi) - pi


def fallback_step(g: FallbackGains, p: VehicleParams, ref: RefSample,
                  x: tuple[float, ...]) -> tuple[float, float]:
    """Fallback controls (tau_u N, tau_r N m) at state ``x`` towards reference ``ref``."""
    px, py, psi, u, v, r = x
    dx, dy = ref.xd - px, ref.yd - py
    if hypot(dx, dy) > g.capture_m:
        psi_d = atan2(dy, dx)
    else:
        psi_d = atan2(ref.yd1, ref.xd1) if hypot(ref.xd1, ref.yd1) > 1e-6 else psi
    e = _wrap(psi - psi_d)
    r_dot = -g.wn_rad_s ** 2 * e - 2.0 * g.zeta * g.wn_rad_s * r   # not in the paper
    tau_r = r_dot / p.M3 - p.Nr_kg_m2_s * r - p.a12 * u * v   # r' = r_dot in eq. (2)
    tau_u = g.k_u * (g.speed_m_s - u) / p.M1 - p.Xu_kg_s * u - p.a23 * v * r   # u' in eq. (2)
    return tau_u, tau_r
