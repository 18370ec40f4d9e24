"""Flying a campaign's runs: local worker processes (default) or a Dask cluster.

Both engines fly each run with :func:`experiments.cli.run_experiment` on the run's
argument list (the ``auv-experiment`` code itself) and hand back, batch by batch,
``(key, summary, error)`` triples: ``summary`` the run's ``--json`` object, or ``error``
the message of the exception it raised (a failed run, never a failed campaign).

- Local (:func:`run_local`): ``workers`` processes, each fed one batch at a time over a
  pipe and answering run by run, so the parent knows which run a worker was flying when
  it died. A worker that dies (killed, ``os._exit``, out of memory) is replaced; the run
  it was flying is retried up to ``retries`` times, then recorded as failed with the
  reason; the rest of its batch is flown again.
- Dask (:func:`run_dask`): batches as tasks on an existing ``distributed`` cluster
  (``dask scheduler``, ``dask worker``; the workers need this package). Dask retries a
  task whose worker died on another worker (its ``allowed-failures``); a batch that still
  fails is split into single runs, each tried ``retries`` more times before it is
  recorded as failed.

Results never depend on the engine, the number of workers or which worker flew a run:
every run carries its own seed (:mod:`experiments.campaign.spec`).
"""

from __future__ import annotations

import multiprocessing
import multiprocessing.connection
import os
import signal
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

Item = tuple[str, list[str]]
"""One run to fly: (key, auv-experiment arguments)."""
Result = tuple[str, dict[str, Any] | None, str | None]
"""One flown run: (key, summary or None, error message or None)."""
Runner = Callable[[Sequence[str]], dict[str, Any]]

DEFAULT_RETRIES = 2
PARENT_CHECK_S = 1.0
MAX_WORKERS = 512
MAX_BATCH = 1_000


def default_runner(argv: Sequence[str]) -> dict[str, Any]:
    """``auv-experiment ARGV --json`` in this process (:func:`experiments.cli.run_experiment`)."""
    from experiments.cli import run_experiment
    return run_experiment(argv)


def fly(key: str, argv: Sequence[str], runner: Runner | None = None) -> Result:
    """Fly one run; an exception becomes its error message (type and text)."""
    try:
        return key, (runner or default_runner)(list(argv)), None
    except Exception as exc:  # noqa: BLE001 - any failure of a run is that run's result
        return key, None, f"{type(exc).__name__}: {exc}"


def run_batch(items: list[Item], runner: Runner | None = None) -> list[Result]:
    """Fly a batch of runs one after the other (the Dask task)."""
    return [fly(key, argv, runner) for key, argv in items]


def batches(items: list[Item], size: int) -> list[list[Item]]:
    return [items[i:i + size] for i in range(0, len(items), size)]


