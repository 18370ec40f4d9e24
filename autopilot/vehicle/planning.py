"""Planning beside the control loop: a bounded queue of plan jobs and their answers.

Plans (mission start, set current, LOITER, GUIDED, re-plans after a parameter change, the
trial plan of a mission upload) can take from milliseconds to about a second (the
planner's budget, :mod:`autopilot.guidance`); the 200 Hz loop must not wait for them. A
job is a function of immutable inputs (the mission, the limits, a state, a time) that
returns a value or raises; its ``done`` callback gets a :class:`PlanOutcome` on the
thread that calls :meth:`Planner.poll`, the control loop's, so that only the loop touches
the vehicle's state.

- :class:`ThreadPlanner` (the process shell's): one worker thread and a queue of at most
  ``max_jobs`` jobs; a job may be cancelled while it waits (its outcome then says so
  without running it). The planner spends most of its time in Python code, so it shares
  the interpreter with the loop: the shell lowers the interpreter's switch interval so
  that the loop gets the interpreter back within a fraction of a control period
  (``benchmarks/bench_plan_loop.py`` measures the loop's step time while a worst-case plan
  runs).
- :class:`InlinePlanner` (tests, sans-IO use): runs a job when it is submitted and hands
  its outcome to the next :meth:`poll`, so a core driven step by step sees the same order
  of events as with the thread, deterministically.

How the vehicle keeps lockstep deterministic while a plan runs is in
:mod:`autopilot.vehicle.core` (it holds the answer of the step the plan is for).
"""

from __future__ import annotations

import queue
import threading
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol


@dataclass
class PlanOutcome:
    """How a job ended: ``value`` (what the job returned), or ``error`` (the exception it
    raised), or ``cancelled`` (it never ran)."""

    value: Any = None
    error: BaseException | None = None
    cancelled: bool = False

    @property
    def ok(self) -> bool:
        return self.error is None and not self.cancelled


@dataclass
class PlanJob:
    """One job: ``run()`` makes the value, ``done(outcome)`` is called on the loop's
    thread. :meth:`cancel` before it runs makes its outcome ``cancelled``."""

    run: Callable[[], Any]
    done: Callable[[PlanOutcome], None]
    label: str = "plan"
    _cancelled: threading.Event = field(default_factory=threading.Event, repr=False)

    def cancel(self) -> None:
        self._cancelled.set()

    @property
    def cancelled(self) -> bool:
        return self._cancelled.is_set()

    def execute(self) -> PlanOutcome:
        if self.cancelled:
            return PlanOutcome(cancelled=True)
        try:
            return PlanOutcome(value=self.run())
        except Exception as exc:   # handed to done(): the caller decides what it means
            return PlanOutcome(error=exc)


class Planner(Protocol):
    """Where the vehicle's plans run."""

    def submit(self, job: PlanJob) -> bool:
        """Queue ``job``; False (nothing queued) when the queue is full."""
        ...

    def poll(self) -> int:
        """Call ``done`` of every job finished since the last call (on the caller's
        thread); returns how many."""
        ...

    @property
    def busy(self) -> bool:
        """Whether a job is queued, running, or waiting for :meth:`poll`."""
        ...

    def close(self) -> None: ...


class InlinePlanner:
    """Runs each job at :meth:`submit`; its ``done`` is called by the next :meth:`poll`."""

    def __init__(self, max_jobs: int = 8) -> None:
        self.max_jobs = max_jobs
        self._finished: deque[tuple[PlanJob, PlanOutcome]] = deque()

    def submit(self, job: PlanJob) -> bool:
        if len(self._finished) >= self.max_jobs:
            return False
        self._finished.append((job, job.execute()))
        return True

    def poll(self) -> int:
        n = 0
        while self._finished:
            job, outcome = self._finished.popleft()
            if job.cancelled and outcome.ok:
                outcome = PlanOutcome(cancelled=True)
            job.done(outcome)
            n += 1
        return n

    @property
    def busy(self) -> bool:
        return bool(self._finished)

    def close(self) -> None:
        self._finished.clear()


class ThreadPlanner:
    """One worker thread; at most ``max_jobs`` jobs queued or running.

    Parameters
    ----------
    max_jobs : int
        Bound of the queue (jobs waiting plus the one running); :meth:`submit` refuses more.
    """

    def __init__(self, max_jobs: int = 4) -> None:
        if max_jobs < 1:
            raise ValueError(f"max_jobs: expected >= 1, got {max_jobs!r}")
        self.max_jobs = max_jobs
        # jobs; an Event is set when the worker reaches it; None stops the worker
        self._jobs: queue.Queue[PlanJob | threading.Event | None] = queue.Queue()
        self._finished: deque[tuple[PlanJob, PlanOutcome]] = deque()
        self._pending = 0               # submitted and not yet polled (loop thread only)
        self._thread = threading.Thread(target=self._work, name="planner", daemon=True)
        self._thread.start()

    def submit(self, job: PlanJob) -> bool:
        if self._pending >= self.max_jobs:
            return False
        self._pending += 1
        self._jobs.put(job)
        return True

    def poll(self) -> int:
        n = 0
        while self._finished:        # deque.popleft is atomic: no lock with the worker
            job, outcome = self._finished.popleft()
            self._pending -= 1
            job.done(outcome)
            n += 1
        return n

    @property
    def busy(self) -> bool:
        return self._pending > 0

    def wait_idle(self, timeout_s: float) -> bool:
        """Block until every job submitted so far has run (tests, benchmarks); their
        ``done`` still waits for :meth:`poll`."""
        reached = threading.Event()
        self._jobs.put(reached)
        return reached.wait(timeout_s)

    def close(self) -> None:
        """Cancel the jobs still waiting and stop the worker after the running one."""
        for job in list(self._jobs.queue):
            if isinstance(job, PlanJob):
                job.cancel()
        self._jobs.put(None)

    def _work(self) -> None:
        while True:
            job = self._jobs.get()
            if job is None:
                return
            if isinstance(job, threading.Event):
                job.set()
                continue
            self._finished.append((job, job.execute()))


__all__ = ["InlinePlanner", "PlanJob", "PlanOutcome", "Planner", "ThreadPlanner"]
