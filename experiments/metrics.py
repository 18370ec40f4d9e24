"""Tracking metrics shared by `auv-experiment` and `auv-gcs analyze`.

All functions take NumPy arrays sampled at the control instants; times in seconds,
positions in metres. Definitions:

- reaching time of a surface: first time ``|S| <= phi``;
- settling time of a signal: last time ``|e| > tol`` (0 if it never exceeds ``tol``);
- position error: ``hypot(x - xd, y - yd)``.
"""

from __future__ import annotations

import numpy as np


def first_time_within(t: np.ndarray, s: np.ndarray, tol: float) -> float | None:
    """First time ``|s| <= tol``, or None if never."""
    idx = np.flatnonzero(np.abs(s) <= tol)
    return float(t[idx[0]]) if idx.size else None


def last_time_outside(t: np.ndarray, e: np.ndarray, tol: float) -> float:
    """Last time ``|e| > tol``; 0.0 if ``|e|`` never exceeds ``tol``."""
    idx = np.flatnonzero(np.abs(e) > tol)
    return float(t[idx[-1]]) if idx.size else 0.0


def position_error(x, y, xd, yd) -> np.ndarray:
    """Euclidean distance (m) between vehicle and reference at each sample."""
    return np.hypot(np.asarray(x) - xd, np.asarray(y) - yd)


def rms(a: np.ndarray) -> float:
    """Root mean square (NaN for an empty array)."""
    a = np.asarray(a, dtype=float)
    return float(np.sqrt(np.mean(a * a))) if a.size else float("nan")


def max_abs(a: np.ndarray) -> float:
    """Largest absolute value (NaN for an empty array)."""
    a = np.asarray(a, dtype=float)
    return float(np.max(np.abs(a))) if a.size else float("nan")


def control_effort(t: np.ndarray, tau: np.ndarray) -> float:
    """Integral of tau^2 dt with tau held between samples (zero-order hold)."""
    if len(t) < 2:
        return 0.0
    dt = np.diff(t)
    return float(np.sum(np.asarray(tau[:-1]) ** 2 * dt))


def total_variation(tau: np.ndarray) -> float:
    """Sum of |tau[k+1] - tau[k]|: a measure of chattering."""
    return float(np.sum(np.abs(np.diff(tau)))) if len(tau) > 1 else 0.0


def saturation_share(tau: np.ndarray, limit: float | None) -> float:
    """Fraction of samples with |tau| >= limit (0 when unlimited)."""
    if limit is None or len(tau) == 0:
        return 0.0
    return float(np.mean(np.abs(tau) >= limit))


def share_nonzero(flags: np.ndarray) -> float:
    """Fraction of samples whose flag is non-zero (e.g. a saturation flag; 0 when empty)."""
    flags = np.asarray(flags)
    return float(np.count_nonzero(flags)) / flags.size if flags.size else 0.0


def activity(t: np.ndarray, angle: np.ndarray) -> tuple[float, float | None, float | None]:
    """Activity of an actuator angle sampled at times ``t`` (s):
    ``(total variation, total variation per second, RMS rate)``.

    Total variation ``sum |a[k+1] - a[k]|`` (the angle's unit), per second of the samples'
    span; RMS of the rate ``diff(a) / diff(t)``. None where fewer than two samples.
    """
    t = np.asarray(t, dtype=float)
    a = np.asarray(angle, dtype=float)
    if len(a) < 2:
        return 0.0, None, None
    da, dt = np.diff(a), np.diff(t)
    tv = float(np.sum(np.abs(da)))
    span = float(t[-1] - t[0])
    ok = dt > 0
    rate = da[ok] / dt[ok]
    return (tv, tv / span if span > 0 else None,
            float(np.sqrt(np.mean(rate * rate))) if rate.size else None)
