"""MAVLink system and component ids of the programs on the SITL network.

The autopilot is the vehicle (system 1, component 1, MAV_TYPE_SUBMARINE). The simulator is
a separate system that does not claim to be a vehicle (MAV_TYPE_ONBOARD_CONTROLLER with
MAV_AUTOPILOT_INVALID: pymavlink, MAVProxy and QGroundControl do not take it for one).
Ground-station tools use the conventional GCS system id 255.
"""

VEHICLE_SYSID = 1
VEHICLE_COMPID = 1            # MAV_COMP_ID_AUTOPILOT1
SIM_SYSID = 250
SIM_COMPID = 191              # MAV_COMP_ID_ONBOARD_COMPUTER
TRUTH_COMPID = 192            # MAV_COMP_ID_ONBOARD_COMPUTER2: the sim's ground truth, for
                              # logs and analysis only (emitted with sensor errors on)
GCS_SYSID = 255
GCS_COMPID = 190              # MAV_COMP_ID_MISSIONPLANNER
LOGGER_COMPID = 155           # MAV_COMP_ID_LOG

DEFAULT_PORT = 14550
LOOPBACK = "127.0.0.1"
