"""REMUS vehicle parameters (paper Table 1) as a validated frozen dataclass.

Sign conventions follow Fossen: linear damping ``Xu, Yv, Nr`` < 0 multiplies ``u, v, r``;
added-mass derivatives ``Xudot, Yvdot, Nrdot`` are the *acceleration* derivatives and are
normally negative. The derived coefficients of paper eq. (2) are

    M1 = 1/(m - Xudot)    M2 = 1/(m - Yvdot)    M3 = 1/(Iz - Nrdot)
    a12 = Yvdot - Xudot   a13 = Xudot - m       a23 = m - Yvdot
"""

from __future__ import annotations

import dataclasses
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
    actuators : ActuatorParams or None
        Rudder and propeller model for control allocation (the ``actuators:`` section of
        the file); ``None``: a force-input vehicle, the laws' (tau_u, tau_r) go out as they
        are.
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
    actuators: ActuatorParams | None = None
    description: str = ""
    source: str = ""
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
        if self.actuators is not None and not isinstance(self.actuators, ActuatorParams):
            fail("actuators", "an actuators section (ActuatorParams) or none", self.actuators)
        if self.speed_min_m_s >= self.speed_max_m_s:
            fail("speed_min_m_s", "speed_min_m_s < speed_max_m_s", self.speed_min_m_s)
        m, iz = self.m_kg, self.Iz_kg_m2
        derived = {
            "M1": 1.0 / (m - self.Xudot_kg),
            "M2": 1.0 / (m - self.Yvdot_kg),
            "M3": 1.0 / (iz - self.Nrdot_kg_m2),
            "a12": self.Yvdot_kg - self.Xudot_kg,
            "a13": self.Xudot_kg - m,
            "a23": m - self.Yvdot_kg,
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
    return load_dataclass(VehicleParams, shipped_path(name_or_path, "autopilot.model",
                                                      VEHICLE_DIR, "vehicle"))


__all__ = ["ActuatorParams", "ParameterError", "VehicleParams", "load_vehicle", "vehicle_names"]
