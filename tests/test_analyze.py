"""``auv-gcs analyze`` on synthetic MCAP files whose metrics are known analytically.

The files are written by the logger's own core (:class:`gcs_tools.mcaplog.logger.McapLogger`
fed pymavlink-encoded datagrams), so they have exactly the layout and time rule of a real
``auv-gcs log`` file. The synthetic run: at rest at (0, 0.1) until t = 1 s (the mission
start), then the reference flies north at 1 m/s from the origin, ``xd = t - 1, yd = 0``,
and the vehicle flies it with a constant 0.1 m offset east: ``x = xd, y = 0.1``. The mission
is two waypoints at (10, 0) and (20, 0) (radius 2 m); the surge command is a square wave
of +-A switching every second from the start, the yaw moment a constant B; S1 = 0.5 e^-(t-1),
S2 = 0.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as mav

from autopilot.link import ids
from autopilot.mission import Loiter, Mission, MissionProgress, SpeedChange, Waypoint
from autopilot.model.vehicle import load_vehicle
from gcs_tools.analysis import (
    AnalysisError,
    analyze_file,
    arrivals_from_positions,
    comparison_table,
    match_reference,
    scheme_from_name,
    write_plots,
)
from gcs_tools.cli import main as gcs_main
from gcs_tools.mcaplog.logger import LoggerSettings, McapLogger

DT = 0.005            # sim step (s)
K_START = 200         # the mission starts at step 200 (t = 1 s)
N_STEPS = 5000        # last step 4999 (t = 24.995 s)
A_N = 100.0           # surge square-wave amplitude (N); 100/2000 is exact enough in float32
B_NM = 5.0            # constant yaw moment (N m)
WAYPOINTS = ((10.0, 0.0), (20.0, 0.0))
RADIUS_M = 2.0


class _Session:
    """Encodes the traffic of a sim, an autopilot and a GCS into an MCAP file."""

    def __init__(self, path: Path) -> None:
        self.logger = McapLogger(LoggerSettings(out=path, foxglove=False))
        self.links = {src: mav.MAVLink(None, *src) for src in (
            (ids.SIM_SYSID, ids.SIM_COMPID), (ids.VEHICLE_SYSID, ids.VEHICLE_COMPID),
            (ids.GCS_SYSID, ids.GCS_COMPID))}
        self.wall_ns = 1_700_000_000_000_000_000

    def send(self, src: tuple[int, int], name: str, *args) -> None:
        link = self.links[src]
        msg = getattr(link, f"{name}_encode")(*args)
        data = msg.pack(link)
        link.seq = (link.seq + 1) % 256
        self.wall_ns += 10_000
        self.logger.add_datagram(data, self.wall_ns)

    def close(self) -> None:
        self.logger.close()


SIM = (ids.SIM_SYSID, ids.SIM_COMPID)
VEH = (ids.VEHICLE_SYSID, ids.VEHICLE_COMPID)
GCS = (ids.GCS_SYSID, ids.GCS_COMPID)


def send_upload(s: _Session) -> None:
    """The upload of WAYPOINTS, message by message (count, requests, items, ack)."""
    s.send(GCS, "mission_count", 1, 1, len(WAYPOINTS), 0)
    for seq, (n, e) in enumerate(WAYPOINTS):
        s.send(VEH, "mission_request_int", GCS[0], GCS[1], seq, 0)
        s.send(GCS, "mission_item_int", 1, 1, seq, mav.MAV_FRAME_LOCAL_NED,
               mav.MAV_CMD_NAV_WAYPOINT, 0, 1, 0.0, RADIUS_M, 0.0, math.nan,
               int(round(n * 1e4)), int(round(e * 1e4)), 0.0, 0)
    s.send(VEH, "mission_ack", GCS[0], GCS[1], mav.MAV_MISSION_ACCEPTED, 0)


def send_armed(s: _Session) -> None:
    """The vehicle arms: STATUSTEXT "armed", then an armed HEARTBEAT (STANDBY mode)."""
    s.send(VEH, "statustext", mav.MAV_SEVERITY_INFO, b"armed", 0, 0)
    s.send(VEH, "heartbeat", mav.MAV_TYPE_SUBMARINE, mav.MAV_AUTOPILOT_GENERIC, 129,
           19, mav.MAV_STATE_ACTIVE)


def send_started(s: _Session) -> None:
    """The mission starts: an AUTO HEARTBEAT, then STATUSTEXT "mission started"."""
    s.send(VEH, "heartbeat", mav.MAV_TYPE_SUBMARINE, mav.MAV_AUTOPILOT_GENERIC, 133, 3,
           mav.MAV_STATE_ACTIVE)
    s.send(VEH, "statustext", mav.MAV_SEVERITY_INFO, b"mission started", 0, 0)


def tau_u_at(k: int) -> float:
    """+A in the first second after the start, -A in the next, ... (0 before)."""
    if k < K_START:
        return 0.0
    return A_N if ((k - K_START) // 200) % 2 == 0 else -A_N


def write_run(path: Path, offset_m: float = 0.1, ref_every: int = 1, params: bool = True,
              mission: bool = True, drop_ref: tuple[float, float] | None = None,
              event_step: int = K_START, hil: bool = True,
              drop_states: tuple[float, float] | None = None,
              drop_reached: tuple[int, ...] = (), disarm_step: int | None = None) -> Path:
    """The synthetic run (see the module docstring) as ``path``.

    ref_every : telemetry every this many steps (1: 200 Hz, 20: 10 Hz).
    drop_ref : (t0, t1) sim times (s) without POSITION_TARGET_LOCAL_NED (a lost stretch).
    event_step : step after whose state the HEARTBEAT in AUTO and 'mission started' come.
    hil : log HIL_ACTUATOR_CONTROLS (else only NAMED_VALUE_FLOAT tau_u/tau_r).
    drop_states : (t0, t1) sim times (s) whose sim states are lost.
    drop_reached : seqs whose MISSION_ITEM_REACHED is lost.
    disarm_step : from this step on the vehicle is disarmed (zero controls, no reference).
    """
    s = _Session(path)
    s.send(VEH, "heartbeat", mav.MAV_TYPE_SUBMARINE, mav.MAV_AUTOPILOT_GENERIC, 1, 19,
           mav.MAV_STATE_STANDBY)
    if mission:
        send_upload(s)
    reached = 0
    for k in range(N_STEPS):
        t = k * DT
        ms, us = 5 * k, 5000 * k
        flying = k >= K_START and (disarm_step is None or k < disarm_step)
        xd = (k - K_START) * DT if flying else 0.0
        x, y = xd, offset_m
        if drop_states is None or not drop_states[0] <= t < drop_states[1]:
            s.send(SIM, "local_position_ned", ms, x, y, 0.0, 1.0 if flying else 0.0, 0.0,
                   0.0)
            s.send(SIM, "attitude", ms, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        if k == 20 and params:
            s.send(VEH, "param_value", b"CTRL_SCHEME", 1.0, mav.MAV_PARAM_TYPE_REAL32, 60, 0)
            s.send(VEH, "param_value", b"FTSMC_PHI", 0.05, mav.MAV_PARAM_TYPE_REAL32, 60, 30)
        if k == 100:
            send_armed(s)
        if k == event_step:
            send_started(s)
        tu, tr = (tau_u_at(k), B_NM) if flying else (0.0, 0.0)
        mode = 133 if flying else (129 if 100 <= k < K_START else 1)
        if hil:
            s.send(VEH, "hil_actuator_controls", us, [tu / 2000.0, tr / 1000.0] + [0.0] * 14,
                   mode, 1)
        if flying and reached < len(WAYPOINTS):
            n, e = WAYPOINTS[reached]
            if math.hypot(x - n, y - e) <= RADIUS_M:
                if reached not in drop_reached:
                    s.send(VEH, "mission_item_reached", reached)
                s.send(VEH, "statustext", mav.MAV_SEVERITY_INFO,
                       f"waypoint {reached} reached".encode(), 0, 0)
                reached += 1
        if k % ref_every == 0:
            lost = drop_ref is not None and drop_ref[0] <= t < drop_ref[1]
            if flying and not lost:
                s.send(VEH, "position_target_local_ned", ms, mav.MAV_FRAME_LOCAL_NED, 0, xd, 0.0,
                       0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
            s1 = 0.5 * math.exp(-(t - 1.0)) if flying else 0.0
            for name, value in ((b"s1", s1), (b"s2", 0.0), (b"tau_u", tu), (b"tau_r", tr)):
                s.send(VEH, "named_value_float", ms, name, value)
    s.close()
    return path


def _first_reach(phi: float, every: int) -> float:
    """First telemetry time after the start (s, relative) with 0.5 e^-t <= phi."""
    k = math.ceil(math.log(0.5 / phi) / DT / every - 1e-9) * every
    return k * DT


# ---------------------------------------------------------------------------- metrics

@pytest.mark.parametrize("ref_every", [1, 20])
@pytest.mark.slow
def test_constant_offset_gives_known_metrics(tmp_path, ref_every):
    r = analyze_file(write_run(tmp_path / "run.mcap", ref_every=ref_every))
    s = r.summary
    # The start is the first armed AUTO control step: t = 1 s, 4800 states from there.
    assert s["start_sim_s"] == pytest.approx(1.0, abs=1e-9)
    assert s["state_samples"] == N_STEPS - K_START
    assert s["scheme"] == "ftsmc" and s["scheme_source"] == "CTRL_SCHEME"
    assert s["phi"] == pytest.approx(0.05, rel=1e-6) and s["phi_source"] == "FTSMC_PHI"
    # A constant 0.1 m offset from the reference: RMS = max = 0.1 m; the positions are
    # float32 on the wire (y = 0.1 -> 0.1 + 1.5e-9), and at 10 Hz the Hermite interpolation of
    # a straight line at constant speed is exact up to float32 rounding of x (~1e-6 m along
    # track, ~1e-11 m in the distance).
    for key in ("tracking_rms_m", "tracking_max_m", "tracking_rms_after_10s_m",
                "tracking_max_after_10s_m", "cross_track_rms_m", "cross_track_max_m"):
        assert s[key] == pytest.approx(0.1, rel=1e-7), key
    if ref_every == 1:
        assert s["reference_interpolated"] == 0 and s["reference_matched"] == s["state_samples"]
    else:
        assert s["reference_matched"] == (N_STEPS - K_START) // 20
        assert s["reference_interpolated"] > 0
        # the last states after the last 10 Hz sample are not extrapolated
        assert s["reference_missing"] == 19
    # cross-track: the two legs (0,0)->(10,0)->(20,0) last until the reference passes
    # (20, 0) at 20 s after the start (xd = t - 1 = 20), i.e. 4000 samples
    assert s["cross_track_samples"] == 4000
    # arrivals: within 2 m of (10, 0) first at x = 8.005 (x = 8.000 is 2.0025 m away),
    # of (20, 0) at x = 18.005: 8.005 s and 18.005 s after the start, logged and computed
    items = s["items"]
    assert [it["seq"] for it in items] == [0, 1]
    for it, expected in zip(items, (8.005, 18.005), strict=True):
        assert it["arrival_s"] == pytest.approx(expected, abs=1e-9)
        assert it["arrival_from_position_s"] == pytest.approx(expected, abs=1e-9)
        assert it["arrival_source"] == "MISSION_ITEM_REACHED"
        assert it["closest_m"] == pytest.approx(0.1, rel=1e-6)
    assert items[1]["reference_passage_s"] == pytest.approx(20.0, abs=1e-9)
    assert s["all_reached"] and s["mission_time_flown_s"] == pytest.approx(18.005, abs=1e-9)
    # S1 = 0.5 e^-t reaches phi = 0.05 at t = ln 10 = 2.3026 s: the first sample after it
    assert s["s1_reach_s"] == pytest.approx(_first_reach(0.05, ref_every), abs=1e-9)
    assert s["s2_reach_s"] == 0.0
    # controls over the 4800 samples from the start (4799 intervals of 5 ms, zero-order
    # hold): effort A^2 * 23.995 s; 23 switches of 2A; tau_r constant. float32 controls
    # (0.05 * 2000 = 100.0000015 N) give rel 1e-7.
    assert s["controls_source"] == "HIL_ACTUATOR_CONTROLS"
    hold_s = (N_STEPS - K_START - 1) * DT
    assert s["effort_tau_u_N2s"] == pytest.approx(A_N ** 2 * hold_s, rel=1e-6)
    assert s["effort_tau_r_N2m2s"] == pytest.approx(B_NM ** 2 * hold_s, rel=1e-6)
    assert s["tv_tau_u_N"] == pytest.approx(23 * 2 * A_N, rel=1e-6)
    assert s["tv_tau_r_Nm"] == 0.0
    assert s["max_abs_tau_u_N"] == pytest.approx(A_N, rel=1e-6)
    # remus100-paper has no actuator limits: nothing saturates
    assert s["saturation_share_tau_u"] == 0.0 and s["saturation_share_tau_r"] == 0.0
    assert s["warnings"] == []
    json.dumps(s, allow_nan=False)      # JSON-ready: no NaN, no numpy types


def test_saturation_share_uses_the_vehicle_limits(tmp_path):
    path = write_run(tmp_path / "run.mcap")
    limited = load_vehicle("remus100-paper").replace(tau_u_max_N=A_N, tau_r_max_Nm=2 * B_NM)
    s = analyze_file(path, limited).summary
    # |tau_u| = A (100.0000015 N in float32) at every sample: all at the limit; tau_r = B < 2B
    assert s["saturation_share_tau_u"] == 1.0
    assert s["saturation_share_tau_r"] == 0.0
    assert s["tau_u_max_N"] == A_N


@pytest.mark.slow
def test_defaults_without_parameters_and_scheme_from_the_file_name(tmp_path):
    s = analyze_file(write_run(tmp_path / "square_ntsmc_run.mcap", params=False)).summary
    assert s["scheme"] == "ntsmc" and s["scheme_source"] == "file name"
    assert s["phi"] == 0.01 and s["phi_source"] == "default"
    assert s["s1_reach_s"] == pytest.approx(_first_reach(0.01, 1), abs=1e-9)
    s = analyze_file(write_run(tmp_path / "plain.mcap", params=False)).summary
    assert s["scheme"] is None and s["scheme_source"] is None


def test_scheme_from_name_takes_whole_words():
    assert scheme_from_name("square_ftsmc_200hz") == "ftsmc"
    assert scheme_from_name("run-smc") == "smc"
    assert scheme_from_name("tsmcx") is None


def test_start_event_logged_one_step_early_is_refined(tmp_path):
    # The logger may stamp 'mission started' with the step before the first AUTO command.
    s = analyze_file(write_run(tmp_path / "run.mcap", event_step=K_START - 1)).summary
    assert s["start_sim_s"] == pytest.approx(1.0, abs=1e-9)
    assert "first armed AUTO control step" in s["start_source"]


def test_lost_reference_stretch_is_not_interpolated(tmp_path):
    # 10 Hz reference with 1 s of it lost: the 0.1 s neighbours are 1.1 s apart, more than
    # 2.5 periods, so those states get no reference (and do not enter the statistics).
    s = analyze_file(write_run(tmp_path / "run.mcap", ref_every=20,
                               drop_ref=(5.0, 6.0))).summary
    assert s["reference_missing"] >= 200
    assert s["tracking_rms_m"] == pytest.approx(0.1, rel=1e-7)


@pytest.mark.parametrize("message_lost", [False, True])
@pytest.mark.slow
def test_arrival_inside_lost_states(tmp_path, message_lost):
    # The sim states of t = 8.5 .. 12 s are lost: the vehicle crossed the 2 m circle of
    # (10, 0) (x = 8.0025 .. 11.9975, t = 9.0025 .. 12.9975) partly unseen; the first state
    # after the gap (t = 12.0, relative 11.0) is inside it.
    path = write_run(tmp_path / "run.mcap", drop_states=(8.5, 12.0),
                     drop_reached=(0,) if message_lost else ())
    s = analyze_file(path).summary
    wp0, wp1 = s["items"]
    assert s["state_gaps"] == 1 and s["state_missing_steps"] == 700
    if message_lost:
        # only known to lie in the gap; the computed arrival is the first sample after it
        assert wp0["arrival_source"] == "positions"
        assert wp0["arrival_s"] == pytest.approx(11.0, abs=1e-9)
        assert wp0["arrival_after_gap_s"] == pytest.approx(3.505, abs=1e-9)
    else:
        assert wp0["arrival_source"] == "MISSION_ITEM_REACHED"
        assert wp0["arrival_s"] == pytest.approx(8.005, abs=1e-9)
        assert wp0["arrival_after_gap_s"] is None
    assert wp1["arrival_s"] == pytest.approx(18.005, abs=1e-9)
    assert wp1["arrival_from_position_s"] == pytest.approx(18.005, abs=1e-9)
    assert s["all_reached"]


def test_waypoint_passed_entirely_in_lost_data(tmp_path):
    # States of t = 8.5 .. 14 s lost (the whole circle of (10, 0): x 7.5 .. 13) and its
    # MISSION_ITEM_REACHED too; the logged arrival at the next waypoint shows it was reached.
    path = write_run(tmp_path / "run.mcap", drop_states=(8.5, 14.0), drop_reached=(0,))
    s = analyze_file(path).summary
    wp0, wp1 = s["items"]
    assert wp0["reached"] and wp0["arrival_source"] == "lost" and wp0["arrival_s"] is None
    np.testing.assert_allclose(wp0["arrival_lost_within_s"], [7.495, 13.0], atol=1e-9)
    # the tracker resumes after the gap: the next arrival is still computed
    assert wp1["arrival_from_position_s"] == pytest.approx(18.005, abs=1e-9)
    assert s["all_reached"]


def test_window_end_at_the_end_of_the_log_or_when_auto_ends(tmp_path):
    # disarmed at step 4000 (t = 20 s, 19 s after the start): zero controls from there
    path = write_run(tmp_path / "run.mcap", disarm_step=4000)
    s = analyze_file(path).summary
    assert s["end_rule"] == "log" and s["end_sim_s"] == pytest.approx(24.995, abs=1e-9)
    assert s["left_auto_s"] == pytest.approx(19.0, abs=1e-9)
    assert any("left armed AUTO at 19.000 s" in w for w in s["warnings"])
    # ZOH effort over samples 200..4999: A^2 on the 3800 intervals that start while flying
    assert s["effort_tau_u_N2s"] == pytest.approx(A_N ** 2 * 3800 * DT, rel=1e-6)
    s = analyze_file(path, end="auto").summary
    assert s["end_rule"] == "auto" and s["end_sim_s"] == pytest.approx(19.995, abs=1e-9)
    assert s["state_samples"] == 3800 and s["reference_missing"] == 0
    assert s["effort_tau_u_N2s"] == pytest.approx(A_N ** 2 * 3799 * DT, rel=1e-6)
    assert not any("left armed AUTO" in w for w in s["warnings"])
    with pytest.raises(AnalysisError, match="end: expected one of"):
        analyze_file(path, end="mission")


def test_controls_from_named_values_without_hil(tmp_path):
    s = analyze_file(write_run(tmp_path / "run.mcap", hil=False, ref_every=1)).summary
    assert s["controls_source"] == "NAMED_VALUE_FLOAT"
    # without HIL the start is the event itself (the heartbeat after step 200's state)
    assert s["start_sim_s"] == pytest.approx(1.0, abs=1e-9)
    assert s["tv_tau_u_N"] == pytest.approx(23 * 2 * A_N, rel=1e-6)


def test_match_reference_hermite_is_exact_for_a_cubic():
    # Cubic Hermite interpolation reproduces cubic polynomials exactly.
    t_ref = np.arange(0, 2_000_001, 100_000)           # 10 Hz, us
    tr = t_ref * 1e-6
    ref = np.column_stack([tr ** 3, 2 * tr, 3 * tr ** 2, 2 + 0 * tr, 6 * tr, 0 * tr])
    t_st = np.arange(0, 2_000_001, 5_000)
    out, interp = match_reference(t_st, t_ref, ref)
    ts = t_st * 1e-6
    np.testing.assert_allclose(out[:, 0], ts ** 3, atol=1e-12)      # exact (rounding only)
    np.testing.assert_allclose(out[:, 2], 3 * ts ** 2, atol=1e-11)
    np.testing.assert_allclose(out[:, 1], 2 * ts, atol=1e-12)
    np.testing.assert_allclose(out[:, 4], 6 * ts, atol=1e-12)       # acceleration: linear
    assert interp.sum() == len(t_st) - len(t_ref)
    # never extrapolated
    out, _ = match_reference(np.array([-5_000, 2_005_000]), t_ref, ref)
    assert np.isnan(out).all()


@st.composite
def _mission_and_track(draw):
    """A random mission (waypoints, a speed change, loiters with turns or time) and a noisy
    track that passes near its places, circling each loiter centre twice."""
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    items, path = [], [np.zeros(2)]
    for _ in range(draw(st.integers(1, 6))):
        kind = draw(st.sampled_from(["waypoint", "waypoint", "loiter", "speed"]))
        c = rng.uniform(-100, 100, 2)
        if kind == "speed":
            items.append(SpeedChange(1.2))
        elif kind == "waypoint":
            items.append(Waypoint(float(c[0]), float(c[1]),
                                  acceptance_radius_m=float(rng.uniform(0.5, 4.0))))
            path.append(c)
        else:
            radius = float(rng.uniform(5, 25))
            turns = float(rng.uniform(0.3, 1.5)) if rng.random() < 0.5 else None
            items.append(Loiter(float(c[0]), float(c[1]), radius_m=radius,
                                clockwise=bool(rng.random() < 0.5), turns=turns,
                                time_s=None if turns else float(rng.uniform(5, 60))))
            sign = 1 if items[-1].clockwise else -1
            ang = np.linspace(0, sign * 4 * np.pi, 200)
            path.extend(c + radius * np.column_stack([np.cos(ang), np.sin(ang)]))
    path = np.array(path)
    seg = np.repeat(path, 25, axis=0)[:-24] if len(path) > 1 else path
    track = seg + rng.normal(0, 0.8, seg.shape)
    t = np.arange(len(track)) * 0.5
    return Mission(tuple(items)), t, track[:, 0], track[:, 1]


@given(_mission_and_track(), st.integers(0, 2))
def test_arrivals_from_positions_equal_the_tracker_at_every_sample(case, first):
    mission, t, x, y = case
    first = min(first, len(mission.items) - 1)
    progress = MissionProgress(mission, first)
    for tk, xk, yk in zip(t.tolist(), x.tolist(), y.tolist(), strict=True):
        progress.update(tk, xk, yk)
    # skipping the samples before a current waypoint's radius changes nothing
    assert arrivals_from_positions(mission, first, t, x, y) == \
        (progress.reached_times, progress.completed_times)


# ---------------------------------------------------------------------------- several runs

@pytest.mark.slow
def test_comparison_table_json_and_plots(tmp_path, capsys):
    a = write_run(tmp_path / "run_tsmc.mcap", offset_m=0.1, params=False)
    b = write_run(tmp_path / "run_ntsmc.mcap", offset_m=0.2, params=False)
    results = [analyze_file(a), analyze_file(b)]
    table = comparison_table(results)
    lines = table.splitlines()
    assert len(lines) == 4 and lines[0].startswith("| run")
    assert "run_tsmc" in lines[2] and "tsmc" in lines[2] and "0.1 / 0.1" in lines[2]
    assert "run_ntsmc" in lines[3] and "ntsmc" in lines[3] and "0.2 / 0.2" in lines[3]
    # the CLI: one table, --json a list, --plots the five figures
    out_dir = tmp_path / "plots"
    assert gcs_main(["analyze", str(a), str(b), "--plots", str(out_dir)]) == 0
    out = capsys.readouterr()
    assert out.out.count("| run_") == 2
    assert gcs_main(["analyze", str(a), str(b), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert [d["label"] for d in data] == ["run_tsmc", "run_ntsmc"]
    assert data[1]["tracking_rms_m"] == pytest.approx(0.2, rel=1e-6)
    pngs = sorted(out_dir.glob("comparison_*.png"))
    assert len(pngs) == 5 and all(p.stat().st_size > 10_000 for p in pngs)
    # one file: its report, --json an object
    assert gcs_main(["analyze", str(a), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["label"] == "run_tsmc"
    assert gcs_main(["analyze", str(a)]) == 0
    assert "item   1 waypoint reached    18.005 s" in capsys.readouterr().out


@pytest.mark.slow
def test_write_plots_single_run_names_files_after_it(tmp_path):
    r = analyze_file(write_run(tmp_path / "one.mcap", ref_every=20))
    paths = write_plots([r], tmp_path / "figs")
    assert [p.name for p in paths] == ["one_path.png", "one_states.png",
                                       "one_position_errors.png", "one_controls.png",
                                       "one_sliding.png"]


# ---------------------------------------------------------------------------- bad input

def _cli_error(capsys, *args: str) -> str:
    assert gcs_main(["analyze", *args]) == 2
    return capsys.readouterr().err


def test_missing_file(tmp_path, capsys):
    err = _cli_error(capsys, str(tmp_path / "nope.mcap"))
    assert "nope.mcap: no such file" in err


def test_not_an_mcap_file(tmp_path, capsys):
    p = tmp_path / "notes.mcap"
    p.write_text("not an mcap\n" * 10)
    err = _cli_error(capsys, str(p))
    assert "notes.mcap: not an MCAP file" in err


def test_truncated_file_points_to_recover(tmp_path, capsys):
    full = write_run(tmp_path / "full.mcap").read_bytes()
    p = tmp_path / "cut.mcap"
    p.write_bytes(full[:len(full) // 2])
    err = _cli_error(capsys, str(p))
    assert "cut.mcap" in err and "auv-gcs recover" in err


def test_mcap_without_the_needed_channels(tmp_path, capsys):
    s = _Session(tmp_path / "heartbeats.mcap")
    for _ in range(3):
        s.send(VEH, "heartbeat", mav.MAV_TYPE_SUBMARINE, mav.MAV_AUTOPILOT_GENERIC, 1, 19,
               mav.MAV_STATE_STANDBY)
    s.close()
    with pytest.raises(AnalysisError) as exc:
        analyze_file(tmp_path / "heartbeats.mcap")
    msg = str(exc.value)
    assert "heartbeats.mcap" in msg
    for what in ("/mavlink/250/191/LOCAL_POSITION_NED", "/mavlink/250/191/ATTITUDE",
                 "/mavlink/1/1/POSITION_TARGET_LOCAL_NED", "HIL_ACTUATOR_CONTROLS"):
        assert what in msg
    err = _cli_error(capsys, str(tmp_path / "heartbeats.mcap"))
    assert "heartbeats.mcap: cannot analyse, missing" in err


def test_one_bad_file_among_several_names_it(tmp_path, capsys):
    good = write_run(tmp_path / "good.mcap", ref_every=20)
    err = _cli_error(capsys, str(good), str(tmp_path / "missing.mcap"))
    assert "missing.mcap: no such file" in err


def test_unknown_vehicle(tmp_path, capsys):
    good = write_run(tmp_path / "good.mcap", ref_every=20)
    err = _cli_error(capsys, str(good), "--vehicle", "no-such-auv")
    assert "no-such-auv" in err
