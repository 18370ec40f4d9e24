"""Stage 2 of ``auv-gcs analyze``: time alignment of the logged series to the state samples.

The sim's true state is logged at every sim step; the autopilot's reference
(POSITION_TARGET_LOCAL_NED) at the telemetry rate, or at every control step when asked.
:func:`match_reference` gives the reference at the state sample times: the logged sample of
the same sim time where there is one; else (telemetry slower than the control rate, or a
lost message) interpolated between its two neighbours: cubic Hermite with their positions
and velocities (the planned reference is a C4 quintic spline, so the error is O(h^4) of its
fourth derivative), acceleration linear; never across a gap longer than
:data:`MAX_REF_GAP_PERIODS` reference periods and never extrapolated. The summary counts
matched and interpolated samples (``reference_matched``, ``reference_interpolated``).
:func:`paired_in_window` pairs two series logged separately (tau_u / tau_r, S1 / S2) by
their sim time.
"""

from __future__ import annotations

import numpy as np

MAX_REF_GAP_PERIODS = 2.5
"""The reference is not interpolated across a gap longer than this many of its periods."""


def _hermite(t: np.ndarray, t0, t1, p0, p1, v0, v1) -> tuple[np.ndarray, np.ndarray]:
    """Cubic Hermite value and derivative at ``t`` between (t0, p0, v0) and (t1, p1, v1)."""
    h = t1 - t0
    s = (t - t0) / h
    s2, s3 = s * s, s * s * s
    p = ((2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * h * v0
         + (-2 * s3 + 3 * s2) * p1 + (s3 - s2) * h * v1)
    v = ((6 * s2 - 6 * s) / h * p0 + (3 * s2 - 4 * s + 1) * v0
         + (-6 * s2 + 6 * s) / h * p1 + (3 * s2 - 2 * s) * v1)
    return p, v


def match_reference(t_state_us: np.ndarray, t_ref_us: np.ndarray, ref: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray]:
    """The reference at the state times: logged where the times match, else interpolated.

    Parameters
    ----------
    t_state_us : ndarray of int, shape (n,)
        State sample times (us).
    t_ref_us : ndarray of int, shape (m,)
        Reference sample times (us), strictly increasing.
    ref : ndarray, shape (m, 6)
        Columns xd, yd (m), vxd, vyd (m/s), axd, ayd (m/s^2).

    Returns
    -------
    values : ndarray, shape (n, 6)
        NaN where neither a sample of the same time nor two neighbours close enough
        (:data:`MAX_REF_GAP_PERIODS`) exist.
    interpolated : ndarray of bool, shape (n,)
    """
    n, m = len(t_state_us), len(t_ref_us)
    out = np.full((n, 6), np.nan)
    interp = np.zeros(n, dtype=bool)
    if m == 0 or n == 0:
        return out, interp
    i = np.searchsorted(t_ref_us, t_state_us)
    ic = np.minimum(i, m - 1)
    exact = t_ref_us[ic] == t_state_us
    out[exact] = ref[ic[exact]]
    if m >= 2:
        period = float(np.median(np.diff(t_ref_us)))
        cand = ~exact & (i > 0) & (i < m)
        i1 = i[cand]
        i0 = i1 - 1
        ok = (t_ref_us[i1] - t_ref_us[i0]) <= MAX_REF_GAP_PERIODS * period
        rows = np.flatnonzero(cand)[ok]
        i0, i1 = i0[ok], i1[ok]
        if rows.size:
            t = t_state_us[rows] * 1e-6
            t0, t1 = t_ref_us[i0] * 1e-6, t_ref_us[i1] * 1e-6
            for c_p, c_v in ((0, 2), (1, 3)):
                p, v = _hermite(t, t0, t1, ref[i0, c_p], ref[i1, c_p], ref[i0, c_v],
                                ref[i1, c_v])
                out[rows, c_p] = p
                out[rows, c_v] = v
            w = (t - t0) / (t1 - t0)
            for c in (4, 5):
                out[rows, c] = (1 - w) * ref[i0, c] + w * ref[i1, c]
            interp[rows] = True
    return out, interp



def paired_in_window(a: tuple[np.ndarray, np.ndarray], b: tuple[np.ndarray, np.ndarray],
                     start_us: int, end_us: int
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The samples of two series at their common times within ``[start_us, end_us]``.

    Parameters
    ----------
    a, b : tuple of ndarray
        (time us, strictly increasing; values) of each series.
    start_us, end_us : int
        The window (us); ``start_us`` is also the origin of the returned times.

    Returns
    -------
    t_s : ndarray
        Common times from ``start_us`` (s).
    a_values, b_values : ndarray
        The values of ``a`` and ``b`` at those times.
    """
    common, ia, ib = np.intersect1d(a[0], b[0], assume_unique=True, return_indices=True)
    w = (common >= start_us) & (common <= end_us)
    return (common[w] - start_us) * 1e-6, a[1][ia][w], b[1][ib][w]


__all__ = ["MAX_REF_GAP_PERIODS", "match_reference", "paired_in_window"]
