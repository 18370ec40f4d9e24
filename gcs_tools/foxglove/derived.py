"""Foxglove well-known messages derived from the MAVLink traffic, for the 3D, Map and Log panels.

Frames (``frame_id`` values) and how MAVLink's NED maps to Foxglove's z-up 3D panel:

``world``
    East-North-Up (x east, y north, z up), origin at the MAVLink local origin. This is the
    frame to pick as the 3D panel's display frame: z is up, the sea surface is the xy-plane
    and the vehicle dives towards -z.
``ned``
    MAVLink's local North-East-Down frame (LOCAL_POSITION_NED, POSITION_TARGET_LOCAL_NED,
    mission items in local frames), same origin. ``/tf`` carries the constant transform
    ``world -> ned``: zero translation and the rotation q = (x, y, z, w) = (1/sqrt2, 1/sqrt2,
    0, 0), a half turn about the north-east bisector, which maps ned x (north) to world y,
    ned y (east) to world x and ned z (down) to world -z.
``base_link``
    The vehicle body frame, forward-right-down (MAVLink/SNAME convention). ``/tf`` carries
    ``ned -> base_link`` from the vehicle's LOCAL_POSITION_NED (translation, m) and ATTITUDE
    (ZYX Euler angles roll, pitch, yaw -> quaternion).

Topics (schema): ``/tf`` (foxglove.FrameTransform), ``/vehicle/pose`` (foxglove.PoseInFrame,
in ``ned``), ``/vehicle/location`` (foxglove.LocationFix, from GLOBAL_POSITION_INT),
``/reference/path`` (foxglove.PosesInFrame: history of POSITION_TARGET_LOCAL_NED positions;
a reference with z ignored in ``type_mask`` is drawn at the vehicle's depth),
``/mission/waypoints`` (foxglove.PosesInFrame: the mission items seen on the wire) and
``/log`` (foxglove.Log, from STATUSTEXT). Every ``timestamp`` is the log time (sim time) of
the MAVLink message it comes from.
"""

from __future__ import annotations

import json
import math
import types
from dataclasses import dataclass
from importlib import resources
from typing import Any

from autopilot.link import ids
from autopilot.link.statustext import Reassembler
from autopilot.mission import constants as mc

SCHEMA_FILES = types.MappingProxyType({
    "foxglove.PoseInFrame": "PoseInFrame.json",
    "foxglove.PosesInFrame": "PosesInFrame.json",
    "foxglove.FrameTransform": "FrameTransform.json",
    "foxglove.LocationFix": "LocationFix.json",
    "foxglove.Log": "Log.json",
})

WORLD_FRAME = "world"
NED_FRAME = "ned"
BODY_FRAME = "base_link"

TOPIC_TF = "/tf"
TOPIC_POSE = "/vehicle/pose"
TOPIC_LOCATION = "/vehicle/location"
TOPIC_REFERENCE_PATH = "/reference/path"
TOPIC_WAYPOINTS = "/mission/waypoints"
TOPIC_LOG = "/log"

SQRT_HALF = math.sqrt(0.5)
Q_WORLD_TO_NED = (SQRT_HALF, SQRT_HALF, 0.0, 0.0)
"""(x, y, z, w) rotation of the ``ned`` frame in ``world`` (ENU)."""
Q_IDENTITY = (0.0, 0.0, 0.0, 1.0)

SEVERITY_WARNING = 4  # MAV_SEVERITY_WARNING: a text whose last chunk never came
SEVERITY_TO_LEVEL = (5, 5, 5, 4, 3, 2, 2, 1)
"""foxglove.LogLevel for MAV_SEVERITY 0..7: EMERGENCY, ALERT, CRITICAL -> FATAL (5), ERROR ->
ERROR (4), WARNING -> WARNING (3), NOTICE, INFO -> INFO (2), DEBUG -> DEBUG (1); other values
-> UNKNOWN (0)."""

EARTH_RADIUS_M = 6378137.0
POSITION_NAV_COMMANDS = frozenset({16, 17, 18, 19, 21, 22, 31, 82})
"""MAV_CMD_NAV_* that carry a position: WAYPOINT, LOITER_UNLIM/TURNS/TIME, LAND, TAKEOFF,
LOITER_TO_ALT, SPLINE_WAYPOINT."""
MISSION_TYPE_MISSION = 0
MISSION_TYPE_ALL = 255
TYPEMASK_XY_IGNORE = 0b011
TYPEMASK_Z_IGNORE = 0b100
TYPEMASK_YAW_IGNORE = 1024
HDG_UNKNOWN = 65535

