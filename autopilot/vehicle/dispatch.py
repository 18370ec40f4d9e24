"""Which part of the vehicle a decoded MAVLink message goes to.

By sender first (every field of a network message is untrusted; the handlers check the
fields they use):

- the sim (system :data:`autopilot.link.ids.SIM_SYSID`), component 191: its HEARTBEAT
  announces the plant's actuator interface; LOCAL_POSITION_NED followed by ATTITUDE with
  the same ``time_boot_ms`` is one vehicle state (one control step); its sensor components
  (:data:`SENSOR_COMPIDS`) go to ``on_sensor``; the rest
  of its traffic (its ground truth, component 192, among it) is not the vehicle's
  business;
- the vehicle's own system id: our own traffic relayed back by the hub (or another vehicle
  with our id): ignored;
- anyone else is a ground station: a HEARTBEAT of MAV_TYPE_GCS feeds the GCS failsafe;
  a message with a handler goes to it if it is addressed to us (target system 0 or ours,
  target component 0 or ours, when the message has those fields); MISSION_* messages go to
  the mission service, which checks their targets itself.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from pymavlink.dialects.v20 import common as mav

from autopilot.link import ids
from autopilot.link.sensors import AHRS_COMPID, DVL_COMPID, FIX_COMPID

SENSOR_COMPIDS = frozenset((DVL_COMPID, AHRS_COMPID, FIX_COMPID))

Handler = Callable[[Any, float], object]


def for_vehicle(msg) -> bool:
    """Whether ``msg`` is addressed to the vehicle (or has no target fields)."""
    ts = getattr(msg, "target_system", 0)
    tc = getattr(msg, "target_component", 0)
    return ts in (0, ids.VEHICLE_SYSID) and tc in (0, ids.VEHICLE_COMPID)


StateHandler = Callable[[int, float, float, float, float, float, float, float], None]
"""Takes one vehicle state: (time_boot_ms, x, y, vx, vy, yaw, yawspeed, wall) with the
LOCAL_POSITION_NED fields in m and m/s, the ATTITUDE fields in rad and rad/s, wall in s."""


class Dispatcher:
    """Routes messages (module text). ``on_state`` takes one vehicle state
    (:data:`StateHandler`), ``on_sim_heartbeat(msg)`` the sim's HEARTBEAT,
    ``on_gcs_heartbeat(wall)`` a ground station's, ``on_sensor(compid, msg)`` a sensor
    component's message; ``handlers`` maps a message type to its
    handler; ``missions`` takes the MISSION_* messages (None: no mission service)."""

    def __init__(self, on_state: StateHandler,
                 on_sim_heartbeat: Callable[[object], None],
                 on_gcs_heartbeat: Callable[[float], None],
                 handlers: Mapping[str, Handler], missions: Handler | None,
                 on_sensor: Callable[[int, Any], None] | None = None) -> None:
        self.on_state = on_state
        self.on_sensor = on_sensor
        self.on_sim_heartbeat = on_sim_heartbeat
        self.on_gcs_heartbeat = on_gcs_heartbeat
        self.handlers = handlers
        self.missions = missions
        self._lp = None       # the sim's LOCAL_POSITION_NED waiting for its ATTITUDE

    def dispatch(self, msg, wall: float) -> bool:
        """Route ``msg`` received at wall time ``wall``; returns whether it came from a
        ground station and was not a HEARTBEAT (after which finished plans are taken)."""
        mtype = msg.get_type()
        src = msg.get_srcSystem()
        if src == ids.SIM_SYSID:
            self._from_sim(mtype, msg, wall)
            return False
        if src == ids.VEHICLE_SYSID:
            return False
        if mtype == "HEARTBEAT":
            if msg.type == mav.MAV_TYPE_GCS:
                self.on_gcs_heartbeat(wall)
            return False
        handler = self.handlers.get(mtype)
        if handler is not None and for_vehicle(msg):
            handler(msg, wall)
        elif self.missions is not None and mtype.startswith("MISSION_"):
            self.missions(msg, wall)
        return True

    def _from_sim(self, mtype: str, msg, wall: float) -> None:
        compid = msg.get_srcComponent()
        if compid != ids.SIM_COMPID:
            if compid in SENSOR_COMPIDS and self.on_sensor is not None:
                self.on_sensor(compid, msg)
            return
        if mtype == "HEARTBEAT":
            self.on_sim_heartbeat(msg)
        elif mtype == "LOCAL_POSITION_NED":
            self._lp = msg
        elif mtype == "ATTITUDE" and self._lp is not None \
                and self._lp.time_boot_ms == msg.time_boot_ms:
            lp, self._lp = self._lp, None
            self.on_state(lp.time_boot_ms, lp.x, lp.y, lp.vx, lp.vy, msg.yaw, msg.yawspeed,
                          wall)


__all__ = ["SENSOR_COMPIDS", "Dispatcher", "for_vehicle"]
