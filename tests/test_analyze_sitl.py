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

Agreement: lockstep makes the SITL the offline run but for float32 on the wire, so the
summary's figures agree within 0.3 % (AGREEMENT, measured) except where float32 shows:
the yaw moment's total variation is about 4.1x the offline one and its effort 0.6 % higher,
both from the float32 positions the vehicle reads (TV_TAU_R_RATIO, EFFORT_TAU_R_RATIO,
compared over the mission).
"""

from __future__ import annotations

import signal
import time
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import common as mav

from experiments import metrics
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

# SITL / offline agreement of the summary, measured: nine flights of fly_logged_mission
# below with the same offline run (streams200 x5, telem200, telem10 x3; a machine at load
# 3-15 on 2 CPUs; none lost a state), |SITL / offline - 1| at most
#   reference at every step (streams200, telem200): tracking RMS 3e-5, after 10 s 1.45e-3,
#     cross-track RMS 4e-5, effort tau_u 4e-5, TV tau_u 5e-5;
#   telem10 (reference interpolated from 10 Hz): 1.6e-3, 3.2e-3, 4e-4, 1e-5, 2e-5.
# Tolerances: those figures with a margin of about 2x or more (relative).
AGREEMENT = {
    "matched": {"tracking_rms_m": 1e-4, "tracking_rms_after_10s_m": 3e-3,
                "cross_track_rms_m": 1e-4, "effort_tau_u_N2s": 2e-4, "tv_tau_u_N": 2e-4},
    "telem10": {"tracking_rms_m": 4e-3, "tracking_rms_after_10s_m": 6e-3,
                "cross_track_rms_m": 1e-3, "effort_tau_u_N2s": 2e-4, "tv_tau_u_N": 2e-4},
}
EFFORT_TAU_R_RATIO = (1.0051, 1.0072)
"""SITL / offline effort of tau_r over the mission (`_yaw_moment_ratios`): measured
1.00613-1.00616 (nine flights), margin +-0.001."""
TV_TAU_R_RATIO = (4.10, 4.19)
"""SITL / offline total variation of tau_r over the mission: measured 4.1385-4.1473 (nine
flights), margin +-1 %.

The law's high gain near the sliding surface turns the rounding of the float32 positions
the vehicle reads (steps of 3.8e-6 m at 32-64 m) into chatter of tau_r that the
double-precision offline run does not have. Offline with only x and y rounded to float32
before the law: the same 4.12x and +0.61 % over the whole window (rounding psi alone gives
1.85x, u, v, r alone 1.00x). The effort moves little (the chatter is small, and the effort
squares it); the total variation adds |delta tau_r| of all ~34,000 steps. Over the whole
analysis window the ratio moves with the window's length (4.04-4.12 for 169.9-172.3 s: the
test stops 0.5 s of wall time after the mission, so a faster machine flies a longer final
loiter), hence the fixed window: the mission start to the offline run's last arrival."""


