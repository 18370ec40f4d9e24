"""The actuated control step (autopilot/control/actuated.py) and its use offline.

The commands are checked against allocate() called independently with the supervised
demand, the anti-windup against the law's plain integration, the zero-thrust rule against
the allocation's zero-thrust speed, and the offline runs against the plant selection rules.
"""

import csv
import math
import random

import pytest

from autopilot.control.actuated import IDLE, ControlPath
from autopilot.control.allocation import Saturation, allocate
from autopilot.control.controller import Controller
from autopilot.control.gains import default_config
from autopilot.control.reference import RefSample
from autopilot.control.supervisor import LawSupervisor, Source, SupervisorSettings
from autopilot.model.vehicle import load_vehicle
from experiments.case import Case, run_case
from experiments.cli import main
from experiments.runner import CSV_COLUMNS, simulate
from sim.plants import make_plant
from sim.truth import ActuatorPlant

NOMINAL = load_vehicle("remus100-prestero-2001")


class Straight:
    """North at ``speed`` m/s from the origin."""

    def __init__(self, speed=1.5):
        self.speed = speed

    def sample(self, t):
        return RefSample(self.speed * t, 0.0, self.speed, 0.0, 0.0, 0.0, 0.0, 0.0)


def _path(vehicle=NOMINAL, policy="fallback"):
    return ControlPath(vehicle, LawSupervisor(SupervisorSettings(policy), vehicle))


def test_commands_are_the_allocation_of_the_supervised_demand():
    rng = random.Random(7)
    for _ in range(300):
        path = _path()
        ctl = Controller(default_config(rng.choice(["tsmc", "ftsmc", "ntsmc", "smc"])),
                         NOMINAL, Straight(rng.uniform(0.3, 1.5)), 200.0)
        t = rng.uniform(0.0, 50.0)
        ref = ctl.reference.sample(t)
        x = (ref.xd + rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(-0.5, 0.5),
             rng.uniform(-0.2, 1.6), rng.uniform(-0.2, 0.2), rng.uniform(-0.3, 0.3))
        cmd = path.step(ctl, t, x)
        assert all(math.isfinite(v) for v in cmd[:6])
        assert -1.0 <= cmd.c0 <= 1.0 and -1.0 <= cmd.c1 <= 1.0
        step = cmd.step
        a = allocate(NOMINAL.actuators, step.tau_u, step.tau_r, x[3])
        assert (cmd.c0, cmd.c1) == (a.shaft_cmd, a.rudder_cmd)
        assert (cmd.tau_u_dem_N, cmd.tau_r_dem_Nm) == (step.tau_u, step.tau_r)
        assert (cmd.tau_u_av_N, cmd.tau_r_av_Nm) == (a.tau_u_N, a.tau_r_Nm)
        assert (cmd.surge_saturation, cmd.yaw_saturation) == (a.surge_saturation,
                                                              a.yaw_saturation)
        if cmd.yaw_saturation is Saturation.NONE:
            assert cmd.tau_r_av_Nm == pytest.approx(cmd.tau_r_dem_Nm, abs=1e-9)
        else:       # the limit on the demand's side
            assert abs(cmd.tau_r_av_Nm) == pytest.approx(a.tau_r_max_Nm)
            assert cmd.tau_r_av_Nm * cmd.tau_r_dem_Nm >= 0


def test_surge_integral_does_not_wind_up_while_saturated():
    """At rest behind a 1.5 m/s reference the propeller cannot give the demand (HIGH): the
    law's eu~ would fall every step (eu < 0); the controlled one is held."""
    ctl = Controller(default_config("tsmc"), NOMINAL, Straight(1.5), 200.0)
    plain = Controller(default_config("tsmc"), NOMINAL, Straight(1.5), 200.0)
    path = _path()
    x = (-3.0, 0.0, 0.0, 0.3, 0.0, 0.0)
    for k in range(200):
        cmd = path.step(ctl, k * 0.005, x)
        plain.update(k * 0.005, x)
        assert cmd.step.source is Source.LAW
        assert cmd.surge_saturation is Saturation.HIGH
    assert ctl.eu_int == default_config("tsmc").eu_int0
    assert plain.eu_int < ctl.eu_int - 0.5


