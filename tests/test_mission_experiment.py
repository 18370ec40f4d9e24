"""Shipped missions in the offline closed loop, and `auv-experiment --mission`.

Each shipped mission is flown once here, the three terminal schemes spread over them (about
1.5 s a run); ``python -m experiments.mission_run --table`` flies all 15 runs per
vehicle (the README's table).
"""

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from experiments.cli import main
from experiments.mission_run import MissionCase, run_mission
from experiments.runner import CSV_COLUMNS

MISSIONS = Path(__file__).resolve().parents[1] / "missions"
CASES = [("survey", "tsmc"), ("square", "ftsmc"), ("hairpin", "ntsmc"), ("loiter", "tsmc"),
         ("line", "ntsmc")]


@pytest.mark.parametrize(("name", "scheme"), CASES)
@pytest.mark.slow
def test_shipped_mission_closed_loop(name, scheme):
    run = run_mission(MissionCase(str(MISSIONS / f"{name}.yaml"), scheme=scheme))
    s = run.summary
    # no law reported an assumption failure (ud > 0, divisor) from the first step to the last
    assert s["ok"], s["message"]
    assert run.result.n == round(s["duration_s"] * 200)
    # every waypoint/loiter reached within its acceptance radius, in order
    assert s["all_reached"]
    for it in s["items"]:
        assert it["closest_m"] <= it["acceptance_radius_m"]
        assert it["arrival_s"] is not None
    arrivals = [it["arrival_s"] for it in s["items"]]
    assert arrivals == sorted(arrivals)
    # tracking error against the reference after the first 10 s
    assert s["tracking_rms_after_10s_m"] < 0.1
    assert s["tracking_max_after_10s_m"] < 0.5
    # the desired surge of eq. (9) stayed positive with margin
    assert np.min(run.result["ud_m_s"]) > 0.1
    # the run covers the final loiter: duration = mission time + one lap
    assert s["duration_s"] == pytest.approx(run.reference.suggested_duration_s, abs=0.01)


@pytest.mark.slow
def test_cli_mission_json_csv_plots(tmp_path, capsys):
    csv_path = tmp_path / "run.csv"
    rc = main(["--mission", str(MISSIONS / "line.yaml"), "--scheme", "ftsmc", "--duration",
               "40", "--json", "--csv", str(csv_path), "--plots", str(tmp_path / "plots")])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("items", "all_reached", "tracking_rms_m", "tracking_max_m",
                "tracking_rms_after_10s_m", "tracking_max_after_10s_m", "cross_track_rms_m",
                "cross_track_max_m", "mission_time_s", "mission_time_flown_s", "ok",
                "s1_reach_s", "rms_pos_error_m", "mission", "law_events", "fallback_time_s"):
        assert key in out
    assert out["mission"] == "line" and out["all_reached"]
    # the default policy is the vehicle's, and nothing failed
    assert out["on_law_failure"] == "fallback" and out["law_failure"] is None
    assert out["law_events"] == [] and out["fallback_time_s"] == 0.0
    assert [it["seq"] for it in out["items"]] == [1, 2, 3]
    # the paper's line: waypoints 10 s apart at 0.559 m/s, cross-track error ~0
    t = [it["arrival_s"] for it in out["items"]]
    assert np.diff(t) == pytest.approx([10.0, 10.0], abs=0.05)
    assert out["cross_track_max_m"] < 0.01
    with open(csv_path) as fh:
        rows = list(csv.reader(fh))
    assert tuple(rows[0]) == CSV_COLUMNS and len(rows) - 1 == 8000
    pngs = sorted(p.name for p in (tmp_path / "plots").glob("*.png"))
    assert len(pngs) == 5 and all(p.startswith("mission_line_ftsmc") for p in pngs)


def test_cli_mission_errors(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("items:\n  - waypoint: {north_m: 5, east_m: 0, acceptance_radius_m: -2}\n")
    assert main(["--mission", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "bad.yaml: item 0 (waypoint): field 'acceptance_radius_m'" in err
    assert main(["--mission", str(tmp_path / "none.yaml")]) == 2
    assert "none.yaml: no such mission file" in capsys.readouterr().err
    assert main(["--mission", str(MISSIONS / "line.yaml"), "--reproduce", str(tmp_path)]) == 2
    assert "--mission and --reproduce exclude each other" in capsys.readouterr().err
    # the paper's cases keep their 30 s default
    assert main(["--scheme", "tsmc", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["duration_s"] == 30.0


def test_mission_case_policy_is_validated_and_passed():
    from autopilot.validation import ParameterError
    with pytest.raises(ParameterError, match="on_law_failure"):
        MissionCase("line", on_law_failure="ignore")
    run = run_mission(MissionCase("line", scheme="tsmc", duration_s=2.0, on_law_failure="stop"))
    assert run.summary["on_law_failure"] == "stop" and run.summary["law_failure"] is None