def _yaw_moment_ratios(result, offline, t_end_s: float) -> tuple[float, float]:
    """SITL / offline (effort, total variation) of tau_r from the mission start to
    ``t_end_s``: the analysed controls against the offline run's columns."""
    c = result.controls
    keep = c.t_s <= t_end_s + 1e-9
    off_keep = offline["t_s"] <= t_end_s + 1e-9
    effort = (metrics.control_effort(c.t_s[keep], c.tau_r_Nm[keep])
              / metrics.control_effort(offline["t_s"][off_keep], offline["tau_r_Nm"][off_keep]))
    tv = (metrics.total_variation(c.tau_r_Nm[keep])
          / metrics.total_variation(offline["tau_r_Nm"][off_keep]))
    return effort, tv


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
    result = analyze_file(path)
    sitl = result.summary
    assert sitl["scheme"] == scheme and sitl["scheme_source"] == "CTRL_SCHEME"
    assert sitl["phi_source"] == "TSMC_PHI"
    assert len(sitl["items"]) == 4
    # The logger drops bursts of datagrams when lockstep outruns it (seen with 200 Hz
    # streams on 2 CPUs); an arrival inside such a gap is only known to the gap.
    lossy = sitl["state_missing_steps"] > 0 or sitl["reference_missing"] > 5
    assert sitl["all_reached"] or lossy
    # offline: the same mission and scheme for the same number of control steps
    n_steps = sitl["state_samples"] + sitl["state_missing_steps"]
    offline = run_mission(MissionCase(str(SQUARE), scheme=scheme,
                                      duration_s=n_steps * STEP_S))
    off = offline.summary
    effort_r, tv_r = _yaw_moment_ratios(result, offline.result, off["mission_time_flown_s"])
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
    report.append(f"  yaw moment to {off['mission_time_flown_s']} s: effort ratio "
                  f"{effort_r:.5f}, total variation ratio {tv_r:.5f}")
    with capsys.disabled():
        print("\n".join(report))     # the measured agreement (pytest -s shows it)
    # The lockstep SITL is the offline run but for the wire: the vehicle reads its state as
    # float32 (LOCAL_POSITION_NED, ATTITUDE), and the analysis reads float32 truth and
    # reference. Controls come from HIL_ACTUATOR_CONTROLS at every control step in every
    # telemetry case (the logger records the commands), so no case samples tau_r at the
    # telemetry rate. Tolerances: the figures of AGREEMENT (measured) plus the margin there.
    tol = AGREEMENT["telem10" if telemetry == "telem10" else "matched"]
    if lossy:   # no lossy run measured: the bounds that held before, unchanged
        tol = {**tol, "tracking_rms_m": 0.10, "tracking_rms_after_10s_m": 0.10,
               "cross_track_rms_m": 0.10, "effort_tau_u_N2s": 0.05}
    for key in ("tracking_rms_m", "tracking_rms_after_10s_m", "cross_track_rms_m",
                "effort_tau_u_N2s", "tv_tau_u_N"):
        if lossy and key == "tv_tau_u_N":   # losing samples can only lower a total
            assert sitl[key] <= off[key] * (1 + tol[key])     # variation (triangle ineq.)
            continue
        assert sitl[key] == pytest.approx(off[key], rel=tol[key]), key
    # The yaw moment over the mission (YAW_MOMENT_WINDOW): see TV_TAU_R_RATIO.
    if lossy:   # losing samples can only lower a total variation (triangle inequality)
        assert effort_r == pytest.approx(1.0, rel=0.05)
        assert 1.0 < tv_r <= TV_TAU_R_RATIO[1]
    else:
        assert EFFORT_TAU_R_RATIO[0] <= effort_r <= EFFORT_TAU_R_RATIO[1]
        assert TV_TAU_R_RATIO[0] <= tv_r <= TV_TAU_R_RATIO[1]
    # Arrivals. From the positions: the offline step (measured 0 s difference in every run;
    # margin one step, the float32 positions could cross the acceptance circle a step
    # apart). As reported (MISSION_ITEM_REACHED): measured +1 or +2 steps, the relay lag
    # checked below (0-4 steps) plus that one step.
    compared = 0
    for a, b in zip(sitl["items"], off["items"], strict=True):
        if a["arrival_s"] is None or a["arrival_after_gap_s"] is not None:
            continue
        compared += 1
        if a["arrival_from_position_s"] is not None:
            assert a["arrival_from_position_s"] == pytest.approx(b["arrival_s"],
                                                                 abs=STEP_S + 1e-9)
        assert -STEP_S - 1e-9 <= a["arrival_s"] - b["arrival_s"] <= 5 * STEP_S + 1e-9
        if a["arrival_logged_s"] is not None:
            # MISSION_ITEM_REACHED is stamped with the step it was sent at or a few later:
            # the sim relays it from its bounded queue (sim/hub.py) after its own state of
            # the next step, and a step's relay chunk may not reach it (measured 0-2 steps)
            lag = a["arrival_logged_s"] - a["arrival_from_position_s"]
            assert -1e-9 <= lag <= 4 * STEP_S + 1e-9
    assert compared >= (2 if lossy else 4)
    if sitl["mission_time_flown_s"] is not None:   # the last item's arrival, as above
        flown = sitl["mission_time_flown_s"] - off["mission_time_flown_s"]
        assert -STEP_S - 1e-9 <= flown <= 5 * STEP_S + 1e-9
    if telemetry != "telem10":
        # S1/S2 at every control step: the reaching times are the offline ones (both 0 here:
        # the reference starts at the vehicle, |S(0)| < phi)
        assert sitl["s1_reach_s"] == pytest.approx(off["s1_reach_s"], abs=STEP_S + 1e-9)
        assert sitl["s2_reach_s"] == pytest.approx(off["s2_reach_s"], abs=STEP_S + 1e-9)
    # and the command line on the same file
    assert gcs_main(["analyze", str(path)]) == 0
    assert "item   3 waypoint reached" in capsys.readouterr().out
