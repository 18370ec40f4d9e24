"""Starting and stopping the project's processes on loopback: the one launcher used by
``auv-run``, the tests and the benchmarks.

- :func:`free_udp_port`: a UDP port on 127.0.0.1 that was free a moment ago (the OS picks
  it; another program may still take it before it is bound, so a caller that binds it
  later must cope with "address in use", as the sim does by failing at start);
- :func:`start`: one child (``python -m MODULE ARGS`` from :func:`module_cmd`, or any
  program) with its output in a log file, in its own process group if asked (so a Ctrl-C
  in the terminal reaches only the parent, which stops the children in its own order), at
  a lower (or, with privileges, higher) priority if asked;
- :class:`Child`: that process: alive?, stop (SIGTERM, then SIGKILL after a timeout), its
  log's text or tail (also after it has been stopped);
- :func:`wait_port_bound`: return once a child has bound its UDP port (a loaded machine
  can take a second to start Python);
- :func:`started`: a context that starts ``python -m`` children in order and always stops
  them, in reverse order, also when the body raises.

Every address is 127.0.0.1.
"""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

LOOPBACK = "127.0.0.1"


def free_udp_port() -> int:
    """A UDP port on 127.0.0.1 that was free a moment ago."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind((LOOPBACK, 0))
        return s.getsockname()[1]


def free_tcp_port() -> int:
    """A TCP port on 127.0.0.1 that was free a moment ago (e.g. a Dask scheduler's)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((LOOPBACK, 0))
        return s.getsockname()[1]


def module_cmd(module: str, *args: str) -> list[str]:
    """The command line running ``module`` with this interpreter."""
    return [sys.executable, "-m", module, *args]


@dataclass
class Child:
    """A started process, named ``name``, whose output goes to ``log_path``."""

    name: str
    proc: subprocess.Popen
    log_path: Path
    _log: IO[str] | None = field(default=None, repr=False)

    def alive(self) -> bool:
        return self.proc.poll() is None

    def stop(self, sig: int = signal.SIGTERM, timeout: float = 10.0) -> int | None:
        """Send ``sig`` (if it still runs), wait up to ``timeout`` s, then kill; returns the
        exit status."""
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        if self._log is not None:
            self._log.close()
            self._log = None
        return self.proc.returncode

    def output(self) -> str:
        """Everything the process wrote so far, also after :meth:`stop` ("" if the log
        cannot be read; bytes that are not UTF-8 read as U+FFFD)."""
        if self._log is not None:
            self._log.flush()
        try:
            return self.log_path.read_text(errors="replace")
        except OSError:
            return ""

    def tail(self, n: int = 15) -> str:
        """The last ``n`` lines of its output."""
        return "\n".join(self.output().splitlines()[-n:])


def start(name: str, argv: Sequence[str], log_path: Path, *, new_session: bool = False,
          env: Mapping[str, str] | None = None, cwd: Path | None = None,
          nice: int = 0) -> Child:
    """Start ``argv`` (e.g. :func:`module_cmd`'s) with stdout and stderr in ``log_path``,
    unbuffered (``PYTHONUNBUFFERED=1`` added to ``env``, default this process's
    environment), in ``cwd`` (default this process's).

    ``new_session``: in a process group of its own. ``nice``: added to this process's
    niceness for the child (clamped to the OS range, 19 at most on Linux), set right after
    the child has exec'd ``argv`` (on Linux niceness is per thread: a thread the child
    started before that would keep the old one; Python's own start-up starts none); a
    negative ``nice`` needs the privilege to raise priority.

    Raises
    ------
    PermissionError
        ``nice`` < 0 without that privilege (the child is killed first).
    """
    fh = open(log_path, "w")  # noqa: SIM115 - closed by Child.stop
    full_env = dict(os.environ if env is None else env, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen(list(argv), stdout=fh, stderr=subprocess.STDOUT, env=full_env,
                            cwd=cwd, start_new_session=new_session)
    child = Child(name, proc, Path(log_path), fh)
    if nice:
        # Not a preexec_fn: that is unsafe in a parent that runs threads.
        try:
            os.setpriority(os.PRIO_PROCESS, proc.pid,
                           os.getpriority(os.PRIO_PROCESS, 0) + nice)
        except ProcessLookupError:
            pass                     # it has already gone: nothing to set
        except PermissionError:
            child.stop(signal.SIGKILL)
            raise
    return child


def wait_port_bound(port: int, child: Child, timeout_s: float = 15.0) -> None:
    """Return once ``child`` has bound UDP ``port`` on 127.0.0.1 (our own bind fails).

    Raises
    ------
    RuntimeError
        Not bound within ``timeout_s`` (or the child exited), with its output's tail.
    """
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and child.alive():
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            try:
                s.bind((LOOPBACK, port))
            except OSError:
                return
        time.sleep(0.02)
    raise RuntimeError(f"{child.name}: port {port} not bound within {timeout_s} s: "
                       f"{child.output()[-2000:]}")


@contextlib.contextmanager
def started(*specs: tuple[str, Sequence[str]], log_dir: Path, settle_s: float = 0.3,
            env: Mapping[str, str] | None = None, cwd: Path | None = None
            ) -> Iterator[list[Child]]:
    """Start each ``(module, args)`` in order, waiting ``settle_s`` after each (logs
    ``log_dir/<i>-<package>.log``; ``env`` and ``cwd`` as :func:`start`'s, for all of
    them); stop all of them on exit, in reverse order, also on failure.

    After starting the sim (``sim.cli --udp PORT``) wait until it has bound its port, so
    that what is sent first is not lost on a slow start."""
    children: list[Child] = []
    try:
        for i, (module, args) in enumerate(specs):
            args = list(args)
            children.append(start(module, module_cmd(module, *args),
                                  log_dir / f"{i}-{module.split('.')[0]}.log", env=env,
                                  cwd=cwd))
            if module == "sim.cli" and "--udp" in args:
                port = int(args[args.index("--udp") + 1].rsplit(":", 1)[-1])
                wait_port_bound(port, children[-1])
            time.sleep(settle_s)
        yield children
    finally:
        for child in reversed(children):
            child.stop(timeout=5.0)


@contextlib.contextmanager
def dask_cluster(workers: int, log_dir: Path, *, env: Mapping[str, str] | None = None,
                 cwd: Path | None = None, timeout_s: float = 60.0) -> Iterator[str]:
    """A Dask scheduler and ``workers`` single-threaded workers (``python -m dask``,
    no nanny, no dashboard) as separate processes on 127.0.0.1; yields the scheduler's
    address ``tcp://127.0.0.1:PORT`` once every worker has joined; stops them all on exit,
    also on failure. Logs ``log_dir/dask-scheduler.log``, ``log_dir/dask-worker-<i>.log``.

    Raises
    ------
    RuntimeError
        The scheduler exited before its workers joined (with its output's tail).
    TimeoutError
        Not every worker joined within ``timeout_s``.
    """
    from distributed import Client  # the cluster extra; only here

    port = free_tcp_port()
    address = f"tcp://{LOOPBACK}:{port}"
    dask = [sys.executable, "-m", "dask"]
    children = [start("dask scheduler", dask + ["scheduler", "--host", LOOPBACK, "--port",
                                               str(port), "--no-dashboard"],
                      log_dir / "dask-scheduler.log", env=env, cwd=cwd)]
    try:
        for i in range(workers):
            children.append(start(f"dask worker {i}", dask + [
                "worker", address, "--host", LOOPBACK, "--nthreads", "1", "--no-dashboard",
                "--no-nanny", "--name", f"w{i}"], log_dir / f"dask-worker-{i}.log",
                env=env, cwd=cwd))
        if not children[0].alive():
            raise RuntimeError(f"dask scheduler exited: {children[0].tail()}")
        with Client(address, timeout=timeout_s, set_as_default=False) as client:
            client.wait_for_workers(workers, timeout=timeout_s)
        yield address
    finally:
        for child in reversed(children):
            child.stop(timeout=15.0)


__all__ = ["Child", "LOOPBACK", "dask_cluster", "free_tcp_port", "free_udp_port",
           "module_cmd", "start", "started", "wait_port_bound"]
