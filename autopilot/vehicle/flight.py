"""What the active mode flies: a reference in sim time plus mission bookkeeping.

A :class:`FlightPlan` turns sim time into a :class:`RefSample` and, for missions, tells
which items the vehicle has reached. The autopilot keeps exactly one while a mode that
moves the vehicle is active. (Not to be confused with navigation in the sense of state
estimation: that is :mod:`autopilot.navigation`.)
"""

from __future__ import annotations

from dataclasses import dataclass, field
from math import atan2, degrees, hypot

from autopilot.control.reference import Reference, RefSample


@dataclass
class FlightPlan:
    """Base: a reference started at sim time ``t0`` (the reference's own time is t - t0).

    Subclasses with mission items override :meth:`progress`, ``current_seq`` and
    :meth:`target`.
    """

    reference: Reference
    t0: float
    label: str = "reference"
    current_seq: int = 0
    finished: bool = False
    events: list[str] = field(default_factory=list)

    def sample(self, t: float) -> RefSample:
        return self.reference.sample(t - self.t0)

    def progress(self, t: float, x: float, y: float) -> list[int]:
        """Mission items reached at this step (none for a plain reference)."""
        return []

    def target(self, t: float) -> tuple[float, float]:
        """Point the vehicle is heading for (for NAV_CONTROLLER_OUTPUT): the reference."""
        r = self.sample(t)
        return r.xd, r.yd

    def cross_track(self, t: float, x: float, y: float) -> float:
        """Signed distance (m) from the reference's current direction of motion line."""
        r = self.sample(t)
        speed = hypot(r.xd1, r.yd1)
        if speed < 1e-9:
            return hypot(x - r.xd, y - r.yd)
        return ((x - r.xd) * r.yd1 - (y - r.yd) * r.xd1) / speed

    def bearing_deg(self, t: float, x: float, y: float) -> float:
        tx, ty = self.target(t)
        return degrees(atan2(ty - y, tx - x)) % 360.0