WANTED = frozenset({
    "LOCAL_POSITION_NED", "ATTITUDE", "GLOBAL_POSITION_INT", "POSITION_TARGET_LOCAL_NED",
    "GPS_GLOBAL_ORIGIN", "MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_ITEM",
    "MISSION_CLEAR_ALL", "STATUSTEXT",
})
"""MAVLink messages the deriver looks at."""
VEHICLE_ONLY = frozenset({"LOCAL_POSITION_NED", "ATTITUDE", "GLOBAL_POSITION_INT",
                          "POSITION_TARGET_LOCAL_NED"})
"""Of those, the ones taken from the vehicle only (the sim's truth copies are not derived)."""


def load_schema(name: str) -> bytes:
    """The packaged JSON Schema text of Foxglove schema ``name`` (e.g. foxglove.PoseInFrame)."""
    try:
        filename = SCHEMA_FILES[name]
    except KeyError:
        raise KeyError(f"no packaged Foxglove schema {name!r}; have {sorted(SCHEMA_FILES)}") \
            from None
    return resources.files("gcs_tools.foxglove").joinpath("schemas", filename).read_bytes()


def timestamp(t_ns: int) -> dict[str, int]:
    """Foxglove ``time`` from nanoseconds."""
    t_ns = max(int(t_ns), 0)
    return {"sec": t_ns // 1_000_000_000, "nsec": t_ns % 1_000_000_000}


def quaternion_from_euler(roll: float, pitch: float, yaw: float) -> tuple[float, ...]:
    """(x, y, z, w) of the ZYX Euler rotation R = Rz(yaw) Ry(pitch) Rx(roll), angles in rad.

    This is MAVLink's ATTITUDE convention: the rotation of the body frame (FRD) in NED.
    """
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
            cr * cp * cy + sr * sp * sy)


def rotate(q: tuple[float, ...], v: tuple[float, float, float]) -> tuple[float, float, float]:
    """Rotate vector ``v`` by unit quaternion ``q`` = (x, y, z, w)."""
    x, y, z, w = q
    vx, vy, vz = v
    # t = 2 q_vec x v ; v' = v + w t + q_vec x t
    tx, ty, tz = 2 * (y * vz - z * vy), 2 * (z * vx - x * vz), 2 * (x * vy - y * vx)
    return (vx + w * tx + (y * tz - z * ty),
            vy + w * ty + (z * tx - x * tz),
            vz + w * tz + (x * ty - y * tx))


def _vec(x: float, y: float, z: float) -> dict[str, float]:
    return {"x": float(x), "y": float(y), "z": float(z)}


def _quat(q: tuple[float, ...]) -> dict[str, float]:
    return {"x": float(q[0]), "y": float(q[1]), "z": float(q[2]), "w": float(q[3])}


def _finite(*values: float) -> bool:
    return all(math.isfinite(v) for v in values)


def _dumps(obj: dict[str, Any]) -> bytes:
    return json.dumps(obj, separators=(",", ":"), allow_nan=False).encode()


def frame_transform(t_ns: int, parent: str, child: str, translation: tuple[float, ...],
                    rotation: tuple[float, ...]) -> dict[str, Any]:
    """A foxglove.FrameTransform message (child frame's pose in the parent frame)."""
    return {"timestamp": timestamp(t_ns), "parent_frame_id": parent, "child_frame_id": child,
            "translation": _vec(*translation), "rotation": _quat(rotation)}


def pose(position: tuple[float, ...], orientation: tuple[float, ...]) -> dict[str, Any]:
    """A foxglove.Pose."""
    return {"position": _vec(*position), "orientation": _quat(orientation)}


def log_message(t_ns: int, severity: int, text: str, name: str) -> dict[str, Any]:
    """A foxglove.Log from a MAVLink STATUSTEXT severity (MAV_SEVERITY) and text."""
    level = SEVERITY_TO_LEVEL[severity] if 0 <= severity < len(SEVERITY_TO_LEVEL) else 0
    return {"timestamp": timestamp(t_ns), "level": level, "message": text, "name": name,
            "file": "", "line": 0}


