"""Parameters and mission kept across restarts: ``auv-autopilot --state-dir DIR``.

Two files in ``DIR``, each versioned JSON with a ``kind`` field (so a file of another
program, or the other file under this name, is recognised as foreign):

``params.json``::

    {"kind": "auv-autopilot.params", "version": 1, "saved_utc": "2025-01-01T12:00:00Z",
     "params": {"TSMC_W1": 0.8, "GUID_CRUISE": 1.2}}

the parameters whose values differ from the command line's (so a parameter nobody set
follows the command line and the defaults of the version that runs); at start they are
set over the command line's values, each validated as a PARAM_SET is.

``mission.json``::

    {"kind": "auv-autopilot.mission", "version": 1, "saved_utc": "...",
     "items": [{"seq": 0, "frame": 6, "command": 16, "current": 0, "autocontinue": 1,
                "param1": 0.0, "param2": 2.0, "param3": 0.0, "param4": "nan",
                "x": 415265000, "y": -706731000, "z": 0.0, "mission_type": 0}, ...]}

the accepted mission, item by item as uploaded (MISSION_ITEM_INT's fields; a non-finite
float is the string "nan", "inf" or "-inf", JSON having none). An empty list: no mission.
At start it is validated as an upload is (mission model, trial plan) and put in force; the
vehicle starts disarmed, in STANDBY, whatever it did before.

Writes happen whenever either changes, beside the control loop (a writer thread; only the
latest content of each file is written if several changes queue up), atomically: a
temporary file in ``DIR``, flushed and fsync'ed, renamed over the file, and ``DIR``
fsync'ed, so that a crash or a power cut leaves the old file or the new one, never a part.

A file that cannot be read (not JSON, wrong kind or version, a bad field), or whose
contents are refused (a parameter out of range, a mission the vehicle cannot fly), is moved
aside to ``<name>.corrupt-<UTC time>`` with a message saying why, and the vehicle starts
with the command line's parameters, or no mission.
"""

from __future__ import annotations

import json
import math
import os
import queue
import threading
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, Protocol

from autopilot.mission.protocol import MissionItem, MissionRefused, describe_result
from autopilot.vehicle.param_protocol import ParamProtocol
from autopilot.vehicle.settings import AutopilotSettings

VERSION = 1
PARAMS_KIND = "auv-autopilot.params"
MISSION_KIND = "auv-autopilot.mission"
PARAMS_FILE = "params.json"
MISSION_FILE = "mission.json"
_ITEM_INTS = ("seq", "frame", "command", "current", "autocontinue", "x", "y", "mission_type")
_ITEM_FLOATS = ("param1", "param2", "param3", "param4", "z")


class StateFileError(ValueError):
    """A state file that cannot be used; the message says which and why."""


def _utc_stamp() -> str:
    return time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())


def _float_out(x: float) -> float | str:
    return x if math.isfinite(x) else ("nan" if math.isnan(x) else ("inf" if x > 0 else "-inf"))


def _float_in(value: Any, where: str) -> float:
    if isinstance(value, str) and value in ("nan", "inf", "-inf"):
        return float(value)
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise StateFileError(f"{where}: expected a number, got {value!r}")
    return float(value)


def encode_items(items: tuple[MissionItem, ...]) -> list[dict[str, Any]]:
    """Mission items as JSON objects (MISSION_ITEM_INT's fields)."""
    out = []
    for it in items:
        row: dict[str, Any] = {name: int(getattr(it, name)) for name in _ITEM_INTS}
        row.update({name: _float_out(float(getattr(it, name))) for name in _ITEM_FLOATS})
        out.append(row)
    return out