def test_force_vehicle_clips_to_its_limits_and_flags_saturation():
    veh = load_vehicle("remus100-prestero")            # 22 N, 3.4 N m
    rng = random.Random(3)
    seen = set()
    for _ in range(200):
        ctl = Controller(default_config("tsmc"), veh, Straight(1.5), 200.0)
        x = (rng.uniform(-20, 20), rng.uniform(-20, 20), rng.uniform(-1, 1),
             rng.uniform(0.2, 2.0), rng.uniform(-0.3, 0.3), rng.uniform(-0.5, 0.5))
        cmd = _path(veh).step(ctl, 0.0, x)
        for dem, c, av, sat, lim in ((cmd.step.tau_u, cmd.c0, cmd.tau_u_av_N,
                                      cmd.surge_saturation, 22.0),
                                     (cmd.step.tau_r, cmd.c1, cmd.tau_r_av_Nm,
                                      cmd.yaw_saturation, 3.4)):
            assert c == av == min(lim, max(-lim, dem))
            want = Saturation.HIGH if dem > lim else (Saturation.LOW if dem < -lim else
                                                      Saturation.NONE)
            assert sat is want
            seen.add(sat)
    assert seen == {Saturation.HIGH, Saturation.LOW, Saturation.NONE}


def test_unlimited_force_vehicle_passes_the_demand_through():
    veh = load_vehicle("remus100-paper")
    ctl = Controller(default_config("ntsmc"), veh, Straight(1.0), 200.0)
    cmd = _path(veh).step(ctl, 0.0, (-2.0, 1.0, 0.3, 0.2, 0.0, 0.0))
    assert (cmd.c0, cmd.c1) == (cmd.step.tau_u, cmd.step.tau_r)
    assert cmd.surge_saturation is cmd.yaw_saturation is Saturation.NONE


def test_stopped_law_commands_a_stopped_shaft_not_the_zero_thrust_speed():
    """Policy stop after a failure: shaft 0 directly. At 1.5 m/s allocating tau_u = 0 would
    turn the shaft at the propeller's zero-thrust speed (> 0)."""
    assert allocate(NOMINAL.actuators, 0.0, 0.0, 1.5).shaft_cmd > 0.0
    path = _path(policy="stop")
    ctl = Controller(default_config("tsmc"), NOMINAL, Straight(0.5), 200.0)
    x = (50.0, 0.0, 0.0, 1.5, 0.0, 0.0)          # far ahead: ud <= 0, the law fails
    cmd = path.step(ctl, 0.0, x)
    assert cmd.step.source is Source.STOPPED
    assert cmd[:6] == (0.0,) * 6
    assert IDLE.c0 == IDLE.c1 == 0.0 and IDLE.step is None


def test_start_state_spins_the_shaft_for_the_start_speed():
    plant = make_plant("remus100-prestero-2001")
    x = plant.start_state((0.0, 0.0, 0.0, 1.5, 0.0, 0.0))
    assert plant.rudder_deg(x) == 0.0
    assert plant.steady_speed_m_s(plant.shaft_rpm(x)) == pytest.approx(1.5, rel=1e-9)
    assert plant.shaft_rpm(plant.start_state((0.0,) * 6)) == 0.0
    # beyond the top speed the shaft starts at its limit
    top = plant.truth.propeller.max_rpm
    assert plant.shaft_rpm(plant.start_state((0.0, 0.0, 0.0, 50.0, 0.0, 0.0))) == \
        pytest.approx(top, rel=1e-12)
    assert plant.actuators(x) == (plant.rudder_deg(x), plant.shaft_rpm(x))


