"""Plan requests: which plans the vehicle has asked for, and the control step held for them.

A command that needs a plan (mission start, set current, LOITER, GUIDED, a guidance
parameter while a plan flies) asks for it here. The plan is made from the state of the
next control step, at that step's sim time (as the offline runner plans at t_k from x_k),
on the planner (:mod:`autopilot.vehicle.planning`: a worker process in ``auv-autopilot``,
at once in tests). Until it is ready the current flight plan keeps flying; a plan that
fails or is refused leaves the current one in force.

Two kinds of request:

- a *mode plan* (:meth:`PlanRequests.ask_mode`): what AUTO (from an item), GUIDED (to a
  target) or LOITER (about a centre) flies. Each new one supersedes every mode plan asked
  before it: their answers are dropped unread (``epoch`` counts them);
- a *parameter re-plan* (:meth:`PlanRequests.ask_param`): the plan that flies, made again
  with a changed guidance parameter, which is set only if that plan can be made. One at a
  time; a mode plan does not supersede it.

The step a plan is made for is *held* (:meth:`hold`): its command is sent when every plan
asked for that step is in, computed with the new plan, exactly as if planning took no time.
In lockstep the sim waits for that answer, so the run is the same whatever planning takes.

Which plan a request makes (:meth:`PlanRequests.work`): AUTO flies the mission from an
item (or the analytic reference), LOITER circles a centre, GUIDED goes to a target (the
last one, or where the vehicle is). The vehicle answers through :class:`PlanHost` (what
flies, whether it is armed, what to do with an answer).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial
from typing import Any, Protocol

from autopilot.control.reference import Reference
from autopilot.model.dynamics import State
from autopilot.vehicle.flight import FlightPlan
from autopilot.vehicle.mission_service import MissionService
from autopilot.vehicle.modes import Mode
from autopilot.vehicle.planning import PlanJob, Planner, PlanOutcome


@dataclass(frozen=True)
class ParamChange:
    """A PARAM_SET of a guidance parameter waiting for the re-plan that checks it."""

    name: str
    value: float


@dataclass
class PlanAsk:
    """A plan asked for: what ``mode`` flies (AUTO from ``first_item``, GUIDED to
    ``target``, LOITER about ``centre``), with ``limits`` (None: the settings'), or the
    re-plan of a guidance parameter change (``param``). ``t`` is the sim time of the step
    it is made for (None until submitted); ``epoch`` the mode plan it follows."""

    mode: Mode
    first_item: int | None = None
    target: tuple[float, float] | None = None
    centre: tuple[float, float] | None = None
    limits: Any = None
    param: ParamChange | None = None
    epoch: int = 0
    t: float | None = None
    job: PlanJob | None = field(default=None, repr=False)
    dropped: bool = False           # superseded or cancelled: its answer is not awaited


class PlanHost(Protocol):
    """What the requests need of the vehicle."""

    @property
    def mode(self) -> Mode: ...

    @property
    def armed(self) -> bool: ...

    def plan_active(self) -> bool:
        """Whether a plan of the mission service flies (what a guidance parameter must keep
        feasible)."""
        ...

    def loiter_centre(self) -> tuple[float, float] | None:
        """The centre of the LOITER circle that flies now, if one does."""
        ...

    def mode_planned(self, ask: PlanAsk, outcome: PlanOutcome) -> None:
        """A mode plan that is still wanted is finished (made, or failed)."""
        ...

    def param_planned(self, ask: PlanAsk, outcome: PlanOutcome) -> None:
        """A parameter re-plan is finished (made, failed, or cancelled: nothing flies)."""
        ...

    def answer_held(self, t: float, x: State, wall: float) -> None:
        """Every plan for the held step at sim time ``t`` is in: run that step now."""
        ...


class PlanRequests:
    """The plans asked for and the held step. ``planner`` makes them
    (:class:`autopilot.vehicle.planning.Planner`) with the mission service ``missions``
    (the plans of AUTO, LOITER, GUIDED; None: none) or, for AUTO, the ``analytic``
    reference when there is one."""

    def __init__(self, host: PlanHost, planner: Planner, missions: MissionService | None = None,
                 analytic: Reference | None = None) -> None:
        self.host = host
        self.planner = planner
        self.missions = missions
        self.analytic = analytic
        # the last GUIDED target: it survives a re-plan (state failsafe recovery)
        self.guided_target: tuple[float, float] | None = None
        self.want: PlanAsk | None = None        # mode plan to make at the next state
        self.param_ask: PlanAsk | None = None   # guidance parameter waiting for its re-plan
        self.asked: list[PlanAsk] = []          # submitted, not answered
        self.epoch = 0                          # number of the latest mode plan asked for
        self.held: tuple[float, State] | None = None

    # -- asking ---------------------------------------------------------------------------
    def ask_mode(self, mode: Mode, first_item: int | None = None,
                 target: tuple[float, float] | None = None) -> None:
        """Ask for the plan of ``mode``, made from the state of the next control step
        (while a step is held: from the held state at once). Supersedes every mode plan
        asked before."""
        self.epoch += 1
        self.cancel_mode_plans()
        self.want = PlanAsk(mode, first_item, target, epoch=self.epoch)
        if self.held is not None:
            self.submit(*self.held)

    def ask_param(self, mode: Mode, limits: Any, change: ParamChange) -> None:
        """Ask for the plan that flies in ``mode`` made again with guidance ``limits``: the
        check of the parameter ``change``."""
        self.param_ask = PlanAsk(mode, limits=limits, param=change)
        if self.held is not None:
            self.submit(*self.held)

    @property
    def pending_param(self) -> ParamChange | None:
        """The guidance parameter whose re-plan is being made, if any."""
        return self.param_ask.param if self.param_ask is not None else None

    def cancel_mode_plans(self) -> None:
        """Drop every mode plan submitted (their answers are not awaited; a worker still
        making one is told to stop). Parameter re-plans go on."""
        for ask in self.asked:
            if ask.param is None:
                ask.dropped = True
                if ask.job is not None:
                    ask.job.cancel()

    def drop(self) -> None:
        """Nothing flies any more: no mode plan wanted or awaited."""
        self.want = None
        self.epoch += 1
        self.cancel_mode_plans()

    # -- submitting -----------------------------------------------------------------------
    def submit(self, t: float, x: State) -> None:
        """Submit the plans asked for, from state ``x`` at sim time ``t``."""
        host = self.host
        want, self.want = self.want, None
        if want is not None and host.armed and want.mode is host.mode:
            self._submit(want, t, x)
        ask = self.param_ask
        if ask is not None and ask.t is None:
            if host.plan_active():
                ask.mode, ask.epoch = host.mode, self.epoch
                if host.mode is Mode.LOITER:
                    centre = host.loiter_centre()
                    if centre is not None:
                        ask.centre = centre     # the same circle, whatever the new radius
                self._submit(ask, t, x)
            else:                               # nothing flies any more: nothing to check
                self.param_ask = None
                host.param_planned(ask, PlanOutcome(cancelled=True))

    def work(self, ask: PlanAsk, t: float, x: State) -> Callable[[], FlightPlan]:
        """The function that makes the plan of ``ask`` from state ``x`` at sim time ``t``
        (its inputs taken now). Raises ValueError when no plan can be asked for."""
        mode = ask.mode
        if mode is Mode.AUTO and self.analytic is not None:
            return partial(FlightPlan, self.analytic, t0=t, label="analytic")
        if self.missions is None:
            raise ValueError("no mission service")
        limits = ask.limits
        if mode is Mode.AUTO:
            return self.missions.plan_job("auto", t, x, first_item=ask.first_item,
                                          limits=limits)
        if mode is Mode.LOITER:
            return self.missions.plan_job("loiter", t, x, centre=ask.centre, limits=limits)
        if mode is Mode.GUIDED:
            target = ask.target or self.guided_target or (x[0], x[1])
            self.guided_target = target
            return self.missions.plan_job("goto", t, x, target=target, limits=limits)
        raise ValueError(f"{mode.name} flies no plan")

    def _submit(self, ask: PlanAsk, t: float, x: State) -> None:
        ask.t = t
        try:
            work = self.work(ask, t, x)
        except ValueError as exc:
            self._answer(ask, PlanOutcome(error=exc))
            return
        ask.job = PlanJob(work, lambda outcome: self._answer(ask, outcome), ask.mode.name)
        self.asked.append(ask)
        if not self.planner.submit(ask.job):
            self.asked.remove(ask)
            self._answer(ask, PlanOutcome(error=RuntimeError("planner busy")))

    # -- answers --------------------------------------------------------------------------
    def awaits(self, t: float) -> bool:
        """Whether a plan made for the step at sim time ``t`` is still being made."""
        return any(ask.t == t and not ask.dropped for ask in self.asked)

    def hold(self, t: float, x: State) -> None:
        """Hold the step at sim time ``t``: answered when its plans are in."""
        self.held = (t, x)

    def release(self) -> tuple[float, State] | None:
        """The held step, no longer held (None if none was)."""
        held, self.held = self.held, None
        return held

    def collect(self, wall: float) -> None:
        """Take the finished plans; answer a held step whose plans are all in."""
        self.planner.poll()
        if self.held is not None and not self.awaits(self.held[0]):
            t, x = self.held
            self.held = None
            self.host.answer_held(t, x, wall)

    def _answer(self, ask: PlanAsk, outcome: PlanOutcome) -> None:
        """A plan is finished (on the loop's thread): hand it to the vehicle unless it was
        dropped."""
        if ask in self.asked:
            self.asked.remove(ask)
        if ask.param is not None:
            if self.param_ask is ask:
                self.param_ask = None
            self.host.param_planned(ask, outcome)
            return
        if ask.dropped or outcome.cancelled:
            return
        self.host.mode_planned(ask, outcome)


__all__ = ["ParamChange", "PlanAsk", "PlanHost", "PlanRequests"]
