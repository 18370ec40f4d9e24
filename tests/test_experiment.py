"""`auv-experiment`: the paper's headline numbers, disturbance rejection, CLI outputs."""

import csv
import json
import subprocess
import sys

import numpy as np
import pytest

from experiments.case import Case, run_case
from experiments.cli import main
from experiments.runner import CSV_COLUMNS

# Paper section 5 (line, no disturbance): S1 and S2 reaching times, S1(0).
PAPER = {"tsmc": (1.5, 5.2, -0.75), "ftsmc": (1.4, 5.2, -0.70), "ntsmc": (0.9, 4.1, None)}


@pytest.fixture(scope="module")
def line_runs():
    return {s: run_case(Case(scheme=s)) for s in PAPER}


@pytest.mark.parametrize("scheme", list(PAPER))
def test_line_reproduces_paper(line_runs, scheme):
    _, s = line_runs[scheme]
    r1, r2, s10 = PAPER[scheme]
    assert s["ok"], s["message"]
    assert s["s1_reach_s"] == pytest.approx(r1, rel=0.10)
    assert s["s2_reach_s"] == pytest.approx(r2, rel=0.10)
    if s10 is not None:
        assert s["s1_0"] == pytest.approx(s10, abs=0.02)
    assert s["final_pos_error_m"] < 0.01


@pytest.mark.parametrize("scheme", ["tsmc", "ftsmc"])
def test_s1_reaches_at_rate_w1(line_runs, scheme):
    # During reaching the law imposes S1' = -W1 sign(S1): S1 grows linearly at W1 = 0.5.
    r, s = line_runs[scheme]
    t, s1 = r["t_s"], r["s1"]
    mask = (t > 0.2) & (t < s["s1_reach_s"] - 0.2)
    slope = np.polyfit(t[mask], s1[mask], 1)[0]
    assert slope == pytest.approx(0.5, rel=0.03)


@pytest.mark.parametrize("disturbance", ["constant", "sinusoidal", "pulse"])
@pytest.mark.parametrize("scheme", list(PAPER))
@pytest.mark.slow
def test_disturbance_rejection(scheme, disturbance):
    _, s = run_case(Case(scheme=scheme, disturbance=disturbance))
    assert s["ok"], s["message"]
    assert s["max_pos_error_last_10s_m"] < 0.05


def test_circle_as_printed_stops_with_policy_stop():
    """The laws as published: the run ends at the first failure (ud(0) < 0), no rows."""
    r, s = run_case(Case(scheme="tsmc", reference="circle", initial_yaw_deg=0.0, duration_s=5,
                         on_law_failure="stop"))
    assert not s["ok"] and r.n == 0
    assert s["fail_time_s"] == 0.0 and "UD_NONPOSITIVE" in s["message"]
    assert s["on_law_failure"] == "stop" and s["law_failure"] == "stopped"
    assert [e["event"] for e in s["law_events"]] == ["stopped"]
    assert s["law_events"][0]["status"] == "UD_NONPOSITIVE" and s["fallback_time_s"] == 0.0


def test_circle_as_printed_falls_back_like_the_vehicle():
    """The default policy: the fallback law turns the vehicle until the law's assumptions
    hold for recover_s, then the law flies again and tracks the circle."""
    r, s = run_case(Case(scheme="tsmc", reference="circle", initial_yaw_deg=0.0,
                         duration_s=20))
    assert s["on_law_failure"] == "fallback" and not s["ok"] and s["law_failure"] == "fallback"
    assert r.n == 4000                          # the whole run is flown
    assert s["fail_time_s"] == 0.0 and s["fail_status"] == "UD_NONPOSITIVE"
    events = s["law_events"]
    assert [e["event"] for e in events] == ["fallback", "resumed"]
    assert events[0]["t_s"] == 0.0 and events[0]["status"] == "UD_NONPOSITIVE"
    t_resume = events[1]["t_s"]
    # the fallback flew every step before the resume and none after
    fb = r.extra["fallback"]
    assert fb[r["t_s"] < t_resume - 1e-9].all() and not fb[r["t_s"] >= t_resume - 1e-9].any()
    assert s["fallback_time_s"] == pytest.approx(t_resume, abs=1e-9)
    assert events[1]["fallback_s"] == pytest.approx(t_resume)
    # the law was OK for 1 s before it resumed: ud > 0 on that window
    window = (r["t_s"] >= t_resume - 1.0 - 1e-9) & (r["t_s"] < t_resume)
    assert np.all(r["ud_m_s"][window] > 0)
    assert s["final_pos_error_m"] < 0.05