def auto_batch(n_runs: int, workers: int) -> int:
    """Runs per batch when not given: about 8 batches per worker, at most 16 runs, so a
    killed campaign loses little and the last batches finish together."""
    return max(1, min(16, n_runs // max(1, 8 * workers)))


def death_reason(exitcode: int | None) -> str:
    if exitcode is None:
        return "worker process lost"
    if exitcode < 0:
        try:
            name = signal.Signals(-exitcode).name
        except ValueError:
            name = f"signal {-exitcode}"
        return f"worker process killed by {name}"
    return f"worker process exited with status {exitcode}"


def _worker(conn: multiprocessing.connection.Connection, runner: Runner | None,
            parent_pid: int) -> None:
    """A local worker: fly batches from ``conn``, answer each run, then 'done'. It stops
    when the pipe closes or when its parent is gone, checked every second while idle and
    before each run of a batch (a forked worker holds copies of the parent's pipe ends, so
    a killed parent closes no pipe)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)   # the parent decides when to stop
    while True:
        try:
            if not conn.poll(PARENT_CHECK_S):
                if os.getppid() != parent_pid:
                    return
                continue
            msg = conn.recv()
        except (EOFError, OSError):
            return
        if msg is None:
            return
        batch_id, items = msg
        try:
            for key, argv in items:
                if os.getppid() != parent_pid:   # the parent is gone: not the rest of it
                    return
                conn.send(("run", batch_id, fly(key, argv, runner)))
            conn.send(("done", batch_id, None))
        except (BrokenPipeError, OSError):   # the parent is gone
            return


@dataclass
class _Slot:
    proc: Any
    conn: multiprocessing.connection.Connection
    batch_id: int | None = None
    items: list[Item] = field(default_factory=list)
    results: list[Result] = field(default_factory=list)


def _context() -> Any:
    # fork: a worker starts in milliseconds with the modules already imported
    methods = multiprocessing.get_all_start_methods()
    return multiprocessing.get_context("fork" if "fork" in methods else "spawn")


def run_local(items: list[Item], workers: int, batch_size: int,
              on_batch: Callable[[list[Result]], None],
              on_run: Callable[[Result], None] | None = None,
              retries: int = DEFAULT_RETRIES, runner: Runner | None = None) -> None:
    """Fly ``items`` on ``workers`` local processes, ``batch_size`` runs per batch.

    ``on_batch`` gets the results of each finished batch (the part of a batch whose
    worker died, too), ``on_run`` each result as it arrives. ``runner`` replaces
    :func:`default_runner` (a module-level function; tests use it to kill workers).
    A run whose worker dies more than ``retries`` times is a failed result naming why.
    """
    if not 1 <= workers <= MAX_WORKERS:
        raise ValueError(f"workers: expected 1..{MAX_WORKERS}, got {workers}")
    ctx = _context()
    queue: deque[list[Item]] = deque(batches(items, batch_size))
    deaths: dict[str, int] = {}
    slots: list[_Slot] = []
    next_id = 0

    def start() -> _Slot:
        parent, child = ctx.Pipe()
        proc = ctx.Process(target=_worker, args=(child, runner, os.getpid()), daemon=True)
        proc.start()
        child.close()
        return _Slot(proc, parent)

    def restart(slot: _Slot) -> None:
        slot.conn.close()
        slot.proc.join(timeout=5)
        if slot.proc.is_alive():
            slot.proc.kill()
            slot.proc.join()
        new = start()
        slot.proc, slot.conn = new.proc, new.conn

    def finish(slot: _Slot) -> None:
        if slot.results:
            on_batch(slot.results)
        slot.batch_id, slot.items, slot.results = None, [], []

    try:
        for _ in range(min(workers, max(1, len(queue)))):
            slots.append(start())
        while queue or any(s.batch_id is not None for s in slots):
            for slot in slots:
                if slot.batch_id is None and queue:
                    if not slot.proc.is_alive():
                        restart(slot)
                    items_ = queue.popleft()
                    try:
                        slot.conn.send((next_id, items_))
                    except OSError:           # died since: the batch never started
                        queue.appendleft(items_)
                        restart(slot)
                        continue
                    slot.items, slot.batch_id, next_id = items_, next_id, next_id + 1
            busy = [s for s in slots if s.batch_id is not None]
            ready = multiprocessing.connection.wait(
                [s.conn for s in busy] + [s.proc.sentinel for s in busy])
            for slot in busy:
                dead = False
                if slot.conn in ready or slot.proc.sentinel in ready:
                    try:
                        while slot.conn.poll():
                            kind, batch_id, result = slot.conn.recv()
                            if kind == "run":
                                slot.results.append(result)
                                if on_run is not None:
                                    on_run(result)
                            elif kind == "done":
                                finish(slot)
                                break
                    except (EOFError, OSError):
                        dead = True
                if slot.batch_id is not None and (dead or not slot.proc.is_alive()):
                    _on_death(slot, queue, deaths, retries, on_run)
                    finish(slot)
                    restart(slot)
    finally:
        for slot in slots:
            try:
                slot.conn.send(None)
            except OSError:
                pass
        for slot in slots:
            slot.proc.join(timeout=5)
            if slot.proc.is_alive():
                slot.proc.kill()
                slot.proc.join()
            slot.conn.close()


def _on_death(slot: _Slot, queue: deque[list[Item]], deaths: dict[str, int], retries: int,
              on_run: Callable[[Result], None] | None) -> None:
    """A worker died during ``slot``'s batch: charge the run it was flying, requeue the
    rest (first, so they are not starved)."""
    slot.proc.join(timeout=5)
    reason = death_reason(slot.proc.exitcode)
    done = {r[0] for r in slot.results}
    left = [it for it in slot.items if it[0] not in done]
    if not left:
        return
    key, _ = left[0]
    deaths[key] = deaths.get(key, 0) + 1
    rest = left[1:]
    if deaths[key] > retries:
        result: Result = (key, None, f"{reason} while flying this run, "
                                     f"{deaths[key]} times (retried {retries})")
        slot.results.append(result)
        if on_run is not None:
            on_run(result)
    else:
        rest = [left[0], *rest]
    if rest:
        queue.appendleft(rest)


def run_dask(items: list[Item], address: str, batch_size: int,
             on_batch: Callable[[list[Result]], None], retries: int = DEFAULT_RETRIES,
             timeout_s: float = 30.0) -> None:
    """Fly ``items`` on the Dask cluster at ``address`` (``tcp://HOST:PORT``), batches of
    ``batch_size`` runs as tasks; ``on_batch`` gets each finished batch's results.

    Raises
    ------
    OSError
        No scheduler answered at ``address`` within ``timeout_s``.
    """
    from distributed import Client, as_completed

    try:
        client = Client(address, timeout=timeout_s, set_as_default=False)
    except (OSError, TimeoutError) as exc:
        raise OSError(f"no Dask scheduler at {address}: {exc}") from None
    tries: dict[str, int] = {}
    try:
        futures = {}
        for batch in batches(items, batch_size):
            futures[client.submit(run_batch, batch, pure=False)] = batch
        pending = as_completed(list(futures), loop=client.loop)
        for fut in pending:
            batch = futures.pop(fut)
            try:
                results = fut.result()
            except Exception as exc:  # noqa: BLE001 - a lost worker, not the run's error
                if len(batch) > 1:
                    for item in batch:
                        f = client.submit(run_batch, [item], pure=False)
                        futures[f] = [item]
                        pending.add(f)
                    continue
                key = batch[0][0]
                tries[key] = tries.get(key, 0) + 1
                if tries[key] > retries:
                    on_batch([(key, None, f"Dask task failed {tries[key]} times (retried "
                                          f"{retries}): {type(exc).__name__}: {exc}")])
                else:
                    f = client.submit(run_batch, batch, pure=False)
                    futures[f] = batch
                    pending.add(f)
                continue
            on_batch(results)
    finally:
        client.close()


def cpu_count() -> int:
    """The cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1
