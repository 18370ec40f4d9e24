"""End to end: a logged lockstep SITL mission, analysed, agrees with the offline run.

auv-sim (--lockstep), auv-gcs log and auv-autopilot run as subprocesses on a free loopback
port; a ground station reads the parameters (so CTRL_SCHEME and the phi are logged), uploads
missions/square.yaml, arms, starts, waits for 'mission complete', and the logger is stopped
with SIGINT. ``auv-gcs analyze`` of the file is compared with
``experiments.mission_run`` flying the same mission and scheme offline for the
same time. Both start at rest at the origin heading north with zero commands before, and
analyze's times are from the mission start, so arrival times compare directly.

Telemetry: by default the reference and the sliding variables are streamed at every control
step with SET_MESSAGE_INTERVAL (POSITION_TARGET_LOCAL_NED, NAMED_VALUE_FLOAT at 200 Hz) and
everything else at the default 10 Hz. The cases marked ``slow`` add ``--telem-rate-hz 200``
(every stream at 200 Hz: the logger then drops bursts of datagrams in lockstep on a 2-CPU
machine, which the analysis must survive) and the default 10 Hz (the reference is
interpolated, S1/S2 sampled at 10 Hz).
"""

from __future__ import annotations

import signal
import time
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import common as mav

from experiments.mission_run import MissionCase, run_mission
from gcs_tools.analysis import analyze_file
from gcs_tools.cli import main as gcs_main
from gcs_tools.mission.client import upload_blocking
from gcs_tools.mission.files import load_items
from tests.sitl import Gcs, free_udp_port, processes

pytestmark = pytest.mark.sitl

SQUARE = Path(__file__).resolve().parents[1] / "missions" / "square.yaml"
STEP_S = 0.005
TELEMETRY = ["streams200", pytest.param("telem200", marks=pytest.mark.slow),
             pytest.param("telem10", marks=pytest.mark.slow)]


def _wait_raw(gcs: Gcs, needle: bytes, timeout_s: float) -> bool:
    """Wait for a datagram containing ``needle`` without decoding the others (the relay
    sends this process every message; decoding them all with pymavlink would take a CPU
    from the lockstep loop and the logger)."""
    deadline = time.monotonic() + timeout_s
    next_hb = 0.0
    while time.monotonic() < deadline:
        if time.monotonic() >= next_hb:
            gcs.heartbeat()
            next_hb = time.monotonic() + 1.0
        for data in gcs.link.datagrams(timeout=0.05):
            if needle in data:
                return True
    return False


def fly_logged_mission(tmp_path: Path, scheme: str, telemetry: str,
                       mission: Path = SQUARE) -> Path:
    """Fly ``mission`` in the lockstep SITL with the logger running; the MCAP path."""
    port = free_udp_port()
    out = tmp_path / f"{mission.stem}_{scheme}_{telemetry}.mcap"
    rate = "200" if telemetry == "telem200" else "10"
    specs = [("sim.cli", ["--udp", str(port), "--lockstep", "--quiet"]),
             ("gcs_tools.cli", ["log", "--out", str(out), "--udp", f"127.0.0.1:{port}",
                                    "--quiet"]),
             ("autopilot.vehicle.cli", ["--connect", f"127.0.0.1:{port}", "--scheme", scheme,
                                "--telem-rate-hz", rate, "--quiet"])]
    with processes(*specs, tmp_path=tmp_path) as procs:
        logger = procs[1]
        gcs = Gcs(port)
        try:
            assert gcs.wait_vehicle(10) is not None, procs[2].output()
            assert gcs.param_list(5.0).get("CTRL_SCHEME") is not None
            result = upload_blocking(gcs.link, load_items(mission), timeout_s=20)
            assert result.ok, result.message
            # after the upload: 200 Hz streams would flood this ground station
            if telemetry == "streams200":
                for msgid in (mav.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED,
                              mav.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT):
                    assert gcs.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, msgid,
                                       STEP_S * 1e6) == mav.MAV_RESULT_ACCEPTED
            assert gcs.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mav.MAV_RESULT_ACCEPTED
            assert gcs.command(mav.MAV_CMD_MISSION_START, 0, 0) == mav.MAV_RESULT_ACCEPTED
            assert _wait_raw(gcs, b"mission complete", 90.0), "no 'mission complete'"
            _wait_raw(gcs, b"\x00never\x00", 0.5)   # a few more sim seconds in the log
        finally:
            gcs.close()
            logger.proc.send_signal(signal.SIGINT)   # the logger finishes the file
            logger.proc.wait(20)
        assert logger.proc.returncode == 0, logger.output()
    return out


