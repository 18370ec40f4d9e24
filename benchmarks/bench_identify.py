"""Benchmark: how long ``auv-identify`` takes per shipped truth model (and the force plant).

Prints, per plant, the wall time of the whole identification (probe, speed steps, turning
circles and zig-zags flown, output-error fit, the fitted model flown and replayed on every
manoeuvre) and its parts, best of ``--repeat`` runs. Target: <= 60 s per truth model.

    python benchmarks/bench_identify.py [--repeat 2]
"""

from __future__ import annotations

import argparse

from experiments.identify.run import Settings, identify
from sim.truth import truth_names

TARGET_S = 60.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=1, help="runs per plant (the best counts)")
    args = ap.parse_args()
    print(f"{'plant':26s} {'total (s)':>9s} {'fly':>6s} {'fit':>6s} {'validate':>8s}  target")
    for name in [*truth_names(), "remus100-paper"]:
        best = None
        for _ in range(max(1, args.repeat)):
            t = identify(Settings(name)).timing_s
            if best is None or t["total_s"] < best["total_s"]:
                best = t
        assert best is not None
        ok = "ok" if best["total_s"] <= TARGET_S else "OVER"
        print(f"{name:26s} {best['total_s']:9.1f} {best['fly_s']:6.1f} {best['fit_s']:6.1f} "
              f"{best['validate_s']:8.1f}  <= {TARGET_S:g} s {ok}")


if __name__ == "__main__":
    main()