def decode_items(rows: Any, where: str) -> tuple[MissionItem, ...]:
    """The items of :func:`encode_items`; raises StateFileError naming the bad one."""
    if not isinstance(rows, list):
        raise StateFileError(f"{where}: 'items': expected a list")
    items = []
    for k, row in enumerate(rows):
        at = f"{where}: item {k}"
        if not isinstance(row, dict) or set(row) != set(_ITEM_INTS) | set(_ITEM_FLOATS):
            raise StateFileError(f"{at}: expected the fields {sorted(_ITEM_INTS + _ITEM_FLOATS)}")
        fields: dict[str, Any] = {}
        for name in _ITEM_INTS:
            v = row[name]
            if isinstance(v, bool) or not isinstance(v, int):
                raise StateFileError(f"{at}: '{name}': expected an integer, got {v!r}")
            fields[name] = v
        for name in _ITEM_FLOATS:
            fields[name] = _float_in(row[name], f"{at}: '{name}'")
        try:
            items.append(MissionItem(**fields))
        except (ValueError, TypeError) as exc:      # MissionError: a field out of range
            raise StateFileError(f"{at}: {exc}") from None
    return tuple(items)


def write_atomically(path: Path, text: str) -> None:
    """Replace ``path`` by ``text``: temporary file in its directory, fsync, rename, fsync
    of the directory."""
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    with open(tmp, "w", encoding="utf-8") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)
    fd = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


class StateStore:
    """The state directory: reads at start, writes beside the loop.

    Parameters
    ----------
    directory : path
        Created if missing.
    log : callable
        Called with each message (files moved aside, write failures).
    background : bool
        Write on a thread (the vehicle's); False writes at once (tests, tools).
    """

    def __init__(self, directory: str | Path, log: Callable[[str], None] = print,
                 background: bool = True) -> None:
        self.dir = Path(directory)
        self.dir.mkdir(parents=True, exist_ok=True)
        self.log = log
        self._latest: dict[str, Callable[[], dict[str, Any]]] = {}   # file -> its content
        self._lock = threading.Lock()
        self._wake: queue.Queue[str | None] | None = None
        self._thread: threading.Thread | None = None
        if background:
            self._wake = queue.Queue()
            self._thread = threading.Thread(target=self._writer, name="state-writer",
                                            daemon=True)
            self._thread.start()

    @property
    def params_path(self) -> Path:
        return self.dir / PARAMS_FILE

    @property
    def mission_path(self) -> Path:
        return self.dir / MISSION_FILE

    # -- reading (at start) ----------------------------------------------------------------
    def _read(self, path: Path, kind: str) -> dict[str, Any] | None:
        """The JSON object of ``path`` (None if there is none); raises StateFileError."""
        if not path.exists():
            return None
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise StateFileError(f"{path}: not readable as JSON ({exc})") from None
        if not isinstance(data, dict) or data.get("kind") != kind:
            found = data.get("kind") if isinstance(data, dict) else type(data).__name__
            raise StateFileError(f"{path}: kind {found!r}, expected {kind!r} (a foreign file)")
        if data.get("version") != VERSION:
            raise StateFileError(f"{path}: version {data.get('version')!r}, this vehicle "
                                 f"reads version {VERSION}")
        return data

    def load_params(self) -> dict[str, float]:
        """The stored parameters (empty if none); raises StateFileError."""
        data = self._read(self.params_path, PARAMS_KIND)
        if data is None:
            return {}
        params = data.get("params")
        if not isinstance(params, dict):
            raise StateFileError(f"{self.params_path}: 'params': expected an object")
        out = {}
        for name, value in params.items():
            v = _float_in(value, f"{self.params_path}: '{name}'")
            if not math.isfinite(v):
                raise StateFileError(f"{self.params_path}: '{name}': {v} is not a value")
            out[str(name)] = v
        return out

    def load_mission(self) -> tuple[MissionItem, ...]:
        """The stored mission items (empty if none); raises StateFileError."""
        data = self._read(self.mission_path, MISSION_KIND)
        if data is None:
            return ()
        return decode_items(data.get("items"), str(self.mission_path))

    def move_aside(self, path: Path, why: str) -> Path:
        """Rename a refused file to ``<name>.corrupt-<UTC time>`` and say so."""
        aside = path.with_name(f"{path.name}.corrupt-{_utc_stamp()}")
        k = 1
        while aside.exists():
            aside = path.with_name(f"{path.name}.corrupt-{_utc_stamp()}-{k}")
            k += 1
        os.replace(path, aside)
        self.log(f"state: {why}; moved to {aside.name}, starting without it")
        return aside

    # -- writing (beside the loop) ------------------------------------------------------------
    def save_params(self, values: Mapping[str, float]) -> None:
        params = {k: float(v) for k, v in values.items()}
        self._queue(PARAMS_FILE, lambda: {"kind": PARAMS_KIND, "version": VERSION,
                                          "saved_utc": _utc_stamp(), "params": params})

    def save_mission(self, items: tuple[MissionItem, ...]) -> None:
        items = tuple(items)        # immutable items: encoded on the writer's thread
        self._queue(MISSION_FILE, lambda: {"kind": MISSION_KIND, "version": VERSION,
                                           "saved_utc": _utc_stamp(),
                                           "items": encode_items(items)})

    def _queue(self, name: str, content: Callable[[], dict[str, Any]]) -> None:
        """Queue the content of file ``name`` (built and written on the writer thread)."""
        with self._lock:
            self._latest[name] = content
        if self._wake is None:
            self._write(name)
        else:
            self._wake.put(name)

    def _write(self, name: str) -> None:
        with self._lock:
            content = self._latest.pop(name, None)
        if content is None:
            return                      # written already with a later content
        try:
            write_atomically(self.dir / name,
                             json.dumps(content(), indent=1, allow_nan=False) + "\n")
        except (OSError, ValueError) as exc:
            self.log(f"state: cannot write {self.dir / name}: {exc}")

    def _writer(self) -> None:
        assert self._wake is not None
        while (name := self._wake.get()) is not None:
            self._write(name)

    def close(self, timeout_s: float = 5.0) -> None:
        """Write what is queued and stop the writer."""
        if self._wake is not None and self._thread is not None:
            self._wake.put(None)
            self._thread.join(timeout_s)
            self._wake = None


