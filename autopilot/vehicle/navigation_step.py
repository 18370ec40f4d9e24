"""The vehicle's navigation: what the laws fly on, and the failsafe on its uncertainty.

``direct`` (the default): the state as the sim measured it (LOCAL_POSITION_NED + ATTITUDE
of system 250, component 191), unchanged. ``ekf``: the estimate of the same
:class:`autopilot.navigation.Navigator` that ``auv-experiment --navigation ekf`` uses, fed
with the sensor messages of the sim's components (:mod:`autopilot.link.sensors`: DVL
ODOMETRY from 197, AHRS ATTITUDE from 200, position fixes GLOBAL_VISION_POSITION_ESTIMATE
from 158). The measured state's ``time_boot_ms`` stays the clock: every sample received
before the state of step k is decoded and handed to the filter at step k, a fix arriving
then (its arrival time is that step's), then the filter steps to t_k. The filter starts at
the position of the first state (the launch position, as the offline runner starts it).
A sim with exact sensors sends no sensor messages: until the first valid one arrives the
filter is fed each step with the measured state as exact samples (what the offline runner
does with exact sensors); from it on, only with sensor messages.

Untrusted input. A sensor message is kept raw (at most :data:`MAX_QUEUED` per step, more
are dropped and counted) and decoded at the next state: a field missing, of the wrong type,
out of range (:mod:`autopilot.navigation.measurements`) or a time of validity after the
state's time (+ :data:`FUTURE_TOLERANCE_S`) is refused and counted (:attr:`NavigationStep.
refused`, NAMED_VALUE_FLOAT ``nav_rej``; a STATUSTEXT ``nav: N sensor messages refused``
at the first and then at most every 10 s of sim time). Nothing a message holds raises out of here.

Failsafe. Every :data:`CHECK_PERIOD_S` of sim time the horizontal uncertainty
``sqrt(P_NN + P_EE)`` is compared with NAV_POS_MAX (``max_position_sigma_m``). Crossing it
is said once (STATUSTEXT, CRITICAL: ``nav uncertainty 2.1 m > NAV_POS_MAX: standby``) with
the action of NAV_FS_ACTION: ``standby`` (the
default: stop, actuators zero, an AUV's way of surfacing for a fix), ``loiter`` (circle at
the estimate) or ``none`` (report only); the action is taken if the vehicle is armed and
not in STANDBY (LOITER is not re-entered). Coming back under the bound is said too
(NOTICE: ``nav uncertainty 1.2 m within NAV_POS_MAX``); the vehicle does not resume by
itself.

Parameters. NAV_POS_MAX and the gates and floors read at every update take effect at once;
a change of any other noise figure restarts the filter at its current position estimate
(a new prior, the heading again from the next AHRS sample).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Protocol

from pymavlink.dialects.v20 import common as mav

from autopilot.link import sensors
from autopilot.model.dynamics import State
from autopilot.navigation import AhrsSample, DvlSample, Navigator, NavParams, NavStatus
from autopilot.navigation.measurements import PositionFix
from autopilot.validation import ParameterError
from autopilot.vehicle.modes import Mode
from autopilot.vehicle.settings import NAV_FAILSAFE_ACTIONS

MAX_QUEUED = 32
"""Sensor messages kept between two states; beyond, the newest are dropped and counted."""
FUTURE_TOLERANCE_S = 2e-3
"""How far after the state's time a sample's time of validity may be (s: the ms rounding of
ATTITUDE's ``time_boot_ms``)."""
CHECK_PERIOD_S = 0.1
"""Sim-time period of the uncertainty check (s)."""
REPORT_PERIOD_S = 10.0
"""Least sim time between two STATUSTEXTs about refused sensor messages (s)."""
LIVE_FIELDS = frozenset({"max_position_sigma_m", "fix_timeout_s", "fix_gate_chi2",
                         "heading_gate_chi2", "dvl_gate_chi2", "fix_sigma_floor_m",
                         "dvl_sigma_floor_m_s"})
"""NavParams fields the filter reads at every update: changed without a restart."""
_KINDS = {sensors.DVL_COMPID: "ODOMETRY", sensors.AHRS_COMPID: "ATTITUDE",
          sensors.FIX_COMPID: "GLOBAL_VISION_POSITION_ESTIMATE"}
SENSOR_COMPIDS = frozenset(_KINDS)


class NavHost(Protocol):
    """What the navigation step needs of the vehicle."""

    armed: bool
    mode: Mode

    @property
    def settings(self) -> Any: ...

    def statustext(self, text: str, severity: int = ...) -> None: ...

    def set_mode(self, mode: Mode) -> int: ...


_FIELDS = {sensors.DVL_COMPID: ("time_usec", "child_frame_id", "vx", "vy",
                                 "velocity_covariance", "quality"),
           sensors.AHRS_COMPID: ("time_boot_ms", "yaw", "yawspeed"),
           sensors.FIX_COMPID: ("usec", "x", "y", "covariance")}
"""The fields each decoder of :mod:`autopilot.link.sensors` takes, by component."""


class NavigationStep:
    """The navigation of the vehicle ``host`` (module text); ``mode`` 'direct' or 'ekf'."""

    def __init__(self, host: NavHost, mode: str, params: NavParams) -> None:
        if mode not in ("direct", "ekf"):
            raise ParameterError(f"navigation: expected 'direct' or 'ekf', got {mode!r}")
        self.host = host
        self.mode = mode
        self.active = mode == "ekf"
        self.params = params
        self.navigator: Navigator | None = None
        self.fed_by_sensors = False
        self.refused = 0          # sensor messages refused (decoding, range, time)
        self.dropped = 0          # beyond MAX_QUEUED between two states
        self.accepted = 0
        self._queue: list[tuple[int, tuple]] = []
        self._t: float | None = None
        self._next_check = 0.0
        self._over = False
        self._next_report = 0.0
        self._reported = 0

    # ---------------------------------------------------------------- inputs
    def on_sensor(self, compid: int, msg: Any) -> None:
        """A pymavlink message from a sensor component of the sim (kept until the next
        state; a message of another type than the component's is not a sample)."""
        if self.active and msg.get_type() == _KINDS.get(compid):
            self._keep(compid, tuple(getattr(msg, name, None) for name in _FIELDS[compid]))

    def on_decoded(self, compid: int, mtype: str, values: dict) -> None:
        """:meth:`on_sensor` of a message decoded by
        :func:`autopilot.link.fastcodec.decode_sensors` (type name, fields by name)."""
        if self.active and mtype == _KINDS.get(compid):
            self._keep(compid, tuple(values.get(name) for name in _FIELDS[compid]))

    def _keep(self, compid: int, fields: tuple) -> None:
        if len(self._queue) >= MAX_QUEUED:
            self.dropped += 1
            return
        self._queue.append((compid, fields))

    def on_state(self, t: float, x: State) -> State:
        """The state the laws fly on at sim time ``t`` (s) given the measured ``x``."""
        if not self.active:
            return x
        nav = self.navigator
        if nav is None or (self._t is not None and t < self._t):
            nav = self._start(t, x[0], x[1])
        self._t = t
        if self._queue:
            self._take(nav, t)
        if not self.fed_by_sensors:
            self._feed_exact(nav, t, x)
        est = nav.step(t)
        if t >= self._next_check:
            self._next_check = t + CHECK_PERIOD_S
            self._check(nav)
        return est

    def _start(self, t: float, north: float, east: float) -> Navigator:
        self.navigator = Navigator(self.params, north, east, t)
        self._next_check = t
        return self.navigator

    def _take(self, nav: Navigator, t: float) -> None:
        """Decode the queued messages at the state of time ``t`` (module text)."""
        queue, self._queue = self._queue, []
        bad = 0
        for compid, f in queue:
            try:
                sample = self._decode(compid, f, t)
            except Exception:                 # whatever a field holds, nothing escapes
                sample = None
            if sample is None:
                bad += 1
                continue
            self.accepted += 1
            self.fed_by_sensors = True
            if isinstance(sample, DvlSample):
                nav.add_dvl(sample)
            elif isinstance(sample, AhrsSample):
                nav.add_ahrs(sample)
            else:
                nav.add_fix(sample)
        if bad:
            self.refused += bad
            if t >= self._next_report or self._reported == 0:
                self._next_report = t + REPORT_PERIOD_S
                self._reported = self.refused
                self.host.statustext(f"nav: {self.refused} sensor messages refused",
                                     mav.MAV_SEVERITY_WARNING)

    @staticmethod
    def _decode(compid: int, f: tuple, t: float) -> DvlSample | AhrsSample | PositionFix | None:
        sample: DvlSample | AhrsSample | PositionFix | None
        if compid == sensors.DVL_COMPID:
            sample = sensors.decode_dvl(*f)
        elif compid == sensors.AHRS_COMPID:
            sample = sensors.decode_ahrs(*f)
        else:
            usec, north, east, cov = f         # arrival t: a fix from the future is refused
            return sensors.decode_fix(usec, north, east, cov, t)
        if sample is not None and sample.t_s > t + FUTURE_TOLERANCE_S:
            return None
        return sample

    def _feed_exact(self, nav: Navigator, t: float, x: State) -> None:
        """The measured state as exact samples (a sim without sensor messages)."""
        try:
            nav.add_dvl(DvlSample(t, x[3], x[4]))
            nav.add_ahrs(AhrsSample(t, x[2], x[5]))
            nav.add_fix(PositionFix(t, t, x[0], x[1]))
        except ParameterError:
            self.refused += 1

    # ---------------------------------------------------------------- failsafe
    def _check(self, nav: Navigator) -> None:
        sigma = nav.position_sigma_m()
        bound = self.params.max_position_sigma_m
        host = self.host
        if sigma > bound and not self._over:
            self._over = True
            action = host.settings.nav_failsafe
            host.statustext(f"nav uncertainty {sigma:.1f} m > NAV_POS_MAX: {action}",
                            mav.MAV_SEVERITY_CRITICAL)
            if host.armed and host.mode is not Mode.STANDBY:
                if action == "standby":
                    host.set_mode(Mode.STANDBY)
                elif action == "loiter" and host.mode is not Mode.LOITER:
                    host.set_mode(Mode.LOITER)
        elif sigma <= bound and self._over:
            self._over = False
            host.statustext(f"nav uncertainty {sigma:.1f} m within NAV_POS_MAX",
                            mav.MAV_SEVERITY_NOTICE)

    # ---------------------------------------------------------------- status, parameters
    def status(self) -> NavStatus | None:
        """The filter's status now (None: ``direct``, or before the first state)."""
        return self.navigator.status() if self.navigator is not None else None

    @property
    def uncertainty_exceeded(self) -> bool:
        """Whether the position uncertainty is above the bound (the failsafe holds)."""
        return self._over

    def configure(self, params: NavParams) -> None:
        """New filter parameters (module text: live fields at once, others restart)."""
        old, self.params = self.params, params
        nav = self.navigator
        if nav is None or params == old:
            return
        changed = {f.name for f in dataclasses.fields(NavParams)
                   if getattr(params, f.name) != getattr(old, f.name)}
        if changed <= LIVE_FIELDS:
            nav.params = params
            return
        n, e = nav.filter_estimate()[:2]
        self._start(self._t if self._t is not None else 0.0, n, e)


def estimator_status(mav_encoder: Any, status: NavStatus, time_usec: int) -> Any:
    """ESTIMATOR_STATUS of a filter status: flags (ESTIMATOR_STATUS_FLAGS' values), the
    velocity, horizontal position and heading (``mag_ratio``) test ratios, the horizontal
    position accuracy (m); the vertical, terrain and airspeed fields 0."""
    def f32(v: float) -> float:
        return v if math.isfinite(v) and abs(v) < 3.0e38 else 0.0
    return mav_encoder.estimator_status_encode(
        time_usec, int(status.flags), f32(status.vel_ratio), f32(status.pos_horiz_ratio),
        0.0, f32(status.heading_ratio), 0.0, 0.0, f32(status.pos_horiz_accuracy_m), 0.0)


__all__ = ["CHECK_PERIOD_S", "FUTURE_TOLERANCE_S", "LIVE_FIELDS", "MAX_QUEUED",
           "NAV_FAILSAFE_ACTIONS", "SENSOR_COMPIDS", "NavHost", "NavigationStep",
           "estimator_status"]
