"""Flight modes and their MAVLink custom_mode numbers.

The numbers follow ArduSub's table, which pymavlink (hence MAVProxy) applies to every
MAV_TYPE_SUBMARINE vehicle, so `mode AUTO`, `mode GUIDED` and `mode CIRCLE` work from
MAVProxy unchanged:

==========  ===========  ======================  ==============================================
mode        custom_mode  MAVProxy shows          behaviour
==========  ===========  ======================  ==============================================
STANDBY     19           MANUAL                  zero actuators (also the disarmed state)
AUTO        3            AUTO                    fly the mission, then loiter at its end
GUIDED      4            GUIDED                  go to a point (SET_POSITION_TARGET_LOCAL_NED or
                                                 MAV_CMD_DO_REPOSITION), then loiter there
LOITER      7            CIRCLE                  circle about the position where it was entered
==========  ===========  ======================  ==============================================

ArduSub's MANUAL with no pilot input commands zero thrust, which is what STANDBY does.
HEARTBEAT.base_mode carries MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, SAFETY_ARMED when armed,
and AUTO_ENABLED / GUIDED_ENABLED in the corresponding modes.

These modes have no sub modes. A MAV_CMD_DO_SET_MODE with a custom sub mode (param3) is
PX4's (main, sub) encoding, which MAVSDK uses for any MAV_AUTOPILOT_GENERIC vehicle: the
two pairs that name one of these modes are taken (:data:`PX4_MODES`: AUTO.MISSION is
AUTO, AUTO.LOITER, MAVSDK's "hold", is LOITER), every other pair is refused. Read as
ours, PX4's main mode 4 would be GUIDED.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from enum import IntEnum


class Mode(IntEnum):
    """Autopilot modes; the values are the HEARTBEAT custom_mode numbers."""

    STANDBY = 19
    AUTO = 3
    GUIDED = 4
    LOITER = 7

    @classmethod
    def from_custom(cls, number: float) -> Mode | None:
        """The mode of a custom_mode number: None unless it is exactly one of the values
        (7.9 is no mode, not LOITER; NaN and inf are none either)."""
        if not (isinstance(number, int | float) and math.isfinite(number)) \
                or number != int(number):
            return None
        try:
            return cls(int(number))
        except ValueError:
            return None

    @classmethod
    def from_name(cls, name: str) -> Mode | None:
        aliases = {"MANUAL": "STANDBY", "CIRCLE": "LOITER"}
        key = aliases.get(name.upper(), name.upper())
        return cls.__members__.get(key)


# Keys are compared with DO_SET_MODE's float params 2 and 3 (4.0 == 4).
PX4_MODES: Mapping[tuple[float, float], Mode] = {(4, 4): Mode.AUTO, (4, 3): Mode.LOITER}
"""PX4 (main mode, sub mode) pairs of DO_SET_MODE taken as these modes: AUTO.MISSION and
AUTO.LOITER (px4_custom_mode.h: main mode AUTO = 4; sub modes LOITER = 3, MISSION = 4)."""