class Store(Protocol):
    """Where the vehicle keeps parameters and the mission (:class:`StateStore` does)."""

    def save_params(self, values: dict[str, float]) -> None: ...

    def save_mission(self, items: tuple) -> None: ...


class Restorable(Protocol):
    """What :func:`restore` needs of the vehicle (:class:`autopilot.vehicle.core.
    AutopilotCore` has it)."""

    @property
    def param_protocol(self) -> ParamProtocol: ...

    @property
    def missions(self) -> Any: ...

    def apply_settings(self, new: AutopilotSettings) -> None: ...


def restore(core: Restorable, store: StateStore) -> None:
    """At start, before the first state: set the stored parameters over the command line's
    and put the stored mission in force (the vehicle stays disarmed, in STANDBY). A file
    that cannot be read, or whose contents are refused, is moved aside (see the module)."""
    store.log(f"state: parameters and mission kept in {store.dir}")
    try:
        values = store.load_params()
        settings, problems = core.param_protocol.restored(values)
        if settings is None:
            raise StateFileError(f"{store.params_path}: refused: {'; '.join(problems)}")
        core.apply_settings(settings)
        if values:
            store.log(f"state: {len(values)} parameters restored from {store.params_path}")
    except StateFileError as exc:
        store.move_aside(store.params_path, str(exc))
    if core.missions is None:
        return
    try:
        items = store.load_mission()
        try:
            core.missions.restore(items)
        except MissionRefused as exc:
            raise StateFileError(f"{store.mission_path}: mission refused: "
                                 f"{describe_result(exc.result, exc.seq, exc.reason)}") from None
        if items:
            store.log(f"state: mission of {len(items)} items restored from "
                      f"{store.mission_path}")
    except StateFileError as exc:
        store.move_aside(store.mission_path, str(exc))


__all__ = ["MISSION_FILE", "MISSION_KIND", "PARAMS_FILE", "PARAMS_KIND", "VERSION",
           "StateFileError", "StateStore", "decode_items", "encode_items", "restore",
           "write_atomically"]
