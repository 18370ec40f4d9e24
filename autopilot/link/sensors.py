"""The sensors on the wire: DVL, AHRS and position-fix records to and from the fields of
common-dialect MAVLink messages (both ends use this module; pure, no pymavlink).

=====================  ==============================  =====================================
record                 message (component of the sim)  fields
=====================  ==============================  =====================================
DvlSample              ODOMETRY (331), comp. 197        time_usec = time of validity (us);
                       (MAV_COMP_ID_VISUAL_INERTIAL_    frame_id MAV_FRAME_LOCAL_FRD (20),
                       ODOMETRY)                        child_frame_id MAV_FRAME_BODY_FRD
                                                        (12); vx, vy = u, v (m/s, NaN without
                                                        bottom lock); x, y, z, vz, q[0] and
                                                        the angular rates NaN;
                                                        velocity_covariance[0] = [6] =
                                                        sigma^2 (NaN without lock),
                                                        [11] NaN; pose_covariance[0] NaN;
                                                        quality 100 in lock, -1 without
AhrsSample             ATTITUDE (30), comp. 200         time_boot_ms = time of validity (ms);
                       (MAV_COMP_ID_IMU)                yaw = heading wrapped to [-pi, pi)
                                                        (rad), yawspeed = yaw rate (rad/s);
                                                        roll, pitch and their rates 0
PositionFix            GLOBAL_VISION_POSITION_          usec = time of validity (us); x, y =
                       ESTIMATE (101), comp. 158        north, east (m, local NED frame);
                       (MAV_COMP_ID_PERIPHERAL)         z, roll, pitch, yaw NaN;
                                                        covariance[0] = [6] = sigma^2, [1] 0,
                                                        [11], [15], [18], [20] NaN
=====================  ==============================  =====================================

The ``encode_*`` functions return the keyword arguments of the pymavlink ``*_encode``
methods; the ``decode_*`` functions take a received message's fields and return a record,
or None when a field is missing, of the wrong type, out of range or inconsistent (the
records' own bounds, :mod:`autopilot.navigation.measurements`): a bad message never reaches
the filter. A fix's arrival time is the receiver's clock, given to :func:`decode_fix`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from autopilot.navigation.measurements import AhrsSample, DvlSample, PositionFix
from autopilot.validation import ParameterError

DVL_COMPID = 197              # MAV_COMP_ID_VISUAL_INERTIAL_ODOMETRY
AHRS_COMPID = 200             # MAV_COMP_ID_IMU
FIX_COMPID = 158              # MAV_COMP_ID_PERIPHERAL
MAV_FRAME_BODY_FRD = 12
MAV_FRAME_LOCAL_FRD = 20
QUALITY_LOCK = 100
QUALITY_FAILED = -1
_NAN = math.nan
_COV_LEN = 21
_TWO_PI = 2.0 * math.pi


def _usec(t_s: float) -> int:
    return int(round(t_s * 1e6))


def encode_dvl(s: DvlSample) -> dict[str, Any]:
    """ODOMETRY fields of a DVL sample (module table)."""
    vel_cov = [0.0] * _COV_LEN
    if s.valid:
        vel_cov[0] = vel_cov[6] = s.sigma_m_s * s.sigma_m_s
    else:
        vel_cov[0] = _NAN
    vel_cov[11] = _NAN
    pose_cov = [0.0] * _COV_LEN
    pose_cov[0] = _NAN
    return dict(time_usec=_usec(s.t_s), frame_id=MAV_FRAME_LOCAL_FRD,
                child_frame_id=MAV_FRAME_BODY_FRD, x=_NAN, y=_NAN, z=_NAN,
                q=[_NAN, 0.0, 0.0, 0.0], vx=s.u_m_s, vy=s.v_m_s, vz=_NAN, rollspeed=_NAN,
                pitchspeed=_NAN, yawspeed=_NAN, pose_covariance=pose_cov,
                velocity_covariance=vel_cov, reset_counter=0, estimator_type=0,
                quality=QUALITY_LOCK if s.valid else QUALITY_FAILED)


def decode_dvl(time_usec: Any, child_frame_id: Any, vx: Any, vy: Any,
               velocity_covariance: Sequence[Any], quality: Any) -> DvlSample | None:
    """The DVL sample of a received ODOMETRY, or None (module text). A velocity in another
    frame than the body's is refused; quality -1 (or a NaN velocity) is a lost lock."""
    try:
        if int(child_frame_id) != MAV_FRAME_BODY_FRD or len(velocity_covariance) < 7:
            return None
        t_s = int(time_usec) * 1e-6
        u, v, q = float(vx), float(vy), int(quality)
        if q == QUALITY_FAILED or math.isnan(u) or math.isnan(v):
            return DvlSample.lost(t_s)
        var = float(velocity_covariance[0])
        sigma = math.sqrt(var) if math.isfinite(var) and var >= 0.0 else 0.0
        return DvlSample(t_s, u, v, True, sigma)
    except (TypeError, ValueError, OverflowError, ParameterError):
        return None


