"""Foxglove messages derived from MAVLink: frames, schemas (validated), mission and path."""

from __future__ import annotations

import hashlib
import json
import math

import jsonschema
import numpy as np
import pytest

from gcs_tools.foxglove import derived as fx

# sha256 of the vendored schemas in gcs_tools/foxglove/schemas/: Foxglove's own, unchanged,
# from the foxglove-sdk repository's schemas/jsonschema/ at commit
# ca8a1ced73b2737d03e2e3f282b57359a1a4cb72 (2026-08-17; see the README there). Updating a
# schema from upstream means updating its hash here, deliberately.
SCHEMA_SHA256 = {
    "foxglove.FrameTransform": "2e69a6dede05bd8f860ac8492cb482c01ced5038281b7e8909648dab2f203c7a",
    "foxglove.LocationFix": "95f0593820c44c7b573c0038ab17670b972a1843ce1e7267cae68fb622e801c2",
    "foxglove.Log": "9602ec5df10d88c9da8b73b1979f9eeaa32802de744ba1f7887dfc3a09b4d932",
    "foxglove.PoseInFrame": "608bb6dfe9fc59cd285b71756304b9ed27a412f9612031d88e81b9821d213d42",
    "foxglove.PosesInFrame": "84cdef3a262e2d9749c945f85632e5008f4ecc0215a78d9cf3502ae1809a83eb",
}
VEHICLE = (1, 1)
SIM = (250, 191)


def validator(name: str) -> jsonschema.Draft202012Validator:
    return jsonschema.Draft202012Validator(json.loads(fx.load_schema(name)))


def check(derived: list) -> list[dict]:
    """Validate every derived message against its Foxglove schema; return them decoded."""
    out = []
    for topic, schema, payload in derived:
        msg = json.loads(payload)
        validator(schema).validate(msg)
        out.append({"topic": topic, "schema": schema, **msg})
    return out


@pytest.mark.parametrize("name", sorted(fx.SCHEMA_FILES))
def test_packaged_schemas_are_foxgloves(name):
    schema = json.loads(fx.load_schema(name))
    assert schema["title"] == name
    jsonschema.Draft202012Validator.check_schema(schema)
    assert hashlib.sha256(fx.load_schema(name)).hexdigest() == SCHEMA_SHA256[name]


def test_every_packaged_schema_is_pinned():
    assert set(SCHEMA_SHA256) == set(fx.SCHEMA_FILES)


def test_world_to_ned_rotation_maps_axes():
    q = fx.Q_WORLD_TO_NED
    # ned x (north) -> world y, ned y (east) -> world x, ned z (down) -> world -z
    np.testing.assert_allclose(fx.rotate(q, (1, 0, 0)), (0, 1, 0), atol=1e-15)
    np.testing.assert_allclose(fx.rotate(q, (0, 1, 0)), (1, 0, 0), atol=1e-15)
    np.testing.assert_allclose(fx.rotate(q, (0, 0, 1)), (0, 0, -1), atol=1e-15)


def test_euler_quaternion_convention():
    # yaw 90 deg: body forward points east; pitch up 30 deg: forward rises (-down)
    np.testing.assert_allclose(fx.rotate(fx.quaternion_from_euler(0, 0, math.pi / 2),
                                         (1, 0, 0)), (0, 1, 0), atol=1e-12)
    np.testing.assert_allclose(
        fx.rotate(fx.quaternion_from_euler(0, math.radians(30), 0), (1, 0, 0)),
        (math.cos(math.radians(30)), 0, -0.5), atol=1e-12)
    # roll 90 deg: starboard (y) points down
    np.testing.assert_allclose(fx.rotate(fx.quaternion_from_euler(math.pi / 2, 0, 0),
                                         (0, 1, 0)), (0, 0, 1), atol=1e-12)
    q = fx.quaternion_from_euler(0.3, -0.2, 2.0)
    assert math.isclose(sum(c * c for c in q), 1.0, rel_tol=1e-12)


def lpn(t_ms, x=1.0, y=2.0, z=3.0):
    return {"time_boot_ms": t_ms, "x": x, "y": y, "z": z, "vx": 0.0, "vy": 0.0, "vz": 0.0}


def att(t_ms, roll=0.0, pitch=0.0, yaw=0.0):
    return {"time_boot_ms": t_ms, "roll": roll, "pitch": pitch, "yaw": yaw,
            "rollspeed": 0.0, "pitchspeed": 0.0, "yawspeed": 0.0}


