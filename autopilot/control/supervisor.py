"""Supervision of a sliding-mode law: what to fly when its assumptions fail.

A law reports every step whether its assumptions held (:class:`LawStatus`). The supervisor
decides what the vehicle flies, the same way in the SITL vehicle and in offline runs:

- policy ``"fallback"`` (what the vehicle does): on the first non-OK status the safe
  fallback law of :mod:`autopilot.control.fallback` takes over; the sliding-mode law keeps
  running beside it, and once it has reported OK for ``recover_s`` of continuous time it
  takes over again with its integral eu~ restarted (at ``eu_int0``), so that the integral
  wound up while it did not steer does not kick the vehicle;
- policy ``"stop"`` (the laws as the paper publishes them): the run ends at the first
  non-OK status.

Each step returns a :class:`SupervisedStep` (the controls, who produced them, and the event
of this step if any); the caller turns events into STATUSTEXT or records them. Pure: no
clocks (time is the caller's ``t``), no I/O. A ``t`` earlier than the previous step's (the
caller's clock restarted) restarts the recovery timer: the law's OK time is counted in
the new time from that step, and the fallback's time from it too.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import NamedTuple, Protocol

from autopilot.control.fallback import FallbackGains, fallback_step
from autopilot.control.laws import LawOutput, LawStatus
from autopilot.control.reference import RefSample
from autopilot.model.dynamics import State
from autopilot.model.vehicle import VehicleParams
from autopilot.validation import fail, require_positive

POLICIES = ("fallback", "stop")


class SupervisedLaw(Protocol):
    """What the supervisor drives (:class:`autopilot.control.controller.Controller`)."""

    dt: float

    def update(self, t: float, state: State) -> tuple[LawOutput, RefSample]: ...

    def reset(self, eu_int: float | None = None) -> None: ...


@dataclass(frozen=True)
class SupervisorSettings:
    """Policy (``"fallback"`` or ``"stop"``), the OK time (s) the law needs before it takes
    over again, and the fallback law's gains."""

    policy: str = "fallback"
    recover_s: float = 1.0
    fallback: FallbackGains = field(default_factory=FallbackGains)

    def __post_init__(self) -> None:
        if self.policy not in POLICIES:
            fail("policy", f"one of {list(POLICIES)}", self.policy)
        require_positive(self, "recover_s")


class Source(Enum):
    """Who produced the controls of a step."""

    LAW = "law"
    FALLBACK = "fallback"
    STOPPED = "stopped"        # policy stop after a failure: zero controls, the run ends


@dataclass(frozen=True)
class FallbackEntered:
    """The law reported ``status`` at ``t_s`` (s): the fallback law flies from this step."""

    t_s: float
    status: LawStatus
    reason: str

    kind = "fallback"


@dataclass(frozen=True)
class LawResumed:
    """The law reported OK for ``recover_s``: it flies again from ``t_s`` (s), with its
    integral restarted; ``fallback_s`` is how long the fallback flew."""

    t_s: float
    fallback_s: float

    kind = "resumed"


@dataclass(frozen=True)
class LawStopped:
    """Policy stop: the law reported ``status`` at ``t_s`` (s) and the run ends here."""

    t_s: float
    status: LawStatus
    reason: str

    kind = "stopped"


SupervisorEvent = FallbackEntered | LawResumed | LawStopped


class SupervisedStep(NamedTuple):
    """One supervised control step: the controls to apply (N, N m), their source, the law's
    own output and the reference sample of this step, and the event of this step."""

    tau_u: float
    tau_r: float
    source: Source
    law: LawOutput
    ref: RefSample
    event: SupervisorEvent | None


class LawSupervisor:
    """The fallback and recovery state machine around one law (see the module text).

    Parameters
    ----------
    settings : SupervisorSettings
        Policy, recovery time and fallback gains (:meth:`configure` changes them).
    vehicle : VehicleParams
        Nominal model of the fallback law.
    """

    def __init__(self, settings: SupervisorSettings, vehicle: VehicleParams) -> None:
        self.settings = settings
        self.vehicle = vehicle
        self._in_fallback = False
        self._stopped = False
        self._ok_since: float | None = None
        self._entered_t = 0.0
        self._last_t: float | None = None

    @property
    def in_fallback(self) -> bool:
        """Whether the fallback law flies."""
        return self._in_fallback

    @property
    def stopped(self) -> bool:
        """Whether policy stop ended the run."""
        return self._stopped

    def configure(self, settings: SupervisorSettings) -> None:
        """New settings, taken at the next step; the state (fallback or not) is kept."""
        self.settings = settings

    def restart(self) -> None:
        """A new plan: the law flies from the next step."""
        self._in_fallback = False
        self._stopped = False
        self._ok_since = None
        self._last_t = None

    def step(self, law: SupervisedLaw, t: float, x: State) -> SupervisedStep:
        """Run ``law`` once at time ``t`` (s) on state ``x`` and decide what flies."""
        if self._last_t is not None and t < self._last_t:
            self._ok_since = None           # the clock restarted: count from here
            self._entered_t = t
        self._last_t = t
        out, ref = law.update(t, x)
        if self._stopped:
            return SupervisedStep(0.0, 0.0, Source.STOPPED, out, ref, None)
        event: SupervisorEvent | None = None
        if out.status is LawStatus.OK:
            if self._in_fallback:
                if self._ok_since is None:
                    self._ok_since = t
                if t - self._ok_since >= self.settings.recover_s:
                    self._in_fallback = False
                    self._ok_since = None
                    law.reset()
                    event = LawResumed(t, t - self._entered_t)
            if not self._in_fallback:
                return SupervisedStep(out.tau_u, out.tau_r, Source.LAW, out, ref, event)
        else:
            self._ok_since = None
            if self.settings.policy == "stop":
                self._stopped = True
                return SupervisedStep(0.0, 0.0, Source.STOPPED, out, ref,
                                      LawStopped(t, out.status, out.reason))
            if not self._in_fallback:
                self._in_fallback = True
                self._entered_t = t
                event = FallbackEntered(t, out.status, out.reason)
        tau_u, tau_r = fallback_step(self.settings.fallback, self.vehicle, ref, x)
        return SupervisedStep(tau_u, tau_r, Source.FALLBACK, out, ref, event)


__all__ = [
    "POLICIES",
    "FallbackEntered",
    "LawResumed",
    "LawStopped",
    "LawSupervisor",
    "Source",
    "SupervisedLaw",
    "SupervisedStep",
    "SupervisorEvent",
    "SupervisorSettings",
]
