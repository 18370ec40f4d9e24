"""`auv-campaign`: seeded Monte Carlo and sweeps of `auv-experiment` runs.

    auv-campaign run campaigns/example.yaml --out out/example            # all local cores
    auv-campaign run campaigns/example.yaml --out out/example --workers 1
    auv-campaign run campaigns/example.yaml --out out/example --scheduler tcp://10.0.0.5:8786
    auv-campaign rerun out/example KEY --csv run.csv --plots figs/
    auv-campaign report out/example

``run`` flies every run of the spec that is not yet in DIR (a killed campaign resumes
where it stopped; a changed spec in DIR is refused with the differences named) and writes
one Parquet row per run. ``rerun`` flies one run alone, prints the ``auv-experiment``
command line that does the same and whether its metrics equal the stored row's. ``report``
writes DIR/report/REPORT.md with PNG figures.

Exit status: 0 done (run: every run recorded, none failed; rerun: the row reproduced);
1 run: some runs failed (recorded with their messages), rerun: the metrics differ;
2 bad input.
"""

from __future__ import annotations

import argparse
import json
import shlex
import signal
import sys
import threading
import time
from pathlib import Path
from typing import Any

from autopilot.validation import ParameterError
from experiments.campaign import engine
from experiments.campaign.spec import Run, load_spec
from experiments.campaign.store import JSON_KEYS, Store, make_row, summary_of
from experiments.progressbar import ProgressBar


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="auv-campaign", description=__doc__.split("\n")[0],
                                 epilog=__doc__.split("\n\n", 2)[2],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="fly the runs of a spec not yet in DIR")
    run.add_argument("spec", type=Path, help="campaign spec (YAML; docs/campaigns.md)")
    run.add_argument("--out", type=Path, required=True, metavar="DIR",
                     help="campaign directory (created; an existing one resumes)")
    run.add_argument("--workers", type=int, default=None, metavar="N",
                     help=f"local worker processes (default: every core, "
                          f"{engine.cpu_count()} here; at most {engine.MAX_WORKERS})")
    run.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                     help="run on this Dask distributed scheduler instead")
    run.add_argument("--connect-timeout", type=float, default=30.0, metavar="S",
                     help="with --scheduler: give up when it does not answer within S s "
                          "(default 30, at most 600)")
    run.add_argument("--batch-size", type=int, default=None, metavar="N",
                     help="runs per batch: per task and per part file (default: about 8 "
                          f"batches per worker, at most 16 runs; at most {engine.MAX_BATCH})")
    run.add_argument("--retries", type=int, default=engine.DEFAULT_RETRIES, metavar="N",
                     help="retries of a run whose worker died, then it is recorded failed "
                          f"(default {engine.DEFAULT_RETRIES}, at most 10)")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    rerun = sub.add_parser("rerun", help="fly one run of DIR alone")
    rerun.add_argument("dir", type=Path, metavar="DIR")
    rerun.add_argument("key", metavar="KEY", help="the run's key (column 'key')")
    rerun.add_argument("--csv", type=Path, default=None, metavar="PATH",
                       help="write its time series")
    rerun.add_argument("--plots", type=Path, default=None, metavar="DIR",
                       help="write its figures")
    rerun.add_argument("--json", action="store_true", help="print its summary as JSON")
    rep = sub.add_parser("report", help="Markdown and PNG statistics of DIR")
    rep.add_argument("dir", type=Path, metavar="DIR")
    rep.add_argument("--out", type=Path, default=None, metavar="DIR",
                     help="where to write REPORT.md and the figures (default DIR/report)")
    rep.add_argument("--complete-draws", action="store_true",
                     help="only the draws every condition has flown (a campaign stopped "
                          "early: the same draws in every condition)")
    return ap


def _fmt_s(s: float) -> str:
    s = max(0.0, s)
    return f"{int(s // 3600)}h{int(s % 3600 // 60):02d}m" if s >= 3600 else \
        f"{int(s // 60)}m{int(s % 60):02d}s"


class Progress:
    """Runs done and failed, rate and time left, on a :class:`ProgressBar` (stderr)."""

    def __init__(self, total: int, already: int, quiet: bool) -> None:
        self.total, self.already = total, already
        self.done = self.failed = 0
        self.t0 = time.monotonic()
        self.bar = None if quiet else ProgressBar(total, "campaign")
        self._last = 0.0

    def add(self, n: int, failed: int, force: bool = False) -> None:
        self.done += n
        self.failed += failed
        now = time.monotonic()
        if self.bar is None or (not force and now - self._last < 0.5):
            return
        self._last = now
        rate = self.done / max(now - self.t0, 1e-9)
        left = self.total - self.already - self.done
        eta = _fmt_s(left / rate) if rate > 0 and left > 0 else "-"
        self.bar.update(self.already + self.done,
                        f"{self.already + self.done}/{self.total} runs, {self.failed} failed, "
                        f"{rate:.2f} runs/s, {eta} left")


def flight_order(runs: list[Run]) -> list[Run]:
    """The runs in the order they are flown: sample by sample (every condition of draw 0,
    then of draw 1, ...), so a campaign stopped early holds complete paired draws for the
    report, and the rate and time left are measured over a mix of every condition. Rows do
    not depend on the order (each run has its own seed)."""
    return sorted(runs, key=lambda r: (r.sample, r.condition, r.index))


