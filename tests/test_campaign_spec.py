"""Campaign specs: refusals that name the field, the runs a spec stands for, their seeds."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from autopilot.validation import ParameterError
from experiments.campaign.spec import (
    MAX_RUNS,
    MAX_SAMPLES,
    load_spec,
    parse_spec,
    run_key,
    run_seed,
    spec_difference,
)
from experiments.cli import parse_argv
from sim.options import plant_scale_from_args
from sim.truth import HYDRO_COEFFICIENTS

GOOD = {
    "name": "t",
    "seed": 11,
    "base": {"mission": "line", "vehicle": "remus100-prestero-2001", "duration": 4},
    "sweep": {"scheme": ["tsmc", "smc"], "position_bias": [[0.0, 0.0], [0.5, -0.5]]},
    "random": {"current": {"speed": {"uniform": [0.0, 0.3]},
                           "direction": {"uniform": [0, 360]}},
               "position_sigma": {"normal": [0.2, 0.05]},
               "heading_sigma": {"choice": [0.0, 1.0]},
               "plant_scale": {"relative_uniform": 0.25}},
    "samples": 5,
}


def with_(path: str, value, data=GOOD, exclusive=True):
    """``data`` with the field at the dotted ``path`` set (None: removed); ``exclusive``:
    an option set in one section is taken out of the other two."""
    out = copy.deepcopy(data)
    *parents, last = path.split(".")
    if exclusive and len(parents) == 1:
        for sec in ("base", "sweep", "random"):
            if sec != parents[0]:
                out.get(sec, {}).pop(last, None)
    node = out
    for p in parents:
        node = node.setdefault(p, {})
    if value is None:
        node.pop(last, None)
    else:
        node[last] = value
    return out


BAD = [
    ("name", "x y", "field 'name'"),
    ("seed", -1, "field 'seed'"),
    ("seed", 2**63, "field 'seed'"),
    ("seed", "7", "field 'seed'"),
    ("samples", 0, "field 'samples'"),
    ("samples", MAX_SAMPLES + 1, "field 'samples'"),
    ("samples", True, "field 'samples'"),
    ("common_random_numbers", "yes", "field 'common_random_numbers'"),
    ("colour", 1, "field 'colour'"),
    ("base.no_such_option", 1, "field 'base.no_such_option'"),
    ("base.csv", "x.csv", "field 'base.csv'"),
    ("base.disturbance", "storm", "field 'base.disturbance'"),
    ("base.duration", "long", "field 'base.duration'"),
    ("base.current", [0.3], "field 'base.current'"),
    ("base.position_sigma", [0.1, 0.2], "field 'base.position_sigma'"),
    ("sweep.scheme", "tsmc", "field 'sweep.scheme'"),
    ("sweep.scheme", [], "field 'sweep.scheme'"),
    ("sweep.scheme", ["tsmc", "pid"], "field 'sweep.scheme[1]'"),
    ("sweep.mission", ["line", "square", "line"], "field 'sweep.mission[2]'"),
    ("sweep.duration", [4, 5], "field 'sweep.duration'"),     # also in base: refused
    ("random.position_sigma", {"uniform": [0.5, 0.1]}, "field 'random.position_sigma.uniform'"),
    ("random.position_sigma", {"uniform": [0.1]}, "field 'random.position_sigma.uniform'"),
    ("random.position_sigma", {"normal": [0.1, -1]},
     "field 'random.position_sigma.normal[1]'"),
    ("random.position_sigma", {"triangular": [0, 1]}, "field 'random.position_sigma'"),
    ("random.position_sigma", 0.3, "field 'random.position_sigma'"),
    ("random.position_sigma", {"relative_uniform": 0.1}, "field 'random.position_sigma'"),
    ("random.current", {"speed": {"uniform": [0, 1]}}, "field 'random.current.direction'"),
    ("random.current", {"speed": 0.1, "direction": 3, "depth": 1},
     "field 'random.current.depth'"),
    ("random.current", {"uniform": [0, 1]}, "field 'random.current'"),
    ("random.scheme", {"choice": ["tsmc", "pid"]}, "field 'random.scheme'"),
    ("random.plant_scale", {"relative_uniform": 1.5}, "relative_uniform"),
    ("random.plant_scale", {"N_nothing": {"uniform": [0.9, 1.1]}},
     "field 'random.plant_scale.N_nothing'"),
    ("base.plant_scale", {"N_uudr_kg": 1000.0}, "field 'base.plant_scale.N_uudr_kg'"),
    ("random.plant_scale", {"X_uu_kg_m": {"uniform": [-1.0, 1.0]}},
     "field 'random.plant_scale.X_uu_kg_m'"),
]


@pytest.mark.parametrize(("path", "value", "named"), BAD,
                         ids=[f"{p}={v!r}"[:60] for p, v, _ in BAD])
def test_bad_spec_refused_with_the_field_named(path, value, named):
    data = with_(path, value, exclusive=path != "sweep.duration")
    with pytest.raises(ParameterError, match="spec.yaml: ") as err:
        spec = parse_spec(data, "spec.yaml")
        spec.runs()
    assert named in str(err.value)
    if named.startswith("field"):
        assert "expected" in str(err.value) and "got" in str(err.value)


def test_missing_name_and_seed_refused():
    for field in ("name", "seed"):
        with pytest.raises(ParameterError, match=f"field '{field}'"):
            parse_spec(with_(field, None))


def test_too_many_runs_refused():
    data = with_("sweep.initial_yaw_deg", list(range(1000)))
    data["samples"] = MAX_RUNS // 4000 + 1     # 4000 conditions x samples > MAX_RUNS
    with pytest.raises(ParameterError, match=f"at most {MAX_RUNS} runs"):
        parse_spec(data)


def test_spec_file_errors_name_the_file(tmp_path):
    big = tmp_path / "big.yaml"
    big.write_text("# " + "x" * 1_000_001)
    with pytest.raises(ParameterError, match="big.yaml: expected a spec of at most"):
        load_spec(big)
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: t\nseed: 1\nsweep: {scheme: [tsmc, pid]}\n")
    with pytest.raises(ParameterError, match=r"bad.yaml: field 'sweep.scheme\[1\]'"):
        load_spec(bad)
    with pytest.raises(ParameterError, match="cannot read"):
        load_spec(tmp_path / "none.yaml")


def test_force_plant_cannot_be_scaled():
    data = with_("base.vehicle", "remus100-paper")
    with pytest.raises(ParameterError, match="field 'random.plant_scale'.*truth-model"):
        parse_spec(data)


def test_runs_grid_order_keys_and_arguments():
    spec = parse_spec(GOOD)
    runs = spec.runs()
    assert spec.n_conditions == 4 and len(runs) == 20 == spec.n_runs
    assert [r.index for r in runs] == list(range(20))
    assert [(r.condition, r.sample) for r in runs[4:7]] == [(0, 4), (1, 0), (1, 1)]
    assert runs[0].label == "scheme=tsmc, position_bias=0.0 0.0"
    assert runs[10].label == "scheme=smc, position_bias=0.0 0.0"
    assert len({r.key for r in runs}) == 20
    for r in runs:
        assert r.key == run_key(r.argv)
        args = parse_argv(r.argv)      # every run is an auv-experiment argument list
        assert args.scheme == r.options["scheme"] and str(args.mission) == "line"
        assert list(args.current) == r.options["current"]
        assert list(args.position_bias) == r.options["position_bias"]
        assert args.position_sigma == r.drawn["position_sigma"]
        scale = dict(plant_scale_from_args(args))
        assert list(scale) == list(HYDRO_COEFFICIENTS["prestero-2001"])
        assert all(0.75 <= f <= 1.25 for f in scale.values())
        assert scale == {k.split(".")[1]: v for k, v in r.drawn.items()
                         if k.startswith("plant_scale.")}
        assert args.sensor_seed == r.drawn["sensor_seed"]
        assert args.current_seed == r.drawn["current_seed"]
        assert 0.0 <= args.current[0] <= 0.3 and 0.0 <= args.current[1] <= 360.0
        assert args.heading_sigma in (0.0, 1.0)
    # the same spec gives the same runs: keys and seeds do not depend on the process
    assert [(r.key, r.seed, r.argv) for r in parse_spec(copy.deepcopy(GOOD)).runs()] == \
        [(r.key, r.seed, r.argv) for r in runs]


def test_common_random_numbers_draw_by_sample_not_condition():
    runs = parse_spec(GOOD).runs()
    for r in runs:
        same_sample = [q for q in runs if q.sample == r.sample]
        assert all(q.drawn == r.drawn and q.seed == r.seed for q in same_sample)
        assert r.seed == run_seed(11, r.sample)
    assert len({r.seed for r in runs}) == 5
    independent = parse_spec(with_("common_random_numbers", False)).runs()
    assert [r.seed for r in independent] == [run_seed(11, i) for i in range(20)]
    assert len({r.drawn["position_sigma"] for r in independent}) == 20


def test_seed_is_seedsequence_of_campaign_seed_and_index():
    ss = np.random.SeedSequence(11).spawn(3)[2]
    assert run_seed(11, 2) == int(ss.generate_state(1, np.uint64)[0] >> np.uint64(1))
    assert run_seed(11, 2) != run_seed(12, 2) and 0 <= run_seed(11, 2) < 2**63


def test_a_new_variable_leaves_the_other_draws_alone():
    runs = parse_spec(GOOD).runs()
    more = parse_spec(with_("random.yaw_rate_sigma", {"uniform": [0, 1]})).runs()
    for a, b in zip(runs, more, strict=True):
        assert all(b.drawn[k] == v for k, v in a.drawn.items())
        assert "yaw_rate_sigma" in b.drawn


def test_seed_option_given_is_not_drawn():
    runs = parse_spec(with_("base.sensor_seed", 5)).runs()
    assert all(parse_argv(r.argv).sensor_seed == 5 and "sensor_seed" not in r.drawn
               for r in runs)


def test_negative_values_and_scale_mapping_reach_the_arguments():
    data = with_("base.initial_yaw_deg", -30.5)
    data["random"]["plant_scale"] = {"N_uudr_kg": {"uniform": [0.5, 0.6]}, "Y_uudr_kg_m": 1.5}
    r = parse_spec(data).runs()[0]
    args = parse_argv(r.argv)
    assert args.initial_yaw_deg == -30.5
    scale = dict(plant_scale_from_args(args))
    assert set(scale) == {"N_uudr_kg", "Y_uudr_kg_m"} and scale["Y_uudr_kg_m"] == 1.5
    assert 0.5 <= scale["N_uudr_kg"] <= 0.6


def test_spec_difference_names_the_fields():
    new = with_("samples", 9)
    new["sweep"]["scheme"] = ["tsmc"]
    assert spec_difference(GOOD, new) == [
        "sweep.scheme: ['tsmc', 'smc'] -> ['tsmc']", "samples: 5 -> 9"]
    assert spec_difference(GOOD, copy.deepcopy(GOOD)) == []


def test_shipped_example_spec_is_valid():
    from pathlib import Path
    spec = load_spec(Path(__file__).resolve().parents[1] / "campaigns" / "example.yaml")
    assert spec.n_runs == len(spec.runs()) == 36


def test_shipped_robustness_spec_covers_what_it_promises():
    from pathlib import Path
    spec = load_spec(Path(__file__).resolve().parents[1] / "campaigns" / "robustness.yaml")
    runs = spec.runs()
    assert spec.n_runs == len(runs) >= 2000
    seen = {k: {r.options[k] for r in runs}
            for k in ("scheme", "vehicle", "mission", "current_compensation", "navigation")}
    assert seen == {"scheme": {"tsmc", "ftsmc", "ntsmc", "smc"},
                    "vehicle": {"remus100-prestero-2001", "remus100-fossen-2021"},
                    "mission": {"square", "survey"}, "current_compensation": {"off", "on"},
                    "navigation": {"ekf"}}
    speeds = [r.drawn["current.speed"] for r in runs]
    assert 0.0 <= min(speeds) < 0.05 and 0.45 < max(speeds) <= 0.5
    factors = [f for r in runs for f in r.options["plant_scale"].values()]
    assert 0.75 <= min(factors) < 0.76 and 1.24 < max(factors) <= 1.25
    fossen = next(r for r in runs if r.options["vehicle"] == "remus100-fossen-2021")
    assert fossen.options["plant_scale"] and "--plant-scale" in fossen.argv


def test_runs_are_flown_sample_by_sample():
    from experiments.campaign.cli import flight_order
    spec = parse_spec(GOOD)
    runs = spec.runs()
    order = flight_order(list(reversed(runs)))
    assert sorted(r.index for r in order) == [r.index for r in runs]
    assert [(r.sample, r.condition) for r in order] == sorted(
        (r.sample, r.condition) for r in runs)
    n_cond = len({r.condition for r in runs})
    assert {r.sample for r in order[:n_cond]} == {0}
    assert {r.condition for r in order[:n_cond]} == set(range(n_cond))
