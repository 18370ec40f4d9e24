"""MAVSDK (the native binding, mavsdk >= 4) as the ground station: discover, telemetry,
QGroundControl plan import and upload, download back, arm, start, hold, the vehicle moves;
parameters; the high-level Mission plugin; goto_location.

MAVSDK treats a MAV_AUTOPILOT_GENERIC vehicle like PX4: start_mission and hold send
DO_SET_MODE with PX4's (main, sub) pairs (4, 4) and (4, 3), which this vehicle takes as
AUTO and LOITER (autopilot.vehicle.modes.PX4_MODES); a pair it has no mode for, such as RTL
(4, 5), is refused.
"""

from __future__ import annotations

import contextlib
import math
import time
from pathlib import Path

import pytest

from autopilot.link import ids
from autopilot.vehicle.modes import Mode
from tests.sitl import Gcs, free_udp_port, handler_errors, processes

try:   # the test extra installs MAVSDK >= 4 where its native binding has wheels
    import mavsdk
    from mavsdk.plugins.action import Action, ActionError, ActionResult
    from mavsdk.plugins.mission import Mission, MissionItem, MissionPlan
    from mavsdk.plugins.mission_raw import MissionRaw
    from mavsdk.plugins.param import Param, ParamError
    from mavsdk.plugins.telemetry import Telemetry
    MISSING = None if int(mavsdk.__version__.split(".")[0]) >= 4 else \
        f"MAVSDK {mavsdk.__version__} < 4"
except ImportError as exc:
    MISSING = f"MAVSDK not importable: {exc}"

pytestmark = [pytest.mark.sitl, pytest.mark.mavsdk, pytest.mark.wallclock,
              pytest.mark.skipif(MISSING is not None, reason=str(MISSING))]

PLAN = Path(__file__).resolve().parents[1] / "missions" / "square.plan"


def _wait(pred, timeout_s: float, poll_s: float = 0.1):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = pred()
        if value:
            return value
        time.sleep(poll_s)
    return None


@contextlib.contextmanager
def vehicle_and_mavsdk(tmp_path):
    """sim (x4) + autopilot, a pymavlink watcher and a MAVSDK ground station on one port;
    yields (procs, watcher, system); everything is stopped on exit, also on failure."""
    port = free_udp_port()
    sim = ("sim.cli", ["--udp", str(port), "--speedup", "4", "--quiet"])
    ap = ("autopilot.vehicle.cli", ["--connect", f"127.0.0.1:{port}", "--quiet"])
    with processes(sim, ap, tmp_path=tmp_path) as procs:
        watcher = Gcs(port)
        sdk = mavsdk.Mavsdk(mavsdk.Configuration.create_with_component_type(
            mavsdk.ComponentType.GROUND_STATION))
        try:
            assert sdk.add_any_connection(f"udpout://127.0.0.1:{port}") \
                == mavsdk.ConnectionResult.SUCCESS
            system = sdk.first_autopilot(10.0)
            assert system is not None, procs[1].output()
            yield procs, watcher, system
            assert handler_errors(watcher) == 0     # no handler exception in the vehicle
        finally:
            sdk.destroy()
            watcher.close()
        assert all(p.alive() for p in procs), [p.output() for p in procs]


def _position(telemetry):
    q = telemetry.position_velocity_ned().position
    return q if math.isfinite(q.north_m) else None     # NaN until the first message


def _drop_heard(watcher) -> None:
    """Forget what the watcher has heard so far (MAVSDK's traffic reaches it too)."""
    watcher.poll(0.0)
    watcher.backlog.clear()


def _param(watcher, name: str) -> float:
    """The vehicle's value of ``name`` now (older PARAM_VALUEs dropped first)."""
    _drop_heard(watcher)
    return watcher.param_get(name).param_value


def _vehicle_mode(watcher):
    """custom_mode of the vehicle's next HEARTBEAT (older ones are dropped first)."""
    _drop_heard(watcher)
    hb = watcher.wait_type("HEARTBEAT", 3, where=lambda m: m.get_srcComponent() == 1)
    return None if hb is None else hb.custom_mode


