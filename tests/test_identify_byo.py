"""Bring your own vehicle: a truth model that is not shipped is identified and then flies.

The vehicle: Prestero's hull with a smaller rudder (70 % of his rudder derivatives, as a
rudder of 70 % of the area) and more mass (36 kg and a yaw inertia scaled with it). The
nominal auv-identify writes flies the square with every terminal scheme on that truth with
Prestero's gains (the route docs/realism.md gives a user), reaching every item with no
fallback.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from autopilot.control.gains import TERMINAL_SCHEMES
from autopilot.model.vehicle import load_vehicle
from experiments.identify.run import Settings, identify
from experiments.identify.vehicle_yaml import to_yaml
from experiments.mission_run import MissionCase, run_mission

ROOT = Path(__file__).resolve().parents[1]
CHANGES = {"m_kg: 30.48 ": "m_kg: 36.0 ", "Iz_kg_m2: 3.45 ": "Iz_kg_m2: 4.07 ",
           "Y_uudr_kg_m: 9.64 ": "Y_uudr_kg_m: 6.748 ", "N_uudr_kg: -6.15 ": "N_uudr_kg: -4.305 "}


@pytest.fixture(scope="module")
def mine(tmp_path_factory):
    d = tmp_path_factory.mktemp("byo")
    text = (ROOT / "sim" / "vehicles" / "remus100-prestero-2001.yaml").read_text()
    for old, new in CHANGES.items():
        assert old in text
        text = text.replace(old, new)
    truth = d / "my-remus.yaml"
    truth.write_text(text.replace("name: remus100-prestero-2001", "name: my-remus"))
    idn = identify(Settings(str(truth), name="my-remus-nominal",
                            gains="gains-remus100-prestero-2001"))
    nominal = d / "my-remus-nominal.yaml"
    nominal.write_text(to_yaml(idn, f"auv-identify {truth} --out {nominal}"))
    return truth, nominal, idn


@pytest.mark.slow
def test_the_identified_nominal_is_its_own(mine):
    truth, nominal, idn = mine
    v = load_vehicle(nominal)
    # measured and fitted, not Prestero's: the smaller rudder gives less moment per angle
    prestero = load_vehicle("remus100-prestero-2001-identified")
    assert v.actuators.rudder_N_delta_kg_rad < 0.85 * prestero.actuators.rudder_N_delta_kg_rad
    assert v.turn_radius_min_m > prestero.turn_radius_min_m
    assert v.identification["plant"] == "my-remus"


@pytest.mark.slow
@pytest.mark.parametrize("scheme", TERMINAL_SCHEMES)
def test_it_flies_the_square(mine, scheme):
    truth, nominal, _ = mine
    run = run_mission(MissionCase("square", scheme=scheme, vehicle=str(nominal),
                                  plant=str(truth)))
    s = run.summary
    assert s["all_reached"], [it for it in s["items"] if not it["reached"]]
    assert s["law_failure"] is None and s["fallback_time_s"] == 0.0, s["message"]