def test_pose_pairs_position_and_attitude_of_the_same_time_in_either_order():
    d = fx.FoxgloveDeriver()
    first = check(d.feed(*VEHICLE, "ATTITUDE", att(100, yaw=math.pi / 2), 100_000_000))
    assert [m["child_frame_id"] for m in first] == ["ned"]  # only world -> ned so far
    assert first[0]["parent_frame_id"] == "world"
    out = check(d.feed(*VEHICLE, "LOCAL_POSITION_NED", lpn(100), 100_000_000))
    pose = next(m for m in out if m["topic"] == fx.TOPIC_POSE)
    assert pose["frame_id"] == "ned"
    assert pose["timestamp"] == {"sec": 0, "nsec": 100_000_000}
    assert pose["pose"]["position"] == {"x": 1.0, "y": 2.0, "z": 3.0}
    np.testing.assert_allclose(list(pose["pose"]["orientation"].values()),
                               fx.quaternion_from_euler(0, 0, math.pi / 2))
    tf = next(m for m in out if m["topic"] == fx.TOPIC_TF)
    assert (tf["parent_frame_id"], tf["child_frame_id"]) == ("ned", "base_link")
    # position first, then the attitude of the same time: one pose, with that attitude
    out = check(d.feed(*VEHICLE, "LOCAL_POSITION_NED", lpn(200), 200_000_000))
    assert not [m for m in out if m["topic"] == fx.TOPIC_POSE]
    out = check(d.feed(*VEHICLE, "ATTITUDE", att(200, roll=0.5), 200_000_000))
    [pose] = [m for m in out if m["topic"] == fx.TOPIC_POSE]
    np.testing.assert_allclose(list(pose["pose"]["orientation"].values()),
                               fx.quaternion_from_euler(0.5, 0, 0))


def test_sim_truth_is_not_the_vehicle():
    d = fx.FoxgloveDeriver()
    assert not d.wants(*SIM, "LOCAL_POSITION_NED")
    assert not d.wants(*SIM, "GLOBAL_POSITION_INT")
    assert d.wants(*SIM, "STATUSTEXT") and d.wants(*VEHICLE, "ATTITUDE")
    assert d.feed(*SIM, "LOCAL_POSITION_NED", lpn(1), 1)[1:] == []


def test_location_fix_from_global_position_int():
    d = fx.FoxgloveDeriver()
    f = {"time_boot_ms": 5, "lat": 415243000, "lon": -706712000, "alt": -3000,
         "relative_alt": -3000, "vx": 150, "vy": -50, "vz": 10, "hdg": 9000}
    [loc] = [m for m in check(d.feed(*VEHICLE, "GLOBAL_POSITION_INT", f, 5_000_000))
             if m["topic"] == fx.TOPIC_LOCATION]
    assert (loc["latitude"], loc["longitude"], loc["altitude"]) == (41.5243, -70.6712, -3.0)
    assert loc["heading"] == pytest.approx(math.pi / 2)
    assert loc["velocity"] == {"x": -0.5, "y": 1.5, "z": -0.1}  # ENU
    f["hdg"] = 65535
    [loc] = [m for m in check(d.feed(*VEHICLE, "GLOBAL_POSITION_INT", f, 6_000_000))
             if m["topic"] == fx.TOPIC_LOCATION]
    assert "heading" not in loc


@pytest.mark.parametrize("severity,level", [(0, 5), (2, 5), (3, 4), (4, 3), (5, 2), (6, 2),
                                            (7, 1), (42, 0)])
def test_statustext_severity_to_log_level(severity, level):
    d = fx.FoxgloveDeriver()
    out = check(d.feed(*VEHICLE, "STATUSTEXT",
                       {"severity": severity, "text": "hi", "id": 0, "chunk_seq": 0}, 7))
    [log] = [m for m in out if m["topic"] == fx.TOPIC_LOG]
    assert (log["level"], log["message"], log["name"]) == (level, "hi", "autopilot")


def test_chunked_statustext_is_joined():
    d = fx.FoxgloveDeriver()
    a, b = "x" * 50, "tail"
    assert not [m for m in d.feed(*SIM, "STATUSTEXT", {"severity": 6, "text": a, "id": 9,
                                                       "chunk_seq": 0}, 1)
                if m[0] == fx.TOPIC_LOG]
    out = check(d.feed(*SIM, "STATUSTEXT", {"severity": 6, "text": b, "id": 9,
                                            "chunk_seq": 1}, 2))
    [log] = [m for m in out if m["topic"] == fx.TOPIC_LOG]
    assert log["message"] == a + b and log["name"] == "sim"


def item(seq, x, y, z, frame=1, command=16, integer=True):
    return {"target_system": 1, "target_component": 1, "seq": seq, "frame": frame,
            "command": command, "current": 0, "autocontinue": 1, "param1": 0.0,
            "param2": 0.0, "param3": 0.0, "param4": math.nan, "x": x, "y": y, "z": z,
            "mission_type": 0}


