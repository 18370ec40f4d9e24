"""A campaign directory: the manifest and the Parquet part files of its runs.

    DIR/manifest.json          the spec, its SHA-256, package version and git commit of
                               each session that ran it
    DIR/runs/part-*.parquet    one file per finished batch of runs, one row per run
    DIR/.lock                  held while a campaign runs (one at a time per directory)

A part file is written to a hidden temporary name, flushed to disk and renamed into
place, so a campaign killed at any moment leaves only whole part files: the runs in
flight are lost, nothing else, and the next ``auv-campaign run`` of the same spec
computes only the runs whose keys are in no part file.

Columns of a row (:func:`make_row`):

- ``key``, ``index``, ``condition``, ``label`` (the sweep values), ``sample``, ``seed``,
  ``status`` ("ok" or "failed"), ``error`` (a failed run's message), ``argv`` (the
  ``auv-experiment`` arguments, a JSON list);
- every resolved input: ``opt_OPTION`` (``opt_position_sigma``; an option of several values
  one column per component, ``opt_current_speed``, ``opt_current_direction``) and
  ``scale_NAME`` for each ``--plant-scale`` factor; seeds drawn for ``*_seed`` options
  are ``opt_sensor_seed`` ...;
- every key of the run's ``auv-experiment --json`` summary under its own name (a mapping
  or list, e.g. ``items``, ``law_events``, ``current``, as a JSON string), and
  ``items_reached`` / ``items_total`` of a mission.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import os
import subprocess
from collections.abc import Iterator
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from autopilot.validation import ParameterError
from experiments.campaign.spec import (
    SCALE_OPTION,
    Run,
    Spec,
    components,
    options,
    spec_difference,
)

FORMAT = 1
RUN_COLUMNS = ("key", "index", "condition", "label", "sample", "seed", "status", "error",
               "argv")
TEXT_COLUMNS = ("key", "label", "status", "error", "argv")
STRING_KEYS = ("scheme", "reference", "disturbance", "vehicle", "message", "law_failure",
               "on_law_failure", "fail_status", "mission", "mission_file", "plant")
BOOL_KEYS = ("ok", "all_reached", "mission_ok", "current_compensation")
INT_KEYS = ("plan_iterations", "items_reached", "items_total", "index", "condition",
            "sample", "seed")
JSON_KEYS = ("items", "law_events", "current", "sensors", "plant_scale",
             "current_compensation_gains", "nav_params", "navigation_error",
             "navigation_status", "argv")
"""Summary keys of a known type: a column whose values are all None in one part file
still gets its type (numbers otherwise are float64)."""


def make_row(run: Run, summary: dict[str, Any] | None, error: str | None) -> dict[str, Any]:
    """The Parquet row of one run: its identity, inputs, and summary or error."""
    row: dict[str, Any] = {
        "key": run.key, "index": run.index, "condition": run.condition, "label": run.label,
        "sample": run.sample, "seed": run.seed,
        "status": "ok" if error is None else "failed", "error": error,
        "argv": json.dumps(list(run.argv))}
    acts = options()
    for dest, value in run.options.items():
        act = acts[dest]
        conv = act.type if callable(act.type) and act.type in (int, float) else None
        if dest == SCALE_OPTION:
            for name, factor in value.items():
                row[f"scale_{name}"] = float(factor)
        elif isinstance(act.nargs, int):
            for (_, short), v in zip(components(act), value, strict=True):
                row[f"opt_{dest}_{short}"] = conv(v) if conv else v
        else:
            row[f"opt_{dest}"] = conv(value) if conv else value
    if summary is not None:
        for k, v in summary.items():
            name = k if k not in row else f"m_{k}"
            row[name] = json.dumps(v) if isinstance(v, (dict, list)) else v
        items = summary.get("items")
        if isinstance(items, list):
            row["items_reached"] = sum(1 for it in items if it.get("reached"))
            row["items_total"] = len(items)
    return row


def summary_of(row: dict[str, Any]) -> dict[str, Any]:
    """The metric columns of a row back as a summary mapping (JSON columns decoded; the
    run's identity and inputs left out; None where the run had no such key)."""
    out = {}
    for k, v in row.items():
        if k in RUN_COLUMNS or k.startswith(("opt_", "scale_")) or k in ("items_reached",
                                                                          "items_total"):
            continue
        name = k[2:] if k.startswith("m_") else k
        out[name] = json.loads(v) if name in JSON_KEYS and isinstance(v, str) else v
    return out


def _type_of(name: str, values: list[Any]) -> pa.DataType:
    base = name[2:] if name.startswith("m_") else name
    if base in JSON_KEYS or base in STRING_KEYS or name in TEXT_COLUMNS:
        return pa.string()
    if base in BOOL_KEYS:
        return pa.bool_()
    if base in INT_KEYS:
        return pa.int64()
    present = [v for v in values if v is not None]
    if not present:
        return pa.float64()
    if all(isinstance(v, bool) for v in present):
        return pa.bool_()
    if all(isinstance(v, int) and not isinstance(v, bool) for v in present) \
            and name.startswith("opt_"):
        return pa.int64()
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in present):
        return pa.float64()
    return pa.string()


def table_of(rows: list[dict[str, Any]]) -> pa.Table:
    """Rows as a table with the column types of :func:`_type_of` (identity columns first)."""
    names: list[str] = list(RUN_COLUMNS)
    for r in rows:
        names += [k for k in r if k not in names]
    cols = {}
    for n in names:
        values = [r.get(n) for r in rows]
        typ = _type_of(n, values)
        if typ == pa.float64():
            values = [None if v is None else float(v) for v in values]
        elif typ == pa.string():
            values = [None if v is None else (v if isinstance(v, str) else json.dumps(v))
                      for v in values]
        cols[n] = pa.array(values, type=typ)
    return pa.table(cols)