@pytest.mark.parametrize("telemetry", TELEMETRY)
def test_analyze_of_sitl_square_agrees_with_offline(tmp_path, telemetry, capsys):
    scheme = "tsmc"
    path = fly_logged_mission(tmp_path, scheme, telemetry)
    sitl = analyze_file(path).summary
    assert sitl["scheme"] == scheme and sitl["scheme_source"] == "CTRL_SCHEME"
    assert sitl["phi_source"] == "TSMC_PHI"
    assert len(sitl["items"]) == 4
    # The logger drops bursts of datagrams when lockstep outruns it (seen with 200 Hz
    # streams on 2 CPUs); an arrival inside such a gap is only known to the gap.
    lossy = sitl["state_missing_steps"] > 0 or sitl["reference_missing"] > 5
    assert sitl["all_reached"] or lossy
    # offline: the same mission and scheme for the same number of control steps
    n_steps = sitl["state_samples"] + sitl["state_missing_steps"]
    off = run_mission(MissionCase(str(SQUARE), scheme=scheme, duration_s=n_steps * STEP_S)
                      ).summary
    report = [f"\n{telemetry}: window {sitl['duration_s']:.3f} s, reference "
              f"{sitl['reference_matched']} matched / {sitl['reference_interpolated']} "
              f"interpolated / {sitl['reference_missing']} missing, states missing "
              f"{sitl['state_missing_steps']}"]
    for key in ("tracking_rms_m", "tracking_rms_after_10s_m", "tracking_max_m",
                "cross_track_rms_m", "mission_time_flown_s", "effort_tau_u_N2s",
                "effort_tau_r_N2m2s", "tv_tau_u_N", "tv_tau_r_Nm"):
        if sitl[key] is not None:
            report.append(f"  {key:26s} sitl {sitl[key]:.6g}  offline {off[key]:.6g}  "
                          f"ratio {sitl[key] / off[key]:.4f}")
    for a, b in zip(sitl["items"], off["items"], strict=True):
        report.append(f"  item {a['seq']}: sitl {a['arrival_s']} s ({a['arrival_source']}, "
                      f"from positions {a['arrival_from_position_s']} s), offline "
                      f"{b['arrival_s']} s")
    with capsys.disabled():
        print("\n".join(report))     # the measured agreement (pytest -s shows it)
    # Tracking error against the reference: same law, plant and reference; the SITL differs
    # by float32 states on the wire and by its first control step seeing the reference one
    # step ahead (planned at the state before MISSION_START): measured 2.5 % higher.
    assert sitl["tracking_rms_m"] == pytest.approx(off["tracking_rms_m"], rel=0.10)
    assert sitl["tracking_rms_after_10s_m"] == pytest.approx(off["tracking_rms_after_10s_m"],
                                                             rel=0.10)
    # the same legs and windows: within 0.1 % when nothing was lost; lost stretches (they
    # come in bursts, not at random) shift the sample statistics
    assert sitl["cross_track_rms_m"] == pytest.approx(off["cross_track_rms_m"],
                                                      rel=0.10 if lossy else 0.01)
    # controls: the effort integrals agree; the total variation of tau_r does not (the
    # yaw law chatters about 4x more on float32 states), so it is printed, not asserted
    assert sitl["effort_tau_u_N2s"] == pytest.approx(off["effort_tau_u_N2s"], rel=0.05)
    assert sitl["effort_tau_r_N2m2s"] == pytest.approx(off["effort_tau_r_N2m2s"], rel=0.05)
    # arrival times from the mission start within 1 % (measured: 0 or one 5 ms step)
    compared = 0
    for a, b in zip(sitl["items"], off["items"], strict=True):
        if a["arrival_s"] is None or a["arrival_after_gap_s"] is not None:
            continue
        compared += 1
        assert a["arrival_s"] == pytest.approx(b["arrival_s"], rel=0.01)
        if a["arrival_logged_s"] is not None:
            # MISSION_ITEM_REACHED is stamped with the step it was sent at or a few later:
            # the sim relays it from its bounded queue (sim/hub.py) after its own state of
            # the next step, and a step's relay chunk may not reach it (measured 0-2 steps)
            lag = a["arrival_logged_s"] - a["arrival_from_position_s"]
            assert -1e-9 <= lag <= 4 * STEP_S + 1e-9
    assert compared >= (2 if lossy else 4)
    if sitl["mission_time_flown_s"] is not None:
        assert sitl["mission_time_flown_s"] == pytest.approx(off["mission_time_flown_s"],
                                                             rel=0.01)
    if telemetry != "telem10":
        # S1/S2 at every control step: the reaching times are the offline ones (both 0 here:
        # the reference starts at the vehicle, |S(0)| < phi)
        assert sitl["s1_reach_s"] == pytest.approx(off["s1_reach_s"], abs=STEP_S + 1e-9)
        assert sitl["s2_reach_s"] == pytest.approx(off["s2_reach_s"], abs=STEP_S + 1e-9)
    # and the command line on the same file
    assert gcs_main(["analyze", str(path)]) == 0
    assert "item   3 waypoint reached" in capsys.readouterr().out
