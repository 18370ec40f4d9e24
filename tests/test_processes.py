"""The one launcher (gcs_tools/processes.py): free ports, children's output, stopping, the
niceness option, waiting for a bound port, and ``started`` stopping every child.

Most children are trivial ``python -c`` programs that touch no network (no marker); the
last test starts the real sim (``sitl``).
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from gcs_tools import processes
from gcs_tools.processes import free_udp_port, module_cmd, start, started, wait_port_bound


def _python(code: str) -> list[str]:
    return [sys.executable, "-c", code]


def _wait_for(child: processes.Child, text: str, timeout_s: float = 30.0) -> None:
    """Until ``text`` is in the child's output (a loaded machine can take seconds)."""
    deadline = time.monotonic() + timeout_s
    while text not in child.output():
        assert child.alive(), f"{child.name} exited: {child.output()}"
        assert time.monotonic() < deadline, f"{child.name}: no {text!r}: {child.output()}"
        time.sleep(0.02)


def _finish(child: processes.Child, timeout_s: float = 30.0) -> int:
    child.proc.wait(timeout_s)
    rc = child.stop()
    assert rc is not None
    return rc


def test_free_udp_port_is_bindable_on_loopback():
    for _ in range(5):
        port = free_udp_port()
        assert 1 <= port <= 65535
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.bind(("127.0.0.1", port))          # free a moment ago: ours now
            assert s.getsockname() == ("127.0.0.1", port)


def test_module_cmd_runs_this_interpreter():
    assert module_cmd("sim.cli", "--udp", "1") == [sys.executable, "-m", "sim.cli", "--udp",
                                                   "1"]


def test_start_sets_env_and_cwd_and_output_survives_stop(tmp_path):
    env = dict(os.environ, PROCESSES_TEST_VALUE="v-42")
    child = start("probe", _python(
        "import os, sys\n"
        "print('cwd', os.getcwd())\n"
        "print('value', os.environ['PROCESSES_TEST_VALUE'])\n"
        "print('unbuffered', os.environ['PYTHONUNBUFFERED'])\n"
        "print('to stderr', file=sys.stderr)\n"
        "sys.stdout.flush()\n"
        "sys.stdout.buffer.write(b'bad \\xff byte\\n')\n"), tmp_path / "probe.log",
        env=env, cwd=tmp_path)
    assert _finish(child) == 0
    text = child.output()                        # read after stop: from the log file
    assert f"cwd {tmp_path}" in text
    assert "value v-42" in text
    assert "unbuffered 1" in text
    assert "to stderr" in text                   # stderr goes to the same log
    assert "bad \ufffd byte" in text             # not UTF-8: replaced, not an exception
    assert child.tail(1) == "bad \ufffd byte"
    assert child.log_path == tmp_path / "probe.log"


def test_stop_terminates_and_kills_what_ignores_sigterm(tmp_path):
    sleeper = start("sleeper", _python("import time\nprint('ready')\ntime.sleep(120)"),
                    tmp_path / "sleeper.log")
    _wait_for(sleeper, "ready")
    assert sleeper.stop() == -signal.SIGTERM
    stubborn = start("stubborn", _python(
        "import signal, time\nsignal.signal(signal.SIGTERM, signal.SIG_IGN)\nprint('ready')\n"
        "time.sleep(120)"), tmp_path / "stubborn.log")
    _wait_for(stubborn, "ready")
    assert stubborn.stop(timeout=0.5) == -signal.SIGKILL
    assert not stubborn.alive()
    assert stubborn.stop() == -signal.SIGKILL    # stopping again: the same status, no error


def test_nice_adds_to_the_parents_niceness(tmp_path):
    mine = os.getpriority(os.PRIO_PROCESS, 0)
    go = tmp_path / "go"
    child = start("nice", _python(
        "import os, time\n"
        f"while not os.path.exists({str(go)!r}):\n"    # until start() has returned
        "    time.sleep(0.01)\n"
        "print('nice', os.getpriority(os.PRIO_PROCESS, 0))"), tmp_path / "nice.log", nice=3)
    go.touch()
    assert _finish(child) == 0
    assert f"nice {min(19, mine + 3)}" in child.output()     # Linux clamps at 19
    plain = start("plain", _python("import os\nprint('nice', os.getpriority(os.PRIO_PROCESS, "
                                   "0))"), tmp_path / "plain.log")
    assert _finish(plain) == 0
    assert f"nice {mine}" in plain.output()


