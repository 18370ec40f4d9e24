"""Parameters and mission kept in ``--state-dir``: the file format, atomic writes, restore
at start, files moved aside, and a SIGKILL mid-mission followed by a restart."""

import json
import math
import os
import signal
import time
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import common as mav

from autopilot.geo import DEFAULT_ORIGIN_DEG
from autopilot.mission import GeoOrigin, mission_to_items
from autopilot.mission.model import Loiter, Mission, SpeedChange, Waypoint
from autopilot.model import load_vehicle
from autopilot.vehicle import persistence
from autopilot.vehicle.core import AutopilotCore
from autopilot.vehicle.mission_service import MissionService
from autopilot.vehicle.modes import Mode
from autopilot.vehicle.persistence import StateFileError, StateStore, restore
from autopilot.vehicle.settings import AutopilotSettings
from gcs_tools.mission.client import download_blocking, upload_blocking
from gcs_tools.mission.files import load_items
from tests.lossy_relay import wire
from tests.sitl import Gcs, free_udp_port, module_cmd, processes, start

V = load_vehicle("remus100-paper")
ORIGIN = GeoOrigin(*DEFAULT_ORIGIN_DEG)
MISSION = Mission((Waypoint(40.0, 0.0, 3.0), SpeedChange(1.2),
                   Loiter(40.0, 40.0, 15.0, False, turns=1.5), Waypoint(0.0, 40.0)))


GCS = mav.MAVLink(None, 255, 190)


def make_core(store=None):
    missions = MissionService.default(V)
    sent, logged = [], []
    core = AutopilotCore(AutopilotSettings(guidance=missions.limits), V, sent.append,
                         missions=missions, store=store, log=logged.append)
    core.sent = sent
    return core, logged


def gcs_to(core, msg):
    core.handle(wire(msg, 255, 190), 0.0)


def upload(core, its):
    """The mission protocol, as a ground station runs it; returns the MISSION_ACK type."""
    sent = core.sent
    before = len(sent)
    gcs_to(core, GCS.mission_count_encode(1, 1, len(its), 0))
    for _ in range(len(its) + 1):
        new = sent[before:]
        acks = [m for m in new if m.get_type() == "MISSION_ACK"]
        if acks:
            return acks[-1].type
        reqs = [m for m in new if m.get_type() == "MISSION_REQUEST_INT"]
        before = len(sent)
        gcs_to(core, its[reqs[-1].seq].to_int_msg(1, 1))
    raise AssertionError("no MISSION_ACK")


def items():
    return tuple(mission_to_items(MISSION, ORIGIN))


def same_items(a, b) -> bool:
    return len(a) == len(b) and all(x.wire_equal(y) for x, y in zip(a, b, strict=True))


def test_items_round_trip_exactly_nan_included():
    its = items()
    assert any(math.isnan(it.param4) for it in its)      # yaw "unset" on waypoints
    text = json.dumps(persistence.encode_items(its), allow_nan=False)
    back = persistence.decode_items(json.loads(text), "test")
    assert same_items(its, back)


def test_save_writes_versioned_json_atomically(tmp_path):
    store = StateStore(tmp_path, background=False)
    store.save_params({"TSMC_W1": 0.8})
    store.save_mission(items())
    data = json.loads((tmp_path / "params.json").read_text())
    assert data["kind"] == "auv-autopilot.params" and data["version"] == 1
    assert data["params"] == {"TSMC_W1": 0.8}
    data = json.loads((tmp_path / "mission.json").read_text())
    assert data["kind"] == "auv-autopilot.mission" and len(data["items"]) == len(items())
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mission.json", "params.json"]


def test_background_writer_writes_the_latest_and_close_flushes(tmp_path):
    store = StateStore(tmp_path)
    for k in range(50):
        store.save_params({"TSMC_W1": 0.5 + k / 100})
    store.close()
    assert json.loads((tmp_path / "params.json").read_text())["params"] == {"TSMC_W1": 0.99}


