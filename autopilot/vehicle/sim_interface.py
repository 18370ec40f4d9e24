"""The actuator interface check between the vehicle and the sim.

The sim announces its plant's interface ('force' or 'actuators') in its HEARTBEAT's
``custom_mode`` (:mod:`autopilot.link.hil`); the vehicle's own follows from its nominal
model. A mismatch is refused: arming is denied with a text that says why, and a mismatch
found while armed disarms (the sim refuses the commands anyway). A force vehicle may arm
before the sim's first HEARTBEAT (the contract of sims older than the marker); an
actuator vehicle waits for it.
"""

from __future__ import annotations

from autopilot.link import hil


class SimInterface:
    """The vehicle's interface ``own`` and what the sim announced."""

    def __init__(self, own: str) -> None:
        self.own = own
        self.heard = False
        self.announced: str | None = None     # None once heard: an unknown code

    def on_heartbeat(self, custom_mode) -> str | None:
        """The sim's HEARTBEAT ``custom_mode``: the pairing error if the announced
        interface is new and does not pair with ours, else None."""
        try:
            announced = hil.interface_from_custom_mode(int(custom_mode))
        except (TypeError, ValueError):
            announced = None
        if self.heard and announced == self.announced:
            return None
        self.heard, self.announced = True, announced
        return hil.pairing_error(self.own, announced)

    def arming_refusal(self) -> str | None:
        """Why arming is refused for the sim's interface, or None."""
        if not self.heard and self.own == hil.INTERFACE_FORCE:
            return None
        if not self.heard:
            return ("arming refused: waiting for the sim's HEARTBEAT (its actuator "
                    "interface); this vehicle takes actuator commands")
        err = hil.pairing_error(self.own, self.announced)
        return None if err is None else f"arming refused: {err}"


__all__ = ["SimInterface"]
