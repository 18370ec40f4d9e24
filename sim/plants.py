"""Which plant a vehicle name selects: a truth model with actuators, or a force-input plant.

``make_plant(name)`` looks the name up in this order (the same for ``auv-sim --vehicle`` and
``auv-experiment --plant``):

1. a truth model shipped in ``sim/vehicles`` (``remus100-prestero-2001``,
   ``remus100-fossen-2021``): :class:`sim.truth.ActuatorPlant`, which takes shaft speed and
   rudder commands, in the given current;
2. a force-input vehicle shipped in ``autopilot/model/vehicles`` (``remus100-paper``,
   ``remus100-prestero``): :class:`sim.force_plant.ForcePlant`, eqs. (1)-(2) with the paper's
   disturbances;
3. a YAML path: a truth model if the file has a ``model:`` field, else a force vehicle.

A nominal model with an ``actuators:`` section is the autopilot's belief, not a plant: it is
refused with a pointer to the truth model of the same name. The force plants have no current
model (the paper's disturbances act on the accelerations instead), and the truth models none
of the paper's disturbances: either combination is refused, never silently dropped.
Either kind is a :class:`sim.plant.Plant`: the sim server and the offline runner use only
that protocol.
"""

from __future__ import annotations

from pathlib import Path

from autopilot.link.hil import interface_of, pairing_error
from autopilot.model.vehicle import VehicleParams, load_vehicle, vehicle_names
from autopilot.validation import ParameterError, load_yaml_mapping
from sim.disturbances import paper_disturbance
from sim.force_plant import ForcePlant
from sim.plant import Plant
from sim.truth import (
    ActuatorPlant,
    CurrentParams,
    PlantScale,
    load_truth,
    make_current,
    truth_names,
)


def _is_truth_file(path: Path) -> bool:
    return "model" in load_yaml_mapping(path)


def make_plant(name_or_path: str | Path, current: CurrentParams | None = None,
               disturbance: str = "none", scale: PlantScale = ()) -> Plant:
    """The plant of a vehicle name or YAML path (order in the module docstring); ``scale``:
    factors on the truth model's coefficients (:func:`sim.truth.scale_truth`).

    Raises
    ------
    ParameterError
        No such vehicle; a nominal model with actuators given as a plant; a current for a
        force plant or a paper disturbance for a truth model; a scale for a force plant or
        of an unknown coefficient; a bad file (file and field named).
    """
    name = str(name_or_path)
    path = Path(name_or_path)
    truth = name in truth_names() or (path.is_file() and _is_truth_file(path))
    if truth:
        if disturbance != "none":
            raise ParameterError(
                f"disturbance {disturbance!r}: the truth model {name} takes no paper "
                "disturbance (eqs. (62)-(64) act on the force plant's accelerations); use a "
                "current (--current) instead")
        return ActuatorPlant(load_truth(name_or_path, scale), make_current(current))
    if not path.is_file() and name not in vehicle_names():
        raise ParameterError(f"{name}: no such plant; truth models {truth_names()}, "
                             f"force vehicles {vehicle_names()}, or a YAML path")
    if scale:
        raise ParameterError(f"plant scale: the force-input plant {name} has no truth-model "
                             f"coefficients; fly a truth model ({', '.join(truth_names())})")
    vehicle = load_vehicle(name_or_path)
    if vehicle.actuators is not None:
        raise ParameterError(
            f"{name}: a nominal model with actuators (the autopilot's fit) is not a plant; "
            f"the truth models are {truth_names()}")
    if current is not None and (current.speed_m_s > 0 or current.varying):
        raise ParameterError(f"current: the force-input plant {vehicle.name} has no current "
                             f"model; fly a truth model ({', '.join(truth_names())})")
    return ForcePlant(vehicle, paper_disturbance(disturbance))


def check_pairing(vehicle: VehicleParams, plant: Plant) -> None:
    """Refuse a nominal vehicle and a plant whose actuator interfaces differ.

    Raises
    ------
    ParameterError
        With :func:`autopilot.link.hil.pairing_error`'s text and the two names.
    """
    err = pairing_error(interface_of(vehicle), plant.interface)
    if err is not None:
        raise ParameterError(f"vehicle {vehicle.name} with plant {plant.name}: {err}")


__all__ = ["check_pairing", "make_plant"]
