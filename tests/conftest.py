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