def test_cli_json_csv_plots(tmp_path, capsys):
    csv_path = tmp_path / "run.csv"
    rc = main(["--scheme", "ftsmc", "--duration", "3", "--json", "--csv", str(csv_path),
               "--plots", str(tmp_path / "plots")])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("scheme", "reference", "disturbance", "s1_0", "s1_reach_s", "s2_reach_s",
                "eu_settle_s", "ev_settle_s", "pos_settle_s", "final_pos_error_m",
                "rms_pos_error_m", "max_abs_tau_u_N", "max_abs_tau_r_Nm", "ok", "message"):
        assert key in out
    with open(csv_path) as fh:
        rows = list(csv.reader(fh))
    assert tuple(rows[0]) == CSV_COLUMNS
    assert rows[0] == ("t_s,x_m,y_m,psi_rad,u_m_s,v_m_s,r_rad_s,xd_m,yd_m,ud_m_s,vd_m_s,"
                       "s1,s2,tau_u_N,tau_r_Nm").split(",")
    assert len(rows) - 1 == 600  # 3 s at 200 Hz, one row per control step
    assert float(rows[1][0]) == 0.0 and float(rows[2][0]) == pytest.approx(0.005)
    pngs = sorted(p.name for p in (tmp_path / "plots").glob("*.png"))
    assert len(pngs) == 5 and all(p.startswith("line_none_ftsmc") for p in pngs)


def test_cli_bad_vehicle_exits_2(tmp_path):
    bad = tmp_path / "v.yaml"
    bad.write_text("name: x\nm_kg: -3\nIz_kg_m2: 3.45\nXu_kg_s: -8.8\nYv_kg_s: -65\n"
                   "Nr_kg_m2_s: -6.7\nXudot_kg: -0.93\nYvdot_kg: -35.5\nNrdot_kg_m2: -4.88\n")
    proc = subprocess.run([sys.executable, "-m", "experiments.cli", "--vehicle",
                           str(bad), "--json"], capture_output=True, text=True)
    assert proc.returncode == 2
    assert "v.yaml" in proc.stderr and "m_kg" in proc.stderr
    assert proc.stdout == ""


@pytest.mark.parametrize("policy", ["fallback", "stop", None])
def test_cli_failed_run_exits_1(capsys, policy):
    args = ["--reference", "circle", "--initial-yaw-deg", "0", "--duration", "2", "--json"]
    rc = main(args + (["--on-law-failure", policy] if policy else []))
    assert rc == 1
    out = json.loads(capsys.readouterr().out)
    assert out["ok"] is False and "t = 0.000 s" in out["message"]
    assert out["on_law_failure"] == (policy or "fallback")
    assert out["law_failure"] == ("stopped" if policy == "stop" else "fallback")


def test_cli_clean_run_says_so(capsys):
    assert main(["--duration", "2", "--json", "--on-law-failure", "stop"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["ok"] and out["law_failure"] is None and out["law_events"] == []


def test_cli_reproduce_refuses_fallback(tmp_path, capsys):
    assert main(["--reproduce", str(tmp_path), "--on-law-failure", "fallback"]) == 2
    assert "--on-law-failure stop" in capsys.readouterr().err
    assert not any(tmp_path.iterdir())


def test_offline_supervisor_defaults_are_the_vehicles():
    from autopilot.control.supervisor import SupervisorSettings
    from autopilot.vehicle.settings import AutopilotSettings
    v, off = AutopilotSettings(), SupervisorSettings()
    assert (off.policy, off.recover_s, off.fallback) == ("fallback", v.recover_s, v.fallback)
