"""auv-identify: the nominal model identified from a plant by standard manoeuvres.

- The force plant remus100-paper has exactly eq. (2)'s structure: every combination of its
  coefficients the laws use and the manoeuvres determine comes back (achieved: 5e-4
  relative, from the fit's RK4 at the 0.1 s sample step against the plant's 25 ms).
- A truth model: the fitted model's full-rudder steady turn at the fit speed against the
  truth's, both computed here (the truth flown by experiments.realism, the model's steady
  state solved from its coefficients with the speed it loses in the turn).
- What cannot be flown or found is refused with its name.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq, root

from autopilot.model.vehicle import load_vehicle
from experiments.case import Case, build
from experiments.identify.cli import main
from experiments.identify.report import write_report
from experiments.identify.run import Settings, identify
from experiments.identify.vehicle_yaml import to_yaml
from experiments.realism import turn_radius_m
from sim.truth import ActuatorPlant, load_truth

PAPER = load_vehicle("remus100-paper")
ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def paper():
    return identify(Settings("remus100-paper"))


@pytest.fixture(scope="module")
def prestero():
    return identify(Settings("remus100-prestero-2001"))


def combinations(p):
    """What the laws use of eq. (2) and the manoeuvres of a force plant determine."""
    return {"M1": p.M1, "M1 Xu": p.M1 * p.Xu_kg_s, "M1 a23": p.M1 * p.a23,
            "M2 Yv": p.M2 * p.Yv_kg_s, "M2 a13": p.M2 * p.a13, "M3": p.M3,
            "M3 Nr": p.M3 * p.Nr_kg_m2_s, "M3 a12": p.M3 * p.a12}


def test_paper_recovers_every_combination_the_laws_use(paper):
    truth = combinations(PAPER)
    fitted = combinations(paper.vehicle)
    for key, value in truth.items():
        # achieved 5e-4 (see the module text) plus margin; the bound asked for is 1 %
        assert fitted[key] == pytest.approx(value, rel=2e-3), key
        assert paper.products[key] == pytest.approx(value, rel=2e-3), key


def test_paper_yaml_is_a_vehicle_and_says_what_it_assumed(paper, tmp_path):
    path = tmp_path / "paper-identified.yaml"
    path.write_text(to_yaml(paper, "auv-identify remus100-paper --out x.yaml"))
    v = load_vehicle(path)
    for key, value in combinations(paper.vehicle).items():
        assert combinations(v)[key] == pytest.approx(value, rel=1e-5), key   # 6 digits
    assert (v.a12_kg, v.a13_kg, v.a23_kg) == (v.a12, v.a13, v.a23)
    ident = v.identification
    assert ident["plant"] == "remus100-paper" and len(ident["plant_sha256"]) == 64
    assert "no input" in ident["assumed"]["M2"]           # which value, and why
    assert {m["name"] for m in ident["manoeuvres"]} == {r.name for r in paper.records}
    assert all(set(m["rms"]) == {"u_m_s", "v_m_s", "r_deg_s", "psi_deg", "pos_m"}
               for m in ident["manoeuvres"])
    # --vehicle FILE takes it
    _, ctl, _, veh = build(Case(vehicle=str(path), plant="remus100-paper"))
    assert veh.name == "remus100-paper-identified" and ctl.vehicle.a12 == v.a12


def model_turn_radius_m(p, u0: float) -> float:
    """The fitted model's steady turn (IMO: shaft held at the straight trim for u0, rudder at
    its limit): u' = v' = r' = 0 of eq. (2) with the nominal actuator map, solved here."""
    act = p.actuators
    n0 = brentq(lambda n: act.thrust_N(n, u0) + p.Xu_kg_s * u0,
                -act.thrust_Ku_N_s2_m * u0 / act.thrust_Kn_N_s2 * 0.5, act.shaft_speed_max_rps)
    delta = act.rudder_max_rad * (1.0 if act.rudder_N_delta_kg_rad > 0 else -1.0)

    def f(z):
        u, v, r = z
        return [p.Xu_kg_s * u + p.a23 * v * r + act.thrust_N(n0, u),
                p.Yv_kg_s * v + p.a13 * u * r,
                p.Nr_kg_m2_s * r + p.a12 * u * v + act.rudder_moment_Nm(delta, u)]

    sol = root(f, [u0, 0.0, 0.1], tol=1e-12)
    assert sol.success
    u, v, r = sol.x
    return math.hypot(u, v) / r


@pytest.mark.slow
def test_truth_full_rudder_turn_within_5_percent_prestero(prestero):
    u0 = prestero.speeds[1]
    plant = ActuatorPlant(load_truth("remus100-prestero-2001"))
    truth = turn_radius_m(plant, u0, plant.truth.rudder.limit_deg)
    model = model_turn_radius_m(prestero.vehicle, u0)
    # achieved 0.1 % (6.04 m both) plus margin; the bound asked for is 5 %
    assert model == pytest.approx(truth, rel=0.01)


@pytest.fixture(scope="module")
def fossen():
    return identify(Settings("remus100-fossen-2021", name="remus100-fossen-2021",
                             gains="gains-remus100-fossen-2021"))


