"""The wire contract between autopilot and sim: commands, interface marker, actuator report.

Two kinds of vehicle share the network. A *force* vehicle (no ``actuators:`` section in its
file, e.g. ``remus100-paper``) takes the laws' surge force and yaw moment; an *actuator*
vehicle (``remus100-prestero-2001``, ``remus100-fossen-2021``) takes a propeller shaft
speed and a rudder angle, as a real REMUS autopilot sends them. Both ends use this module,
so that no vehicle setting can make them disagree.

Commands: HIL_ACTUATOR_CONTROLS (16 normalised controls in [-1, 1])
-------------------------------------------------------------------
=======  ========================================  ==========================================
channel  force vehicle                             actuator vehicle
=======  ========================================  ==========================================
0        surge force: tau_u_N = c0 * 2000 N         shaft speed command as a fraction of its
                                                   limit (-1..1; below 0 only where the
                                                   vehicle file allows reverse)
1        yaw moment: tau_r_Nm = c1 * 1000 N m       rudder angle command as a fraction of its
                                                   angle limit, signed so that a positive
                                                   value gives a positive yaw moment
                                                   (clockwise seen from above, towards
                                                   starboard) at forward speed
2..14    unused, sent as 0                         unused, sent as 0
15       interface marker 0.0 ("force")            interface marker 1.0 ("actuators")
=======  ========================================  ==========================================

Values are clipped to [-1, 1] and a non-finite value is sent as 0 by the sender; the sim
then applies its vehicle's own limits (force vehicles: ``tau_u_max_N``, ``tau_r_max_Nm``;
actuator vehicles: the clipping, lags and rate limit of :class:`sim.truth.ActuatorPlant`).
``time_usec`` is the sim time of the state the command answers (lockstep matches on it);
``flags`` has HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP (1) set. Autopilots written before the
marker existed send 0 in channel 15, i.e. "force": the encoding of force vehicles is
unchanged.

Interface check (both ends; a mismatched pairing is refused, never flown)
--------------------------------------------------------------------------
- The sim announces its vehicle's interface in its HEARTBEAT (MAV_TYPE_ONBOARD_CONTROLLER,
  system 250): ``custom_mode`` 0 = force, 1 = actuators (:func:`sim_custom_mode`). The
  autopilot refuses to arm while the sim's announced interface differs from its vehicle's;
  an actuator vehicle also waits for the announcement (a force vehicle may arm before it:
  that is the contract of sims older than the marker, whose HEARTBEAT says 0 anyway).
- The sim reads the marker of every command (:func:`controls_interface`) and refuses a
  command whose marker is not its own interface: it keeps its actuators at zero and says
  why in a STATUSTEXT. Both ends word the refusal with :func:`pairing_error`.

Actuator report: ACTUATOR_OUTPUT_STATUS from the sim (actuator vehicles only)
-----------------------------------------------------------------------------
Once per sim state of an actuator vehicle: ``time_usec`` the sim time of that state,
``active`` = 0b11, ``actuator[0]`` the actual shaft speed (rpm), ``actuator[1]`` the actual
rudder angle (deg, signed like the command: positive turns to starboard), the other 30
entries 0 (:func:`encode_actuator_status`, :func:`decode_actuator_status`). ``auv-gcs
analyze`` reads, reports and plots them when present.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from math import isfinite
from typing import Protocol

TAU_U_FULL_SCALE_N = 2000.0
TAU_R_FULL_SCALE_NM = 1000.0
FLAG_LOCKSTEP = 1

INTERFACE_FORCE = "force"
INTERFACE_ACTUATORS = "actuators"
INTERFACES = (INTERFACE_FORCE, INTERFACE_ACTUATORS)
INTERFACE_CHANNEL = 15
"""HIL_ACTUATOR_CONTROLS channel that carries the interface marker."""
_MARKER = {INTERFACE_FORCE: 0.0, INTERFACE_ACTUATORS: 1.0}
_CUSTOM_MODE = {INTERFACE_FORCE: 0, INTERFACE_ACTUATORS: 1}
_WHAT = {INTERFACE_FORCE: "force commands (surge force, yaw moment)",
         INTERFACE_ACTUATORS: "actuator commands (shaft speed, rudder angle)"}

ACTUATOR_SHAFT_RPM = 0
"""ACTUATOR_OUTPUT_STATUS index of the actual shaft speed (rpm)."""
ACTUATOR_RUDDER_DEG = 1
"""ACTUATOR_OUTPUT_STATUS index of the actual rudder angle (deg, positive: to starboard)."""
ACTUATOR_ACTIVE = (1 << ACTUATOR_SHAFT_RPM) | (1 << ACTUATOR_RUDDER_DEG)
ACTUATOR_STATUS_LEN = 32
RUDDER_DEG_BOUND = 90.0
"""A reported rudder angle beyond this is not an angle (rudder limits are <= 45 deg)."""
SHAFT_RPM_BOUND = 1e5
"""A reported shaft speed beyond this is not a shaft speed."""


class _HasActuators(Protocol):
    @property
    def actuators(self) -> object | None: ...


def _clip1(x: float) -> float:
    return 1.0 if x > 1.0 else (-1.0 if x < -1.0 else x)


def _finite_or_zero(x: float) -> float:
    x = float(x)
    return x if isfinite(x) else 0.0


def interface_of(vehicle: _HasActuators) -> str:
    """The wire interface of a nominal vehicle: "actuators" if its file has an
    ``actuators:`` section, else "force"."""
    return INTERFACE_ACTUATORS if vehicle.actuators is not None else INTERFACE_FORCE


# ------------------------------------------------------------------------- commands

def encode_controls(tau_u_N: float, tau_r_Nm: float) -> list[float]:
    """Controls of a force vehicle (non-finite input becomes 0; marker 0.0)."""
    cu = tau_u_N / TAU_U_FULL_SCALE_N if isfinite(tau_u_N) else 0.0
    cr = tau_r_Nm / TAU_R_FULL_SCALE_NM if isfinite(tau_r_Nm) else 0.0
    return [_clip1(cu), _clip1(cr)] + [0.0] * 14


def decode_controls(controls: Sequence[float]) -> tuple[float, float, bool]:
    """(tau_u_N, tau_r_Nm, ok) from a force vehicle's controls; non-finite -> (0, 0, False)."""
    cu, cr = float(controls[0]), float(controls[1])
    if not (isfinite(cu) and isfinite(cr)):
        return 0.0, 0.0, False
    return _clip1(cu) * TAU_U_FULL_SCALE_N, _clip1(cr) * TAU_R_FULL_SCALE_NM, True


