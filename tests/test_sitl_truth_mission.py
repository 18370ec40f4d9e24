"""End to end on the realistic vehicle: auv-sim --vehicle remus100-prestero-2001 (truth model,
rudder and propeller) in lockstep with auv-autopilot on its nominal fit and the shipped
gains, a mission uploaded over the mission protocol; every item reached in order, the
tracking error at the same instants within 1 % of the offline run's, the same arrivals.
"""

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from pymavlink.dialects.v20 import common as mav

from experiments.mission_run import MissionCase, run_mission
from gcs_tools.mission.client import upload_blocking
from gcs_tools.mission.files import load_items
from tests.sitl import Gcs, free_udp_port, processes
from tests.test_sitl_mission import fly, mission_start_ms

pytestmark = pytest.mark.sitl

VEHICLE = "remus100-prestero-2001"


NAV = (mav.MAV_CMD_NAV_WAYPOINT, mav.MAV_CMD_NAV_LOITER_TURNS, mav.MAV_CMD_NAV_LOITER_TIME,
       mav.MAV_CMD_NAV_LOITER_UNLIM)


def last_nav(items) -> int:
    """The sequence number of the last navigation item."""
    return max(i for i, it in enumerate(items) if it.command in NAV)


def sim_start(mission: str) -> list[str]:
    """auv-sim options that start the vehicle where the mission file says (position,
    heading, speed), as the offline run does."""
    start = yaml.safe_load(Path(f"missions/{mission}.yaml").read_text()).get("start", {})
    return ["--initial-xy", str(start.get("north_m", 0.0)), str(start.get("east_m", 0.0)),
            "--initial-yaw-deg", str(start.get("heading_deg", 0.0)),
            "--initial-speed", str(start.get("speed_m_s", 0.0))]
GAINS = "autopilot/control/gains-remus100-prestero-2001.yaml"


def fly_truth(tmp_path, mission: str, scheme: str, timeout: float, reference: bool = False):
    """Start the truth sim in lockstep and the autopilot on its nominal fit and gains, upload
    ``mission`` and fly it to its last navigation item: (items, :func:`fly`'s result). With
    ``reference`` the vehicle streams its reference at every step."""
    port = free_udp_port()
    sim = ("sim.cli", ["--udp", str(port), "--lockstep", "--quiet", "--vehicle", VEHICLE,
                       *sim_start(mission)])
    ap = ("autopilot.vehicle.cli",
          ["--connect", f"127.0.0.1:{port}", "--scheme", scheme, "--quiet",
           "--vehicle", VEHICLE, "--gains", GAINS])
    items = load_items(f"missions/{mission}.yaml")
    with processes(sim, ap, tmp_path=tmp_path):
        gcs = Gcs(port)
        try:
            assert gcs.wait_vehicle(10) is not None
            if reference:
                assert gcs.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL,
                                   mav.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED,
                                   5000) == mav.MAV_RESULT_ACCEPTED
            result = upload_blocking(gcs.link, items, timeout_s=30)
            assert result.ok, result.message
            return items, fly(gcs, len(items), timeout=timeout, until_seq=last_nav(items))
        finally:
            gcs.close()


def check_flown(items, reached, texts) -> None:
    """Every navigation item reached, in order; no fallback to another law."""
    n_nav = sum(1 for it in items if it.command in NAV)
    assert len(reached) == n_nav and reached == sorted(reached), (reached, texts)
    assert not any("fallback" in t for t in texts), texts


@pytest.mark.parametrize("mission, scheme", [("survey", "ftsmc"), ("square", "ntsmc"),
                                             ("loiter", "tsmc")])
def test_truth_lockstep_mission_matches_offline(tmp_path, mission, scheme):
    items, flown = fly_truth(tmp_path, mission, scheme, timeout=240, reference=True)
    reached, item_msgs, _, truth, ref, texts = flown
    check_flown(items, reached, texts)
    assert item_msgs == reached
    keys = sorted(k for k in ref if k in truth)
    assert len(keys) > 0.9 * (keys[-1] - keys[0]) / 5
    pos = np.array([truth[k] for k in keys])
    assert np.isfinite(pos).all()
    run = run_mission(MissionCase(mission, scheme=scheme, vehicle=VEHICLE, gains=GAINS))
    r = run.result
    xd, yd = r["xd_m"], r["yd_m"]
    start_ms = mission_start_ms(ref, keys, xd, yd)
    # the same instants: those of the offline run (the SITL flies on in an unlimited loiter)
    keys = [k for k in keys if (k - start_ms) // 5 < len(xd)]
    idx = np.array([(k - start_ms) // 5 for k in keys])
    off = np.hypot(r["x_m"][idx] - xd[idx], r["y_m"][idx] - yd[idx])
    offline_rms = float(np.sqrt(np.mean(off ** 2)))
    err = np.array([math.hypot(truth[k][0] - ref[k][0], truth[k][1] - ref[k][1]) for k in keys])
    sitl_rms = float(np.sqrt(np.mean(err ** 2)))
    assert sitl_rms == pytest.approx(offline_rms, rel=0.01), (sitl_rms, offline_rms)
    # The same arrivals: the offline run reaches the same items; at each arrival time the
    # SITL's truth is within the item's acceptance radius (seen in the positions received).
    offline = [it["seq"] for it in run.summary["items"] if it["reached"]]
    assert offline == reached
    for it in run.summary["items"]:
        k = start_ms + int(round(it["arrival_s"] * 1000 / 5)) * 5
        near = [truth[j] for j in range(k - 25, k + 30, 5) if j in truth]
        assert near, it
        circle = it["loiter_radius_m"] or 0.0     # a loiter is reached at its circle
        d = min(abs(math.hypot(p[0] - it["north_m"], p[1] - it["east_m"]) - circle)
                for p in near)
        assert d <= it["acceptance_radius_m"] + 0.05, (it, d)


SHIPPED_MISSIONS = ("line", "square", "hairpin", "survey", "loiter")
FAST = {("survey", "ftsmc"), ("square", "ntsmc"), ("loiter", "tsmc")}   # in the default suite


@pytest.mark.slow
@pytest.mark.parametrize("mission, scheme", [
    (m, s) for m in SHIPPED_MISSIONS for s in ("tsmc", "ftsmc", "ntsmc") if (m, s) not in FAST])
def test_truth_lockstep_flies_every_shipped_mission(tmp_path, mission, scheme):
    """Every shipped mission x terminal scheme in lockstep on the truth
    model (the three of the default suite above are compared with offline too): every
    navigation item reached in order, finite states, no fallback to another law."""
    items, (reached, _, _, truth, _, texts) = fly_truth(tmp_path, mission, scheme, timeout=600)
    check_flown(items, reached, texts)
    assert truth and np.isfinite(np.array(list(truth.values()))).all()