def waypoints(out):
    [wp] = [m for m in out if m["topic"] == fx.TOPIC_WAYPOINTS][-1:]
    return [tuple(p["position"].values()) for p in wp["poses"]]


def test_mission_waypoints_local_and_global():
    d = fx.FoxgloveDeriver()
    check(d.feed(255, 190, "MISSION_COUNT", {"target_system": 1, "target_component": 1,
                                              "count": 3, "mission_type": 0}, 1))
    check(d.feed(255, 190, "MISSION_ITEM_INT", item(0, 100000, -50000, 2.0), 2))
    out = check(d.feed(255, 190, "MISSION_ITEM_INT", item(1, 0, 0, 0, command=178), 3))
    assert waypoints(out) == [(10.0, -5.0, 2.0)]  # DO_CHANGE_SPEED has no position
    # a global item waits for the origin, then is placed 111.3 m north (flat earth)
    out = check(d.feed(255, 190, "MISSION_ITEM_INT", item(2, 415253000, -706712000, -4.0,
                                                          frame=5), 4))
    assert waypoints(out) == [(10.0, -5.0, 2.0)]
    out = check(d.feed(*VEHICLE, "GPS_GLOBAL_ORIGIN", {"latitude": 415243000,
                                                       "longitude": -706712000,
                                                       "altitude": 0, "time_usec": 0}, 5))
    (n0, e0, d0), (n1, e1, d1) = waypoints(out)
    assert (n0, e0, d0) == (10.0, -5.0, 2.0)
    # 0.001 deg of latitude on a 6378137 m sphere
    assert n1 == pytest.approx(math.radians(0.001) * 6378137.0, rel=1e-9)
    assert e1 == pytest.approx(0.0, abs=1e-6) and d1 == 4.0
    out = check(d.feed(255, 190, "MISSION_CLEAR_ALL", {"target_system": 1,
                                                       "target_component": 1,
                                                       "mission_type": 0}, 6))
    assert waypoints(out) == []


def target(t_ms, x, y, yaw=0.0, mask=0):
    return {"time_boot_ms": t_ms, "coordinate_frame": 1, "type_mask": mask, "x": x, "y": y,
            "z": 1.0, "vx": 1.0, "vy": 0.0, "vz": 0.0, "afx": 0.0, "afy": 0.0, "afz": 0.0,
            "yaw": yaw, "yaw_rate": 0.0}


def test_reference_path_thinned_bounded_and_periodic():
    d = fx.FoxgloveDeriver(fx.DeriverSettings(path_spacing_m=1.0, path_max_points=10,
                                              path_period_s=1.0))
    paths = []
    for k in range(200):  # 0.1 m per 10 ms: a point every 10 steps, 20 points in 2 s
        t_ns = k * 10_000_000
        out = check(d.feed(*VEHICLE, "POSITION_TARGET_LOCAL_NED",
                           target(k * 10, 0.1 * k, 0.0), t_ns))
        paths += [m for m in out if m["topic"] == fx.TOPIC_REFERENCE_PATH]
    # published at t = 0, 1.0 s (period) ...
    assert [p["timestamp"]["sec"] + p["timestamp"]["nsec"] / 1e9 for p in paths] == [0.0, 1.0]
    final = check(d.finish(2_000_000_000))
    [last] = [m for m in final if m["topic"] == fx.TOPIC_REFERENCE_PATH]
    xs = [p["position"]["x"] for p in last["poses"]]
    assert len(xs) < 10 and xs[0] == 0.0 and xs == sorted(xs)  # decimated, whole path kept
    assert xs[-1] == pytest.approx(19.0, abs=1e-9)
    # x/y ignored: no point
    d2 = fx.FoxgloveDeriver()
    d2.feed(*VEHICLE, "POSITION_TARGET_LOCAL_NED", target(0, 5, 5, mask=0b011), 0)
    assert d2.finish(1) == []


def test_planar_reference_is_drawn_at_the_vehicle_depth():
    # the autopilot's 2-D reference: z (and yaw) ignored, as its type_mask 3364 says
    d = fx.FoxgloveDeriver()
    d.feed(*VEHICLE, "LOCAL_POSITION_NED", lpn(0, z=7.5), 0)
    out = d.feed(*VEHICLE, "POSITION_TARGET_LOCAL_NED", target(0, 1.0, 2.0, mask=3364), 0)
    [path] = [m for m in check(out + d.finish(1)) if m["topic"] == fx.TOPIC_REFERENCE_PATH]
    [p] = path["poses"]
    assert p["position"] == {"x": 1.0, "y": 2.0, "z": 7.5}
    # yaw ignored: heading from the reference velocity (vx = 1, vy = 0 -> north)
    assert p["orientation"] == {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}
