"""The tiny campaign of the campaign tests: 2 schemes x 3 draws of 4 s on the line mission
(Prestero's truth, a random current, position noise, +-25 % on every coefficient)."""

from __future__ import annotations

from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
GAINS = str(ROOT / "autopilot" / "control" / "gains-remus100-prestero-2001.yaml")
SPEC = {
    "name": "tiny", "seed": 20261222,
    "base": {"mission": "line", "vehicle": "remus100-prestero-2001", "gains": GAINS,
             "duration": 4},
    "sweep": {"scheme": ["tsmc", "smc"]},
    "random": {"current": {"speed": {"uniform": [0.0, 0.3]},
                           "direction": {"uniform": [0, 360]}},
               "position_sigma": {"uniform": [0.0, 0.2]},
               "plant_scale": {"relative_uniform": 0.25}},
    "samples": 3, "common_random_numbers": True,
}


def write_spec(path: Path, data=SPEC) -> Path:
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    return path