@pytest.mark.slow
def test_truth_full_rudder_turn_within_5_percent_fossen(fossen):
    idn = fossen
    u0 = idn.speeds[1]
    plant = ActuatorPlant(load_truth("remus100-fossen-2021"))
    truth = turn_radius_m(plant, u0, plant.truth.rudder.limit_deg)
    model = model_turn_radius_m(idn.vehicle, u0)
    assert model == pytest.approx(truth, rel=0.01)     # achieved 0.2 % (19.6 m)


@pytest.mark.slow
def test_the_shipped_nominals_are_what_auv_identify_writes(fossen, prestero):
    """remus100-fossen-2021 and remus100-prestero-2001-identified are auv-identify's output
    for today's truth files (the YAML rounds to 6 digits)."""
    for idn, name in ((fossen, "remus100-fossen-2021"),
                      (prestero, "remus100-prestero-2001-identified")):
        shipped = load_vehicle(name)
        fresh = idn.vehicle
        for key, value in combinations(fresh).items():
            assert combinations(shipped)[key] == pytest.approx(value, rel=1e-5), (name, key)
        for f in ("rudder_N_delta_kg_rad", "thrust_Kn_N_s2", "thrust_Ku_N_s2_m",
                  "rudder_max_deg", "shaft_speed_max_rpm"):
            assert getattr(shipped.actuators, f) == pytest.approx(
                getattr(fresh.actuators, f), rel=1e-5), (name, f)
        assert (shipped.speed_min_m_s, shipped.speed_max_m_s, shipped.turn_radius_min_m) == (
            fresh.speed_min_m_s, fresh.speed_max_m_s, fresh.turn_radius_min_m)
        assert shipped.identification["plant_sha256"] == idn.info.sha256


@pytest.mark.slow
def test_report_gives_every_manoeuvre_and_where_the_fit_departs(prestero, tmp_path):
    path = write_report(prestero, tmp_path, "auv-identify remus100-prestero-2001")
    text = path.read_text()
    errors = text.split("## The fit's error on every manoeuvre")[1].split("## IMO")[0]
    for rec in prestero.records:
        row = re.search(rf"^\| {re.escape(rec.name)} \| ([^|]+) \|(.+)$", errors, re.M)
        assert row is not None, rec.name
        cells = [c.strip() for c in row.group(2).split("|") if c.strip()]
        assert len(cells) == 6 and all(re.match(r"^[-\d.e+/ ]+$", c) for c in cells), row
    departs = text.split("## Where the fit departs")[1]
    # a linear model cannot follow Prestero's turns at every rudder angle: it departs at
    # the small ones (truth 6.93 m and 8.51 m) and not at the fitted full rudder (6.04 m)
    assert "turn 9.07 deg @ 1.28 m/s: steady radius" in departs
    assert "turn 4.53 deg @ 1.28 m/s: steady radius" in departs
    assert "turn 13.6 deg @ 1.28 m/s: steady" not in departs
    assert (tmp_path / "turn-4-53-deg-1-28-m-s.png").stat().st_size > 10_000
    assert (tmp_path / "speed-steps.png").is_file()


def test_the_fit_uses_the_cruise_manoeuvres_and_validates_on_the_rest(prestero):
    used = [r.name for r, y in zip(prestero.records, prestero.in_sway_yaw_fit, strict=True)
            if y]
    assert used == ["turn 13.6 deg @ 1.28 m/s"]
    kinds = {r.kind for r in prestero.records}
    assert kinds == {"speed-step", "turn", "zigzag"}
    assert any(r.name.startswith("zigzag 10/10") for r in prestero.records)
    # the rudder is 13.6 deg: the 20/20 zig-zag becomes 13.6/20
    assert any(r.name.startswith("zigzag 13.6/20") for r in prestero.records)
    # the laws' yaw divisor M2 a13 u + ud stays positive near u = ud
    assert prestero.vehicle.M2 * prestero.vehicle.a13 >= -0.6 - 1e-12
    assert np.isfinite(prestero.vehicle.turn_radius_min_m)


@pytest.mark.parametrize("argv, message", [
    (["no-such-plant"], "no-such-plant: no such plant"),
    (["remus100-prestero-2001", "--speed", "3"],
     "--speed 3 m/s: outside the plant remus100-prestero-2001's speed range"),
    (["remus100-prestero-2001", "--zigzag", "20/20"],
     "zigzag 20/20 @ 1.282 m/s: rudder 20 deg is beyond the plant remus100-prestero-2001's "
     "limit 13.6 deg"),
    (["remus100-prestero-2001", "--turn", "10@2.0"],
     "turn 10 deg @ 2 m/s: approach speed 2 m/s is outside what the plant "
     "remus100-prestero-2001 holds straight"),
    (["remus100-paper", "--zigzag", "30/10"],
     "equivalent rudder (yaw moment) of 30 deg is beyond the plant remus100-paper's limit"),
    (["remus100-fossen-2021-identified-nonexistent.yaml"], "no such plant"),
])
def test_refused_with_a_message_that_names_it(argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err, err


def test_a_nominal_is_not_a_plant(capsys):
    nominal = ROOT / "autopilot" / "model" / "vehicles" / "remus100-prestero-2001-identified.yaml"
    assert main([str(nominal)]) == 2
    assert "is not a plant" in capsys.readouterr().err
