"""``--plant-scale NAME=FACTOR``: the truth's coefficients scaled, on both command lines.

The steady turn of Prestero's truth at a held rudder follows from his sway and yaw
equations with v' = r' = 0 (solved here from the coefficients of the shipped file, with
the factor applied here); the simulated plant built through the options must turn on
that radius.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import fsolve

from autopilot.validation import ParameterError
from experiments.cli import parse_argv, run_experiment
from sim.cli import build_parser as sim_parser
from sim.options import plant_scale_from_args
from sim.plants import make_plant
from sim.truth import load_truth

TRUTH = "remus100-prestero-2001"
RUDDER_DEG, RPM = 4.0, 1500.0
DT, SUBSTEPS = 0.01, 4


def steady_turn(h, n_uudr: float, u: float, delta_rad: float) -> tuple[float, float]:
    """(v, r) of the steady turn at surge speed u, rudder delta (Prestero's equations)."""
    def residual(z):
        v, r = z
        return [h.Y_vv_kg_m * v * abs(v) + h.Y_rr_kg_m * r * abs(r) + h.Y_uv_kg_m * u * v
                + (h.Y_ur_kg - h.m_kg) * u * r + h.Y_uudr_kg_m * u * u * delta_rad,
                h.N_vv_kg * v * abs(v) + h.N_rr_kg_m2 * r * abs(r) + h.N_uv_kg * u * v
                + h.N_ur_kg_m * u * r + n_uudr * u * u * delta_rad]
    v, r = fsolve(residual, [0.0, 0.1], xtol=1e-13)
    assert np.allclose(residual((v, r)), 0.0, atol=1e-10)
    return float(v), float(r)


def held_turn(argv: list[str]) -> tuple[float, float, float]:
    """(u, v, r) after 150 s at the held rudder, the plant built from ``argv``'s options."""
    args = parse_argv(argv)
    plant = make_plant(args.plant, scale=plant_scale_from_args(args))
    limit = plant.truth.rudder.limit_deg
    x = plant.initial_state((0, 0, 0, 1.0, 0, 0), shaft_rpm=RPM)
    t = 0.0
    while t < 150.0 - 1e-9:
        x = plant.step(t, x, RPM / plant.truth.propeller.max_rpm, RUDDER_DEG / limit, DT,
                       SUBSTEPS)
        t += DT
    return x[3], x[4], x[5]


@pytest.mark.parametrize("factor", [0.5, 1.0, 2.0])
def test_scaled_rudder_moment_moves_the_turn_radius_as_computed(factor):
    h = load_truth(TRUTH).prestero
    u, v, r = held_turn(["--plant", TRUTH, "--plant-scale", f"N_uudr_kg={factor!r}"])
    # his sign: a positive (starboard) command is delta_r = -angle
    v_ss, r_ss = steady_turn(h, factor * h.N_uudr_kg, u, -math.radians(RUDDER_DEG))
    # RK4 at 2.5 ms after 150 s of settling: as in tests/test_truth_prestero.py
    assert r == pytest.approx(r_ss, rel=1e-6)
    assert v == pytest.approx(v_ss, rel=1e-6)
    radius = u / r
    assert radius == pytest.approx(u / r_ss, rel=1e-6)
    nominal = 8.78      # the note's radius at 4 deg (tests/test_truth_prestero.py)
    if factor == 1.0:
        assert radius == pytest.approx(nominal, abs=0.005)
    else:
        # the factor moves the radius by more than 10 % (to 7.45 m at 0.5: with the
        # rudder's side force Y_uudr kept, a smaller moment N_uudr gives the tighter turn)
        assert abs(radius / nominal - 1.0) > 0.1


def test_auv_sim_takes_the_same_option():
    args = sim_parser().parse_args(["--vehicle", TRUTH, "--plant-scale", "N_uudr_kg=0.5",
                                    "--plant-scale", "Y_uudr_kg_m=0.5"])
    plant = make_plant(args.vehicle, scale=plant_scale_from_args(args))
    nominal = load_truth(TRUTH).prestero
    assert plant.truth.prestero.N_uudr_kg == 0.5 * nominal.N_uudr_kg
    assert plant.truth.prestero.Y_uudr_kg_m == 0.5 * nominal.Y_uudr_kg_m
    assert plant.truth.prestero.N_rr_kg_m2 == nominal.N_rr_kg_m2
    assert plant.truth.name == TRUTH


@pytest.mark.parametrize(("item", "match"), [
    ("N_nothing=0.5", "not a coefficient of the prestero-2001 model; expected one of"),
    ("N_uudr_kg=0", r"expected a factor in \[0.01, 100\]"),
    ("X_uu_kg_m=1e3", r"expected a factor in \[0.01, 100\]"),
])
def test_bad_scales_refused(item, match):
    args = parse_argv(["--plant", TRUTH, "--plant-scale", item])
    with pytest.raises(ParameterError, match=match):
        make_plant(args.plant, scale=plant_scale_from_args(args))


def test_malformed_twice_and_force_plant_refused():
    with pytest.raises(ParameterError, match="expected NAME=FACTOR"):
        parse_argv(["--plant-scale", "N_uudr_kg"])
    with pytest.raises(ParameterError, match="expected NAME=FACTOR"):
        parse_argv(["--plant-scale", "N_uudr_kg=nan"])
    with pytest.raises(ParameterError, match="given twice"):
        make_plant(TRUTH, scale=(("N_uudr_kg", 0.5), ("N_uudr_kg", 0.6)))
    with pytest.raises(ParameterError, match="force-input plant remus100-paper"):
        make_plant("remus100-paper", scale=(("N_uudr_kg", 0.5),))


def test_the_factors_are_in_the_run_summary():
    base = ["--mission", "line", "--vehicle", TRUTH, "--duration", "1"]
    out = run_experiment(base + ["--plant-scale", "N_uudr_kg=0.75"])
    assert out["plant_scale"] == {"N_uudr_kg": 0.75}
    assert "plant_scale" not in run_experiment(base)
