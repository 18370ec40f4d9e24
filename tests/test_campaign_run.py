"""`auv-campaign run | rerun | report` on tiny campaigns (6 runs of 4 s on the line mission).

Rows are compared whole (every column, floats exactly): with 1 and 2 local workers, after
a resume, against ``auv-experiment ARGV --json`` in a fresh process and ``rerun``.
"""

from __future__ import annotations

import json
import os
import re
import shlex
import signal
import subprocess
import sys
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from autopilot.validation import ParameterError
from experiments.campaign import cli
from experiments.campaign.engine import default_runner
from experiments.campaign.report import SECTIONS
from experiments.campaign.store import Store, summary_of
from tests.campaign_specs import GAINS, SPEC, write_spec

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The tiny campaign flown by one local worker: (spec path, rows)."""
    d = tmp_path_factory.mktemp("ref")
    spec = write_spec(d / "tiny.yaml")
    assert cli.run_campaign(spec, d / "out", workers=1, quiet=True) == (6, 0)
    return spec, Store(d / "out").rows()


def test_two_workers_give_the_same_rows(reference, tmp_path):
    spec, rows = reference
    assert cli.main(["run", str(spec), "--out", str(tmp_path / "out"), "--workers", "2",
                     "--batch-size", "2", "--quiet"]) == 0
    assert Store(tmp_path / "out").rows() == rows
    assert len(rows) == 6 and [r["index"] for r in rows] == list(range(6))
    assert all(r["status"] == "ok" and r["error"] is None for r in rows)
    # every input and metric is a column: the drawn values, every factor, the mission table
    r = rows[0]
    assert {"opt_current_speed", "opt_current_direction", "opt_position_sigma",
            "opt_sensor_seed", "scale_N_uudr_kg", "scale_X_udot_kg", "items_reached",
            "items_total", "fallback_time_s", "tracking_rms_m", "tracking_max_m",
            "cross_track_rms_m", "cross_track_max_m", "saturation_share_tau_u",
            "saturation_share_tau_r", "rudder_activity_deg_s", "effort_tau_u_N2s"} <= set(r)


@pytest.mark.slow
def test_row_equals_rerun_and_the_printed_command(reference, tmp_path, capsys):
    spec, rows = reference
    out = tmp_path / "out"
    assert cli.run_campaign(spec, out, workers=2, quiet=True) == (6, 0)
    row = rows[4]
    csv = tmp_path / "run.csv"
    assert cli.main(["rerun", str(out), row["key"], "--csv", str(csv), "--json"]) == 0
    printed = capsys.readouterr().out.splitlines()
    assert printed[0].startswith("auv-experiment ")
    assert json.loads(printed[1]) and csv.stat().st_size > 0
    argv = shlex.split(printed[0])[1:]
    assert "--csv" in argv and "--json" in argv
    proc = subprocess.run([sys.executable, "-m", "experiments.cli", *argv],
                          capture_output=True, text=True, cwd=tmp_path, timeout=120,
                          env=dict(os.environ, PYTHONPATH=str(ROOT)))
    assert proc.returncode in (0, 1), proc.stderr
    fresh = json.loads(proc.stdout)
    stored = summary_of(row)
    assert fresh == json.loads(printed[1])
    # every metric to the last digit, and nothing stored that the command did not print
    assert {k: v for k, v in stored.items() if v is not None} == \
        {k: v for k, v in fresh.items() if v is not None}
    assert all(k in fresh or v is None for k, v in stored.items())
    assert cli.compare(row, fresh) == []
    assert json.loads(row["argv"]) == [a for a in argv if a not in
                                       ("--csv", str(csv), "--json")]


def test_a_row_with_the_ekf_equals_its_rerun(tmp_path):
    # the navigation's mappings (its parameters, error and status) are JSON columns too:
    # read back, they equal what the run printed
    data = dict(SPEC, base=dict(SPEC["base"], navigation="ekf", fix_period=1.0,
                                velocity_sigma=0.01, heading_sigma=0.5, yaw_rate_sigma=0.1),
                sweep={"scheme": ["tsmc"]}, samples=1)
    spec = write_spec(tmp_path / "ekf.yaml", data)
    assert cli.run_campaign(spec, tmp_path / "out", workers=1, quiet=True) == (1, 0)
    row = Store(tmp_path / "out").rows()[0]
    fresh = default_runner(json.loads(row["argv"]))
    assert {"nav_params", "navigation_error", "navigation_status"} <= set(fresh)
    assert cli.compare(row, fresh) == []


def test_resume_computes_only_what_is_missing(reference, tmp_path, capsys):
    spec, rows = reference
    out = tmp_path / "out"
    cli.run_campaign(spec, out, workers=1, batch_size=1, quiet=True)
    parts = Store(out).parts()
    assert len(parts) == 6
    for p in parts[1:4]:
        p.unlink()
    torn = out / "runs" / ".part-0000002-0123456789ab.parquet.999.tmp"
    torn.write_bytes(b"PAR1 torn")        # what a kill during a write leaves
    capsys.readouterr()
    cli.run_campaign(spec, out, workers=1, batch_size=1)
    assert "3 in " in capsys.readouterr().err and len(Store(out).parts()) == 6
    assert not torn.exists()
    assert Store(out).rows() == rows
    cli.run_campaign(spec, out, workers=1, quiet=True)       # nothing left: no new part
    assert len(Store(out).parts()) == 6
    keys = [k for p in Store(out).parts() for k in pq.read_table(p).column("key").to_pylist()]
    assert sorted(keys) == sorted(r["key"] for r in rows)
    manifest = Store(out).manifest()
    assert manifest["spec_sha256"] and manifest["package_version"]
    assert len(manifest["sessions"]) == 3 and "git_commit" in manifest


def test_a_changed_spec_is_refused_with_the_difference_named(reference, tmp_path, capsys):
    spec, _ = reference
    out = tmp_path / "out"
    cli.run_campaign(spec, out, workers=1, quiet=True)
    changed = dict(SPEC, samples=4, sweep={"scheme": ["tsmc", "ftsmc"]})
    other = write_spec(tmp_path / "other.yaml", changed)
    assert cli.main(["run", str(other), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "holds another spec" in err
    assert "samples: 3 -> 4" in err and "sweep.scheme: ['tsmc', 'smc'] -> ['tsmc', 'ftsmc']" in err


def test_a_run_that_raises_is_a_failed_row(reference, tmp_path):
    spec, rows = reference
    bad = dict(SPEC, base={**SPEC["base"], "gains": None},
               sweep={"scheme": ["tsmc", "smc"],
                      "gains": [GAINS, str(tmp_path / "missing.yaml")]})
    del bad["base"]["gains"]
    out = tmp_path / "out"
    assert cli.run_campaign(write_spec(tmp_path / "bad.yaml", bad), out, workers=2,
                            quiet=True) == (12, 6)
    got = Store(out).rows()
    failed = [r for r in got if r["status"] == "failed"]
    assert len(failed) == 6 and all("missing.yaml" in r["label"] for r in failed)
    assert all(r["error"].startswith("ParameterError: ") and "missing.yaml" in r["error"]
               and r["tracking_rms_m"] is None for r in failed)
    good = [r for r in got if r["status"] == "ok"]
    # the other runs completed, with the metrics of the same draws in the clean campaign
    assert [summary_of(r) for r in good] == [summary_of(r) for r in rows]


def dying_runner(argv):
    """Kill the worker process when flying an smc run: always if CAMPAIGN_DIE is 'always',
    else once (the marker file CAMPAIGN_DIE names)."""
    if "smc" in argv:
        marker = os.environ["CAMPAIGN_DIE"]
        if marker == "always":
            os._exit(3)
        if marker == "always-sigkill":
            os.kill(os.getpid(), signal.SIGKILL)
        if not os.path.exists(marker):
            Path(marker).touch()
            os._exit(3)
    return default_runner(argv)


def test_a_worker_that_dies_is_replaced_and_its_run_retried(reference, tmp_path, monkeypatch):
    spec, rows = reference
    monkeypatch.setenv("CAMPAIGN_DIE", str(tmp_path / "died"))
    out = tmp_path / "out"
    assert cli.run_campaign(spec, out, workers=2, batch_size=2, quiet=True,
                            runner=dying_runner) == (6, 0)
    assert (tmp_path / "died").exists()
    assert Store(out).rows() == rows


@pytest.mark.parametrize(("how", "reason"), [
    ("always", "worker process exited with status 3"),
    ("always-sigkill", "worker process killed by SIGKILL")])
def test_a_run_that_kills_every_worker_is_recorded_failed(reference, tmp_path, monkeypatch,
                                                           how, reason):
    spec, rows = reference
    monkeypatch.setenv("CAMPAIGN_DIE", how)
    out = tmp_path / "out"
    assert cli.run_campaign(spec, out, workers=2, batch_size=3, retries=1, quiet=True,
                            runner=dying_runner) == (6, 3)
    got = Store(out).rows()
    assert [r["status"] for r in got] == ["ok"] * 3 + ["failed"] * 3
    assert all(r["error"] == f"{reason} while flying this run, 2 times (retried 1)"
               for r in got[3:])
    assert got[:3] == rows[:3]


def test_report_has_every_section(reference, tmp_path):
    spec, _ = reference
    out = tmp_path / "out"
    cli.run_campaign(spec, out, workers=2, quiet=True)
    assert cli.main(["report", str(out)]) == 0
    text = (out / "report" / "REPORT.md").read_text()
    for section in SECTIONS:
        assert f"\n## {section}\n" in text
    for needle in ("| scheme=tsmc | 3 |", "95 % interval", "![tracking error RMS: box plot]",
                   "![cross-track error RMS: CDF]", "rudder activity", "control energy",
                   "| `scale_", "| all | smc vs tsmc | 3 |", "Wilcoxon", "read_parquet(",
                   "| TSMC | 3 |", "| SMC | 3 |", "cross-track RMS, straight legs (m): median"):
        assert needle in text, needle
    images = re.findall(r"\]\(([\w.]+\.png)\)", text)
    assert len(images) >= 8
    assert all((out / "report" / im).stat().st_size > 1000 for im in images)


def test_lock_and_bad_arguments(reference, tmp_path):
    spec, _ = reference
    store = Store(tmp_path / "out")
    with store.lock(), pytest.raises(ParameterError, match="another auv-campaign"):
        cli.run_campaign(spec, tmp_path / "out", workers=1, quiet=True)
    with pytest.raises(ParameterError, match="--workers"):
        cli.run_campaign(spec, tmp_path / "x", workers=0)
    with pytest.raises(ParameterError, match="--batch-size"):
        cli.run_campaign(spec, tmp_path / "x", batch_size=10_000)
    with pytest.raises(ParameterError, match="no run with key"):
        cli.find_row(Store(tmp_path / "out"), "0123")