def encode_actuator_controls(shaft_cmd: float, rudder_cmd: float) -> list[float]:
    """Controls of an actuator vehicle: shaft and rudder fractions clipped to [-1, 1] (a
    non-finite value becomes 0), marker 1.0 in channel 15."""
    out = [_clip1(_finite_or_zero(shaft_cmd)), _clip1(_finite_or_zero(rudder_cmd))]
    out += [0.0] * 13
    out.append(_MARKER[INTERFACE_ACTUATORS])
    return out


def decode_actuator_controls(controls: Sequence[float]) -> tuple[float, float, bool]:
    """(shaft_cmd, rudder_cmd, ok) from an actuator vehicle's controls (fractions clipped
    to [-1, 1]); non-finite -> (0, 0, False). The marker is checked apart
    (:func:`controls_interface`)."""
    cs, cr = float(controls[0]), float(controls[1])
    if not (isfinite(cs) and isfinite(cr)):
        return 0.0, 0.0, False
    return _clip1(cs), _clip1(cr), True


def encode_command(interface: str, a: float, b: float) -> list[float]:
    """Controls for ``interface``: (tau_u_N, tau_r_Nm) of a force vehicle or (shaft_cmd,
    rudder_cmd) of an actuator vehicle."""
    if interface == INTERFACE_ACTUATORS:
        return encode_actuator_controls(a, b)
    if interface == INTERFACE_FORCE:
        return encode_controls(a, b)
    raise ValueError(f"interface: expected one of {list(INTERFACES)}, got {interface!r}")


def decoder(interface: str) -> Callable[[Sequence[float]], tuple[float, float, bool]]:
    """The decoder of received controls for ``interface``: :func:`decode_controls` (force)
    or :func:`decode_actuator_controls` (actuators)."""
    if interface == INTERFACE_ACTUATORS:
        return decode_actuator_controls
    if interface == INTERFACE_FORCE:
        return decode_controls
    raise ValueError(f"interface: expected one of {list(INTERFACES)}, got {interface!r}")


