"""Planning beside the control loop: a bounded queue of plan jobs and their answers.

Plans (mission start, set current, LOITER, GUIDED, re-plans after a parameter change, the
trial plan of a mission upload) take from milliseconds to about a second (the planner's
budget, :mod:`autopilot.guidance`); the 200 Hz loop must not wait for them. A job is a
function of immutable inputs (the mission, the limits, a state, a time) that returns a
value or raises; its ``done`` callback gets a :class:`PlanOutcome` on the thread that calls
:meth:`Planner.poll`, the control loop's, so that only the loop touches the vehicle.

- :class:`ProcessPlanner` (the process shell's): a worker *process* and a queue of at most
  ``max_jobs`` jobs (picklable: ``functools.partial`` of module functions). A worker
  thread shares the interpreter with the loop: the loop then waits for it up to Python's
  switch interval (5 ms, a whole control period) and through every single call that holds
  it (before the reference made its rows lazily, one ``tolist`` of a 200-waypoint plan held
  it 83 ms; LAPACK's banded solve through f2py holds it too). Measured on a 14 000-segment
  go-to (near the planner's budget): on a thread the loop woke up to 5.1 ms late; from the
  process its only cost is unpickling the answer, 0.9 - 3.4 ms, on a reader thread
  (``benchmarks/bench_plan_loop.py`` measures the loop while plans are made). A process
  also bounds what a plan can do to the vehicle: a job not answered within ``timeout_s``
  restarts the worker and fails with that reason.
- :class:`ThreadPlanner`: the same on a thread (jobs need not be picklable; tests).
- :class:`InlinePlanner` (tests, sans-IO use): runs a job when it is submitted and hands
  its outcome to the next :meth:`poll`, so a core driven step by step sees the same order
  of events as with a worker, deterministically.

How the vehicle keeps lockstep deterministic while a plan runs is in
:mod:`autopilot.vehicle.core` (it holds the answer of the step the plan is for).
"""

from __future__ import annotations

import multiprocessing
import queue
import signal
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from multiprocessing.connection import Connection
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


def _deliver(finished: deque[tuple[PlanJob, PlanOutcome]]) -> int:
    """Call ``done`` of every finished job, oldest first (a cancelled job's plan is
    reported as cancelled, not delivered); returns how many."""
    n = 0
    while finished:
        job, outcome = finished.popleft()
        if job.cancelled and outcome.ok:
            outcome = PlanOutcome(cancelled=True)
        job.done(outcome)
        n += 1
    return n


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
        return _deliver(self._finished)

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


_EXPIRY_CHECK_S = 0.1      # how often poll() checks the worker's health and the timeout


