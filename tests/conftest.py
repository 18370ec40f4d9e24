"""Shared pytest configuration: a seeded hypothesis profile (deterministic in CI).

Markers (registered in pyproject.toml): ``sitl`` on every module that starts project
processes talking over loopback UDP, ``slow`` on the long extra cases. All run by
default, CI included; ``python -m pytest -m "not slow"`` skips the slow ones,
``-m "not slow and not sitl"`` runs only what needs no processes.
"""

from hypothesis import HealthCheck, settings

settings.register_profile(
    "ci", derandomize=True, deadline=None, max_examples=200,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile("ci")


def pytest_addoption(parser):
    group = parser.getgroup("fuzz", "tests/test_fuzz.py")
    group.addoption("--fuzz-seed", type=int, default=1, help="seed of the fuzz stream")
    group.addoption("--fuzz-seconds", type=float, default=25.0,
                    help="seconds of fuzzing (default 25)")
    group.addoption("--fuzz-rate", type=float, default=250.0,
                    help="fuzz datagrams per second (default 250)")


def pytest_configure(config):
    config.addinivalue_line("markers", "sitl: starts auv-sim and auv-autopilot processes")
