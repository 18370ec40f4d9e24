"""The report's headline per scheme on rows with known answers."""

from __future__ import annotations

import numpy as np

from experiments.campaign.report import headline


def _row(scheme, mission, ok, xt, law_failure=None):
    return {"opt_scheme": scheme, "opt_mission": mission, "status": "ok",
            "law_failure": law_failure, "mission_ok": ok, "cross_track_straight_rms_m": xt,
            "cross_track_rms_m": 2 * xt, "tracking_rms_m": 3 * xt}


def test_headline_shares_medians_and_percentiles():
    xs = [float(x) for x in range(1, 11)]
    rows = [_row("tsmc", "square" if i < 5 else "survey", i not in (0, 7), x)
            for i, x in enumerate(xs)]
    rows += [_row("smc", "square", True, 0.5), _row("smc", "survey", True, 0.7,
                                                    law_failure="fallback"),
             {"opt_scheme": "smc", "opt_mission": "survey", "status": "error"}]
    text = "\n".join(headline(rows, ["scheme", "mission"]))
    p95 = float(np.percentile(xs, 95))
    assert f"| TSMC | 10 | 80.0 % | 5.5 / {p95:.3g} | 11 / {2 * p95:.3g} | 16.5 / " in text
    # the run that raised counts in the runs, not in the metrics; the fallback is not done
    assert "| SMC | 3 | 33.3 % | 0.6 / 0.69 |" in text
    assert "| TSMC | 80.0 % (5) | 80.0 % (5) |" in text
    assert "| SMC | 100.0 % (1) | 0.0 % (2) |" in text


def test_no_scheme_sweep_says_so():
    assert headline([_row("tsmc", "square", True, 1.0)], ["mission"])[0].startswith(
        "No scheme sweep")


def test_complete_draws_keeps_the_samples_every_condition_flew():
    from experiments.campaign.report import _complete, _ranges
    rows = [{"condition": c, "sample": s} for c in range(3) for s in range(6)
            if not (c == 2 and s in (1, 4))]
    kept, samples = _complete(rows)
    assert samples == [0, 2, 3, 5]
    assert len(kept) == 12 and {r["sample"] for r in kept} == {0, 2, 3, 5}
    assert _ranges(samples) == "0, 2-3, 5" and _ranges([]) == "none"