def test_both_plants_implement_the_protocol():
    """The sim server and the runner use only sim.plant.Plant: both kinds carry it."""
    from sim.plant import Plant
    for name, interface, columns in (("remus100-paper", "force", ()),
                                     ("remus100-prestero-2001", "actuators",
                                      ("rudder_deg", "shaft_rpm"))):
        plant: Plant = make_plant(name)
        assert plant.name == name and plant.interface == interface
        assert plant.actuator_columns == columns
        x = plant.start_state((1.0, 2.0, 0.3, 1.0, 0.0, 0.0))
        assert x[:6] == (1.0, 2.0, 0.3, 1.0, 0.0, 0.0)
        assert len(plant.actuators(x)) == len(columns) == len(x) - 6
        assert len(plant.step(0.0, x, 0.1, 0.1, 0.005, 4)) == len(x)


@pytest.mark.parametrize("vehicle, plant", [("remus100-paper", "remus100-prestero-2001"),
                                            ("remus100-prestero-2001", "remus100-paper"),
                                            ("remus100-fossen-2021", "remus100-prestero")])
def test_mismatched_pairing_is_refused(vehicle, plant, capsys):
    assert main(["--vehicle", vehicle, "--plant", plant, "--duration", "1"]) == 2
    err = capsys.readouterr().err
    assert "interface mismatch" in err and vehicle in err and plant in err
    ctl = Controller(default_config("tsmc"), load_vehicle(vehicle), Straight(), 200.0)
    with pytest.raises(ValueError, match="interface mismatch"):
        simulate(make_plant(plant), ctl, (0.0,) * 6, 1.0)


@pytest.mark.parametrize("argv, words", [
    (["--vehicle", "remus100-paper", "--current", "0.2", "90"], "no current model"),
    (["--vehicle", "remus100-prestero-2001", "--disturbance", "pulse"], "no paper disturbance"),
    (["--vehicle", "remus100-prestero-2001", "--current", "0.2", "nan"], "direction_deg"),
    (["--vehicle", "remus100-prestero-2001", "--current", "-0.2", "0"], "speed_m_s"),
    (["--vehicle", "remus100-prestero-2001", "--heading-sigma", "-1"], "heading_sigma_deg"),
    (["--vehicle", "remus100-prestero-2001", "--plant", "nowhere"], "no such plant"),
    (["--plant", "remus100-prestero-2001", "--vehicle", "remus100-prestero-2001",
      "--reproduce", "x"], "--reproduce"),
])
def test_environment_errors_exit_2(argv, words, capsys):
    assert main(argv + ["--duration", "1", "--on-law-failure", "stop"]) == 2
    assert words in capsys.readouterr().err


def test_a_nominal_fit_is_not_a_plant(tmp_path):
    path = tmp_path / "fit.yaml"
    src = load_vehicle("remus100-prestero-2001")
    text = (f"name: fit\nm_kg: {src.m_kg}\nIz_kg_m2: {src.Iz_kg_m2}\nXu_kg_s: -2.4\n"
            "Yv_kg_s: -160\nNr_kg_m2_s: -26\nXudot_kg: -0.9\nYvdot_kg: -35\n"
            "Nrdot_kg_m2: -4.9\nactuators: {rudder_max_deg: 13.6, rudder_N_delta_kg_rad: -6.15,"
            " shaft_speed_max_rpm: 1525, thrust_Kn_N_s2: 0.01}\n")
    path.write_text(text)
    with pytest.raises(ValueError, match="not a plant"):
        make_plant(str(path))


def test_csv_keeps_its_columns_and_appends_the_actuators(tmp_path):
    out = tmp_path / "truth.csv"
    assert main(["--vehicle", "remus100-prestero-2001", "--duration", "2", "--csv", str(out),
                 "--json"]) in (0, 1)
    with open(out) as f:
        rows = list(csv.reader(f))
    assert tuple(rows[0]) == CSV_COLUMNS + ("rudder_deg", "shaft_rpm")
    assert len(rows) == 401 and all(math.isfinite(float(v)) for r in rows[1:] for v in r)
    rudder = [float(r[15]) for r in rows[1:]]
    assert max(abs(v) for v in rudder) <= 13.6 + 1e-9
    out2 = tmp_path / "force.csv"
    assert main(["--duration", "2", "--csv", str(out2), "--json"]) == 0
    with open(out2) as f:
        assert tuple(next(csv.reader(f))) == CSV_COLUMNS


