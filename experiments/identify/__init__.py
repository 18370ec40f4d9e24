"""System identification of the laws' nominal model from a plant (``auv-identify``).

- :mod:`experiments.identify.manoeuvres`: the standard manoeuvres (IMO MSC.137(76): speed
  steps, turning circles, zig-zags) flown open-loop on any :class:`sim.plant.Plant`, and
  their IMO figures;
- :mod:`experiments.identify.fit`: output-error least squares of eq. (2) and the nominal
  actuator map on the recorded inputs;
- :mod:`experiments.identify.report`: truth beside the fitted model, PNG figures, tables;
- :mod:`experiments.identify.cli`: the command line and the vehicle YAML it writes.
"""
