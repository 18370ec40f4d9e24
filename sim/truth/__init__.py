"""REMUS 100 truth models with rudder and propeller, ocean current and sensor errors.

Horizontal plane; hydrodynamics in the velocity relative to the water. One implementation
per model, used by the SITL and the offline runs alike:

- :mod:`sim.truth.params`: vehicle files (``sim/vehicles/*.yaml``), :func:`load_truth`;
- :mod:`sim.truth.hydro`: the state derivatives (Prestero 2001, Fossen 2021);
- :mod:`sim.truth.current`: constant or Gauss-Markov earth-fixed current;
- :mod:`sim.truth.sensors`: DVL, AHRS and position fixes at their own rates (noise, bias,
  latency, dropouts, outliers, drift) and the state emitted from them;
- :mod:`sim.truth.plant`: :class:`ActuatorPlant`, RK4 with held rudder/shaft commands.
"""

from sim.truth.current import (
    ConstantCurrent,
    Current,
    CurrentParams,
    GaussMarkovCurrent,
    make_current,
)
from sim.truth.hydro import crossflow_integrals, make_derivative, rudder_yaw_moment_Nm
from sim.truth.params import (
    HYDRO_COEFFICIENTS,
    MODELS,
    SCALE_FACTOR_MAX,
    FossenHydro,
    PlantScale,
    PresteroHydro,
    PropellerParams,
    RudderParams,
    TruthVehicle,
    load_truth,
    scalable_names,
    scale_truth,
    truth_names,
)
from sim.truth.plant import RAD_S_PER_RPM, ActuatorPlant, TruthState
from sim.truth.sensors import Readings, SensorModel, SensorParams, SensorSuite

__all__ = [
    "HYDRO_COEFFICIENTS",
    "MODELS",
    "SCALE_FACTOR_MAX",
    "RAD_S_PER_RPM",
    "ActuatorPlant",
    "ConstantCurrent",
    "Current",
    "CurrentParams",
    "FossenHydro",
    "GaussMarkovCurrent",
    "PlantScale",
    "PresteroHydro",
    "PropellerParams",
    "Readings",
    "RudderParams",
    "SensorModel",
    "SensorParams",
    "SensorSuite",
    "TruthState",
    "TruthVehicle",
    "crossflow_integrals",
    "load_truth",
    "make_current",
    "make_derivative",
    "rudder_yaw_moment_Nm",
    "scalable_names",
    "scale_truth",
    "truth_names",
]