def test_truth_run_in_current_and_noise_is_seeded_and_finite():
    from sim.truth import CurrentParams, SensorParams
    cur = CurrentParams(speed_m_s=0.3, direction_deg=90.0, speed_sigma_m_s=0.05, seed=3)
    sen = SensorParams(position_sigma_m=0.2, heading_sigma_deg=0.5, seed=4)
    case = Case(vehicle="remus100-prestero-2001", duration_s=10.0, current=cur, sensors=sen)
    r1, s1 = run_case(case)
    r2, s2 = run_case(case)
    assert (r1["x_m"] == r2["x_m"]).all() and s1 == s2
    assert s1["plant"] == "remus100-prestero-2001" and s1["current"]["speed_m_s"] == 0.3
    r3, _ = run_case(Case(vehicle="remus100-prestero-2001", duration_s=10.0))
    assert not (r1["y_m"] == r3["y_m"]).all()
    for name in (*CSV_COLUMNS, *ActuatorPlant.actuator_columns):
        assert all(math.isfinite(v) for v in r1[name])
    for key in ("saturation_share_tau_u", "saturation_share_tau_r", "rudder_activity_deg_s",
                "rudder_rate_rms_deg_s"):
        assert 0.0 <= s1[key] < math.inf


def test_straight_leg_cross_track_is_the_offset_beside_the_reference():
    """A track 0.5 m to the right of the line mission's reference, by construction: on the
    straight legs (the reference within 1 cm of them) the cross-track is 0.5 m exactly."""
    import numpy as np

    from autopilot.guidance import plan_mission
    from autopilot.guidance.limits import load_limits
    from autopilot.mission import load_mission
    from experiments.mission_run import mission_metrics, resolve_mission_path, start_state
    from experiments.runner import RunResult
    veh = load_vehicle("remus100-paper")
    mission = load_mission(resolve_mission_path("line"), veh)
    ref = plan_mission(mission, start_state(mission), load_limits(veh, None))
    t = np.arange(0.0, ref.final_loiter_start_s, 0.005)
    p, v = ref.sample_array(t, 0), ref.sample_array(t, 1)
    n = v / np.linalg.norm(v, axis=1)[:, None]
    x, y = p[:, 0] - 0.5 * n[:, 1], p[:, 1] + 0.5 * n[:, 0]      # right of the direction
    cols = {"t_s": t, "x_m": x, "y_m": y, "xd_m": p[:, 0], "yd_m": p[:, 1]}
    m = mission_metrics(mission, ref, RunResult(cols, True, "", 0.01))
    assert m["cross_track_straight_rms_m"] == pytest.approx(0.5, abs=2e-3)
    assert m["cross_track_straight_max_m"] == pytest.approx(0.5, abs=1e-2)


@pytest.mark.slow
def test_compensation_switch_and_table(capsys):
    assert main(["--vehicle", "remus100-prestero-2001", "--mission", "line", "--json",
                 "--current", "0.2", "90", "--current-compensation", "on",
                 "--duration", "20"]) in (0, 1)
    import json
    s = json.loads(capsys.readouterr().out)
    assert s["current_compensation"] is True and s["current_compensation_gains"]["kv"] > 0
    from experiments.mission_run import actuator_table
    from sim.truth import CurrentParams
    text = actuator_table("remus100-prestero-2001", current=CurrentParams(0.2, 90.0),
                          missions=("line",), schemes=("ftsmc",))
    assert text.count("| line | ftsmc |") == 3
    assert "compensation off" in text and "compensation on" in text
