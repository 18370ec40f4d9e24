"""Shared pytest configuration: hypothesis profiles, the marker audit, and the check that
the ground-station tests ran.

Hypothesis profiles: ``ci`` (the default: derandomized, 200 examples per property, no
deadline) and ``dev`` (derandomized, 20 examples) for the fast loop:
``python -m pytest --hypothesis-profile dev -m "not slow and not sitl"``.

Markers (registered in pyproject.toml), audited on every run so that they say what a test
does:

- ``sitl``: the test starts processes that talk over loopback (auv-sim, auv-autopilot,
  auv-gcs, MAVProxy, a Dask scheduler or worker, ...). A test that starts such a process
  without the marker fails, and so does a test marked ``sitl`` that starts none (directly
  or through a fixture).
- ``wallclock``: the outcome depends on real time passing (a sim in real time or at a
  speed-up, wall-clock timeouts). A test that starts ``auv-sim`` without ``--lockstep`` (or
  with a pace, ``--speedup``) must carry it.
- ``slow``: cases of 1.5 s or more on 2 cores (closed-loop runs, identification, lossy
  protocol sessions, process tests), deselected by the fast loop.
- ``mavproxy`` / ``mavsdk``: the test needs that ground station (both are in the ``test``
  extra). With ``--require-ground-stations`` (what ``.ci/run`` passes) a skip of such a
  test is a failure: CI never passes with the real ground stations untested.
"""

from __future__ import annotations

import subprocess
from collections.abc import Sequence

import pytest
from hypothesis import HealthCheck, settings

settings.register_profile(
    "ci", derandomize=True, deadline=None, max_examples=200,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.register_profile(
    "dev", derandomize=True, deadline=None, max_examples=20,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile("ci")      # --hypothesis-profile dev overrides it after this

_NETWORK_ARGS = ("--udp", "--connect", "--master")
_PROJECT = ("sim.cli", "autopilot.vehicle.cli", "gcs_tools.cli", "gcs_tools.run")
_REAL_POPEN = subprocess.Popen


def _words(proc) -> list[str]:
    argv = proc.args
    return [str(a) for a in (argv if isinstance(argv, Sequence) and not isinstance(argv, str)
                             else [argv])]


def _refused(proc) -> bool:
    """A project process that refused its input: exit status 2 (the project's convention for
    bad input), before it joined any network."""
    return proc.poll() == 2


def _networked(proc) -> bool:
    """Whether a started process joined the loopback network: a project process with a
    network option (or auv-run, which starts the sim, vehicle and logger), a ground station
    (MAVProxy), or a Dask cluster; a process that refused its input did not."""
    words = _words(proc)
    if _refused(proc):
        return False
    if any("mavproxy" in w.lower() for w in words):
        return True
    if "dask" in words and ("scheduler" in words or "worker" in words):
        return True      # a Dask cluster on loopback TCP (the campaign tests)
    if "gcs_tools.run" in words:
        return True
    return any(w in _PROJECT for w in words) and any(
        w in _NETWORK_ARGS or w.startswith(_NETWORK_ARGS) for w in words)


def _realtime_sim(proc) -> bool:
    """Whether a started process ran a sim against the wall clock: in real time, at a
    speed-up or paced (``--speedup``, auv-run's ``--pace``); a refusal did not."""
    words = _words(proc)
    if _refused(proc):
        return False
    if "gcs_tools.run" in words:
        return "--pace" in words
    return "sim.cli" in words and "--udp" in words and (
        "--lockstep" not in words or "--speedup" in words)


class _Audit:
    """What the running test (or fixture) started."""

    def __init__(self) -> None:
        self.started: list = []
        self.fixtures: set[str] = set()        # fixtures whose setup started processes
        self.realtime_fixtures: set[str] = set()


_AUDIT = _Audit()


class _RecordingPopen(_REAL_POPEN):   # type: ignore[misc, valid-type]
    def __init__(self, args, *a, **k) -> None:
        super().__init__(args, *a, **k)
        _AUDIT.started.append(self)


def pytest_addoption(parser):
    group = parser.getgroup("fuzz", "tests/test_fuzz.py")
    group.addoption("--fuzz-seed", type=int, default=1, help="seed of the fuzz stream")
    group.addoption("--fuzz-seconds", type=float, default=25.0,
                    help="seconds of fuzzing (default 25)")
    group.addoption("--fuzz-rate", type=float, default=250.0,
                    help="fuzz datagrams per second (default 250)")
    parser.addoption("--require-ground-stations", action="store_true",
                     help="a skipped test marked mavproxy or mavsdk fails (CI)")
    parser.addoption("--no-marker-audit", action="store_true",
                     help="do not check that sitl/wallclock markers match what tests start")


def pytest_configure(config):
    if not config.getoption("--no-marker-audit"):
        subprocess.Popen = _RecordingPopen       # type: ignore[misc]


def pytest_unconfigure(config):
    subprocess.Popen = _REAL_POPEN               # type: ignore[misc]


@pytest.hookimpl(hookwrapper=True)
def pytest_fixture_setup(fixturedef, request):
    before = list(_AUDIT.started)
    yield
    new = _AUDIT.started[len(before):] if _AUDIT.started[:len(before)] == before else []
    if any(_networked(a) for a in new):
        _AUDIT.fixtures.add(fixturedef.argname)
    if any(_realtime_sim(a) for a in new):
        _AUDIT.realtime_fixtures.add(fixturedef.argname)


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_setup(item):
    _AUDIT.started = []
    yield


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report = outcome.get_result()
    if report.when == "call" and report.passed and not item.config.getoption(
            "--no-marker-audit"):
        problem = _marker_problem(item)
        if problem is not None:
            report.outcome = "failed"
            report.longrepr = f"marker audit: {item.nodeid}: {problem}"
    if report.skipped and item.config.getoption("--require-ground-stations"):
        needs = [m for m in ("mavproxy", "mavsdk") if item.get_closest_marker(m)]
        if needs:
            report.outcome = "failed"
            report.longrepr = (f"{item.nodeid} needs {' and '.join(needs)} (in the test "
                               f"extra) but was skipped: {report.longrepr}")


def _marker_problem(item) -> str | None:
    """Why the test's markers do not match what it started, or None."""
    fixtures = set(getattr(item, "fixturenames", ()))
    started = list(_AUDIT.started)
    networked = any(_networked(a) for a in started) or bool(fixtures & _AUDIT.fixtures)
    realtime = any(_realtime_sim(a) for a in started) or bool(
        fixtures & _AUDIT.realtime_fixtures)
    sitl = item.get_closest_marker("sitl") is not None
    if networked and not sitl:
        return "starts processes on the loopback network but is not marked sitl"
    if sitl and not networked:
        return "is marked sitl but starts no process on the loopback network"
    if realtime and item.get_closest_marker("wallclock") is None:
        return "runs auv-sim in real time or paced but is not marked wallclock"
    return None
