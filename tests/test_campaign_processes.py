"""Campaigns across processes: SIGKILL in the middle and a resume; a Dask cluster of a
scheduler and two workers started here on 127.0.0.1 (always stopped). Both give the rows of
an uninterrupted one-worker campaign.

Markers: the Dask test is ``sitl`` (processes on loopback TCP); the kill test starts a
campaign process that joins no network, and lands its kill in the middle of the campaign by
watching real time (``wallclock``), as the refused scheduler waits for its timeout."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from experiments.campaign import cli
from experiments.campaign.store import Store
from gcs_tools.processes import dask_cluster, free_tcp_port, module_cmd, start
from tests.campaign_specs import write_spec

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    d = tmp_path_factory.mktemp("ref")
    spec = write_spec(d / "tiny.yaml")
    assert cli.run_campaign(spec, d / "out", workers=1, quiet=True) == (6, 0)
    return spec, Store(d / "out").rows()


def env() -> dict[str, str]:
    return dict(os.environ, PYTHONPATH=str(ROOT), PYTHONUNBUFFERED="1")


def group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


def group_gone(pgid: int, timeout_s: float) -> bool:
    """Whether the process group ``pgid`` is gone within ``timeout_s`` (s)."""
    deadline = time.monotonic() + timeout_s
    while group_alive(pgid) and time.monotonic() < deadline:
        time.sleep(0.05)
    return not group_alive(pgid)


def kill_group(child) -> None:
    child.stop(signal.SIGKILL)
    if group_alive(child.proc.pid):
        os.killpg(child.proc.pid, signal.SIGKILL)


def start_campaign(spec: Path, out: Path, batch_size: int, log: Path):
    """``auv-campaign run`` with one worker in a session of its own (its group killable)."""
    return start("auv-campaign", module_cmd(
        "experiments.campaign.cli", "run", str(spec), "--out", str(out), "--workers", "1",
        "--batch-size", str(batch_size), "--quiet"), log, env=env(), new_session=True)


def wait_for_parts(out: Path, n: int, proc, timeout_s: float = 60.0) -> None:
    """Wait until the campaign in ``out`` has written ``n`` part files, its process ``proc``
    has ended, or ``timeout_s`` has passed (the caller's assertions say which)."""
    deadline = time.monotonic() + timeout_s
    while len(Store(out).parts()) < n and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.02)


@pytest.mark.wallclock
@pytest.mark.slow
def test_sigkill_then_resume_gives_the_same_rows(reference, tmp_path):
    spec, rows = reference
    out = tmp_path / "out"
    child = start_campaign(spec, out, 1, tmp_path / "campaign.log")
    p = child.proc
    try:
        wait_for_parts(out, 2, p)
        os.kill(p.pid, signal.SIGKILL)
        assert p.wait(10) == -signal.SIGKILL
        n_killed = len(Store(out).parts())
        assert 2 <= n_killed < 6, "the kill came after the campaign had finished"
        # the orphaned worker stops by itself (its pipe closed) once its run is over
        assert group_gone(p.pid, 20)
    finally:
        kill_group(child)
    # only whole part files count; a temporary one (if the kill came mid-write) is removed
    assert cli.run_campaign(spec, out, workers=2, batch_size=1, quiet=True) == (6, 0)
    assert not list((out / "runs").glob(".*"))
    keys = [k for part in Store(out).parts()
            for k in pq.read_table(part).column("key").to_pylist()]
    assert sorted(keys) == sorted(r["key"] for r in rows)       # none missing or twice
    assert Store(out).rows() == rows


@pytest.mark.sitl
def test_dask_cluster_gives_the_same_rows(reference, tmp_path):
    from distributed import Client

    spec, rows = reference
    with dask_cluster(2, tmp_path, env=env(), cwd=tmp_path) as address:
        with Client(address, timeout=60, set_as_default=False) as client:
            assert len(client.scheduler_info()["workers"]) == 2
        out = tmp_path / "out"
        assert cli.main(["run", str(spec), "--out", str(out), "--scheduler", address,
                         "--batch-size", "2", "--quiet"]) == 0
        assert Store(out).rows() == rows


@pytest.mark.wallclock
@pytest.mark.slow
def test_no_scheduler_is_bad_input(reference, tmp_path, capsys):
    spec, _ = reference
    address = f"tcp://127.0.0.1:{free_tcp_port()}"
    t = time.monotonic()
    assert cli.main(["run", str(spec), "--out", str(tmp_path / "o"), "--scheduler", address,
                     "--connect-timeout", "3", "--quiet"]) == 2
    assert "no Dask scheduler" in capsys.readouterr().err
    assert time.monotonic() - t < 60


@pytest.mark.wallclock
@pytest.mark.slow
def test_sigterm_stops_the_campaign_and_its_workers_and_a_resume_completes(reference,
                                                                          tmp_path):
    spec, rows = reference
    out = tmp_path / "out"
    child = start_campaign(spec, out, 3, tmp_path / "campaign.log")
    p = child.proc
    try:
        wait_for_parts(out, 1, p)
        os.kill(p.pid, signal.SIGTERM)
        assert p.wait(20) == 130            # the interrupted exit, not killed by the signal
        assert "interrupted; the same command resumes" in (tmp_path / "campaign.log").read_text()
        assert group_gone(p.pid, 10)        # no worker outlives it
    finally:
        kill_group(child)
    assert cli.run_campaign(spec, out, workers=1, quiet=True) == (6, 0)
    assert Store(out).rows() == rows