def test_mavsdk_uploads_a_qgc_plan_arms_starts_and_vehicle_moves(tmp_path):
    with vehicle_and_mavsdk(tmp_path) as (procs, watcher, system):
        assert system.get_system_id() == ids.VEHICLE_SYSID
        assert system.vehicle_type() == mavsdk.Vehicle.SUBMARINE
        telemetry, action = Telemetry(system), Action(system)
        mission = MissionRaw(system)

        # the vehicle's own LOCAL_POSITION_NED, at rest at the origin
        start = _wait(lambda: _position(telemetry), 5.0)
        assert start is not None and math.hypot(start.north_m, start.east_m) < 0.5

        # MAVSDK reads the shipped QGroundControl plan; the vehicle takes it whole
        items = mission.import_qgroundcontrol_mission(str(PLAN)).mission_items
        assert len(items) == 4
        mission.upload_mission(items)
        back = mission.download_mission()
        assert [(i.seq, i.frame, i.command, i.x, i.y) for i in back] \
            == [(i.seq, i.frame, i.command, i.x, i.y) for i in items]

        assert _wait(lambda: telemetry.health().is_armable, 5.0)   # SYS_STATUS prearm bit
        action.arm()
        assert _wait(telemetry.armed, 5.0)

        # PX4's AUTO.MISSION (4, 4): AUTO, not GUIDED (this vehicle's 4)
        mission.start_mission()
        assert watcher.wait_type("HEARTBEAT", 5,
                                 where=lambda m: m.custom_mode == Mode.AUTO) is not None

        # MAVSDK sees the mission progress (MISSION_CURRENT) and the vehicle move
        progress = _wait(lambda: (p := mission.mission_progress()).current >= 1 and p, 60.0)
        assert progress is not None, procs[1].output()
        assert progress.total == 4
        now = telemetry.position_velocity_ned().position
        assert math.hypot(now.north_m - start.north_m, now.east_m - start.east_m) > 50.0

        # hold (PX4's AUTO.LOITER) circles where it is; RTL (4, 5) has no mode here
        action.hold()
        assert _vehicle_mode(watcher) == Mode.LOITER
        with pytest.raises(ActionError) as refused:
            action.return_to_launch()
        assert refused.value.result == ActionResult.COMMAND_DENIED
        assert _vehicle_mode(watcher) == Mode.LOITER


def test_mavsdk_parameters_mission_plugin_and_goto(tmp_path):
    """Param: the list, a get, a set that takes effect, a refused set that leaves the
    value. Mission (the high-level plugin): its waypoints come with a DO_CHANGE_SPEED each
    (z = NaN, MAV_FRAME_MISSION); upload and download agree. Action.goto_location
    (DO_REPOSITION in COMMAND_INT, MAV_FRAME_GLOBAL, degE7) drives the vehicle there."""
    with vehicle_and_mavsdk(tmp_path) as (procs, watcher, system):
        telemetry, action = Telemetry(system), Action(system)
        param, mission = Param(system), Mission(system)

        names = {p.name for p in param.get_all_params().float_params}
        assert {"CTRL_SCHEME", "TSMC_W1", "LOIT_RADIUS_M"} <= names
        assert param.get_param_float("TSMC_W1") == pytest.approx(0.5)
        param.set_param_float("TSMC_W1", 0.8)
        assert _param(watcher, "TSMC_W1") == pytest.approx(0.8)
        with pytest.raises(ParamError):
            param.set_param_float("LOIT_RADIUS_M", -5.0)     # refused: echo unchanged
        assert _param(watcher, "LOIT_RADIUS_M") == pytest.approx(20.0)

        origin = _wait(telemetry.position, 5.0)
        lat0, lon0 = origin.latitude_deg, origin.longitude_deg
        nan = math.nan

        def waypoint(north_m, east_m):
            return MissionItem(
                latitude_deg=lat0 + north_m / 111_132.0,
                longitude_deg=lon0 + east_m / (111_320.0 * math.cos(math.radians(lat0))),
                relative_altitude_m=0.0, speed_m_s=1.5, is_fly_through=True,
                acceptance_radius_m=2.0, yaw_deg=nan, loiter_time_s=nan,
                gimbal_pitch_deg=nan, gimbal_yaw_deg=nan, camera_photo_interval_s=1.0,
                camera_photo_distance_m=nan)

        plan = [waypoint(60.0, 0.0), waypoint(60.0, 60.0)]
        mission.upload_mission(MissionPlan(plan))
        back = mission.download_mission().mission_items
        assert [(round(i.latitude_deg, 6), round(i.longitude_deg, 6), i.speed_m_s)
                for i in back] == [(round(i.latitude_deg, 6), round(i.longitude_deg, 6), 1.5)
                                   for i in plan]

        action.arm()
        assert _wait(telemetry.armed, 5.0)
        action.goto_location(lat0 + 30.0 / 111_132.0, lon0, 0.0, nan)
        assert _vehicle_mode(watcher) == Mode.GUIDED
        near = _wait(lambda: (q := _position(telemetry)) is not None
                     and math.hypot(q.north_m - 30.0, q.east_m) < 3.0, 60.0)
        assert near, procs[1].output()
