"""The vehicle's telemetry messages: what each streamed message says, built from the state.

:class:`TelemetryMessages` encodes one message id at a time (the schedule in
:mod:`autopilot.vehicle.telemetry` decides which are due) from a :class:`TelemetrySource`,
the read-only view of the vehicle it needs. Every float goes through :func:`wire_float`,
so no NaN, inf or value a float32 field cannot hold reaches the wire. HEARTBEAT and
MISSION_CURRENT are the coordinator's (it also sends them outside the schedule; this module
has :func:`heartbeat` and :func:`base_mode` for it); the rest:

- SYS_STATUS: sensors present and healthy (unhealthy while the state failsafe holds; the
  pre-arm bit cleared while arming would be refused);
- AUTOPILOT_VERSION: the capabilities of :data:`CAPABILITIES`;
- GPS_GLOBAL_ORIGIN, HOME_POSITION: the geodetic origin of the local frame;
- LOCAL_POSITION_NED, ATTITUDE, GLOBAL_POSITION_INT: the state the laws fly (NED velocity
  from the body velocity rotated by the heading);
- POSITION_TARGET_LOCAL_NED, NAV_CONTROLLER_OUTPUT: the reference and the flight plan's
  target, bearing and cross-track distance (only while a plan flies);
- NAMED_VALUE_FLOAT: the sliding surfaces, the forces demanded and available, and the
  count of handler errors (``hdl_err``); with ``--navigation ekf`` also the count of
  sensor messages refused or dropped (``nav_rej``);
- ESTIMATOR_STATUS (``--navigation ekf`` only): the filter's flags, test ratios and
  horizontal accuracy (:func:`autopilot.vehicle.navigation_step.estimator_status`).

The messages that need the state are not sent before the first state.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

from pymavlink.dialects.v20 import common as mav

from autopilot.geo import ned_to_latlon
from autopilot.model.dynamics import State
from autopilot.vehicle.flight import FlightPlan
from autopilot.vehicle.modes import Mode
from autopilot.vehicle.navigation_step import NavigationStep, estimator_status
from autopilot.vehicle.settings import AutopilotSettings

CAPABILITIES = (mav.MAV_PROTOCOL_CAPABILITY_MISSION_INT | mav.MAV_PROTOCOL_CAPABILITY_MAVLINK2
                | mav.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT | mav.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
                | mav.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
                | mav.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT)

FLOAT32_MAX = 3.4028234663852886e38

_SENSORS = (mav.MAV_SYS_STATUS_SENSOR_3D_GYRO | mav.MAV_SYS_STATUS_SENSOR_GPS
            | mav.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS | mav.MAV_SYS_STATUS_PREARM_CHECK)
_TARGET_MASK = (mav.POSITION_TARGET_TYPEMASK_Z_IGNORE | mav.POSITION_TARGET_TYPEMASK_VZ_IGNORE
                | mav.POSITION_TARGET_TYPEMASK_AZ_IGNORE
                | mav.POSITION_TARGET_TYPEMASK_YAW_IGNORE
                | mav.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE)


def wire_float(x: float) -> float:
    """``x`` as a float32 field may carry it: NaN and inf become 0, anything beyond
    +-FLOAT32_MAX is clipped to it (packing it would raise)."""
    if not math.isfinite(x):
        return 0.0
    return min(max(x, -FLOAT32_MAX), FLOAT32_MAX)


def base_mode(armed: bool, mode: Mode) -> int:
    """HEARTBEAT / HIL_ACTUATOR_CONTROLS base_mode: custom modes, armed, AUTO, GUIDED."""
    base = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    if armed:
        base |= mav.MAV_MODE_FLAG_SAFETY_ARMED
    if mode is Mode.AUTO:
        base |= mav.MAV_MODE_FLAG_AUTO_ENABLED
    if mode is Mode.GUIDED:
        base |= mav.MAV_MODE_FLAG_GUIDED_ENABLED
    return base


def heartbeat(mav_encoder, armed: bool, mode: Mode, critical: bool):
    """The vehicle's HEARTBEAT: MAV_TYPE_SUBMARINE, custom mode ``mode``, system status
    CRITICAL while a failsafe holds (``critical``), else ACTIVE armed, STANDBY disarmed."""
    if critical:
        status = mav.MAV_STATE_CRITICAL
    elif armed:
        status = mav.MAV_STATE_ACTIVE
    else:
        status = mav.MAV_STATE_STANDBY
    return mav_encoder.heartbeat_encode(mav.MAV_TYPE_SUBMARINE, mav.MAV_AUTOPILOT_GENERIC,
                                        base_mode(armed, mode), int(mode), status)


def no_mission_current(mav_encoder, mode: Mode):
    """MISSION_CURRENT of a vehicle without a mission service: no mission (seq 0, total
    0xFFFF), mission mode 1 in AUTO."""
    return mav_encoder.mission_current_encode(0, 0xFFFF, mav.MISSION_STATE_NO_MISSION,
                                              1 if mode is Mode.AUTO else 0)


@dataclass
class StepOutput:
    """What the last control step did (for telemetry and tests)."""

    t: float = 0.0
    tau_u: float = 0.0          # demanded by the flying law (N, N m)
    tau_r: float = 0.0
    tau_u_av: float = 0.0       # available: what the commands give (actuated.Command)
    tau_r_av: float = 0.0
    c0: float = 0.0             # wire channels 0, 1 (autopilot.link.hil)
    c1: float = 0.0
    s1: float = 0.0
    s2: float = 0.0
    xd: float = 0.0
    yd: float = 0.0
    vxd: float = 0.0
    vyd: float = 0.0
    axd: float = 0.0
    ayd: float = 0.0


class TelemetrySource(Protocol):
    """What the messages are built from: the vehicle's state (sim time ``t`` in s and the
    state ``x`` the laws fly, None before the first), its last control step, the flight
    plan that flies (None in STANDBY), the settings, and its health."""

    @property
    def t(self) -> float | None: ...

    @property
    def x(self) -> State | None: ...

    @property
    def out(self) -> StepOutput: ...

    @property
    def flight(self) -> FlightPlan | None: ...

    @property
    def settings(self) -> AutopilotSettings: ...

    @property
    def handler_errors(self) -> int: ...

    @property
    def state_failsafe(self) -> bool: ...

    @property
    def navigation(self) -> NavigationStep: ...

    def prearm_ok(self) -> bool:
        """Whether arming would be accepted now (a state, and the sim's interface matches)."""
        ...


Encoder = Callable[["TelemetryMessages", TelemetrySource], list]


class TelemetryMessages:
    """Builds the streamed messages with the vehicle's pymavlink encoder ``mav``."""

    def __init__(self, mav_encoder) -> None:
        self.mav = mav_encoder

    def encode(self, msgid: int, src: TelemetrySource) -> list:
        """The messages for ``msgid`` now (none if it needs a state or a plan there is not,
        or is not one of this module's)."""
        enc = _ENCODERS.get(msgid)
        if enc is None:
            return []
        if msgid in _NEED_STATE and src.x is None:
            return []
        return enc(self, src)

    @staticmethod
    def sim_ms(src: TelemetrySource) -> int:
        """time_boot_ms: the sim time in ms, wrapped to 32 bits."""
        return int(round((src.t or 0.0) * 1000.0)) & 0xFFFFFFFF

    def _sys_status(self, src: TelemetrySource) -> list:
        health = 0 if src.state_failsafe else _SENSORS
        if not src.prearm_ok():
            health &= ~mav.MAV_SYS_STATUS_PREARM_CHECK      # arming would be refused
        return [self.mav.sys_status_encode(_SENSORS, _SENSORS, health, 0, 0xFFFF, -1, -1,
                                           0, 0, 0, 0, 0, 0)]

    def _autopilot_version(self, src: TelemetrySource) -> list:
        return [self.mav.autopilot_version_encode(CAPABILITIES, 0x00010000, 0, 0, 0,
                                                  b"\0" * 8, b"\0" * 8, b"\0" * 8, 0, 0, 0)]

    def _origin(self, src: TelemetrySource) -> list:
        s = src.settings
        return [self.mav.gps_global_origin_encode(int(round(s.origin_lat_deg * 1e7)),
                                                  int(round(s.origin_lon_deg * 1e7)), 0,
                                                  int(round((src.t or 0.0) * 1e6)))]

    def _home(self, src: TelemetrySource) -> list:
        s = src.settings
        return [self.mav.home_position_encode(int(round(s.origin_lat_deg * 1e7)),
                                              int(round(s.origin_lon_deg * 1e7)), 0,
                                              0.0, 0.0, 0.0, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0,
                                              0.0, int(round((src.t or 0.0) * 1e6)))]

    def _local_position(self, src: TelemetrySource) -> list:
        x = src.x
        assert x is not None
        c, sn = math.cos(x[2]), math.sin(x[2])
        f = wire_float
        return [self.mav.local_position_ned_encode(self.sim_ms(src), f(x[0]), f(x[1]), 0.0,
                                                   f(x[3] * c - x[4] * sn),
                                                   f(x[3] * sn + x[4] * c), 0.0)]

    def _attitude(self, src: TelemetrySource) -> list:
        x = src.x
        assert x is not None
        return [self.mav.attitude_encode(self.sim_ms(src), 0.0, 0.0, wire_float(x[2]), 0.0, 0.0,
                                         wire_float(x[5]))]

    def _global_position(self, src: TelemetrySource) -> list:
        x = src.x
        assert x is not None
        s = src.settings
        lat, lon = ned_to_latlon(x[0], x[1], s.origin_lat_deg, s.origin_lon_deg)
        c, sn = math.cos(x[2]), math.sin(x[2])
        vx, vy = x[3] * c - x[4] * sn, x[3] * sn + x[4] * c
        hdg = int(round(math.degrees(x[2]) % 360.0 * 100)) % 36000
        return [self.mav.global_position_int_encode(self.sim_ms(src), int(round(lat * 1e7)),
                                                    int(round(lon * 1e7)), 0, 0,
                                                    int(round(wire_float(vx) * 100)),
                                                    int(round(wire_float(vy) * 100)), 0, hdg)]

    def _position_target(self, src: TelemetrySource) -> list:
        if src.flight is None:
            return []
        o, f = src.out, wire_float
        return [self.mav.position_target_local_ned_encode(
            self.sim_ms(src), mav.MAV_FRAME_LOCAL_NED, _TARGET_MASK, f(o.xd), f(o.yd), 0.0,
            f(o.vxd), f(o.vyd), 0.0, f(o.axd), f(o.ayd), 0.0, 0.0, 0.0)]

    def _nav_controller(self, src: TelemetrySource) -> list:
        flight, t, x, o = src.flight, src.t, src.x, src.out
        if flight is None or t is None:
            return []
        assert x is not None
        tx, ty = flight.target(t)
        dist = math.hypot(tx - x[0], ty - x[1])
        bearing = int(round(flight.bearing_deg(t, x[0], x[1]))) % 360
        nav_bearing = int(round(math.degrees(math.atan2(o.vyd, o.vxd)))) \
            if math.hypot(o.vxd, o.vyd) > 1e-6 else bearing
        return [self.mav.nav_controller_output_encode(
            0.0, 0.0, nav_bearing, bearing, min(int(dist), 65535), 0.0, 0.0,
            wire_float(flight.cross_track(t, x[0], x[1])))]

    def _named_values(self, src: TelemetrySource) -> list:
        o, ms = src.out, self.sim_ms(src)
        return [self.mav.named_value_float_encode(ms, name, wire_float(value))
                for name, value in ((b"s1", o.s1), (b"s2", o.s2), (b"tau_u", o.tau_u),
                                    (b"tau_r", o.tau_r), (b"tau_u_dem", o.tau_u),
                                    (b"tau_u_av", o.tau_u_av), (b"tau_r_dem", o.tau_r),
                                    (b"tau_r_av", o.tau_r_av),
                                    (b"hdl_err", float(src.handler_errors)))] + (
            [self.mav.named_value_float_encode(ms, b"nav_rej", float(
                src.navigation.refused + src.navigation.dropped))]
            if src.navigation.active else [])

    def _estimator_status(self, src: TelemetrySource) -> list:
        status = src.navigation.status()
        if status is None:
            return []
        return [estimator_status(self.mav, status, int(round((src.t or 0.0) * 1e6)))]


_ENCODERS: dict[int, Encoder] = {
    mav.MAVLINK_MSG_ID_SYS_STATUS: TelemetryMessages._sys_status,
    mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION: TelemetryMessages._autopilot_version,
    mav.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN: TelemetryMessages._origin,
    mav.MAVLINK_MSG_ID_HOME_POSITION: TelemetryMessages._home,
    mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED: TelemetryMessages._local_position,
    mav.MAVLINK_MSG_ID_ATTITUDE: TelemetryMessages._attitude,
    mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: TelemetryMessages._global_position,
    mav.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED: TelemetryMessages._position_target,
    mav.MAVLINK_MSG_ID_NAV_CONTROLLER_OUTPUT: TelemetryMessages._nav_controller,
    mav.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT: TelemetryMessages._named_values,
    mav.MAVLINK_MSG_ID_ESTIMATOR_STATUS: TelemetryMessages._estimator_status,
}
_NEED_STATE = frozenset({
    mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED, mav.MAVLINK_MSG_ID_ATTITUDE,
    mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, mav.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED,
    mav.MAVLINK_MSG_ID_NAV_CONTROLLER_OUTPUT, mav.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT})

__all__ = ["CAPABILITIES", "FLOAT32_MAX", "StepOutput", "TelemetryMessages", "TelemetrySource",
           "base_mode", "heartbeat", "no_mission_current", "wire_float"]
