"""Truth vehicle files, their refusals, the wire commands and the actuator dynamics."""

import math
from pathlib import Path

import pytest
import yaml

from autopilot.validation import ParameterError, load_dataclass
from sim.force_plant import ForcePlant
from sim.truth import (
    ActuatorPlant,
    CurrentParams,
    SensorParams,
    load_truth,
    truth_names,
)

SHIPPED = ["remus100-fossen-2021", "remus100-prestero-2001"]
VEHICLE_DIR = Path(__file__).resolve().parents[1] / "sim" / "vehicles"


def shipped_mapping(name):
    return yaml.safe_load((VEHICLE_DIR / f"{name}.yaml").read_text())


def write(tmp_path, data, name="bad.yaml"):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data))
    return path


def test_shipped_truth_vehicles_load():
    assert truth_names() == SHIPPED
    for name in SHIPPED:
        truth = load_truth(name)
        assert truth.name == name
        assert load_truth(VEHICLE_DIR / f"{name}.yaml") == truth


def test_unknown_name_lists_shipped():
    with pytest.raises(ParameterError, match="remus100-prestero-2001"):
        load_truth("no-such-vehicle")


def test_interfaces_tell_force_from_actuator_plants():
    assert ForcePlant.interface == "force"
    assert ActuatorPlant.interface == "actuators"
    assert ActuatorPlant(load_truth(SHIPPED[0])).interface == "actuators"


def edit(name, section, key, value):
    data = shipped_mapping(name)
    if key is None:
        del data[section]
    elif section is None:
        data[key] = value
    else:
        data[section][key] = value
    return data


@pytest.mark.parametrize("name", SHIPPED)
@pytest.mark.parametrize("section,key,value,field", [
    ("rudder", None, None, "rudder"),                       # actuator model missing
    ("propeller", None, None, "propeller"),
    ("rudder", "time_constant_s", -0.1, "rudder.time_constant_s"),
    ("propeller", "time_constant_s", -1.0, "propeller.time_constant_s"),
    ("rudder", "limit_deg", 50.0, "rudder.limit_deg"),      # above 45 deg
    ("rudder", "rate_limit_deg_s", 0.0, "rudder.rate_limit_deg_s"),
    ("propeller", "max_rpm", float("nan"), "propeller.max_rpm"),
    ("propeller", "wake_fraction", 1.2, "propeller.wake_fraction"),
    ("propeller", "kt_slope", 0.3, "propeller.kt_slope"),
    (None, "model", "prestero-1999", "model"),
    (None, "colour", "yellow", "colour"),
])
def test_bad_vehicle_files_are_refused_naming_file_and_field(tmp_path, name, section, key,
                                                             value, field):
    path = write(tmp_path, edit(name, section, key, value))
    with pytest.raises(ParameterError) as info:
        load_truth(path)
    msg = str(info.value)
    assert str(path) in msg and f"field '{field}'" in msg


def test_hydrodynamics_section_must_match_the_model(tmp_path):
    data = shipped_mapping("remus100-prestero-2001")
    data["model"] = "fossen-2021"
    with pytest.raises(ParameterError, match="field 'fossen'"):
        load_truth(write(tmp_path, data))
    data = shipped_mapping("remus100-prestero-2001")
    data["fossen"] = shipped_mapping("remus100-fossen-2021")["fossen"]
    with pytest.raises(ParameterError, match="field 'fossen'"):
        load_truth(write(tmp_path, data))


@pytest.mark.parametrize("key,value", [
    ("X_uu_kg_m", 1.62), ("Y_vv_kg_m", 0.0), ("N_uudr_kg", 0.0), ("Y_vdot_kg", 40.0),
    ("m_kg", -30.0)])
def test_bad_prestero_coefficients_are_refused(tmp_path, key, value):
    path = write(tmp_path, edit("remus100-prestero-2001", "prestero", key, value))
    with pytest.raises(ParameterError, match=f"field 'prestero.{key}'"):
        load_truth(path)


def test_partial_thrust_calibration_is_refused(tmp_path):
    data = shipped_mapping("remus100-prestero-2001")
    del data["propeller"]["calibration_rpm"]
    with pytest.raises(ParameterError, match="field 'propeller.calibration_rpm'"):
        load_truth(write(tmp_path, data))


@pytest.mark.parametrize("text,field", [
    ("speed_m_s: 0.3\ndirection_deg: .nan\n", "direction_deg"),
    ("speed_m_s: 0.3\ndirection_deg: .inf\n", "direction_deg"),
    ("speed_m_s: -0.3\n", "speed_m_s"),
    ("speed_m_s: 0.3\nspeed_tau_s: -5\n", "speed_tau_s"),
    ("speed_m_s: 0.3\nspeed_sigma_m_s: -0.1\n", "speed_sigma_m_s"),
])
def test_bad_current_files_are_refused(tmp_path, text, field):
    path = tmp_path / "current.yaml"
    path.write_text(text)
    with pytest.raises(ParameterError) as info:
        load_dataclass(CurrentParams, path)
    assert str(path) in str(info.value) and f"field '{field}'" in str(info.value)
    with pytest.raises(ParameterError):
        CurrentParams(direction_deg=math.nan)


