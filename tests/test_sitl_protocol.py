"""Mission protocol against the real auv-sim + auv-autopilot processes: loss, cut-off
uploads, bad items, limits."""

import math
import time

import pytest
from pymavlink.dialects.v20 import common as mav

from autopilot.link import ids
from autopilot.mission.protocol import MissionItem
from gcs_tools.mission.client import (
    MissionClient,
    MissionClientSettings,
    download_blocking,
    upload_blocking,
)
from gcs_tools.mission.files import load_items
from tests.lossy_relay import LossyBridge
from tests.sitl import Gcs, free_udp_port, processes

pytestmark = pytest.mark.sitl

VEHICLE = (ids.VEHICLE_SYSID, ids.VEHICLE_COMPID)
# Through the 20 % lossy link the ground station retries up to 12 times, not the spec's 5:
# with 5, a download (only the GCS retries) legitimately gives up on ~0.2 % of items
# (tests/test_mission_protocol_lossy.py measures it): for the survey's items, 2-3 % of
# runs, and it was seen in a full run. The spec budget's success rates are measured there.
ROBUST = MissionClientSettings(max_retries=12)


@pytest.fixture
def sitl(tmp_path):
    port = free_udp_port()
    sim = ("sim.cli", ["--udp", str(port), "--quiet"])
    ap = ("autopilot.vehicle.cli", ["--connect", f"127.0.0.1:{port}", "--quiet"])
    with processes(sim, ap, tmp_path=tmp_path) as procs:
        yield port, procs
    # processes() stopped both; they must not have died before that
    for p in procs:
        assert p.proc.returncode in (0, -15), p.output()


def _same(a, b) -> bool:
    return len(a) == len(b) and all(x.wire_equal(y) for x, y in
                                    zip((i.replace(current=0) for i in a),
                                        (i.replace(current=0) for i in b), strict=True))


def test_upload_through_lossy_link_and_cut_off_upload(sitl):
    port, _ = sitl
    survey = load_items("missions/survey.yaml")
    square = load_items("missions/square.yaml")
    with LossyBridge(("127.0.0.1", port), drop=0.2, duplicate=0.05, seed=3) as bridge:
        gcs = Gcs(bridge.address[1])
        try:
            assert gcs.wait_vehicle(10) is not None
            up = upload_blocking(gcs.link, survey, timeout_s=60, settings=ROBUST)
            assert up.ok, up.message
            down = download_blocking(gcs.link, timeout_s=60, settings=ROBUST)
            assert down.ok, down.message
            assert _same(down.items, survey)
            assert bridge.dropped["up"] > 0 and bridge.dropped["down"] > 0
            # Now an upload of the square that is cut off halfway.
            client = MissionClient(gcs.link.send, sysid=ids.GCS_SYSID, compid=ids.GCS_COMPID,
                                   target=VEHICLE)
            bridge.drop = 0.0
            client.upload(square, time.monotonic())
            highest = -1
            while client.busy and highest < 2:
                for m in gcs.link.recv(0.05):
                    if m.get_type() == "MISSION_REQUEST_INT":
                        highest = max(highest, m.seq)
                    if highest >= 2:
                        break               # the vehicle wants item 2 of 4: stop here
                    client.handle(m, time.monotonic())
                client.tick(time.monotonic())
            assert client.busy and highest == 2
            bridge.cut()                       # the GCS goes silent mid-upload
            time.sleep(3.0)                    # longer than the vehicle's upload timeouts
            bridge.restore()
            down = download_blocking(gcs.link, timeout_s=30, settings=ROBUST)
            assert down.ok and _same(down.items, survey)   # the old mission is in force
        finally:
            gcs.close()


def _ack(gcs):
    return gcs.wait_type("MISSION_ACK", 3)


def test_out_of_sequence_item_is_re_requested_and_nan_refused(sitl):
    port, _ = sitl
    gcs = Gcs(port)
    try:
        assert gcs.wait_vehicle(10) is not None
        m = gcs.mav
        gcs.send(m.mission_count_encode(1, 1, 2, 0))
        req = gcs.wait_type("MISSION_REQUEST_INT", 3)
        assert req is not None and req.seq == 0
        good = MissionItem(frame=mav.MAV_FRAME_LOCAL_NED, x=100000, y=0, param2=2.0)
        gcs.send(good.to_int_msg(1, 1, seq=1))            # seq 1 before seq 0
        req = gcs.wait_type("MISSION_REQUEST_INT", 3)
        assert req is not None and req.seq == 0           # the expected item again
        bad = good.replace(z=math.nan)
        gcs.send(bad.to_int_msg(1, 1, seq=0))
        ack = _ack(gcs)
        assert ack is not None and ack.type == mav.MAV_MISSION_INVALID_PARAM7
        # Legacy float items: NaN latitude/x and inf longitude/y.
        for field, value, result in (("x", math.nan, mav.MAV_MISSION_INVALID_PARAM5_X),
                                     ("y", math.inf, mav.MAV_MISSION_INVALID_PARAM6_Y)):
            gcs.send(m.mission_count_encode(1, 1, 1, 0))
            assert gcs.wait_type("MISSION_REQUEST_INT", 3) is not None
            xy = {"x": 10.0, "y": 0.0, field: value}
            gcs.send(m.mission_item_encode(1, 1, 0, mav.MAV_FRAME_LOCAL_NED,
                                           mav.MAV_CMD_NAV_WAYPOINT, 0, 1, 0, 2.0, 0, 0,
                                           xy["x"], xy["y"], 0.0))
            ack = _ack(gcs)
            assert ack is not None and ack.type == result, (field, ack)
        # Above the documented limit (500 items): no space.
        gcs.send(m.mission_count_encode(1, 1, 501, 0))
        ack = _ack(gcs)
        assert ack is not None and ack.type == mav.MAV_MISSION_NO_SPACE
        # An unsupported command is refused by name, and the vehicle keeps no mission.
        land = MissionItem(command=mav.MAV_CMD_NAV_LAND, frame=mav.MAV_FRAME_LOCAL_NED)
        res = upload_blocking(gcs.link, [land], timeout_s=10)
        assert not res.ok and res.result == mav.MAV_MISSION_UNSUPPORTED
        assert "MAV_CMD_NAV_LAND" in res.message + " ".join(res.vehicle_text)
        down = download_blocking(gcs.link, timeout_s=10)
        assert down.ok and down.items == ()
    finally:
        gcs.close()