def test_nice_refused_kills_the_child_and_raises(tmp_path, monkeypatch):
    started_procs: list[subprocess.Popen] = []
    popen = subprocess.Popen

    class Recording(popen):                      # type: ignore[misc, valid-type]
        def __init__(self, *a, **k) -> None:
            super().__init__(*a, **k)
            started_procs.append(self)

    def refuse(*_a) -> None:
        raise PermissionError(1, "Operation not permitted")

    monkeypatch.setattr(subprocess, "Popen", Recording)
    monkeypatch.setattr(os, "setpriority", refuse)
    with pytest.raises(PermissionError):
        start("refused", _python("import time\ntime.sleep(120)"), tmp_path / "refused.log",
              nice=-5)
    (proc,) = started_procs
    assert proc.returncode == -signal.SIGKILL    # not left running


def test_wait_port_bound_raises_with_the_output_of_a_child_that_exited(tmp_path):
    child = start("quitter", _python("import sys\nprint('quitter-marker: bad option')\n"
                                     "sys.exit(3)"), tmp_path / "quitter.log")
    try:
        with pytest.raises(RuntimeError) as err:
            wait_port_bound(free_udp_port(), child, timeout_s=60.0)
        assert "quitter" in str(err.value)
        assert "quitter-marker: bad option" in str(err.value)
        assert child.proc.wait(10) == 3
    finally:
        child.stop()


STOPPER = """\
import signal, sys, time
name, order = sys.argv[1], sys.argv[2]

def bye(*_):
    with open(order, "a") as fh:
        fh.write(name + "\\n")
    sys.exit(0)

signal.signal(signal.SIGTERM, bye)
print("ready", flush=True)
while True:
    time.sleep(1)
"""


class BodyFailed(Exception):
    pass


def test_started_stops_every_child_in_reverse_order_when_the_body_raises(tmp_path):
    (tmp_path / "stopper.py").write_text(STOPPER)
    order = tmp_path / "order.txt"
    seen: list[processes.Child] = []
    with pytest.raises(BodyFailed):
        with started(*[("stopper", [name, str(order)]) for name in ("a", "b", "c")],
                     log_dir=tmp_path, settle_s=0.0, cwd=tmp_path) as children:
            seen.extend(children)
            for child in children:
                _wait_for(child, "ready")        # their SIGTERM handlers are installed
            raise BodyFailed
    assert [c.log_path.name for c in seen] == ["0-stopper.log", "1-stopper.log",
                                               "2-stopper.log"]
    assert all(not c.alive() and c.proc.returncode == 0 for c in seen)
    # stop() waits for each child before the next: the order file is the stop order
    assert order.read_text().split() == ["c", "b", "a"]


def test_started_stops_every_child_when_the_body_raises_at_once(tmp_path):
    (tmp_path / "stopper.py").write_text(STOPPER)
    seen: list[processes.Child] = []
    with pytest.raises(BodyFailed):
        with started(("stopper", ["a", str(tmp_path / "o")]),
                     ("stopper", ["b", str(tmp_path / "o")]),
                     log_dir=tmp_path, settle_s=0.0, cwd=tmp_path) as children:
            seen.extend(children)
            raise BodyFailed                     # maybe before the handlers: killed anyway
    assert len(seen) == 2
    assert all(not c.alive() for c in seen)


@pytest.mark.sitl
def test_started_waits_until_the_sim_holds_its_port_and_stops_it(tmp_path: Path):
    port = free_udp_port()
    with started(("sim.cli", ["--udp", str(port), "--lockstep", "--quiet"]),
                 log_dir=tmp_path, settle_s=0.0) as (sim,):
        assert sim.alive(), sim.output()
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s, \
                pytest.raises(OSError):
            s.bind(("127.0.0.1", port))          # the sim has it
    assert not sim.alive()
    assert sim.proc.returncode is not None
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", port))              # released