def encode_ahrs(s: AhrsSample) -> dict[str, Any]:
    """ATTITUDE fields of an AHRS sample (module table)."""
    yaw = (s.heading_rad + math.pi) % _TWO_PI - math.pi
    return dict(time_boot_ms=int(round(s.t_s * 1e3)), roll=0.0, pitch=0.0, yaw=yaw,
                rollspeed=0.0, pitchspeed=0.0, yawspeed=s.yaw_rate_rad_s)


def decode_ahrs(time_boot_ms: Any, yaw: Any, yawspeed: Any) -> AhrsSample | None:
    """The AHRS sample of a received ATTITUDE, or None (a heading beyond +-2 pi is
    refused as garbage)."""
    try:
        h = float(yaw)
        if not abs(h) <= _TWO_PI:
            return None
        return AhrsSample(int(time_boot_ms) * 1e-3, h, float(yawspeed))
    except (TypeError, ValueError, OverflowError, ParameterError):
        return None


def encode_fix(f: PositionFix) -> dict[str, Any]:
    """GLOBAL_VISION_POSITION_ESTIMATE fields of a position fix (module table)."""
    cov = [0.0] * _COV_LEN
    var = f.sigma_m * f.sigma_m
    cov[0] = cov[6] = var
    for i in (11, 15, 18, 20):
        cov[i] = _NAN
    return dict(usec=_usec(f.t_s), x=f.north_m, y=f.east_m, z=_NAN, roll=_NAN, pitch=_NAN,
                yaw=_NAN, covariance=cov, reset_counter=0)


def decode_fix(usec: Any, x: Any, y: Any, covariance: Sequence[Any],
               arrival_s: float) -> PositionFix | None:
    """The position fix of a received GLOBAL_VISION_POSITION_ESTIMATE that arrived at
    ``arrival_s`` (s, the receiver's sim time), or None; a time of validity after the
    arrival is refused. The sigma is the larger of the two axes' (0 when unknown)."""
    try:
        t_s = int(usec) * 1e-6
        if len(covariance) < 7:
            return None
        vs = [float(covariance[0]), float(covariance[6])]
        ok = [v for v in vs if math.isfinite(v) and v >= 0.0]
        sigma = math.sqrt(max(ok)) if len(ok) == 2 else 0.0
        return PositionFix(t_s, float(arrival_s), float(x), float(y), sigma)
    except (TypeError, ValueError, OverflowError, ParameterError):
        return None


__all__ = ["AHRS_COMPID", "DVL_COMPID", "FIX_COMPID", "MAV_FRAME_BODY_FRD",
           "MAV_FRAME_LOCAL_FRD", "QUALITY_FAILED", "QUALITY_LOCK", "decode_ahrs",
           "decode_dvl", "decode_fix", "encode_ahrs", "encode_dvl", "encode_fix"]
