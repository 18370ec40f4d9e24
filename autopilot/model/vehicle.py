"""REMUS vehicle parameters (paper Table 1) as a validated frozen dataclass.

Sign conventions follow Fossen: linear damping ``Xu, Yv, Nr`` < 0 multiplies ``u, v, r``;
added-mass derivatives ``Xudot, Yvdot, Nrdot`` are the *acceleration* derivatives and are
normally negative. The coefficients of paper eq. (2) are

    M1 = 1/(m - Xudot)    M2 = 1/(m - Yvdot)    M3 = 1/(Iz - Nrdot)
    a12 = Yvdot - Xudot   a13 = Xudot - m       a23 = m - Yvdot     (when not given)

The coupling coefficients follow from the inertias as above (the added-mass Coriolis terms of
a body whose only coupling is its added mass) unless the file gives them itself
(``a12_kg``, ``a13_kg``, ``a23_kg``): a real hull's sway-yaw coupling holds fin lift and, in
some truth models, no Munk moment at all, and an identified model fits them
(``auv-identify``). Where each enters eq. (2) and the laws:

- ``a23`` (kg): surge, ``u' = M1 (Xu u + a23 v r + tau_u)``; the surge laws' feedforward
  ``-a23 v r`` (eqs. (24), (35), (48)) and the model's ``u'`` in the yaw laws.
- ``a13`` (kg): sway, ``v' = M2 (Yv v + a13 u r)``; the sway error ``ev'`` of every S2, the
  yaw laws' divisor ``M3 (M2 a13 u + ud)`` and their ``-M2 a13 u' r`` term (eqs. (25), (36),
  (49)).
- ``a12`` (kg): yaw, ``r' = M3 (Nr r + a12 u v + tau_r)``; the yaw laws' and the fallback
  law's feedforward ``-a12 u v`` (the Munk moment when it follows from the inertias).

The laws use M2 only in the products ``M2 Yv`` and ``M2 a13``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from autopilot.model.actuators import ActuatorParams
from autopilot.validation import (
    ParameterError,
    fail,
    load_dataclass,
    require_finite,
    require_positive,
    shipped_names,
    shipped_path,
)

VEHICLE_DIR = "vehicles"


@dataclass(frozen=True)
class VehicleParams:
    """Horizontal-plane REMUS model parameters and actuator limits.

    Parameters
    ----------
    name : str
        Identifier of the set (file stem).
    m_kg, Iz_kg_m2 : float
        Mass and yaw moment of inertia; both > 0.
    Xu_kg_s, Yv_kg_s, Nr_kg_m2_s : float
        Linear damping in surge, sway and yaw; all < 0 (a damping that adds energy is
        non-physical).
    Xudot_kg, Yvdot_kg, Nrdot_kg_m2 : float
        Added-mass derivatives; each must leave a positive total inertia (m - Xudot > 0 ...).
    tau_u_max_N, tau_r_max_Nm : float or None
        Symmetric actuator limits applied on the plant side; ``None`` means unlimited.
    speed_min_m_s, speed_max_m_s : float
        Forward speed range guidance may command (the laws need u_d > 0).
    turn_radius_min_m : float
        The tightest turn guidance may plan (m, >= 0; 0: none beyond the acceleration
        limits): a vehicle turned by a rudder has a smallest turning circle at any speed.
    actuators : ActuatorParams or None
        Rudder and propeller model for control allocation (the ``actuators:`` section of
        the file); ``None``: a force-input vehicle, the laws' (tau_u, tau_r) go out as they
        are.
    a12_kg, a13_kg, a23_kg : float or None
        The coupling coefficients of eq. (2) (module text); ``None``: from the inertias.
    cruise_speed_m_s : float or None
        The speed the model was fitted about and guidance cruises at by default (m/s, within
        the speed range); ``None``: guidance's default (1.5 m/s clipped into the range).
    gains : str or None
        The vehicle's gains file, used unless a ``--gains`` is given: the name of a gains
        file shipped in ``autopilot/control`` (``gains-remus100-prestero-2001``) or a path
        (relative paths are taken from the vehicle file's directory by
        :func:`load_vehicle`); ``None``: the paper's section-5 gains.
    identification : mapping or None
        How an identified model was made (``auv-identify``: command, plant file hash,
        manoeuvres, residuals, assumed values); not used by any law.
    """

    name: str
    m_kg: float
    Iz_kg_m2: float
    Xu_kg_s: float
    Yv_kg_s: float
    Nr_kg_m2_s: float
    Xudot_kg: float
    Yvdot_kg: float
    Nrdot_kg_m2: float
    tau_u_max_N: float | None = None
    tau_r_max_Nm: float | None = None
    speed_min_m_s: float = 0.2
    speed_max_m_s: float = 2.5
    turn_radius_min_m: float = 0.0
    actuators: ActuatorParams | None = None
    a12_kg: float | None = None
    a13_kg: float | None = None
    a23_kg: float | None = None
    cruise_speed_m_s: float | None = None
    gains: str | None = None
    description: str = ""
    source: str = ""
    identification: Mapping[str, Any] | None = field(default=None, compare=False, repr=False)
    M1: float = field(init=False, repr=False)
    M2: float = field(init=False, repr=False)
    M3: float = field(init=False, repr=False)
    a12: float = field(init=False, repr=False)
    a13: float = field(init=False, repr=False)
    a23: float = field(init=False, repr=False)

    def __post_init__(self) -> None:
        require_positive(self, "m_kg", "Iz_kg_m2")
        require_finite(self, "Xu_kg_s", "Yv_kg_s", "Nr_kg_m2_s",
                       "Xudot_kg", "Yvdot_kg", "Nrdot_kg_m2")
        for name in ("Xu_kg_s", "Yv_kg_s", "Nr_kg_m2_s"):
            if getattr(self, name) >= 0:
                fail(name, "a negative damping coefficient (< 0)", getattr(self, name))
        pairs = (("Xudot_kg", "m_kg"), ("Yvdot_kg", "m_kg"), ("Nrdot_kg_m2", "Iz_kg_m2"))
        for name, rigid in pairs:
            if getattr(self, rigid) - getattr(self, name) <= 0:
                fail(name, f"{rigid} - {name} > 0 (positive total inertia)", getattr(self, name))
        for name in ("tau_u_max_N", "tau_r_max_Nm"):
            if getattr(self, name) is not None:
                require_positive(self, name)
        require_positive(self, "speed_min_m_s", "speed_max_m_s")
        require_finite(self, "turn_radius_min_m")
        if self.turn_radius_min_m < 0:
            fail("turn_radius_min_m", "a radius >= 0 m (0: none)", self.turn_radius_min_m)
        if self.actuators is not None and not isinstance(self.actuators, ActuatorParams):
            fail("actuators", "an actuators section (ActuatorParams) or none", self.actuators)
        if self.speed_min_m_s >= self.speed_max_m_s:
            fail("speed_min_m_s", "speed_min_m_s < speed_max_m_s", self.speed_min_m_s)
        for name in ("a12_kg", "a13_kg", "a23_kg"):
            if getattr(self, name) is not None:
                require_finite(self, name)
        if self.cruise_speed_m_s is not None:
            require_positive(self, "cruise_speed_m_s")
            if not self.speed_min_m_s <= self.cruise_speed_m_s <= self.speed_max_m_s:
                fail("cruise_speed_m_s", f"a speed within [{self.speed_min_m_s:g}, "
                     f"{self.speed_max_m_s:g}] m/s", self.cruise_speed_m_s)
        if self.gains is not None and (not isinstance(self.gains, str) or not self.gains):
            fail("gains", "the name or path of a gains file", self.gains)
        if self.identification is not None and not isinstance(self.identification, Mapping):
            fail("identification", "a mapping (auv-identify's record) or none",
                 self.identification)
        m, iz = self.m_kg, self.Iz_kg_m2
        derived = {
            "M1": 1.0 / (m - self.Xudot_kg),
            "M2": 1.0 / (m - self.Yvdot_kg),
            "M3": 1.0 / (iz - self.Nrdot_kg_m2),
            "a12": self.Yvdot_kg - self.Xudot_kg if self.a12_kg is None else self.a12_kg,
            "a13": self.Xudot_kg - m if self.a13_kg is None else self.a13_kg,
            "a23": m - self.Yvdot_kg if self.a23_kg is None else self.a23_kg,
        }
        for key, value in derived.items():
            object.__setattr__(self, key, value)

    def replace(self, **changes: Any) -> VehicleParams:
        """Return a copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)


def vehicle_names() -> list[str]:
    """Names of the vehicle files shipped with the package."""
    return shipped_names("autopilot.model", VEHICLE_DIR)


def load_vehicle(name_or_path: str | Path) -> VehicleParams:
    """Load a vehicle from a YAML file path, or by name from the shipped set.

    Raises
    ------
    ParameterError
        The file is missing, unreadable, or a field is missing, unknown or non-physical;
        the message names the file and the field.
    """
    path = shipped_path(name_or_path, "autopilot.model", VEHICLE_DIR, "vehicle")
    vehicle = load_dataclass(VehicleParams, path)
    if vehicle.gains is not None:
        # a relative path is the vehicle file's neighbour; a bare name may be a shipped one
        near = path.parent / vehicle.gains
        if not Path(vehicle.gains).is_absolute() and near.is_file():
            vehicle = dataclasses.replace(vehicle, gains=str(near.resolve()))
    return vehicle


__all__ = ["ActuatorParams", "ParameterError", "VehicleParams", "load_vehicle", "vehicle_names"]