class ProcessPlanner:
    """One worker process; at most ``max_jobs`` jobs queued or running (see the module).

    Parameters
    ----------
    max_jobs : int
        Bound of the queue (jobs waiting plus the one running); :meth:`submit` refuses more.
    timeout_s : float
        A job not answered this long after it was submitted fails, and the worker is
        restarted (the jobs queued behind it fail too, with that reason).
    warm_up : callable, optional
        Run by the worker when it starts (picklable; e.g. a small plan, which imports the
        planner and fills its caches), so that the first plan a ground station waits for
        is not slow: an upload's MISSION_ACK must come within about 1.5 s.
    ready_timeout_s : float
        The constructor waits this long for the worker to be started and warmed up.
    """

    def __init__(self, max_jobs: int = 4, timeout_s: float = 60.0,
                 warm_up: Callable[[], Any] | None = None,
                 ready_timeout_s: float = 60.0) -> None:
        if max_jobs < 1:
            raise ValueError(f"max_jobs: expected >= 1, got {max_jobs!r}")
        self.max_jobs = max_jobs
        self.timeout_s = timeout_s
        self.warm_up = warm_up
        self.ready_timeout_s = ready_timeout_s
        self._ctx = multiprocessing.get_context("spawn")
        self._finished: deque[tuple[PlanJob, PlanOutcome]] = deque()
        self._waiting: dict[int, tuple[PlanJob, float]] = {}   # id -> (job, submitted at)
        self._lock = threading.Lock()
        self._answered = threading.Condition(self._lock)
        self._next_id = 0
        self._next_expiry_check = 0.0
        self._start()

    def _start(self) -> None:
        jobs_rx, jobs_tx = self._ctx.Pipe(duplex=False)
        results_rx, results_tx = self._ctx.Pipe(duplex=False)
        self._proc = self._ctx.Process(target=_worker_main,
                                       args=(jobs_rx, results_tx, self.warm_up),
                                       name="auv-autopilot-planner", daemon=True)
        self._proc.start()
        jobs_rx.close()
        results_tx.close()
        # The worker says "ready" once started and warmed up (its first message).
        if results_rx.poll(self.ready_timeout_s):
            try:
                results_rx.recv()
            except (EOFError, OSError):
                pass
        self._outbox: queue.Queue[tuple[int, Any] | None] = queue.Queue()
        # Sending and receiving on threads: a full pipe must never block the loop.
        self._sender = threading.Thread(target=self._send_loop, args=(jobs_tx, self._outbox),
                                        name="planner-send", daemon=True)
        self._reader = threading.Thread(target=self._read_loop, args=(results_rx,),
                                        name="planner-read", daemon=True)
        self._sender.start()
        self._reader.start()

    def submit(self, job: PlanJob) -> bool:
        with self._lock:
            if len(self._waiting) >= self.max_jobs:
                return False
            self._next_id += 1
            job_id = self._next_id
            self._waiting[job_id] = (job, time.monotonic())
        self._outbox.put((job_id, job.run))
        return True

    def poll(self) -> int:
        if not self._finished and not self._waiting:
            return 0                # the common case, at every control step: nothing to do
        now = time.monotonic()
        if now >= self._next_expiry_check:
            self._next_expiry_check = now + _EXPIRY_CHECK_S
            self._expire()
        return _deliver(self._finished)

    @property
    def busy(self) -> bool:
        return bool(self._waiting) or bool(self._finished)

    def wait_idle(self, timeout_s: float) -> bool:
        """Block until every job submitted so far is answered (tests, benchmarks); their
        ``done`` still waits for :meth:`poll`."""
        deadline = time.monotonic() + timeout_s
        with self._answered:
            while self._waiting:
                left = deadline - time.monotonic()
                if left <= 0 or not self._proc.is_alive():
                    return False
                self._answered.wait(min(left, 0.1))
        return True

    def close(self) -> None:
        """Stop the worker (the job it runs is abandoned; queued jobs are not answered)."""
        self._outbox.put(None)
        self._proc.join(1.0)
        if self._proc.is_alive():
            self._proc.terminate()
            self._proc.join(1.0)

    # -- threads -----------------------------------------------------------------------------
    def _send_loop(self, conn: Connection, outbox: queue.Queue) -> None:
        while (item := outbox.get()) is not None:
            job_id, run = item
            with self._lock:
                entry = self._waiting.get(job_id)
            if entry is None:
                continue
            if entry[0].cancelled:          # superseded while it waited: not run
                self._answer(job_id, PlanOutcome(cancelled=True))
                continue
            try:
                conn.send(item)
            except Exception as exc:      # unpicklable job, or the worker is gone
                self._answer(job_id, PlanOutcome(error=RuntimeError(
                    f"plan not sent to the planner process: {type(exc).__name__}: {exc}")))
                if isinstance(exc, OSError):
                    return
        try:
            conn.send(None)
            conn.close()
        except OSError:
            pass

    def _read_loop(self, conn: Connection) -> None:
        while True:
            try:
                job_id, outcome = conn.recv()
            except (EOFError, OSError):
                return
            except Exception as exc:      # an answer that does not unpickle
                self._fail_all(f"planner answer unreadable: {type(exc).__name__}: {exc}")
                continue
            self._answer(job_id, outcome)

    def _answer(self, job_id: int, outcome: PlanOutcome) -> None:
        with self._answered:
            entry = self._waiting.pop(job_id, None)
            if entry is not None:
                self._finished.append((entry[0], outcome))
            self._answered.notify_all()

    def _fail_all(self, why: str) -> None:
        with self._answered:
            for job, _ in self._waiting.values():
                self._finished.append((job, PlanOutcome(error=RuntimeError(why))))
            self._waiting.clear()
            self._answered.notify_all()

    def _expire(self) -> None:
        """Restart the worker if the oldest job is overdue (or the worker died)."""
        with self._lock:
            oldest = min((t for _, t in self._waiting.values()), default=None)
        alive = self._proc.is_alive()
        if oldest is None and alive:
            return
        if alive and oldest is not None and time.monotonic() - oldest < self.timeout_s:
            return
        why = (f"plan not made within {self.timeout_s:g} s: planner restarted" if alive
               else f"planner process exited ({self._proc.exitcode}): restarted")
        self._outbox.put(None)
        self._proc.terminate()
        self._proc.join(1.0)
        self._fail_all(why)
        self._start()


def _worker_main(jobs: Connection, results: Connection,
                 warm_up: Callable[[], Any] | None) -> None:
    """The planner process: run ``warm_up``, say ready, then run each job received and
    send back its outcome; stop at None or when the vehicle process is gone (end of
    file)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)     # the vehicle decides when to stop
    if warm_up is not None:
        try:
            warm_up()
        except Exception:           # a failed warm-up only costs the first plan time
            pass
    results.send("ready")
    while True:
        try:
            item = jobs.recv()
        except (EOFError, OSError):
            return
        if item is None:
            return
        job_id, run = item
        try:
            outcome = PlanOutcome(value=run())
        except Exception as exc:
            outcome = PlanOutcome(error=exc)
        try:
            results.send((job_id, outcome))
        except (EOFError, OSError):
            return
        except Exception as exc:    # the value or the exception does not pickle
            results.send((job_id, PlanOutcome(error=RuntimeError(
                f"planner answer not sendable: {type(exc).__name__}: {exc}"))))


__all__ = ["InlinePlanner", "PlanJob", "PlanOutcome", "Planner", "ProcessPlanner",
           "ThreadPlanner"]