def controls_interface(controls: Sequence[float]) -> str | None:
    """The interface a received controls array was encoded for (its channel-15 marker), or
    None if the marker is neither 0.0 nor 1.0 (or the array is too short)."""
    if len(controls) <= INTERFACE_CHANNEL:
        return None
    marker = controls[INTERFACE_CHANNEL]
    for name, value in _MARKER.items():
        if marker == value:
            return name
    return None


# ------------------------------------------------------------------------- interface check

def sim_custom_mode(interface: str) -> int:
    """HEARTBEAT ``custom_mode`` by which the sim announces its vehicle's interface."""
    return _CUSTOM_MODE[interface]


def interface_from_custom_mode(custom_mode: int) -> str | None:
    """The interface a sim HEARTBEAT announces, or None for an unknown code."""
    for name, code in _CUSTOM_MODE.items():
        if custom_mode == code:
            return name
    return None


def pairing_error(autopilot: str | None, sim: str | None) -> str | None:
    """None if the autopilot's and the sim's interfaces agree, else the refusal's text.

    ``None`` for either side stands for an interface that was not announced or not
    recognised (e.g. a marker other than 0.0 / 1.0), which never agrees.
    """
    if autopilot is not None and autopilot == sim:
        return None

    def what(side: str | None) -> str:
        return _WHAT[side] if side in _WHAT else "an unknown actuator interface"
    return (f"actuator interface mismatch: the autopilot sends {what(autopilot)}, the sim's "
            f"vehicle takes {what(sim)}; refused")


# ------------------------------------------------------------------------- actuator report

def encode_actuator_status(t_s: float, shaft_rpm: float, rudder_deg: float
                           ) -> tuple[int, int, list[float]]:
    """``(time_usec, active, actuator)`` of ACTUATOR_OUTPUT_STATUS for the state at sim
    time ``t_s`` (s): actual shaft speed (rpm) and rudder angle (deg, positive to
    starboard); non-finite values are sent as 0."""
    actuator = [0.0] * ACTUATOR_STATUS_LEN
    actuator[ACTUATOR_SHAFT_RPM] = _finite_or_zero(shaft_rpm)
    actuator[ACTUATOR_RUDDER_DEG] = _finite_or_zero(rudder_deg)
    return sim_time_usec(t_s), ACTUATOR_ACTIVE, actuator


def decode_actuator_status(time_usec: int, active: int, actuator: Sequence[float]
                           ) -> tuple[float, float, float] | None:
    """``(t_s, shaft_rpm, rudder_deg)`` of a received ACTUATOR_OUTPUT_STATUS, or None
    unless both entries are marked active, finite and plausible (|rudder| <= 90 deg,
    |shaft| <= 1e5 rpm)."""
    try:
        if int(active) & ACTUATOR_ACTIVE != ACTUATOR_ACTIVE or len(actuator) < 2:
            return None
        rpm = float(actuator[ACTUATOR_SHAFT_RPM])
        deg = float(actuator[ACTUATOR_RUDDER_DEG])
        t_us = int(time_usec)
    except (TypeError, ValueError):
        return None
    if not (isfinite(rpm) and isfinite(deg)) or abs(deg) > RUDDER_DEG_BOUND \
            or abs(rpm) > SHAFT_RPM_BOUND or t_us < 0:
        return None
    return t_us * 1e-6, rpm, deg


def sim_time_usec(t_s: float) -> int:
    """Sim time in whole microseconds, the lockstep key."""
    return int(round(t_s * 1e6))


__all__ = [
    "ACTUATOR_ACTIVE", "ACTUATOR_RUDDER_DEG", "ACTUATOR_SHAFT_RPM", "ACTUATOR_STATUS_LEN",
    "FLAG_LOCKSTEP", "INTERFACES", "INTERFACE_ACTUATORS", "INTERFACE_CHANNEL",
    "INTERFACE_FORCE", "TAU_R_FULL_SCALE_NM", "TAU_U_FULL_SCALE_N", "controls_interface",
    "decode_actuator_controls", "decode_actuator_status", "decode_controls",
    "encode_actuator_controls", "encode_actuator_status", "encode_command", "encode_controls",
    "interface_from_custom_mode", "interface_of", "pairing_error", "sim_custom_mode",
    "sim_time_usec",
]