def test_a_parameter_set_and_an_upload_are_stored_and_restored(tmp_path):
    store = StateStore(tmp_path, background=False)
    core, _ = make_core(store)
    core.on_state(0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    gcs_to(core, GCS.param_set_encode(1, 1, b"TSMC_W1", 0.8, mav.MAV_PARAM_TYPE_REAL32))
    assert upload(core, items()) == mav.MAV_MISSION_ACCEPTED
    w1 = core.settings.laws["tsmc"].gains.W1            # float32(0.8), as PARAM_SET has it
    assert json.loads(store.params_path.read_text())["params"] == {"TSMC_W1": w1}
    fresh, logged = make_core()
    restore(fresh, store)
    assert fresh.settings.laws["tsmc"].gains.W1 == w1
    assert fresh.param_protocol.changed() == {"TSMC_W1": w1}
    assert same_items(fresh.missions.server.items, items())
    assert fresh.mode is Mode.STANDBY and not fresh.armed
    assert not [p for p in tmp_path.iterdir() if ".corrupt-" in p.name]
    # a clear is stored too: an empty mission
    gcs_to(core, GCS.mission_clear_all_encode(1, 1, 0))
    assert json.loads(store.mission_path.read_text())["items"] == []


@pytest.mark.parametrize("name, content, why", [
    ("params.json", "{not json", "not readable as JSON"),
    ("params.json", '{"kind": "something-else", "version": 1}', "a foreign file"),
    ("params.json", '{"kind": "auv-autopilot.mission", "version": 1, "items": []}',
     "a foreign file"),
    ("params.json", '{"kind": "auv-autopilot.params", "version": 7, "params": {}}',
     "version 7"),
    ("params.json", '{"kind": "auv-autopilot.params", "version": 1, "params": {"A": "x"}}',
     "expected a number"),
    ("params.json", '{"kind": "auv-autopilot.params", "version": 1,'
                    ' "params": {"TSMC_W1": 1000000.0}}', "refused: TSMC_W1"),
    ("params.json", '{"kind": "auv-autopilot.params", "version": 1,'
                    ' "params": {"NO_SUCH": 1.0}}', "no such parameter"),
    ("mission.json", '[1, 2, 3]', "a foreign file"),
    ("mission.json", '{"kind": "auv-autopilot.mission", "version": 1, "items": [{}]}',
     "item 0: expected the fields"),
])
def test_a_bad_file_is_moved_aside_and_the_vehicle_starts_with_defaults(tmp_path, name,
                                                                        content, why):
    (tmp_path / name).write_text(content)
    messages = []
    store = StateStore(tmp_path, log=messages.append, background=False)
    core, _ = make_core(store)
    defaults, _ = make_core()
    restore(core, store)
    assert core.settings == defaults.settings
    assert core.missions.item_count == 0
    assert not (tmp_path / name).exists()
    aside = [p for p in tmp_path.iterdir() if p.name.startswith(f"{name}.corrupt-")]
    assert len(aside) == 1 and aside[0].read_text() == content
    moved = [m for m in messages if "moved to" in m]
    assert len(moved) == 1 and why in moved[0] and aside[0].name in moved[0]


def test_a_mission_the_vehicle_refuses_is_moved_aside(tmp_path):
    its = items()
    far = (its[0].replace(x=its[0].x + 10_000_000),) + its[1:]     # 1 degree (111 km) north
    store = StateStore(tmp_path, background=False)
    store.save_mission(far)
    messages = []
    store.log = messages.append
    core, _ = make_core(store)
    restore(core, store)
    assert core.missions.item_count == 0
    moved = [m for m in messages if "moved to" in m]
    assert len(moved) == 1 and "mission refused" in moved[0]
    assert not store.mission_path.exists()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith("mission.json.corrupt-")]


def test_store_errors_say_which_item_and_field():
    row = persistence.encode_items(items())[0]
    with pytest.raises(StateFileError, match="f.json: item 0: 'seq': expected an integer"):
        persistence.decode_items([dict(row, seq=1.5)], "f.json")


# ---------------------------------------------------------------------------- SITL
def _wait_file(path: Path, pred, timeout_s: float = 10.0):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if path.exists():
            try:
                data = json.loads(path.read_text())
            except json.JSONDecodeError:      # not possible with atomic writes
                raise
            if pred(data):
                return data
        time.sleep(0.05)
    raise AssertionError(f"{path}: not written as expected")


@pytest.mark.sitl
def test_sigkill_mid_mission_and_restart_keeps_mission_and_parameters(tmp_path):
    """Upload, two PARAM_SETs, arm and start; SIGKILL the autopilot after the second
    waypoint; start it again with the same --state-dir: the same mission (downloaded item
    by item), the same parameters (the whole list), disarmed and in STANDBY."""
    port = free_udp_port()
    state = tmp_path / "state"
    ap_args = ["--connect", f"127.0.0.1:{port}", "--state-dir", str(state)]
    survey = load_items("missions/survey.yaml")
    sim = ("sim.cli", ["--udp", str(port), "--lockstep", "--speedup", "20", "--quiet"])
    with processes(sim, tmp_path=tmp_path) as procs:
        ap = start("autopilot", module_cmd("autopilot.vehicle.cli", *ap_args),
                   tmp_path / "ap1.log")
        gcs = Gcs(port)
        try:
            assert gcs.wait_vehicle(15) is not None
            up = upload_blocking(gcs.link, survey, timeout_s=30)
            assert up.ok, up.message
            assert gcs.param_set("TSMC_W1", 0.8).param_value == pytest.approx(0.8)
            assert gcs.param_set("GUID_CRUISE", 1.2).param_value == pytest.approx(1.2)
            assert gcs.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mav.MAV_RESULT_ACCEPTED
            assert gcs.command(mav.MAV_CMD_MISSION_START) == mav.MAV_RESULT_ACCEPTED
            reached = gcs.wait(lambda m: m.get_type() == "MISSION_ITEM_REACHED"
                               and m.seq == 1, 60)
            assert reached is not None
            before = gcs.param_list(10)
            assert before["TSMC_W1"] == pytest.approx(0.8)
            _wait_file(state / "params.json", lambda d: set(d["params"]) ==
                       {"TSMC_W1", "GUID_CRUISE"})
            _wait_file(state / "mission.json", lambda d: len(d["items"]) == len(survey))
            os.kill(ap.proc.pid, signal.SIGKILL)
            ap.proc.wait(5)
            ap.stop()
            assert ap.proc.returncode == -signal.SIGKILL

            ap = start("autopilot", module_cmd("autopilot.vehicle.cli", *ap_args),
                       tmp_path / "ap2.log")
            gcs.seen.clear()
            gcs.backlog.clear()
            hb = gcs.wait_vehicle(15)
            assert hb is not None
            assert hb.custom_mode == Mode.STANDBY and not hb.base_mode & 128
            down = download_blocking(gcs.link, timeout_s=30)
            assert down.ok, down.message
            assert same_items(tuple(i.replace(current=0) for i in down.items),
                              tuple(i.replace(current=0) for i in survey))
            after = gcs.param_list(10)
            assert after == before
            hdl = gcs.wait(lambda m: m.get_type() == "NAMED_VALUE_FLOAT"
                           and m.name == "hdl_err", 10)
            assert hdl is not None and hdl.value == 0.0
        finally:
            gcs.close()
            ap.stop()
        assert procs[0].alive()
    out = (tmp_path / "ap2.log").read_text()
    assert "2 parameters restored" in out and f"mission of {len(survey)} items" in out
