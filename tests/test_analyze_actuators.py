"""``auv-gcs analyze`` on a synthetic actuator-vehicle log whose metrics are known exactly.

The run of tests/test_analyze.py (the vehicle flies north 0.1 m east of the reference from
t = 1 s), but the autopilot commands shaft and rudder fractions (HIL marker 1.0) and the sim
reports ACTUATOR_OUTPUT_STATUS: the rudder a triangle wave between -5 and +5 deg at 5 deg/s
(period 4 s, extremes on sample times), the shaft at 1200 rpm. The autopilot's
NAMED_VALUE_FLOATs: demanded surge force 4 N, available 4 N in the first half of the window
and 2 N in the second (saturated half of the time); yaw demanded = available.
"""

from __future__ import annotations

import json
import math

import pytest
from pymavlink.dialects.v20 import common as mav

from autopilot.link import hil
from gcs_tools.analysis import analyze_file, comparison_table, write_plots
from gcs_tools.cli import main as gcs_main
from tests.test_analyze import (
    DT,
    K_START,
    N_STEPS,
    RADIUS_M,
    SIM,
    VEH,
    WAYPOINTS,
    _Session,
    send_armed,
    send_started,
    send_upload,
    write_run,
)

K_MID = K_START + (N_STEPS - K_START) // 2


def rudder_at(k: int) -> float:
    """Triangle wave from -5 deg at the start, 5 deg/s, period 800 steps."""
    p = (k - K_START) % 800
    return -5.0 + 0.025 * p if p <= 400 else 5.0 - 0.025 * (p - 400)


def write_actuator_run(path, bad_reports: bool = True):
    s = _Session(path)
    s.send(VEH, "heartbeat", mav.MAV_TYPE_SUBMARINE, mav.MAV_AUTOPILOT_GENERIC, 1, 19,
           mav.MAV_STATE_STANDBY)
    send_upload(s)
    reached = 0
    for k in range(N_STEPS):
        ms, us = 5 * k, 5000 * k
        flying = k >= K_START
        xd = (k - K_START) * DT if flying else 0.0
        x, y = xd, 0.1
        s.send(SIM, "local_position_ned", ms, x, y, 0.0, 1.0 if flying else 0.0, 0.0, 0.0)
        s.send(SIM, "attitude", ms, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        rudder = rudder_at(k) if flying else 0.0
        s.send(SIM, "actuator_output_status", *hil.encode_actuator_status(k * DT, 1200.0,
                                                                          rudder))
        if bad_reports and k % 97 == 0:     # refused by the decoder: skipped
            s.send(SIM, "actuator_output_status", us + 1, 0b01, [9999.0, 40.0] + [0.0] * 30)
        if k == 100:
            send_armed(s)
        if k == K_START:
            send_started(s)
        mode = 133 if flying else (129 if 100 <= k < K_START else 1)
        s.send(VEH, "hil_actuator_controls", us,
               hil.encode_actuator_controls(0.8 if flying else 0.0, rudder / 13.6), mode, 1)
        if flying and reached < len(WAYPOINTS):
            n, e = WAYPOINTS[reached]
            if math.hypot(x - n, y - e) <= RADIUS_M:
                s.send(VEH, "mission_item_reached", reached)
                reached += 1
        if flying:
            s.send(VEH, "position_target_local_ned", ms, mav.MAV_FRAME_LOCAL_NED, 0, xd, 0.0,
                   0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        tu, tr = (4.0, 0.3) if flying else (0.0, 0.0)
        tu_av = tu if k < K_MID else 2.0
        for name, value in ((b"s1", 0.0), (b"s2", 0.0), (b"tau_u", tu), (b"tau_r", tr),
                            (b"tau_u_dem", tu), (b"tau_u_av", tu_av), (b"tau_r_dem", tr),
                            (b"tau_r_av", tr)):
            s.send(VEH, "named_value_float", ms, name, value)
    s.close()
    return path


@pytest.fixture(scope="module")
def actuator_result(tmp_path_factory):
    path = write_actuator_run(tmp_path_factory.mktemp("act") / "square_tsmc.mcap")
    return analyze_file(path, "remus100-prestero-2001")


@pytest.mark.slow
def test_actuator_metrics_are_the_known_ones(actuator_result):
    s = actuator_result.summary
    assert s["interface"] == "actuators" and s["controls_source"] == "NAMED_VALUE_FLOAT"
    n_window = N_STEPS - K_START
    assert s["actuator_samples"] == n_window
    assert s["saturation_share_tau_u"] == (N_STEPS - K_MID) / n_window == 0.5
    assert s["saturation_share_tau_r"] == 0.0
    assert s["max_abs_rudder_deg"] == 5.0 and s["max_shaft_rpm"] == 1200.0
    span = (n_window - 1) * DT
    assert s["rudder_tv_deg"] == pytest.approx(5.0 * span, rel=1e-5)
    assert s["rudder_activity_deg_s"] == pytest.approx(5.0, rel=1e-5)
    assert s["rudder_rate_rms_deg_s"] == pytest.approx(5.0, rel=1e-5)
    assert s["max_abs_tau_u_N"] == 4.0                 # the demanded forces
    assert s["all_reached"]
    act = actuator_result.actuators
    assert act.shaft_cmd.size == n_window and float(act.shaft_cmd[-1]) == pytest.approx(0.8)


@pytest.mark.slow
def test_force_logs_say_force_and_have_no_actuator_metrics(tmp_path):
    s = analyze_file(write_run(tmp_path / "force_ftsmc.mcap")).summary
    assert s["interface"] == "force" and s["controls_source"] == "HIL_ACTUATOR_CONTROLS"
    assert s["rudder_activity_deg_s"] is None and s["actuator_samples"] is None


@pytest.mark.slow
def test_table_json_and_actuator_plot(actuator_result, tmp_path, capsys):
    table = comparison_table([actuator_result])
    assert "rudder TV/s / RMS rate (deg/s)" in table
    assert table.splitlines()[-1].rstrip(" |").endswith("| 5 / 5")
    files = write_plots([actuator_result], tmp_path / "plots")
    assert (tmp_path / "plots" / "square_tsmc_actuators.png") in files
    assert gcs_main(["analyze", str(actuator_result.path), "--vehicle",
                     "remus100-prestero-2001", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    got = out[0] if isinstance(out, list) else out
    assert got["rudder_rate_rms_deg_s"] == pytest.approx(5.0, rel=1e-5)