def location_fix(t_ns: int, fields: dict[str, Any]) -> dict[str, Any]:
    """A foxglove.LocationFix from GLOBAL_POSITION_INT fields (degE7, mm, cm/s, cdeg)."""
    msg: dict[str, Any] = {
        "timestamp": timestamp(t_ns), "frame_id": BODY_FRAME,
        "latitude": fields["lat"] / 1e7, "longitude": fields["lon"] / 1e7,
        "altitude": fields["alt"] / 1000.0,
        "position_covariance": [0.0] * 9, "position_covariance_type": 0,
        # NED cm/s -> ENU m/s
        "velocity": _vec(fields["vy"] / 100.0, fields["vx"] / 100.0, -fields["vz"] / 100.0),
    }
    if fields["hdg"] != HDG_UNKNOWN:
        msg["heading"] = math.radians(fields["hdg"] / 100.0)
    return msg


@dataclass(frozen=True)
class DeriverSettings:
    """What the Foxglove deriver listens to and how it thins the reference path.

    Attributes
    ----------
    vehicle : tuple of int
        (sysid, compid) whose LOCAL_POSITION_NED, ATTITUDE, GLOBAL_POSITION_INT and
        POSITION_TARGET_LOCAL_NED are the vehicle's (the autopilot, 1/1).
    names : tuple of ((int, int), str)
        Known sources and the ``name`` their STATUSTEXT gets in foxglove.Log.
    path_spacing_m : float
        A reference point is kept when it is this far from the last kept one.
    path_max_points : int
        When the path reaches this many points every other one is dropped (keeps the whole
        path at half the resolution).
    path_period_s : float
        /reference/path is republished at most once per this much log (sim) time.
    static_tf_period_s : float
        world -> ned is republished once per this much log time (so any seek finds it).
    """

    vehicle: tuple[int, int] = (ids.VEHICLE_SYSID, ids.VEHICLE_COMPID)
    names: tuple[tuple[tuple[int, int], str], ...] = (
        ((ids.VEHICLE_SYSID, ids.VEHICLE_COMPID), "autopilot"),
        ((ids.SIM_SYSID, ids.SIM_COMPID), "sim"))
    path_spacing_m: float = 0.25
    path_max_points: int = 2000
    path_period_s: float = 1.0
    static_tf_period_s: float = 1.0

    def __post_init__(self) -> None:
        for name in ("path_spacing_m", "path_period_s", "static_tf_period_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name}: expected a finite value >= 0, got {value!r}")
        if self.path_max_points < 2:
            raise ValueError(f"path_max_points: expected >= 2, got {self.path_max_points!r}")


Derived = tuple[str, str, bytes]
"""(topic, Foxglove schema name, JSON payload) of one derived message."""


