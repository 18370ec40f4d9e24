"""The offline loop on its compiled kernels against the loop before them, on every shipped
mission x scheme x plant.

tests/data/fastpath_main_30s.json holds, for every mission of missions/ (YAML) with TSMC,
FTSMC, NTSMC and SMC on the paper plant, on Prestero's and on Fossen's truth (each with its
own nominal and gains), and FTSMC with the typical sensors, the navigation EKF and a
0.3 m/s current with compensation on, the first 30 s flown by the code before the kernels
(pure Python: ``python benchmarks/fastpath_reference.py --dump`` on that checkout, then
``--golden``): the last row of every series and every top-level number of the summary.
The kernels are the same arithmetic in the same order, so the numbers agree to the last
bit when compiled and interpreted alike; the tolerance is 1e-9 relative (absolute below
magnitude 1), the bound the fast path is held to, far above the 0 measured.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from autopilot.navigation.options import nav_params_from_args
from experiments.cli import parse_argv
from experiments.mission_run import MissionCase, run_mission
from sim.options import current_from_args, plant_scale_from_args, sensors_from_args

DATA = json.loads((Path(__file__).parent / "data" / "fastpath_main_30s.json").read_text())
TOL = 1e-9


def _run(options: list[str]):
    args = parse_argv(options)
    case = MissionCase(mission=str(args.mission), scheme=args.scheme, vehicle=args.vehicle,
                       duration_s=args.duration, plant=args.plant,
                       current=current_from_args(args), sensors=sensors_from_args(args),
                       current_compensation=(None if args.current_compensation is None
                                             else args.current_compensation == "on"),
                       plant_scale=plant_scale_from_args(args), navigation=args.navigation,
                       nav_params=nav_params_from_args(args))
    return run_mission(case)


def _numbers(summary: dict, prefix: str = "") -> dict[str, float]:
    out: dict[str, float] = {}
    for k, v in summary.items():
        if isinstance(v, bool) or v is None:
            continue
        if isinstance(v, (int, float)):
            out[prefix + k] = float(v)
        elif isinstance(v, dict):
            out.update(_numbers(v, f"{prefix}{k}."))
    return out


def _close(a: float, b: float) -> bool:
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return abs(a - b) <= TOL * max(abs(a), abs(b), 1.0)


def test_the_reference_covers_every_shipped_mission_scheme_and_plant():
    missions = {p.stem for p in (Path(__file__).parents[1] / "missions").glob("*.yaml")}
    labels = set(DATA)
    for mission in missions:
        for scheme in ("tsmc", "ftsmc", "ntsmc", "smc"):
            assert f"paper/{mission}/{scheme}" in labels
            assert f"remus100-prestero-2001/{mission}/{scheme}" in labels
            # Fossen's truth flies every mission but the loiter (its guidance refuses it)
            if mission != "loiter":
                assert f"remus100-fossen-2021/{mission}/{scheme}" in labels


@pytest.mark.parametrize("label", sorted(DATA))
@pytest.mark.slow
def test_run_equals_the_loop_before_the_kernels(label):
    ref = DATA[label]
    run = _run(ref["options"])
    series = {**run.result.columns, **run.result.extra}
    assert set(series) == set(ref["last"])
    bad = {k: (float(np.asarray(series[k])[-1]), v) for k, v in ref["last"].items()
           if not _close(float(np.asarray(series[k])[-1]), v)}
    got = _numbers(run.summary)
    bad.update({k: (got.get(k, math.nan), v) for k, v in ref["summary"].items()
                if not _close(got.get(k, math.nan), v)})
    assert not bad