@pytest.mark.parametrize("text,field", [
    ("position_sigma_m: -1\n", "position_sigma_m"),
    ("latency_steps: -2\n", "latency_steps"),
    ("latency_steps: 1.5\n", "latency_steps"),
    ("position_fix_period_s: 0\n", "position_fix_period_s"),
    ("heading_bias_deg: .nan\n", "heading_bias_deg"),
])
def test_bad_sensor_files_are_refused(tmp_path, text, field):
    path = tmp_path / "sensors.yaml"
    path.write_text(text)
    with pytest.raises(ParameterError) as info:
        load_dataclass(SensorParams, path)
    assert str(path) in str(info.value) and f"field '{field}'" in str(info.value)


@pytest.mark.parametrize("name", SHIPPED)
def test_commands_are_clipped_and_nan_is_zero(name):
    plant = ActuatorPlant(load_truth(name))
    lim = plant.truth.rudder.limit_rad
    wmax = plant.truth.propeller.max_rpm * 2 * math.pi / 60
    s = plant.rudder_sign
    assert plant.commands(0.5, 0.25) == pytest.approx((s * 0.25 * lim, 0.5 * wmax))
    assert plant.commands(3.0, -7.0) == pytest.approx((-s * lim, wmax))
    assert plant.commands(-0.5, 2.0) == pytest.approx((s * lim, 0.0))  # no reverse
    assert plant.commands(math.nan, math.nan) == (0.0, 0.0)
    x = plant.step(0.0, plant.initial_state((0, 0, 0, 1, 0, 0)), math.nan, math.inf, 0.005, 4)
    assert all(math.isfinite(c) for c in x)


def test_reverse_only_where_the_file_allows(tmp_path):
    data = shipped_mapping("remus100-fossen-2021")
    data["propeller"]["reverse"] = True
    plant = ActuatorPlant(load_truth(write(tmp_path, data)))
    assert plant.commands(-0.5, 0.0)[1] == pytest.approx(-0.5 * 1525 * 2 * math.pi / 60)


@pytest.mark.parametrize("name", SHIPPED)
def test_positive_rudder_command_gives_positive_yaw_moment(name):
    # Wire convention: +1 turns to starboard in both models (Prestero's delta is then < 0).
    plant = ActuatorPlant(load_truth(name))
    x = plant.initial_state((0, 0, 0, 1.5, 0, 0), shaft_rpm=1200)
    t = 0.0
    for _ in range(50):
        x = plant.step(t, x, 1200 / 1525, 1.0, 0.005, 4)
        t += 0.005
    assert x[5] > 0
    assert (x[6] < 0) == (name == "remus100-prestero-2001")
    assert plant.rudder_deg(x) > 0


def test_rudder_lag_rate_limit_and_shaft_lag_are_exact():
    # Rudder: from 0 to a full command with T = 0.1 s and 30 deg/s: (delta_c - delta)/T
    # starts at 136 deg/s, so the rate limit holds until delta_c - delta = 3 deg, i.e. the
    # angle is 30 t (deg) up to t1 = (13.6 - 3)/30 s, then delta_c - 3 exp(-(t - t1)/T).
    # Shaft: omega_c (1 - exp(-t/T_n)) from rest, T_n = 1 s. RK4 integrates the constant
    # derivative exactly and the exponential to ~1e-12 at h = 1.25 ms; the switch between
    # the two rudder phases falls inside one RK4 step, which costs at most ~1e-6 deg.
    plant = ActuatorPlant(load_truth("remus100-prestero-2001"))
    x = plant.initial_state((0, 0, 0, 0, 0, 0))
    t1 = (13.6 - 3.0) / 30.0
    t, dt = 0.0, 0.005
    wc = 0.8 * 1525
    for _ in range(200):
        x = plant.step(t, x, 0.8, 1.0, dt, 4)
        t += dt
        expected = 30.0 * t if t <= t1 else 13.6 - 3.0 * math.exp(-(t - t1) / 0.1)
        assert plant.rudder_deg(x) == pytest.approx(expected, abs=2e-6)
        assert plant.shaft_rpm(x) == pytest.approx(wc * (1 - math.exp(-t)), rel=1e-9)


def test_step_size_is_checked():
    plant = ActuatorPlant(load_truth("remus100-fossen-2021"))
    x = plant.initial_state()
    with pytest.raises(ValueError, match="RK4 step"):
        plant.step(0.0, x, 0.5, 0.0, 0.2, 1)
    with pytest.raises(ValueError, match="RK4 step"):
        plant.step(0.0, x, 0.5, 0.0, -0.01, 4)


def test_initial_state_and_reporting():
    plant = ActuatorPlant(load_truth("remus100-prestero-2001"))
    x = plant.initial_state((1, 2, 0.5, 1.2, 0.0, 0.0), shaft_rpm=1000.0, rudder_deg=5.0)
    assert x[:6] == (1.0, 2.0, 0.5, 1.2, 0.0, 0.0)
    assert x[6] == pytest.approx(-math.radians(5.0))  # Prestero's own sign
    assert plant.rudder_deg(x) == pytest.approx(5.0)
    assert plant.shaft_rpm(x) == pytest.approx(1000.0)
    with pytest.raises(ValueError, match="top speed"):
        plant.trim_shaft_rpm(2.0)
