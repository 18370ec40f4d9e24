"""A nominal vehicle names its gains file: auv-experiment, auv-autopilot and auv-run fly it
unless --gains is given, and say which file flies."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from autopilot.control.gains import SCHEMES, gains_path, load_gains, resolve_gains
from autopilot.model.vehicle import load_vehicle
from autopilot.validation import ParameterError
from autopilot.vehicle.cli import build_core, build_parser
from experiments.case import Case, build
from experiments.mission_run import MissionCase, run_mission
from gcs_tools.processes import module_cmd, start
from tests.sitl import free_udp_port

ROOT = Path(__file__).resolve().parents[1]
PRESTERO_GAINS = ROOT / "autopilot" / "control" / "gains-remus100-prestero-2001.yaml"
FOSSEN_GAINS = ROOT / "autopilot" / "control" / "gains-remus100-fossen-2021.yaml"


def test_shipped_vehicles_name_their_gains():
    assert resolve_gains(load_vehicle("remus100-prestero-2001")) == PRESTERO_GAINS
    assert resolve_gains(load_vehicle("remus100-prestero-2001-identified")) == PRESTERO_GAINS
    assert resolve_gains(load_vehicle("remus100-fossen-2021")) == FOSSEN_GAINS
    # the force vehicles fly the paper's gains, as the reproduction needs
    assert resolve_gains(load_vehicle("remus100-paper")) is None
    assert resolve_gains(load_vehicle("remus100-prestero")) is None


def test_explicit_gains_win_and_paper_asks_for_section_5():
    v = load_vehicle("remus100-prestero-2001")
    assert resolve_gains(v, str(FOSSEN_GAINS)) == FOSSEN_GAINS
    assert resolve_gains(v, "gains-remus100-fossen-2021") == FOSSEN_GAINS
    assert resolve_gains(v, "paper") is None
    with pytest.raises(ParameterError, match="no-such-gains.*no such gains file"):
        resolve_gains(v, "no-such-gains")


def _vehicle(tmp_path: Path, gains: str) -> Path:
    text = (ROOT / "autopilot/model/vehicles/remus100-prestero-2001.yaml").read_text()
    text = text.replace("gains: gains-remus100-prestero-2001", f"gains: {gains}")
    sub = tmp_path / "mine"
    sub.mkdir(exist_ok=True)
    path = sub / "v.yaml"
    path.write_text(text)
    return path


def test_a_relative_gains_path_is_the_vehicle_files_neighbour(tmp_path):
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "g.yaml").write_text("tsmc: {W2: 0.123}\n")
    v = load_vehicle(_vehicle(tmp_path, "g.yaml"))
    assert resolve_gains(v) == (tmp_path / "mine" / "g.yaml").resolve()
    assert load_gains("tsmc", resolve_gains(v)).gains.W2 == 0.123


def test_a_missing_gains_file_is_named(tmp_path):
    v = load_vehicle(_vehicle(tmp_path, "absent.yaml"))
    with pytest.raises(ParameterError, match=r"vehicle remus100-prestero-2001: field 'gains'"):
        resolve_gains(v)


def test_auv_experiment_flies_the_vehicles_gains():
    _, ctl, _, _ = build(Case(vehicle="remus100-prestero-2001", reference="line",
                              plant="remus100-prestero-2001"))
    assert ctl.cfg == load_gains("tsmc", PRESTERO_GAINS)
    _, ctl, _, _ = build(Case(vehicle="remus100-prestero-2001", gains="paper"))
    assert ctl.cfg == load_gains("tsmc")
    run = run_mission(MissionCase("line", scheme="ntsmc", vehicle="remus100-fossen-2021",
                                  duration_s=2.0))
    assert run.summary["gains"] == str(FOSSEN_GAINS)
    assert gains_path("gains-remus100-fossen-2021") == FOSSEN_GAINS


def test_auv_autopilot_flies_the_vehicles_gains():
    def laws(argv):
        core = build_core(build_parser().parse_args(argv), send=lambda m: None,
                          log=lambda t: None)
        return core.settings.laws

    own = laws(["--vehicle", "remus100-fossen-2021"])
    assert all(own[s] == load_gains(s, FOSSEN_GAINS) for s in SCHEMES)
    other = laws(["--vehicle", "remus100-fossen-2021", "--gains", str(PRESTERO_GAINS)])
    assert other["ntsmc"] == load_gains("ntsmc", PRESTERO_GAINS)
    assert laws(["--vehicle", "remus100-paper"])["tsmc"] == load_gains("tsmc")


@pytest.mark.sitl
def test_the_start_line_names_the_gains_file(tmp_path):
    port = free_udp_port()      # nobody there: the autopilot only starts and waits
    log = tmp_path / "ap.log"
    child = start("auv-autopilot", module_cmd(
        "autopilot.vehicle.cli", "--connect", f"127.0.0.1:{port}", "--vehicle",
        "remus100-fossen-2021"), log)
    try:
        deadline = time.monotonic() + 20
        while "joining" not in log.read_text() and time.monotonic() < deadline:
            time.sleep(0.1)
    finally:
        child.stop()
    text = log.read_text()
    assert (f"tsmc on remus100-fossen-2021, gains {FOSSEN_GAINS}, navigation direct: "
            "joining") in text, text


def test_auv_run_refuses_an_unknown_gains_file_before_starting_anything(capsys):
    from gcs_tools.run import main
    assert main(["square", "--vehicle", "remus100-prestero-2001", "--gains", "nope"]) == 2
    assert "nope: no such gains file" in capsys.readouterr().err
