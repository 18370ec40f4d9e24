"""End to end: the navigation filter in the lockstep SITL (auv-sim with sensor errors emits
its sensors and its truth; auv-autopilot --navigation ekf flies the estimate).

- The same suite and seed give the same log twice (auv-gcs log, the sim-time channels).
- The SITL and the offline run (auv-experiment's runner, --navigation ekf) agree: the same
  arrivals, tracking RMS on the truth within the measured agreement plus a margin.
- The uncertainty failsafe in the loop: fixes only at the start and a DVL dropout; the
  vehicle says so and stops.
"""

from __future__ import annotations

import math
import signal
import time

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mav

from autopilot.link import fastcodec, ids
from autopilot.link.frame import source as frame_source
from experiments.mission_run import MissionCase, run_mission
from gcs_tools.analysis.reader import read_channels
from gcs_tools.mission.client import upload_blocking
from gcs_tools.mission.files import load_items
from sim.truth import SensorParams
from tests.sitl import Gcs, free_udp_port, processes, value_name
from tests.test_sitl_truth_mission import GAINS, VEHICLE, check_flown, last_nav, sim_start

pytestmark = pytest.mark.sitl

TYPICAL = ["--position-sigma", "0.5", "--fix-period", "1", "--velocity-sigma", "0.01",
           "--heading-sigma", "0.5", "--heading-bias", "1", "--yaw-rate-sigma", "0.1"]
TYPICAL_PARAMS = SensorParams(position_sigma_m=0.5, position_fix_period_s=1.0,
                              velocity_sigma_m_s=0.01, heading_sigma_deg=0.5,
                              heading_bias_deg=1.0, yaw_rate_sigma_deg_s=0.1)
TRUTH = (ids.SIM_SYSID, ids.TRUTH_COMPID)
STALL = ["--command-timeout", "10"]
"""A lockstep step waits this long (wall s) for its command before the sim free-runs: a
loaded machine stalls a process for more than the default 1 s now and then."""
SKIPPED = {(ids.SIM_SYSID, ids.SIM_COMPID), (ids.SIM_SYSID, 197), (ids.SIM_SYSID, 200),
           (ids.SIM_SYSID, 158)}


def _ap(port: int, scheme: str, *extra: str) -> tuple[str, list[str]]:
    # a loaded 2-core machine stalls a process for longer than the default 0.5 s state
    # timeout now and then; its failsafe would change the run (it zeroes one command)
    return ("autopilot.vehicle.cli", ["--connect", f"127.0.0.1:{port}", "--scheme", scheme,
                                      "--quiet", "--vehicle", VEHICLE, "--gains", GAINS,
                                      "--navigation", "ekf", "--state-timeout", "10", *extra])


def fly_navigated(tmp_path, mission: str, scheme: str, sim_extra: list[str], timeout: float):
    """Fly ``mission`` in lockstep with the sensors of ``sim_extra`` and the filter; return
    (items, reached, truth by sim ms, reference by sim ms, estimate by sim ms, texts)."""
    port = free_udp_port()
    sim = ("sim.cli", ["--udp", str(port), "--lockstep", *STALL, "--quiet", "--vehicle",
                       VEHICLE, *sim_start(mission), *sim_extra])
    items = load_items(f"missions/{mission}.yaml")
    with processes(sim, _ap(port, scheme), tmp_path=tmp_path):
        gcs = Gcs(port, skip_sim_stream=False)
        gcs.link.skip = lambda d: frame_source(d) in SKIPPED or fastcodec.decode_hil(d) is not None
        try:
            assert gcs.wait_vehicle(10) is not None
            assert gcs.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL,
                               mav.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED,
                               5000) == mav.MAV_RESULT_ACCEPTED
            result = upload_blocking(gcs.link, items, timeout_s=30)
            assert result.ok, result.message
            assert gcs.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mav.MAV_RESULT_ACCEPTED
            assert gcs.command(mav.MAV_CMD_MISSION_START) == mav.MAV_RESULT_ACCEPTED
            truth, ref, est, texts, reached, hdl = {}, {}, {}, [], [], []
            deadline = time.monotonic() + timeout
            until = last_nav(items)
            while time.monotonic() < deadline and until not in reached:
                msgs = []
                for n, data in enumerate(gcs.link.datagrams(0.05, skip=gcs.link.skip)):
                    if n >= 2000:
                        break
                    if frame_source(data) == TRUTH:
                        s = fastcodec.decode_state(data, *TRUTH)
                        if s is not None:
                            truth[s[0]] = (s[1], s[2])
                        continue
                    msgs.extend(gcs.link.decode(data))
                gcs.heartbeat_if_due()
                for m in msgs:
                    if m.get_srcSystem() != ids.VEHICLE_SYSID:
                        continue
                    kind = m.get_type()
                    if kind == "POSITION_TARGET_LOCAL_NED":
                        ref[m.time_boot_ms] = (m.x, m.y)
                    elif kind == "LOCAL_POSITION_NED":
                        est[m.time_boot_ms] = (m.x, m.y)
                    elif kind == "MISSION_ITEM_REACHED":
                        reached.append(m.seq)
                    elif kind == "STATUSTEXT":
                        texts.append(m.text)
                    elif kind == "NAMED_VALUE_FLOAT" and value_name(m) == "hdl_err":
                        hdl.append(m.value)
            assert hdl and set(hdl) == {0.0}, hdl
            return items, sorted(set(reached)), truth, ref, est, texts
        finally:
            gcs.close()


