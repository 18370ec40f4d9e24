"""Kinematic tracks and a feeding loop for the navigation tests (no plant, no laws)."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator

from autopilot.navigation import Navigator, NavParams
from sim.truth import SensorParams, SensorSuite

DT = 0.005


def track(duration_s: float, speed: float = 1.3, psi0: float = 0.0,
          yaw_rate: Callable[[float], float] = lambda t: 0.0, x0: float = 0.0,
          y0: float = 0.0, sway: float = 0.0) -> Iterator[tuple[float, tuple[float, ...]]]:
    """``(t, (x, y, psi, u, v, r))`` every :data:`DT` s: constant body velocity
    ``(speed, sway)``, yaw rate ``yaw_rate(t)``, exact midpoint integration."""
    x, y, psi = x0, y0, psi0
    n = int(round(duration_s / DT))
    for k in range(n + 1):
        t = k * DT
        r = yaw_rate(t)
        yield t, (x, y, psi, speed, sway, r)
        ph = psi + 0.5 * r * DT
        c, s = math.cos(ph), math.sin(ph)
        x += (c * speed - s * sway) * DT
        y += (s * speed + c * sway) * DT
        psi += r * DT


def fly(sensors: SensorParams, params: NavParams | None = None, duration_s: float = 60.0,
        every: Callable[[Navigator, float, tuple[float, ...]], None] | None = None,
        **track_kw) -> tuple[Navigator, tuple[float, ...]]:
    """Feed the sensors of a track to a navigator started at the track's start position;
    ``every(nav, t, truth)`` after each step. Returns the navigator and the last truth."""
    suite = SensorSuite(sensors)
    nav: Navigator | None = None
    truth: tuple[float, ...] = ()
    for t, x in track(duration_s, **track_kw):
        if nav is None:
            nav = Navigator(params, x[0], x[1], t)
        dvl, ahrs, fixes = suite.measure(t, x)
        if dvl is not None:
            nav.add_dvl(dvl)
        if ahrs is not None:
            nav.add_ahrs(ahrs)
        for f in fixes:
            nav.add_fix(f)
        nav.step(t)
        truth = x
        if every is not None:
            every(nav, t, x)
    assert nav is not None
    return nav, truth
