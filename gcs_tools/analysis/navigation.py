"""The ground truth and the navigation error in ``auv-gcs analyze``.

With sensor errors on, the sim publishes its true state on a component of its own
(LOCAL_POSITION_NED + ATTITUDE of 250/192, :data:`autopilot.link.ids.TRUTH_COMPID`;
:mod:`sim.sensor_link`) beside the state as measured (250/191). The analysis then takes
the truth for the vehicle's track, so tracking is on the truth; without it (exact sensors)
250/191 is the truth and is taken (:func:`state_topics`).

The navigation error (:func:`navigation_summary`) is the vehicle's reported position
(LOCAL_POSITION_NED of 1/1: the state its laws fly on, the filter's estimate with
``--navigation ekf``) minus the truth at the same sim time (``time_boot_ms``; a vehicle
report without a truth sample of that millisecond is not counted), over the analysis
window: ``navigation_error_rms_m``, ``navigation_error_max_m`` (horizontal, m) and
``navigation_error_samples``; None for all three without a truth channel or without
reports.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from autopilot.link import ids

_TRUTH = f"/mavlink/{ids.SIM_SYSID}/{ids.TRUTH_COMPID}/"
_SIM = f"/mavlink/{ids.SIM_SYSID}/{ids.SIM_COMPID}/"
TOPIC_TRUTH_POS = _TRUTH + "LOCAL_POSITION_NED"
TOPIC_TRUTH_ATT = _TRUTH + "ATTITUDE"
TOPIC_VEHICLE_POS = f"/mavlink/{ids.VEHICLE_SYSID}/{ids.VEHICLE_COMPID}/LOCAL_POSITION_NED"
TOPICS = (TOPIC_TRUTH_POS, TOPIC_TRUTH_ATT, TOPIC_VEHICLE_POS)
"""The channels this module reads (besides the sim's state)."""


def has_truth(channels: Mapping[str, Any]) -> bool:
    """Whether the log holds the sim's separate truth channels with messages."""
    return all(t in channels and channels[t].messages for t in (TOPIC_TRUTH_POS,
                                                                 TOPIC_TRUTH_ATT))


def state_topics(channels: Mapping[str, Any]) -> tuple[str, str, str]:
    """(position topic, attitude topic, what they are) of the vehicle's true track."""
    if has_truth(channels):
        return TOPIC_TRUTH_POS, TOPIC_TRUTH_ATT, "truth (250/192)"
    return _SIM + "LOCAL_POSITION_NED", _SIM + "ATTITUDE", "sim state (250/191)"


def navigation_summary(channels: Mapping[str, Any], st_us: np.ndarray, st: np.ndarray,
                       start_us: int, end_us: int) -> dict[str, Any]:
    """``state_source`` and the navigation error over ``[start_us, end_us]`` (module
    text); ``st_us``, ``st`` the true state samples (time us, columns x, y, ...)."""
    out: dict[str, Any] = {"state_source": state_topics(channels)[2],
                           "navigation_error_rms_m": None, "navigation_error_max_m": None,
                           "navigation_error_samples": 0}
    vp = channels.get(TOPIC_VEHICLE_POS)
    if not has_truth(channels) or vp is None or not vp.messages:
        return out
    rows = [(m["time_boot_ms"], m["x"], m["y"]) for m in vp.messages
            if m.get("x") is not None and m.get("y") is not None]
    if not rows:
        return out
    est = np.array(rows, dtype=float)
    est_us = np.rint(est[:, 0] * 1000).astype(np.int64)
    keep = (est_us >= start_us) & (est_us <= end_us)
    est_us, est = est_us[keep], est[keep]
    _, ie, it = np.intersect1d(est_us, st_us, assume_unique=False, return_indices=True)
    if ie.size == 0:
        return out
    e = np.hypot(est[ie, 1] - st[it, 0], est[ie, 2] - st[it, 1])
    out.update(navigation_error_rms_m=float(np.sqrt(np.mean(e * e))),
               navigation_error_max_m=float(np.max(e)),
               navigation_error_samples=int(e.size))
    return out


__all__ = ["TOPICS", "TOPIC_TRUTH_ATT", "TOPIC_TRUTH_POS", "TOPIC_VEHICLE_POS", "has_truth",
           "navigation_summary", "state_topics"]