def run_campaign(spec_path: Path, out: Path, workers: int | None = None,
                 scheduler: str | None = None, batch_size: int | None = None,
                 retries: int = engine.DEFAULT_RETRIES, quiet: bool = False,
                 runner: engine.Runner | None = None,
                 connect_timeout_s: float = 30.0) -> tuple[int, int]:
    """Fly the runs of the spec at ``spec_path`` that are not yet in ``out`` and return
    (runs in the campaign, failed runs recorded). ``runner``: local engine only, in place of
    ``auv-experiment``'s (tests). Raises ParameterError (bad spec or arguments, another spec
    in ``out``) or OSError (no scheduler)."""
    if workers is not None and not 1 <= workers <= engine.MAX_WORKERS:
        raise ParameterError(f"--workers: expected 1..{engine.MAX_WORKERS}, got {workers}")
    if batch_size is not None and not 1 <= batch_size <= engine.MAX_BATCH:
        raise ParameterError(f"--batch-size: expected 1..{engine.MAX_BATCH}, got {batch_size}")
    if not 0 <= retries <= 10:
        raise ParameterError(f"--retries: expected 0..10, got {retries}")
    if not 0 < connect_timeout_s <= 600:
        raise ParameterError(f"--connect-timeout: expected (0, 600] s, got {connect_timeout_s}")
    spec = load_spec(spec_path)
    runs = spec.runs()
    store = Store(out)
    with store.lock():
        store.open(spec)
        done = store.done_keys()
        todo = flight_order([r for r in runs if r.key not in done])
        by_key = {r.key: r for r in todo}
        n_workers = workers or engine.cpu_count()
        size = batch_size or engine.auto_batch(len(todo), n_workers)
        where = f"Dask at {scheduler}" if scheduler else f"{n_workers} local workers"
        if not quiet:
            print(f"auv-campaign: {spec.name}: {len(runs)} runs, {len(runs) - len(todo)} in "
                  f"{out} already, {len(todo)} to fly on {where}, {size} per batch",
                  file=sys.stderr)
        progress = Progress(len(runs), len(runs) - len(todo), quiet)

        def on_batch(results: list[engine.Result]) -> None:
            store.write_part([make_row(by_key[k], s, e) for k, s, e in results])
            if scheduler:
                progress.add(len(results), sum(1 for _, _, e in results if e is not None))

        def on_run(result: engine.Result) -> None:
            progress.add(1, 1 if result[2] is not None else 0)

        items = [(r.key, list(r.argv)) for r in todo]
        if items and scheduler:
            engine.run_dask(items, scheduler, size, on_batch, retries, connect_timeout_s)
        elif items:
            engine.run_local(items, n_workers, size, on_batch, on_run, retries, runner)
        progress.add(0, 0, force=True)
        if progress.bar is not None:
            progress.bar.__exit__()
    n_failed = sum(1 for r in store.rows() if r["status"] != "ok")
    if not quiet:
        print(f"auv-campaign: {spec.name}: {len(runs)} runs in {out}, {n_failed} failed "
              f"({progress.failed} in this session)", file=sys.stderr)
    return len(runs), n_failed


def cmd_run(args: argparse.Namespace) -> int:
    _, n_failed = run_campaign(args.spec, args.out, args.workers, args.scheduler,
                               args.batch_size, args.retries, args.quiet,
                               connect_timeout_s=args.connect_timeout)
    return 1 if n_failed else 0


def find_row(store: Store, key: str) -> dict[str, Any]:
    rows = [r for r in store.rows() if r["key"] == key]
    if not rows:
        raise ParameterError(f"{store.root}: no run with key {key!r}")
    return rows[0]


def experiment_command(argv: list[str] | tuple[str, ...]) -> str:
    """The ``auv-experiment`` command line of a run's arguments."""
    return "auv-experiment " + shlex.join(argv)


def compare(row: dict[str, Any], summary: dict[str, Any]) -> list[str]:
    """Keys where a stored row and a summary differ (exactly; None for a key missing)."""
    stored = summary_of(row)
    # a JSON column comes back as lists where the summary may hold tuples
    flown = {k: json.loads(json.dumps(v)) if k in JSON_KEYS else v for k, v in summary.items()}
    return sorted(k for k in set(stored) | set(flown) if stored.get(k) != flown.get(k))


def cmd_rerun(args: argparse.Namespace) -> int:
    from experiments.cli import run_experiment
    store = Store(args.dir)
    row = find_row(store, args.key)
    argv = json.loads(row["argv"])
    extra = ([] if args.csv is None else ["--csv", str(args.csv)]) + \
        ([] if args.plots is None else ["--plots", str(args.plots)])
    print(experiment_command(argv + extra + ["--json"]))
    if row["status"] != "ok":
        print(f"auv-campaign: the stored run failed: {row['error']}", file=sys.stderr)
    summary = run_experiment(argv + extra)
    if args.json:
        print(json.dumps(summary))
    if row["status"] != "ok":
        return 1
    diff = compare(row, summary)
    if diff:
        print(f"auv-campaign: the rerun differs from the stored row in {diff}",
              file=sys.stderr)
        return 1
    print(f"auv-campaign: run {args.key}: every metric equals the stored row's",
          file=sys.stderr)
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    from experiments.campaign.report import write_report
    store = Store(args.dir)
    out = write_report(store, args.out or args.dir / "report",
                       complete_draws=args.complete_draws)
    print(f"wrote {out}")
    return 0


def _terminate(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt     # SIGTERM stops a campaign as Ctrl-C does: workers stopped


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    previous = None
    if args.command == "run" and threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        if args.command == "run":
            return cmd_run(args)
        if args.command == "rerun":
            return cmd_rerun(args)
        return cmd_report(args)
    except (ParameterError, OSError) as exc:
        print(f"auv-campaign: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("auv-campaign: interrupted; the same command resumes", file=sys.stderr)
        return 130
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    sys.exit(main())
