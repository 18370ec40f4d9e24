"""Vehicle parameters, the horizontal-plane equations of motion (paper eqs. 1-2), actuators."""

from autopilot.model.actuators import ActuatorParams
from autopilot.model.dynamics import body_accelerations, state_derivative
from autopilot.model.vehicle import VehicleParams, load_vehicle, vehicle_names

__all__ = [
    "ActuatorParams",
    "VehicleParams",
    "body_accelerations",
    "load_vehicle",
    "state_derivative",
    "vehicle_names",
]
