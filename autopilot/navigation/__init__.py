"""The state estimator: dead reckoning on a DVL and an AHRS, corrected by heading and by
position fixes that may arrive late (pure: no sockets, clocks or pymavlink).

measurements  DvlSample, AhrsSample, PositionFix: the validated records it consumes
params        NavParams: noise figures, gates, history, the uncertainty bound; load_nav_params
ekf           the extended Kalman filter's epoch maps (prediction, heading and fix updates)
navigator     Navigator: the filter with its bookkeeping (epochs, late fixes, DVL lock,
              what the laws see)
status        NavFlags, NavStatus: what it reports (ESTIMATOR_STATUS's flags and ratios)
"""

from autopilot.navigation.measurements import AhrsSample, DvlSample, PositionFix
from autopilot.navigation.navigator import Estimate, Navigator
from autopilot.navigation.params import NavParams, load_nav_params
from autopilot.navigation.status import NavFlags, NavStatus

NAVIGATION_MODES = ("direct", "ekf")
"""What the laws fly on: ``direct`` the measured state as it comes (each channel held between
its samples), ``ekf`` the :class:`Navigator`'s estimate."""

__all__ = ["NAVIGATION_MODES", "AhrsSample", "DvlSample", "Estimate", "NavFlags", "NavParams",
           "NavStatus", "Navigator", "PositionFix", "load_nav_params"]
