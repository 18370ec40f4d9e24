"""remus100-fossen-2021 flies with its shipped (identified) nominal and gains.

Offline, the survey and the square with TSMC, FTSMC, NTSMC and SMC reach every item with no
fallback; the loiter mission, whose 20 m and 25 m circles are tighter than the vehicle's
smallest turn, is refused before flying with a message naming the loiter and the radius;
in the lockstep SITL (`auv-run square --vehicle remus100-fossen-2021`) the square reaches
every item with no fallback STATUSTEXT.
"""

from __future__ import annotations

import subprocess
import sys

import pytest

from autopilot.control.gains import SCHEMES
from autopilot.guidance import GuidanceLimits, plan_mission
from autopilot.guidance.planner import GuidanceError
from autopilot.mission import load_mission
from autopilot.model.vehicle import load_vehicle
from experiments.mission_run import MissionCase, resolve_mission_path, run_mission, start_state

FOSSEN = load_vehicle("remus100-fossen-2021")


def test_the_loiter_mission_is_refused_before_flying():
    mission = load_mission(resolve_mission_path("loiter"), FOSSEN)
    with pytest.raises(GuidanceError, match=r"item 1 \(loiter\): radius 20 m is tighter than "
                       r"the vehicle's smallest turn 31.2 m"):
        plan_mission(mission, start_state(mission), GuidanceLimits.for_vehicle(FOSSEN))


@pytest.mark.slow
@pytest.mark.parametrize("mission", ["square", "survey"])
@pytest.mark.parametrize("scheme", SCHEMES)
def test_it_flies_offline(mission, scheme):
    run = run_mission(MissionCase(mission, scheme=scheme, vehicle="remus100-fossen-2021"))
    s = run.summary
    assert s["plant"] == "remus100-fossen-2021" and s["gains"].endswith(
        "gains-remus100-fossen-2021.yaml")
    assert s["all_reached"], [it for it in s["items"] if not it["reached"]]
    assert s["law_failure"] is None and s["fallback_time_s"] == 0.0, s["message"]


@pytest.mark.sitl
@pytest.mark.slow
def test_auv_run_square_in_the_lockstep_sitl(tmp_path):
    out = tmp_path / "run"
    p = subprocess.run([sys.executable, "-m", "gcs_tools.run", "square", "--vehicle",
                        "remus100-fossen-2021", "--scheme", "ftsmc", "--loiter-laps", "0",
                        "--no-plots", "--no-pin", "--out", str(out)],
                       capture_output=True, text=True, timeout=900)
    assert p.returncode == 0, p.stderr[-3000:]
    assert "gains " in p.stderr and "gains-remus100-fossen-2021.yaml" in p.stderr
    assert "| square-ftsmc |" in p.stdout and "4/4" in p.stdout, p.stdout
    from mcap.reader import make_reader
    texts = []
    with open(out / "square-ftsmc.mcap", "rb") as fh:
        for _, channel, message in make_reader(fh).iter_messages():
            if channel.topic.endswith("STATUSTEXT"):
                texts.append(message.data.decode())
    assert any("mission complete" in t for t in texts), texts
    assert not any("fallback" in t for t in texts), texts
