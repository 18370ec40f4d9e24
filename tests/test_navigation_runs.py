"""Offline runs with the navigation filter (``auv-experiment --navigation ekf``): the laws fly
on the estimate, never the truth; the JSON keys; and the acceptance cases on the
remus100-prestero-2001 plant with its shipped gains (typical sensors, outliers, a DVL
dropout on a straight leg)."""

from __future__ import annotations

import json

import pytest

from autopilot.navigation import NavParams
from autopilot.validation import ParameterError
from experiments.case import Case, run_case
from experiments.cli import main as experiment_main
from experiments.mission_run import MissionCase, run_mission
from experiments.navigation_table import (
    STRAIGHT_LEG_S,
    TABLE_GAINS,
    TABLE_VEHICLE,
    TYPICAL_SENSORS,
)
from sim.truth import SensorParams


def _json(capsys, argv):
    code = experiment_main(argv + ["--json"])
    return code, json.loads(capsys.readouterr().out)


def test_direct_is_the_default_and_adds_nothing(capsys):
    code, s = _json(capsys, ["--duration", "5"])
    assert code == 0
    assert not {"navigation", "nav_params", "navigation_error", "navigation_status"} & set(s)


def test_ekf_json_reports_the_navigation(capsys):
    code, s = _json(capsys, ["--duration", "10", "--navigation", "ekf", "--position-sigma",
                             "0.2", "--fix-period", "1"])
    assert code == 0 and s["navigation"] == "ekf"
    assert s["nav_params"] == {k: v for k, v in NavParams().__dict__.items()}
    assert s["navigation_status"]["fixes_accepted"] == 10      # t = 0, 1, ..., 9 s
    err = s["navigation_error"]
    assert 0 < err["position_rms_m"] <= err["position_max_m"] < 0.5


def test_the_laws_fly_on_the_estimate_not_the_truth():
    # Fixes biased 2 m north: the filter believes them, the laws bring the estimate onto the
    # reference, and the truth ends 2 m south of it (0.2 m allowed for the transient).
    case = Case(duration_s=30.0, navigation="ekf",
                sensors=SensorParams(position_bias_north_m=2.0))
    result, s = run_case(case)
    assert s["ok"]
    assert s["final_pos_error_m"] == pytest.approx(2.0, abs=0.2)
    assert result.extra["nav_x_m"][-1] - result["x_m"][-1] == pytest.approx(2.0, abs=0.2)
    exact, s_exact = run_case(Case(duration_s=30.0, navigation="ekf"))
    assert s_exact["final_pos_error_m"] < 0.2


def test_bad_navigation_options_are_refused(tmp_path, capsys):
    with pytest.raises(ParameterError, match="navigation"):
        Case(navigation="kalman")
    with pytest.raises(ParameterError, match="navigation"):
        MissionCase("square", navigation="kalman")
    bad = tmp_path / "nav.yaml"
    bad.write_text("epoch_s: -1\n")
    assert experiment_main(["--navigation", "ekf", "--nav-params", str(bad)]) == 2
    assert "nav.yaml" in capsys.readouterr().err
    assert experiment_main(["--nav-params", str(bad)]) == 2
    assert "--navigation ekf" in capsys.readouterr().err
    assert experiment_main(["--reproduce", str(tmp_path / "r"), "--navigation", "ekf"]) == 2


def _fly(mission, scheme, **sensors):
    return run_mission(MissionCase(mission, scheme=scheme, vehicle=TABLE_VEHICLE,
                                   gains=TABLE_GAINS, navigation="ekf",
                                   sensors=SensorParams(**{**TYPICAL_SENSORS, **sensors})))


@pytest.mark.slow
@pytest.mark.parametrize("scheme", ["tsmc", "ftsmc", "smc"])
def test_typical_sensors_fly_the_square(scheme):
    # Every item, no fallback, tracking on the truth within 0.10 m of the exact-sensor run's
    # (measured: +0.03 to +0.06 m; direct navigation: +0.17 to +0.30 m).
    exact = run_mission(MissionCase("square", scheme=scheme, vehicle=TABLE_VEHICLE,
                                    gains=TABLE_GAINS)).summary
    s = _fly("square", scheme).summary
    assert s["mission_ok"] and s["law_failure"] is None
    assert s["tracking_rms_m"] <= exact["tracking_rms_m"] + 0.10


@pytest.mark.slow
def test_outliers_are_refused_in_flight():
    # 5 % of the fixes 10 m off: every one refused and counted, every item reached.
    s = _fly("square", "tsmc", fix_outlier_share=0.05, fix_outlier_m=10.0).summary
    st = s["navigation_status"]
    assert st["fix_outliers_made"] >= 5
    assert st["fixes_refused"] == st["fix_outliers_made"]
    assert st["position_resets"] == 0
    assert s["mission_ok"] and s["law_failure"] is None


@pytest.mark.slow
@pytest.mark.parametrize("scheme", ["tsmc", "ftsmc"])
def test_a_dvl_dropout_on_a_straight_leg(scheme):
    # 30 s without bottom lock on the square's second side: no fallback, every item reached,
    # the truth inside the 3-sigma circle at (measured) every step.
    start = STRAIGHT_LEG_S["square"]
    s = _fly("square", scheme, dvl_dropouts=((start, 30.0),)).summary
    assert s["mission_ok"] and s["law_failure"] is None
    assert s["navigation_error"]["inside_3sigma_share"] >= 0.99
