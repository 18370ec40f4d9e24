"""Optional compilation of the pure-math kernels with numba.

:func:`kernel` marks a function written in the subset of Python that numba compiles (floats,
ints, tuples of them, ``math``, other kernels): with numba installed (the ``fast`` extra) it
is compiled on first call (and cached on disk, so a new process loads it in milliseconds);
without numba, or with ``NUMBA_DISABLE_JIT=1``, it is the very same Python function. There is
one implementation either way: the compiled code is LLVM's translation of the same source,
IEEE arithmetic without fast-math (no reassociation, no fused multiply-add), and ``math``'s
functions call the same C library as the interpreter, so both give the same bits
(tests/test_jit.py compares them).

Kernels take their parameters as tuples of floats (:func:`floats`), built once from the
frozen parameter dataclasses, never the dataclasses themselves.
"""

from __future__ import annotations

import importlib
import importlib.util
import os
from collections.abc import Callable
from typing import Any, TypeVar

F = TypeVar("F", bound=Callable[..., Any])

_numba: Any = (importlib.import_module("numba")     # the fast extra
               if importlib.util.find_spec("numba") is not None else None)

ENABLED = _numba is not None and os.environ.get("NUMBA_DISABLE_JIT", "0") in ("", "0")
"""Whether kernels are compiled (numba importable and not disabled)."""


def kernel(fn: F) -> F:
    """``fn`` compiled in nopython mode (no fast-math, cached), or ``fn`` itself."""
    if _numba is None:
        return fn
    compiled: F = _numba.njit(cache=True, fastmath=False, error_model="python")(fn)
    return compiled


def python_function(fn: Callable[..., Any]) -> Callable[..., Any]:
    """The Python source function of a kernel (itself when it is not compiled)."""
    return getattr(fn, "py_func", fn)


def floats(*values: float) -> tuple[float, ...]:
    """A kernel's parameter tuple: every value as a Python float."""
    return tuple(float(v) for v in values)


def kernel_params(values: tuple[float, ...]) -> Any:
    """What a kernel takes for the parameter tuple ``values``: a float64 array when kernels
    are compiled (typing an array argument costs a fraction of a tuple's), else the tuple
    (indexing a tuple is what the interpreter does fastest). Kernels only index it."""
    if not ENABLED:
        return values
    import numpy as np
    out = np.array(values, dtype=np.float64)
    out.flags.writeable = False
    return out


def warm(fn: Callable[..., Any], *args: Any) -> None:
    """Compile ``fn`` (or load it from the cache) for the types of ``args`` now, when its
    module is imported: a process pays for it as it starts, not in its first control step
    (a lockstep sim waits for a command about a second of wall time, then runs on without
    it). Nothing when kernels are not compiled."""
    if ENABLED:
        fn(*args)


__all__ = ["ENABLED", "floats", "kernel", "kernel_params", "python_function", "warm"]