def test_sitl_ekf_agrees_with_offline(tmp_path, capsys):
    """Square, TSMC, Prestero truth, shipped gains, the typical suite: every item reached
    without fallback, the same arrivals as offline; tracking RMS on the truth and the
    navigation error from t = 20 s on within the measured agreement plus a margin. Before
    that the runs differ by their start: the SITL plans its mission from the filter's
    estimate a few steps after launch (its position from the first fix, its heading with
    the AHRS bias not yet found), the offline run from the exact start pose; the start
    transient (1.3 m RMS over the first 20 s offline) follows. The noise realisations differ
    too (the SITL's sensors start at sim time 0, its mission a little later)."""
    mission, scheme = "square", "tsmc"
    items, reached, truth, ref, est, texts = fly_navigated(tmp_path, mission, scheme, TYPICAL,
                                                           timeout=400)
    check_flown(items, reached, texts)
    run = run_mission(MissionCase(mission, scheme=scheme, vehicle=VEHICLE, gains=GAINS,
                                  sensors=TYPICAL_PARAMS, navigation="ekf"))
    r = run.result
    xd, yd = r["xd_m"], r["yd_m"]
    keys = sorted(k for k in ref if k in truth)
    # the mission's t = 0: its first reference sample (streamed at every step from the
    # start; none lost there, or the alignment would be off). The references differ by the
    # estimate's error at the start (each run plans from its own), so each run's tracking
    # is measured against its own reference.
    start_ms = keys[0]
    assert keys[:400] == list(range(start_ms, start_ms + 2000, 5))
    keys = [k for k in keys if (k - start_ms) // 5 < len(xd)]
    idx = np.array([(k - start_ms) // 5 for k in keys])
    off = np.hypot(r["x_m"][idx] - xd[idx], r["y_m"][idx] - yd[idx])
    err = np.array([math.hypot(truth[k][0] - ref[k][0], truth[k][1] - ref[k][1]) for k in keys])
    late = idx * 0.005 >= 20.0

    def rms(a):
        return float(np.sqrt(np.mean(a ** 2)))
    # the navigation error at the vehicle's reports (10 Hz), offline at the same instants
    nav_keys = [k for k in sorted(est) if k in truth and 20_000 <= k - start_ms
                and (k - start_ms) // 5 < len(xd)]
    nav_idx = np.array([(k - start_ms) // 5 for k in nav_keys])
    nav_sitl = np.array([math.hypot(est[k][0] - truth[k][0], est[k][1] - truth[k][1])
                         for k in nav_keys])
    nav_off = np.hypot(r.extra["nav_x_m"][nav_idx] - r["x_m"][nav_idx],
                       r.extra["nav_y_m"][nav_idx] - r["y_m"][nav_idx])
    with capsys.disabled():
        print(f"\nSITL / offline tracking RMS on the truth: whole run {rms(err):.4f} / "
              f"{rms(off):.4f} m, from 20 s {rms(err[late]):.4f} / {rms(off[late]):.4f} m "
              f"(ratio {rms(err[late]) / rms(off[late]):.4f}); navigation error RMS from 20 s "
              f"{rms(nav_sitl):.4f} / {rms(nav_off):.4f} m ({len(nav_keys)} reports)")
    assert [it["seq"] for it in run.summary["items"] if it["reached"]] == reached
    # Measured 2026-12-22: from 20 s tracking 0.3157 / 0.3009 m (+4.9 %), navigation
    # error 0.1376 / 0.1387 m (-0.8 %); whole run 0.661 / 0.496 m (the start, above).
    # Tolerance: the measured deviation plus 5 points.
    assert rms(err[late]) == pytest.approx(rms(off[late]), rel=0.10)
    assert rms(nav_sitl) == pytest.approx(rms(nav_off), rel=0.06)


def _logged_run(tmp_path, name: str) -> dict[str, list]:
    """30 s of sim time in lockstep: the line reference from the first state
    (``--autostart``), the typical suite with seed 7; logged; the sim-time channels."""
    port = free_udp_port()
    out = tmp_path / f"{name}.mcap"
    (tmp_path / name).mkdir()
    sim = ("sim.cli", ["--udp", str(port), "--lockstep", *STALL, "--quiet",
                       "--vehicle", VEHICLE, "--initial-speed", "1.5", "--duration", "30",
                       *TYPICAL, "--sensor-seed", "7"])
    log = ("gcs_tools.cli", ["log", "--out", str(out), "--udp", f"127.0.0.1:{port}",
                             "--quiet"])
    with processes(sim, log, _ap(port, "tsmc", "--reference", "line", "--autostart"),
                   tmp_path=tmp_path / name) as procs:
        deadline = time.monotonic() + 120
        while procs[0].proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.2)            # the sim stops after --duration of sim time
        assert procs[0].proc.poll() is not None, "the sim did not finish"
        time.sleep(0.5)
        procs[1].proc.send_signal(signal.SIGINT)
        procs[1].proc.wait(20)
    sim_time = ("LOCAL_POSITION_NED", "ATTITUDE", "ODOMETRY", "GLOBAL_VISION_POSITION_ESTIMATE",
                "HIL_ACTUATOR_CONTROLS", "ESTIMATOR_STATUS", "POSITION_TARGET_LOCAL_NED",
                "NAMED_VALUE_FLOAT", "MISSION_CURRENT")

    def wanted(topic: str) -> bool:
        parts = topic.split("/")
        return len(parts) == 5 and parts[2] in ("1", "250") and parts[4] in sim_time
    channels, _ = read_channels(out, wanted=wanted)
    # the messages of each channel in order; not their log times: a message carrying a
    # sim time behind the newest the logger saw is logged at the newest, which depends on
    # the order in which two processes' datagrams reach it. Until the autopilot answers,
    # the sim re-sends step 0 every 0.1 s of wall time (and the vehicle answers each):
    # consecutive repeats count once.
    return {t: [m for i, m in enumerate(c.messages) if i == 0 or m != c.messages[i - 1]]
            for t, c in channels.items()}


def test_lockstep_navigation_run_is_the_same_twice(tmp_path):
    a = _logged_run(tmp_path, "first")
    b = _logged_run(tmp_path, "second")
    for topic in ("/mavlink/250/192/LOCAL_POSITION_NED", "/mavlink/250/197/ODOMETRY",
                  "/mavlink/250/200/ATTITUDE", "/mavlink/250/158/GLOBAL_VISION_POSITION_ESTIMATE",
                  "/mavlink/1/1/ESTIMATOR_STATUS", "/mavlink/1/1/HIL_ACTUATOR_CONTROLS"):
        assert topic in a and len(a[topic]) > 10, topic
    assert len(a["/mavlink/250/192/LOCAL_POSITION_NED"]) >= 30 * 200   # every step
    assert a.keys() == b.keys()
    for topic in a:
        assert a[topic] == b[topic], topic


def test_the_uncertainty_failsafe_fires_in_the_loop(tmp_path):
    """A fix only at t = 0 and no bottom lock from 5 s on, NAV_POS_MAX 3 m: the vehicle
    says so (STATUSTEXT) and goes to STANDBY (NAV_FS_ACTION default); its commands are
    zero from then on."""
    port = free_udp_port()
    sim = ("sim.cli", ["--udp", str(port), "--lockstep", "--quiet", "--vehicle", VEHICLE,
                       "--initial-speed", "1.5", *TYPICAL[:2], "--fix-period", "1000",
                       *TYPICAL[4:], "--dvl-dropout", "5", "1000"])
    with processes(sim, _ap(port, "tsmc", "--reference", "line"), tmp_path=tmp_path):
        gcs = Gcs(port)
        try:
            assert gcs.wait_vehicle(10) is not None
            got = gcs.param_set("NAV_POS_MAX", 3.0)
            assert got is not None and got.param_value == 3.0
            assert gcs.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mav.MAV_RESULT_ACCEPTED
            assert gcs.command(mav.MAV_CMD_MISSION_START) == mav.MAV_RESULT_ACCEPTED
            text = gcs.wait(lambda m: m.get_type() == "STATUSTEXT"
                            and m.get_srcSystem() == ids.VEHICLE_SYSID
                            and m.text.startswith("nav uncertainty"), 120)
            assert text is not None and text.text.endswith("> NAV_POS_MAX: standby"), text
            assert text.severity == mav.MAV_SEVERITY_CRITICAL
            hb = gcs.wait(lambda m: m.get_type() == "HEARTBEAT"
                          and m.get_srcSystem() == ids.VEHICLE_SYSID
                          and m.custom_mode == 19, 10)            # Mode.STANDBY
            assert hb is not None
        finally:
            gcs.close()
