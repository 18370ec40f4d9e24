"""End to end: a mission uploaded to the SITL over the mission protocol, flown in lockstep."""

import math
import time

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mav

from autopilot.link import fastcodec, ids
from autopilot.link.udp import is_lockstep_traffic
from experiments.mission_run import MissionCase, run_mission
from gcs_tools.mission.client import upload_blocking
from gcs_tools.mission.files import load_items
from tests.sitl import Gcs, free_udp_port, processes, value_name

pytestmark = pytest.mark.sitl


def mission_start_ms(ref, keys, xd, yd) -> int:
    """The SITL's sim time (ms) of the offline run's t = 0: where the first 50 reference
    samples received (``ref[k]`` at sim ms ``keys``) coincide with the offline reference
    ``xd``, ``yd`` (5 ms steps); asserted to within 1 mm (float32 on the wire)."""
    head = keys[:50]

    def mismatch(start_ms: int) -> float:
        return max(math.hypot(ref[k][0] - xd[(k - start_ms) // 5],
                              ref[k][1] - yd[(k - start_ms) // 5]) for k in head)

    start_ms = min(range(keys[0] - 2000, keys[0] + 5, 5), key=mismatch)
    assert mismatch(start_ms) < 1e-3
    return start_ms


def fly(gcs: Gcs, n_items: int, timeout: float, until_seq: int | None = None):
    """Arm, start, and record until the mission completes (or, with ``until_seq``, that
    item is reached: a mission ending in an unlimited loiter never completes): (reached
    seqs, start time, truth positions by sim ms, reference by sim ms, texts)."""
    assert gcs.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mav.MAV_RESULT_ACCEPTED
    assert gcs.command(mav.MAV_CMD_MISSION_START) == mav.MAV_RESULT_ACCEPTED
    reached, truth, ref, texts, texts_reached, hdl = [], {}, {}, [], [], []
    t_start = None
    done = False
    deadline = time.monotonic() + timeout
    # The sim's 200 Hz state is read with the fast codec (pymavlink would need 12 us a
    # datagram, and a slow reader loses datagrams at 40x real time); commands are skipped.
    while time.monotonic() < deadline and not done:
        msgs = []
        # (at most a batch per pass: a reader slower than the lockstep would drain forever)
        for n, data in enumerate(gcs.link.datagrams(0.05)):
            if n >= 2000:
                break
            state = fastcodec.decode_state(data, ids.SIM_SYSID)
            if state is not None:
                truth[state[0]] = (state[1], state[2])
            elif not is_lockstep_traffic(data):
                msgs.extend(gcs.link.decode(data))
        gcs.heartbeat_if_due()
        for m in msgs:
            kind, src = m.get_type(), m.get_srcSystem()
            if kind == "POSITION_TARGET_LOCAL_NED" and src == ids.VEHICLE_SYSID:
                ref[m.time_boot_ms] = (m.x, m.y)
                if t_start is None:
                    t_start = m.time_boot_ms
            elif kind == "MISSION_ITEM_REACHED" and src == ids.VEHICLE_SYSID:
                reached.append(m.seq)
                done = done or m.seq == until_seq
            elif kind == "NAMED_VALUE_FLOAT" and src == ids.VEHICLE_SYSID \
                    and value_name(m) == "hdl_err":
                hdl.append(m.value)
            elif kind == "STATUSTEXT" and src == ids.VEHICLE_SYSID:
                texts.append(m.text)
                done = done or "mission complete" in m.text
                if m.text.startswith("waypoint ") and m.text.endswith(" reached"):
                    texts_reached.append(int(m.text.split()[1]))
    # No handler exception in the vehicle (hdl_err streams at 10 Hz with the others).
    assert hdl and set(hdl) == {0.0}, hdl
    # Each arrival is announced twice (MISSION_ITEM_REACHED and a STATUSTEXT).
    return sorted(set(reached) | set(texts_reached)), reached, t_start, truth, ref, texts


def test_survey_lockstep_reaches_every_item_and_matches_offline(tmp_path):
    port = free_udp_port()
    sim = ("sim.cli", ["--udp", str(port), "--lockstep", "--quiet"])
    ap = ("autopilot.vehicle.cli",
          ["--connect", f"127.0.0.1:{port}", "--scheme", "tsmc", "--quiet"])
    items = load_items("missions/survey.yaml")
    with processes(sim, ap, tmp_path=tmp_path):
        gcs = Gcs(port)
        try:
            assert gcs.wait_vehicle(10) is not None
            # The reference at every control step (200 Hz of sim time); the rest at 10 Hz.
            assert gcs.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL,
                               mav.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED,
                               5000) == mav.MAV_RESULT_ACCEPTED
            result = upload_blocking(gcs.link, items, timeout_s=30)
            assert result.ok, result.message
            reached, item_msgs, t0_ms, truth, ref, texts = fly(gcs, len(items), timeout=120)
        finally:
            gcs.close()
    assert reached == list(range(len(items))), (reached, texts)
    assert item_msgs == list(range(len(items)))      # every MISSION_ITEM_REACHED, in order
    # Tracking error against the reference at every control step the ground station got.
    keys = sorted(k for k in ref if k in truth)
    assert len(keys) > 0.9 * (keys[-1] - keys[0]) / 5
    err = np.array([math.hypot(truth[k][0] - ref[k][0], truth[k][1] - ref[k][1]) for k in keys])
    sitl_rms = float(np.sqrt(np.mean(err ** 2)))
    # The offline run's error at the same instants. A loaded machine makes the ground
    # station lose datagrams unevenly (and maybe the first reference samples), so the sim
    # time of the mission start is found where the two references coincide.
    run = run_mission(MissionCase("survey", scheme="tsmc"))
    r = run.result
    xd, yd = r["xd_m"], r["yd_m"]
    start_ms = mission_start_ms(ref, keys, xd, yd)
    idx = np.array([(k - start_ms) // 5 for k in keys])
    idx = idx[idx < len(xd)]
    off = np.hypot(r["x_m"][idx] - xd[idx], r["y_m"][idx] - yd[idx])
    offline_rms = float(np.sqrt(np.mean(off ** 2)))
    # The same run: lockstep makes the SITL the offline run but for float32 on the wire
    # (the state the vehicle reads, and the truth and reference this ground station
    # reads). That offline, emulated (the controller fed float32-rounded
    # LOCAL_POSITION_NED + ATTITUDE, the error taken between float32 truth and reference):
    # the RMS moves by 6.4e-7 relative on this survey. Tolerance: 4x that.
    assert sitl_rms == pytest.approx(offline_rms, rel=2.5e-6)
