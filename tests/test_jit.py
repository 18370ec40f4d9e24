"""The compiled kernels (autopilot/jit.py) against their Python source, bit for bit.

numba compiles the same functions without fast-math and calls the same C library for
``math``, so the compiled and the interpreted kernel give the same floats; these tests
compare them on seeded random inputs (with numba absent or NUMBA_DISABLE_JIT=1 both sides
are the same Python function and the comparisons hold trivially), then a whole offline run
in a process with NUMBA_DISABLE_JIT=1 against the same run compiled.
"""

from __future__ import annotations

import json
import os
import random
import subprocess
import sys
from dataclasses import replace

import pytest

from autopilot import jit
from autopilot.control.allocation import allocation_kernel
from autopilot.control.gains import SCHEMES, load_gains, resolve_gains
from autopilot.control.laws import law_kernel, law_params
from autopilot.jit import python_function
from autopilot.model.vehicle import load_vehicle
from sim.truth import load_truth, truth_names
from sim.truth.hydro import derivative, derivative_kernel
from sim.truth.plant import rk4_steps

N = 2000
NOMINALS = ("remus100-prestero-2001", "remus100-fossen-2021")


def _same(a, b) -> bool:
    """Equal as floats, bit for bit (NaN equal to NaN)."""
    return repr(tuple(map(float, a))) == repr(tuple(map(float, b)))


def test_kernels_are_compiled_when_numba_is_installed():
    """The test extra installs numba: the kernels must be compiled unless disabled."""
    if os.environ.get("NUMBA_DISABLE_JIT", "0") not in ("", "0"):
        assert not jit.ENABLED
        return
    assert jit.ENABLED
    assert python_function(law_kernel) is not law_kernel


@pytest.mark.parametrize("name", truth_names())
def test_truth_derivative_and_rk4_compiled_equal_python(name):
    model, k = derivative_kernel(load_truth(name))
    kt = tuple(float(v) for v in k)
    f, f_py = derivative, python_function(derivative)
    rk, rk_py = rk4_steps, python_function(rk4_steps)
    rng = random.Random(11)
    for _ in range(N):
        s = (rng.uniform(-4, 4), rng.uniform(-0.5, 2.5), rng.uniform(-0.6, 0.6),
             rng.uniform(-0.6, 0.6), rng.uniform(-0.4, 0.4), rng.uniform(-20, 170))
        env = (rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5), rng.uniform(-0.01, 0.01),
               rng.uniform(-0.01, 0.01), rng.uniform(-0.3, 0.3), rng.uniform(0, 160))
        assert _same(f(model, k, *s, *env), f_py(model, kt, *s, *env))
        x = (rng.uniform(-50, 50), rng.uniform(-50, 50), *s)
        got = rk(model, k, x, *env[:4], env[4], env[5], 0.00125, 4)
        # the Python RK4 calls the Python derivative when numba is disabled; here the
        # compiled derivative (which takes the array), found equal to it just above
        assert _same(got, rk_py(model, k, x, *env[:4], env[4], env[5], 0.00125, 4))


@pytest.mark.parametrize("vehicle", NOMINALS)
@pytest.mark.parametrize("scheme", SCHEMES)
@pytest.mark.parametrize("compensation", [False, True])
def test_law_kernel_compiled_equals_python(vehicle, scheme, compensation):
    v = load_vehicle(vehicle)
    cfg = load_gains(scheme, resolve_gains(v, None))
    k = cfg.kinematics
    cfg = replace(cfg, kinematics=replace(k, compensation=compensation, ki=k.ki or 0.01,
                                          kv=k.kv or 0.1))
    P = jit.kernel_params(law_params(cfg, v))
    Pt = law_params(cfg, v)
    py = python_function(law_kernel)
    rng = random.Random(5)
    statuses = set()
    for i in range(N):
        ref = tuple(rng.uniform(-3, 3) for _ in range(8))
        x = (rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(-4, 4), rng.uniform(-0.3, 2.5),
             rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5))
        if i % 97 == 0:
            x = (float("nan"), *x[1:])
        args = (ref, x, rng.uniform(-1, 1), 0.005, rng.uniform(-0.5, 0.5),
                rng.uniform(-0.5, 0.5), float(rng.choice((-1, 0, 1))), float(rng.choice((0, 1))))
        out = law_kernel(P, *args)
        assert _same(out, py(Pt, *args))
        statuses.add(out[9])
    assert {0, 1, 2}.issubset(statuses)       # flown, non-finite input and ud <= ud_min seen


@pytest.mark.parametrize("vehicle", NOMINALS)
@pytest.mark.parametrize("reverse", [False, True])
def test_allocation_kernel_compiled_equals_python(vehicle, reverse):
    act = replace(load_vehicle(vehicle).actuators, reverse_allowed=reverse)
    A, At = act.kernel_params, tuple(float(v) for v in act.kernel_params)
    py = python_function(allocation_kernel)
    rng = random.Random(7)
    for i in range(N):
        args = (rng.uniform(-60, 60), rng.uniform(-20, 20),
                0.0 if i % 50 == 0 else rng.uniform(-1, 3))
        if i % 101 == 0:
            args = (args[0], args[1], float("inf"))
        assert _same(allocation_kernel(A, *args), py(At, *args))


RUN = ["--mission", "square", "--scheme", "ftsmc", "--duration", "20", "--json",
       "--navigation", "ekf", "--position-sigma", "0.5", "--fix-period", "1",
       "--velocity-sigma", "0.01", "--heading-sigma", "0.5", "--heading-bias", "1",
       "--yaw-rate-sigma", "0.1", "--current", "0.3", "45", "--current-compensation", "on"]


@pytest.mark.parametrize("truth", NOMINALS)
@pytest.mark.slow
def test_a_run_is_the_same_with_and_without_compilation(truth):
    """The whole offline loop, interpreted (NUMBA_DISABLE_JIT=1, a process of its own) and
    compiled: the same JSON to the last digit."""
    argv = [*RUN, "--plant", truth, "--vehicle", truth]
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    proc = subprocess.run([sys.executable, "-m", "experiments.cli", *argv], env=env,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode in (0, 1), proc.stderr
    from experiments.cli import run_experiment
    compiled = run_experiment(argv)
    assert json.loads(proc.stdout) == json.loads(json.dumps(compiled))
