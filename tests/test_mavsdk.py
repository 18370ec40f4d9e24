"""MAVSDK (the native binding, mavsdk >= 4) as the ground station: discover, telemetry,
QGroundControl plan import and upload, download back, arm, start, the vehicle moves.

MAVSDK treats a MAV_AUTOPILOT_GENERIC vehicle like PX4: its MissionRaw.start_mission
sends DO_SET_MODE with PX4's (main AUTO 4, sub MISSION 4), which this vehicle refuses
(its custom_mode 4 is GUIDED, see autopilot.core). A MAVSDK user starts the mission with
MAV_CMD_MISSION_START through MavlinkDirect.send_command, as the README says.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import pytest

from autopilot.link import ids
from autopilot.modes import Mode
from tests.sitl import Gcs, free_udp_port, processes

mavsdk = pytest.importorskip("mavsdk", minversion="4")
from mavsdk.plugins.action import Action                       # noqa: E402
from mavsdk.plugins.mavlink_direct import MavlinkDirect, MavlinkMessage  # noqa: E402
from mavsdk.plugins.mission_raw import MissionRaw, MissionRawError, MissionRawResult  # noqa: E402
from mavsdk.plugins.telemetry import Telemetry                 # noqa: E402

PLAN = Path(__file__).resolve().parents[1] / "missions" / "square.plan"
MAV_CMD_MISSION_START = 300


def _wait(pred, timeout_s: float, poll_s: float = 0.1):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = pred()
        if value:
            return value
        time.sleep(poll_s)
    return None


def test_mavsdk_uploads_a_qgc_plan_arms_starts_and_vehicle_moves(tmp_path):
    port = free_udp_port()
    sim = ("sim.cli", ["--udp", str(port), "--speedup", "4", "--quiet"])
    ap = ("autopilot.cli", ["--connect", f"127.0.0.1:{port}", "--quiet"])
    with processes(sim, ap, tmp_path=tmp_path) as procs:
        watcher = Gcs(port)
        sdk = mavsdk.Mavsdk(mavsdk.Configuration.create_with_component_type(
            mavsdk.ComponentType.GROUND_STATION))
        try:
            assert sdk.add_any_connection(f"udpout://127.0.0.1:{port}") \
                == mavsdk.ConnectionResult.SUCCESS
            system = sdk.first_autopilot(10.0)
            assert system is not None, procs[1].output()
            assert system.get_system_id() == ids.VEHICLE_SYSID
            assert system.vehicle_type() == mavsdk.Vehicle.SUBMARINE
            telemetry, action = Telemetry(system), Action(system)
            mission, direct = MissionRaw(system), MavlinkDirect(system)

            # the vehicle's own LOCAL_POSITION_NED, at rest at the origin
            def position():
                q = telemetry.position_velocity_ned().position
                return q if math.isfinite(q.north_m) else None   # NaN until the first

            start = _wait(position, 5.0)
            assert start is not None and math.hypot(start.north_m, start.east_m) < 0.5

            # MAVSDK reads the shipped QGroundControl plan; the vehicle takes it whole
            plan = mission.import_qgroundcontrol_mission(str(PLAN))
            items = plan.mission_items
            assert len(items) == 4
            mission.upload_mission(items)
            back = mission.download_mission()
            assert [(i.seq, i.frame, i.command, i.x, i.y) for i in back] \
                == [(i.seq, i.frame, i.command, i.x, i.y) for i in items]

            action.arm()
            assert _wait(telemetry.armed, 5.0)

            # PX4's (4, 4) is refused, not taken for GUIDED
            with pytest.raises(MissionRawError) as refused:
                mission.start_mission()
            assert refused.value.result == MissionRawResult.DENIED
            hb = watcher.wait_type("HEARTBEAT", 3, where=lambda m: m.get_srcComponent() == 1)
            assert hb is not None and hb.custom_mode == Mode.STANDBY

            # MISSION_START as a user would send it with MAVSDK
            ack = direct.send_command(MavlinkMessage(
                message_name="COMMAND_LONG", system_id=245, component_id=190,
                target_system_id=1, target_component_id=1,
                fields_json=json.dumps({"target_system": 1, "target_component": 1,
                                        "command": MAV_CMD_MISSION_START, "confirmation": 0,
                                        **{f"param{k}": 0 for k in range(1, 8)}})))
            assert json.loads(ack.fields_json)["result"] == 0, ack.fields_json
            auto = watcher.wait_type("HEARTBEAT", 5, where=lambda m: m.custom_mode == Mode.AUTO)
            assert auto is not None

            # MAVSDK sees the mission progress (MISSION_CURRENT) and the vehicle move
            progress = _wait(lambda: (p := mission.mission_progress()).current >= 1 and p, 60.0)
            assert progress is not None, procs[1].output()
            assert progress.total == 4
            now = telemetry.position_velocity_ned().position
            assert math.hypot(now.north_m - start.north_m, now.east_m - start.east_m) > 50.0
        finally:
            sdk.destroy()
            watcher.close()
        assert all(p.alive() for p in procs), [p.output() for p in procs]
