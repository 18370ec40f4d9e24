"""REMUS plant simulator: truth model integration, disturbances, actuator limits, and the
`auv-sim` MAVLink process."""