class FoxgloveDeriver:
    """Turns the MAVLink messages of :data:`WANTED` into Foxglove messages.

    Call :meth:`feed` for each such message (with its log time) and :meth:`finish` at the
    end; both return the derived messages to write, in order.
    """

    def __init__(self, settings: DeriverSettings | None = None) -> None:
        self.settings = settings or DeriverSettings()
        self._names = dict(self.settings.names)
        self._attitude: tuple[int, tuple[float, ...]] | None = None  # (time_boot_ms, q)
        self._pending_pos: tuple[int, int, tuple[float, ...]] | None = None  # (ms, t_ns, xyz)
        self._next_static_tf_ns: int | None = None
        self._vehicle_z: float | None = None
        self._path: list[tuple[tuple[float, float, float], bytes]] = []  # (xyz, pose JSON)
        self._path_dirty = False
        self._next_path_ns = 0
        self._origin: tuple[float, float, float] | None = None  # lat deg, lon deg, alt m
        self._mission: dict[int, tuple[int, int, float, float, float, bool]] = {}
        self._mission_count: int | None = None
        self._texts = Reassembler()

    def wants(self, sysid: int, compid: int, msgname: str) -> bool:
        """Whether :meth:`feed` uses messages ``msgname`` from ``(sysid, compid)``."""
        return msgname in WANTED and (msgname not in VEHICLE_ONLY
                                      or (sysid, compid) == self.settings.vehicle)

    def feed(self, sysid: int, compid: int, msgname: str, fields: dict[str, Any],
             t_ns: int) -> list[Derived]:
        """Derived messages caused by one MAVLink message (``fields`` as ``to_dict()``).

        Messages that :meth:`wants` rejects are ignored.
        """
        out: list[Derived] = []
        if self._next_static_tf_ns is None or t_ns >= self._next_static_tf_ns:
            out.append((TOPIC_TF, "foxglove.FrameTransform", _dumps(frame_transform(
                t_ns, WORLD_FRAME, NED_FRAME, (0.0, 0.0, 0.0), Q_WORLD_TO_NED))))
            self._next_static_tf_ns = t_ns + int(self.settings.static_tf_period_s * 1e9)
        if self.wants(sysid, compid, msgname):
            getattr(self, "_on_" + msgname.lower())(sysid, compid, fields, t_ns, out)
        if self._path_dirty and t_ns >= self._next_path_ns:
            out.append(self._path_message(t_ns))
        return out

    def finish(self, t_ns: int) -> list[Derived]:
        """Flush what is pending: the last vehicle pose and the latest reference path."""
        out: list[Derived] = []
        if self._pending_pos is not None:
            self._emit_pose(out)
        if self._path_dirty:
            out.append(self._path_message(t_ns))
        for (sysid, compid), stale in self._texts.expire(math.inf):
            self._log(out, t_ns, sysid, compid, SEVERITY_WARNING, stale)
        return out

    # vehicle pose ---------------------------------------------------------------------
    def _on_attitude(self, sysid, compid, f, t_ns, out) -> None:
        if not _finite(f["roll"], f["pitch"], f["yaw"]):
            return
        self._attitude = (f["time_boot_ms"], quaternion_from_euler(f["roll"], f["pitch"],
                                                                   f["yaw"]))
        pending = self._pending_pos
        if pending is not None and pending[0] <= f["time_boot_ms"]:
            self._emit_pose(out)

    def _on_local_position_ned(self, sysid, compid, f, t_ns, out) -> None:
        if not _finite(f["x"], f["y"], f["z"]):
            return
        if self._pending_pos is not None:  # no ATTITUDE came for the previous one
            self._emit_pose(out)
        self._pending_pos = (f["time_boot_ms"], t_ns, (f["x"], f["y"], f["z"]))
        self._vehicle_z = f["z"]
        if self._attitude is not None and self._attitude[0] == f["time_boot_ms"]:
            self._emit_pose(out)

    def _emit_pose(self, out: list[Derived]) -> None:
        """Pose of the pending position with the latest attitude (identity if none yet)."""
        _ms, t_ns, xyz = self._pending_pos
        self._pending_pos = None
        q = self._attitude[1] if self._attitude is not None else Q_IDENTITY
        out.append((TOPIC_POSE, "foxglove.PoseInFrame", _dumps(
            {"timestamp": timestamp(t_ns), "frame_id": NED_FRAME, "pose": pose(xyz, q)})))
        out.append((TOPIC_TF, "foxglove.FrameTransform", _dumps(
            frame_transform(t_ns, NED_FRAME, BODY_FRAME, xyz, q))))

    def _on_global_position_int(self, sysid, compid, f, t_ns, out) -> None:
        out.append((TOPIC_LOCATION, "foxglove.LocationFix", _dumps(location_fix(t_ns, f))))

    # reference path ----------------------------------------------------------------------
    def _on_position_target_local_ned(self, sysid, compid, f, t_ns, out) -> None:
        mask = f["type_mask"]
        if mask & TYPEMASK_XY_IGNORE or not _finite(f["x"], f["y"]):
            return
        if mask & TYPEMASK_Z_IGNORE or not _finite(f["z"]):  # a 2-D reference: at the
            z = self._vehicle_z if self._vehicle_z is not None else 0.0  # vehicle's depth
        else:
            z = f["z"]
        xyz = (f["x"], f["y"], z)
        if self._path and math.dist(self._path[-1][0], xyz) < self.settings.path_spacing_m:
            return
        if not f["type_mask"] & TYPEMASK_YAW_IGNORE and _finite(f["yaw"]):
            q = quaternion_from_euler(0.0, 0.0, f["yaw"])
        elif _finite(f["vx"], f["vy"]) and (f["vx"] or f["vy"]):
            q = quaternion_from_euler(0.0, 0.0, math.atan2(f["vy"], f["vx"]))
        else:
            q = Q_IDENTITY
        self._path.append((xyz, _dumps(pose(xyz, q))))
        if len(self._path) >= self.settings.path_max_points:
            last = self._path[-1]
            self._path = self._path[:-1:2] + [last]
        self._path_dirty = True

    def _path_message(self, t_ns: int) -> Derived:
        self._path_dirty = False
        self._next_path_ns = t_ns + int(self.settings.path_period_s * 1e9)
        head = _dumps({"timestamp": timestamp(t_ns), "frame_id": NED_FRAME, "poses": []})
        body = b",".join(p for _xyz, p in self._path)
        return (TOPIC_REFERENCE_PATH, "foxglove.PosesInFrame", head[:-2] + body + b"]}")

    # mission ---------------------------------------------------------------------------
    def _on_gps_global_origin(self, sysid, compid, f, t_ns, out) -> None:
        origin = (f["latitude"] / 1e7, f["longitude"] / 1e7, f["altitude"] / 1000.0)
        if origin != self._origin:
            self._origin = origin
            if self._mission:
                out.append(self._waypoints_message(t_ns))

    def _on_mission_count(self, sysid, compid, f, t_ns, out) -> None:
        if f["mission_type"] == MISSION_TYPE_MISSION:
            self._mission = {}
            self._mission_count = f["count"]
            out.append(self._waypoints_message(t_ns))

    def _on_mission_clear_all(self, sysid, compid, f, t_ns, out) -> None:
        if f["mission_type"] in (MISSION_TYPE_MISSION, MISSION_TYPE_ALL):
            self._mission = {}
            self._mission_count = 0
            out.append(self._waypoints_message(t_ns))

    def _on_mission_item_int(self, sysid, compid, f, t_ns, out) -> None:
        self._mission_item(f, t_ns, out, integer=True)

    def _on_mission_item(self, sysid, compid, f, t_ns, out) -> None:
        self._mission_item(f, t_ns, out, integer=False)

    def _mission_item(self, f, t_ns, out, integer: bool) -> None:
        if f["mission_type"] != MISSION_TYPE_MISSION:
            return
        if self._mission_count is not None and f["seq"] >= self._mission_count:
            return
        item = (f["frame"], f["command"], f["x"], f["y"], f["z"], integer)
        if self._mission.get(f["seq"]) != item:
            self._mission[f["seq"]] = item
            out.append(self._waypoints_message(t_ns))

    def _waypoint_ned(self, item) -> tuple[float, float, float] | None:
        frame, command, x, y, z, integer = item
        if command not in POSITION_NAV_COMMANDS:
            return None
        if frame == mc.MAV_FRAME_LOCAL_NED:
            scale = 1e-4 if integer else 1.0
            ned = (x * scale, y * scale, z)
        elif frame == mc.MAV_FRAME_LOCAL_ENU:
            scale = 1e-4 if integer else 1.0
            ned = (y * scale, x * scale, -z)
        elif frame in mc.GLOBAL_FRAMES:
            if self._origin is None:
                return None
            lat0, lon0, alt0 = self._origin
            scale = 1e-7 if integer else 1.0
            lat, lon = x * scale, y * scale
            north = math.radians(lat - lat0) * EARTH_RADIUS_M
            east = math.radians(lon - lon0) * EARTH_RADIUS_M * math.cos(math.radians(lat0))
            down = -(z - alt0) if frame in mc.GLOBAL_ABSOLUTE_FRAMES else -z
            ned = (north, east, down)
        else:
            return None
        return ned if _finite(*ned) else None

    def _waypoints_message(self, t_ns: int) -> Derived:
        poses = []
        for seq in sorted(self._mission):
            ned = self._waypoint_ned(self._mission[seq])
            if ned is not None:
                poses.append(pose(ned, Q_IDENTITY))
        return (TOPIC_WAYPOINTS, "foxglove.PosesInFrame", _dumps(
            {"timestamp": timestamp(t_ns), "frame_id": NED_FRAME, "poses": poses}))

    # log -------------------------------------------------------------------------------
    def _on_statustext(self, sysid, compid, f, t_ns, out) -> None:
        now = t_ns / 1e9
        for (s_id, c_id), stale in self._texts.expire(now):   # a lost last chunk
            self._log(out, t_ns, s_id, c_id, SEVERITY_WARNING, stale)
        text = self._texts.feed((sysid, compid), f["text"], f["id"], f["chunk_seq"], now)
        if text is not None:
            self._log(out, t_ns, sysid, compid, f["severity"], text)

    def _log(self, out, t_ns: int, sysid: int, compid: int, severity: int, text: str) -> None:
        name = self._names.get((sysid, compid), f"mavlink {sysid}/{compid}")
        out.append((TOPIC_LOG, "foxglove.Log", _dumps(
            log_message(t_ns, severity, text, name))))