def package_version() -> str:
    try:
        return metadata.version("remus-tsmc-sitl")
    except metadata.PackageNotFoundError:
        return "unknown"


def git_commit() -> str | None:
    """The commit of the checkout the code runs from (with ``+dirty`` if it has changes),
    or None outside a git checkout."""
    here = Path(__file__).resolve().parent
    try:
        head = subprocess.run(["git", "-C", str(here), "rev-parse", "HEAD"],
                              capture_output=True, text=True, timeout=10)
        if head.returncode != 0:
            return None
        dirty = subprocess.run(["git", "-C", str(here), "status", "--porcelain",
                                "--untracked-files=no"], capture_output=True, text=True,
                               timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    return head.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")


class Store:
    """The files of one campaign directory (module docstring)."""

    def __init__(self, root: Path) -> None:
        self.root = Path(root)
        self.manifest_path = self.root / "manifest.json"
        self.runs_dir = self.root / "runs"

    def manifest(self) -> dict[str, Any]:
        """The manifest. Raises ParameterError if there is none or it is unreadable."""
        try:
            return json.loads(self.manifest_path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise ParameterError(f"{self.manifest_path}: no campaign manifest ({exc})") \
                from None

    def open(self, spec: Spec) -> dict[str, Any]:
        """Create the directory for ``spec`` or check that it holds the same spec, and
        add this session (time, package version, commit) to the manifest. Call it holding
        :meth:`lock`: it removes the temporary files a killed campaign left.

        Raises
        ------
        ParameterError
            The directory holds another campaign or a different spec (the differences
            named), or files that are not a campaign's.
        """
        self.runs_dir.mkdir(parents=True, exist_ok=True)
        # left by a killed writer (the caller holds the lock: no writer is alive)
        for tmp in [*self.runs_dir.glob(".part-*.tmp"), *self.root.glob(".manifest.json.*.tmp")]:
            tmp.unlink()
        session = {"started_utc": datetime.now(UTC).isoformat(timespec="seconds"),
                   "package_version": package_version(), "git_commit": git_commit()}
        if self.manifest_path.exists():
            m = self.manifest()
            if m.get("spec_sha256") != spec.digest:
                diff = spec_difference(m.get("spec"), spec.data)
                raise ParameterError(
                    f"{self.root}: holds another spec (sha256 {str(m.get('spec_sha256'))[:12]}"
                    f", this one {spec.digest[:12]}); differences: {'; '.join(diff)}. "
                    "Use another --out directory, or the spec it was made with.")
            m.setdefault("sessions", []).append(session)
        else:
            if any(self.runs_dir.iterdir()):
                raise ParameterError(f"{self.runs_dir}: has files but no manifest")
            m = {"format": FORMAT, "name": spec.name, "spec": spec.data,
                 "spec_sha256": spec.digest, "runs": spec.n_runs,
                 "package_version": session["package_version"],
                 "git_commit": session["git_commit"], "sessions": [session]}
        _write_atomic(self.manifest_path, (json.dumps(m, indent=1) + "\n").encode())
        return m

    @contextlib.contextmanager
    def lock(self) -> Iterator[None]:
        """Hold the directory's lock (one campaign at a time). Raises ParameterError if
        another process holds it."""
        self.root.mkdir(parents=True, exist_ok=True)
        with open(self.root / ".lock", "a+") as fh:
            try:
                fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                raise ParameterError(f"{self.root}: another auv-campaign is running in "
                                     "this directory") from None
            try:
                yield
            finally:
                fcntl.flock(fh, fcntl.LOCK_UN)

    def parts(self) -> list[Path]:
        return sorted(self.runs_dir.glob("part-*.parquet")) if self.runs_dir.is_dir() else []

    def done_keys(self) -> set[str]:
        """Keys of the runs already in a part file."""
        keys: set[str] = set()
        for p in self.parts():
            keys.update(pq.read_table(p, columns=["key"]).column("key").to_pylist())
        return keys

    def write_part(self, rows: list[dict[str, Any]]) -> Path:
        """Write rows as one part file, atomically (temporary name, fsync, rename)."""
        if not rows:
            raise ValueError("no rows")
        digest = hashlib.sha256("".join(sorted(r["key"] for r in rows)).encode()).hexdigest()
        first = min(r["index"] for r in rows)
        path = self.runs_dir / f"part-{first:07d}-{digest[:12]}.parquet"
        buf = pa.BufferOutputStream()
        pq.write_table(table_of(rows), buf)
        _write_atomic(path, buf.getvalue().to_pybytes())
        return path

    def table(self) -> pa.Table:
        """Every row, by run index (a key in two part files counted once)."""
        tables = [pq.read_table(p) for p in self.parts()]
        if not tables:
            return pa.table({c: pa.array([], type=_type_of(c, [])) for c in RUN_COLUMNS})
        t = pa.concat_tables(tables, promote_options="permissive")
        t = t.take(pc.sort_indices(t, [("index", "ascending")]))
        keys = t.column("key").to_pylist()
        first: dict[str, int] = {}
        for i, k in enumerate(keys):
            first.setdefault(k, i)
        keep = sorted(first.values())
        return t.take(pa.array(keep, type=pa.int64())) if len(keep) < len(keys) else t

    def rows(self) -> list[dict[str, Any]]:
        """Every row as a mapping, by run index."""
        return self.table().to_pylist()


def _write_atomic(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)
    dir_fd = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(dir_fd)
    finally:
        os.close(dir_fd)
