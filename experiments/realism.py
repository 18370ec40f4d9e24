"""How realistic is it: manoeuvring figures of each REMUS 100 truth model, as a markdown table.

    python -m experiments.realism            # every shipped truth model
    python -m experiments.realism remus100-prestero-2001 path/to/other.yaml

For each truth model (``sim/vehicles``), in still water:

- steady turning radius U/r (m) with the rudder held at its limit and at 4 deg, from a
  simulated turn (200 s with the rudder held, 5 ms steps of 4 RK4 substeps, shaft speed held
  at the straight-line trim for 1.0 and for 1.5 m/s);
- steady straight-line speed (m/s) at 500, 1000 and 1500 rpm (thrust = drag);
- yaw authority: the rudder's yaw moment (N m) at its limit, at 0.5, 1.0 and 1.5 m/s
  through the water (no sway, no yaw rate).
"""

from __future__ import annotations

import argparse
import math
import sys

from autopilot.validation import ParameterError
from sim.truth import ActuatorPlant, load_truth, rudder_yaw_moment_Nm, truth_names

TURN_SPEEDS_M_S = (1.0, 1.5)
SHAFT_RPM = (500.0, 1000.0, 1500.0)
AUTHORITY_SPEEDS_M_S = (0.5, 1.0, 1.5)
SMALL_RUDDER_DEG = 4.0
DT_S, SUBSTEPS, TURN_S = 0.005, 4, 200.0


def turn_radius_m(plant: ActuatorPlant, trim_speed_m_s: float, rudder_deg: float) -> float:
    """Steady turning radius U/r (m) with the rudder held at ``rudder_deg`` and the shaft
    speed held at the straight-line trim for ``trim_speed_m_s``."""
    rpm = plant.trim_shaft_rpm(trim_speed_m_s)
    x = plant.initial_state((0, 0, 0, trim_speed_m_s, 0, 0), shaft_rpm=rpm)
    shaft_cmd = rpm / plant.truth.propeller.max_rpm
    rudder_cmd = rudder_deg / plant.truth.rudder.limit_deg
    t = 0.0
    for _ in range(round(TURN_S / DT_S)):
        x = plant.step(t, x, shaft_cmd, rudder_cmd, DT_S, SUBSTEPS)
        t += DT_S
    return math.hypot(x[3], x[4]) / abs(x[5])


def figures(plant: ActuatorPlant) -> dict[str, float]:
    """The table's figures for one truth model."""
    truth = plant.truth
    row: dict[str, float] = {}
    limit = truth.rudder.limit_deg
    for speed in TURN_SPEEDS_M_S:
        row[f"R full @{speed:g}"] = turn_radius_m(plant, speed, limit)
        row[f"R 4deg @{speed:g}"] = turn_radius_m(plant, speed, SMALL_RUDDER_DEG)
    for rpm in SHAFT_RPM:
        row[f"u @{rpm:g}"] = plant.steady_speed_m_s(rpm)
    for speed in AUTHORITY_SPEEDS_M_S:
        row[f"N @{speed:g}"] = abs(rudder_yaw_moment_Nm(truth, speed, math.radians(limit)))
    return row


def table(names: list[str]) -> str:
    """Markdown table of :func:`figures` for the named truth models."""
    header = (["truth model", "rudder limit (deg)"]
              + [f"R at limit, {s:g} m/s (m)" for s in TURN_SPEEDS_M_S]
              + [f"R at 4 deg, {s:g} m/s (m)" for s in TURN_SPEEDS_M_S]
              + [f"speed at {rpm:g} rpm (m/s)" for rpm in SHAFT_RPM]
              + [f"max rudder N at {s:g} m/s (N m)" for s in AUTHORITY_SPEEDS_M_S])
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for name in names:
        plant = ActuatorPlant(load_truth(name))
        f = figures(plant)
        cells = ([plant.truth.name, f"{plant.truth.rudder.limit_deg:g}"]
                 + [f"{f[f'R full @{s:g}']:.2f}" for s in TURN_SPEEDS_M_S]
                 + [f"{f[f'R 4deg @{s:g}']:.2f}" for s in TURN_SPEEDS_M_S]
                 + [f"{f[f'u @{rpm:g}']:.3f}" for rpm in SHAFT_RPM]
                 + [f"{f[f'N @{s:g}']:.3f}" for s in AUTHORITY_SPEEDS_M_S])
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m experiments.realism",
                                 description=__doc__.split("\n")[0])
    ap.add_argument("vehicles", nargs="*", help="truth vehicle names or YAML paths "
                    "(default: every shipped one)")
    args = ap.parse_args(argv)
    try:
        print(table(args.vehicles or truth_names()))
    except (ParameterError, ValueError) as exc:
        print(f"realism: error: {exc}", file=sys.stderr)
        return 2
    print("\nR = U/r of the steady turn, shaft speed held at the straight-line trim for the "
          "given speed;\nspeeds in still water, straight; N = rudder yaw moment at the "
          "rudder limit, no sway or yaw rate.")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
