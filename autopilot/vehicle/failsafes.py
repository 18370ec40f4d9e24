"""The vehicle's failsafes: the age of the vehicle state and the ground station's heartbeat.

Both run on the wall clock (s, monotonic), so they work whatever the sim's speed:

- *state*: no vehicle state for more than ``state_timeout_s`` (parameter FS_STATE_TMO)
  while no control step is held for a plan (then the vehicle, not the sim, is late): the
  actuators are zeroed; the next state ends it;
- *GCS*: with ``gcs_failsafe`` other than ``none``, no HEARTBEAT from a ground station for
  more than ``gcs_timeout_s`` (FS_GCS_TMO) after one was heard: the action ``loiter`` or
  ``standby`` (FS_GCS_ACTION); the next GCS heartbeat ends it.

:class:`Failsafes` only decides; :meth:`Failsafes.tick` returns what tripped and the
vehicle acts (STATUSTEXT, zero command, mode change).
"""

from __future__ import annotations

from dataclasses import dataclass

from autopilot.vehicle.settings import AutopilotSettings


@dataclass(frozen=True)
class Tripped:
    """What :meth:`Failsafes.tick` found: the state failsafe tripped now, and the GCS
    failsafe's action if it tripped now (None if not)."""

    state: bool = False
    gcs_action: str | None = None


NOTHING = Tripped()


class Failsafes:
    """The two failsafes' clocks and whether each is active."""

    def __init__(self) -> None:
        self.last_state_wall: float | None = None
        self.state_active = False
        self.gcs_last_wall: float | None = None
        self.gcs_active = False

    def state_seen(self, wall: float) -> None:
        """A vehicle state arrived at ``wall`` (or the state is current at ``wall``: the sim
        waited for a held step's answer)."""
        self.last_state_wall = wall

    def end_state_failsafe(self) -> bool:
        """A new state is taken: returns whether that ends the state failsafe."""
        if self.state_active:
            self.state_active = False
            return True
        return False

    def gcs_seen(self, wall: float) -> bool:
        """A ground station's HEARTBEAT at ``wall``; returns whether it ends the GCS
        failsafe."""
        self.gcs_last_wall = wall
        if self.gcs_active:
            self.gcs_active = False
            return True
        return False

    def tick(self, wall: float, settings: AutopilotSettings, holding: bool) -> Tripped:
        """What trips at ``wall`` (``holding``: a control step is held for a plan)."""
        state = (self.last_state_wall is not None and not self.state_active and not holding
                 and wall - self.last_state_wall > settings.state_timeout_s)
        if state:
            self.state_active = True
        action = None
        if (settings.gcs_failsafe != "none" and self.gcs_last_wall is not None
                and not self.gcs_active and wall - self.gcs_last_wall > settings.gcs_timeout_s):
            self.gcs_active = True
            action = settings.gcs_failsafe
        if not state and action is None:
            return NOTHING
        return Tripped(state, action)


__all__ = ["Failsafes", "Tripped"]
