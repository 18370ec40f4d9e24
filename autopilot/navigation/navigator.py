"""The state estimator the laws fly on: :class:`Navigator` (DVL + AHRS dead reckoning
corrected by heading and position fixes; the filter's maps are in
:mod:`autopilot.navigation.ekf`).

Use: hand it every sample as it arrives (:meth:`Navigator.add_dvl`,
:meth:`Navigator.add_ahrs`, :meth:`Navigator.add_fix`), then call :meth:`Navigator.step`
once per control step with the time; it returns the estimate ``(N, E, psi, u, v, r)`` the
laws take. :meth:`Navigator.status` reports flags, test ratios and uncertainty as
ArduPilot's EKF does in ESTIMATOR_STATUS.

Timing. The mean is integrated at every step (inputs held between their samples; a DVL or
AHRS sample acts from the step at which it arrives); the covariance, the heading update and
the fixes run once per epoch (``epoch_s``, 0.05 s by default: the downsampling PX4's EKF2
does with its IMU), so a step costs a few float operations and an epoch a few 7x7 products.

Late fixes. Each epoch boundary is kept for ``history_s`` (a ring of
:attr:`NavParams.history_epochs` records: the state and covariance after the heading update,
the fixes fused there and the inputs of the epoch that follows). A fix is fused at the
boundary nearest its time of validity, referred to it by the estimated velocity over the
offset (at most half an epoch), and the epochs since are re-run from their recorded inputs:
a fix that arrives late gives, once it has arrived, the estimate it would have given on
time. A fix older than the history is refused and counted. Each fix is gated once, when it
is first fused; a replay re-fuses the accepted ones and re-decides the heading updates.

Dead reckoning. Without fixes the position follows the DVL and the heading, its covariance
growing with the DVL noise, the heading and bias uncertainty. Without bottom lock (a sample
marked invalid, or no valid sample for ``dvl_timeout_s``) the last smoothed velocity is
held and the DVL-bias states stand for its error: at the loss (an epoch boundary) their
mean and covariance are saved and their variance grows by the held velocity's noise, then
by a random walk of density ``dropout_velocity_walk`` (so the position variance grows as
``q tau^3 / 3``, and fixes during the loss correct the held velocity); when the lock returns
(another boundary) the saved bias is restored, uncorrelated with the rest.

DVL gate. A valid sample differing from the last accepted one by more than the noise and
``dvl_accel_max_m_s2`` times the interval allow (chi-square, 2 dof) is refused and counted
(a bogus zero at cruise speed is); ``reset_after`` refusals in a row re-seed it.

What the laws see (:meth:`Navigator.estimate`): the position and heading of the filter,
whose jumps at each update are spread out (the remainder decays with ``correction_tau_s``);
the DVL velocity minus its estimated bias and the yaw rate minus the gyro bias, each
smoothed by a first-order filter (``surge_tau_s``, ``sway_tau_s``, ``yaw_rate_tau_s``): the
terminal laws' fractional powers amplify noise on the sway velocity most.
:meth:`Navigator.filter_estimate` is the filter's own.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from autopilot.navigation import ekf
from autopilot.navigation.ekf import IBG, IBH, IBU, IBV, IE, IN, IPSI, EpochInputs
from autopilot.navigation.measurements import AhrsSample, DvlSample, PositionFix
from autopilot.navigation.params import NavParams
from autopilot.navigation.status import NavFlags, NavStatus

Estimate = tuple[float, float, float, float, float, float]
MAX_PENDING_FIXES = 64
"""Fixes waiting for the next epoch beyond this many are dropped (oldest first) and counted."""
_EPS_S = 1e-9


@dataclass(slots=True)
class _Record:
    """One epoch boundary: the state after the heading update there, the fixes fused there
    (north, east, variance; ``reset`` True for a position reset), the change of bottom lock
    applied after them, and the inputs of the epoch that starts there (None while it
    runs)."""

    t_s: float
    x: np.ndarray
    P: np.ndarray
    heading_refused: bool = False
    fixes: list[tuple[float, float, float, bool]] = field(default_factory=list)
    inputs: EpochInputs | None = None
    transition: tuple[str, float] | None = None     # ("lost", hold variance) or ("relock", 0)


class Navigator:
    """The extended Kalman filter of :mod:`autopilot.navigation.ekf` with its bookkeeping
    (module text). ``north_m``, ``east_m``: the launch position (m), known to
    ``initial_position_sigma_m``; ``t0_s``: the time of the first :meth:`step` (s)."""

    def __init__(self, params: NavParams | None = None, north_m: float = 0.0,
                 east_m: float = 0.0, t0_s: float = 0.0) -> None:
        p = params if params is not None else NavParams()
        self.params = p
        d = math.radians
        self._noise = ekf.NoiseModel(p.heading_bias_tau_s, d(p.heading_bias_sigma_deg) ** 2,
                                     d(p.gyro_bias_walk_deg_s_sqrt_s) ** 2,
                                     p.dvl_bias_walk_m_s_sqrt_s ** 2)
        self._var_h = d(p.heading_sigma_deg) ** 2
        self._var_r = d(p.yaw_rate_sigma_deg_s) ** 2
        self._q_pfloor = p.position_walk_m_sqrt_s ** 2
        self._q_hfloor = d(p.heading_walk_deg_sqrt_s) ** 2
        self._q_drop = p.dropout_velocity_walk_m_s_sqrt_s ** 2
        x = np.zeros(ekf.N_STATES)
        x[IN], x[IE] = north_m, east_m
        s0 = p.initial_position_sigma_m ** 2
        self._P0_heading = (d(p.heading_bias_sigma_deg) ** 2, self._var_h)
        P = np.diag((s0, s0, math.pi ** 2, d(p.heading_bias_sigma_deg) ** 2,
                     d(p.gyro_bias_sigma_deg_s) ** 2, p.dvl_bias_sigma_m_s ** 2,
                     p.dvl_bias_sigma_m_s ** 2))
        self._x, self._P = x, P
        self._history: deque[_Record] = deque(maxlen=p.history_epochs)
        self._history.append(_Record(t0_s, x.copy(), P.copy()))
        self._t = self._t0 = t0_s
        self._heading_known = False
        # held inputs (raw) and their noise rates
        self._r = 0.0
        self._u = self._v = 0.0
        self._q_pos_rate = self._q_pfloor
        self._t_ahrs = self._t_dvl = -math.inf
        # sample intervals, measured from the second sample on (one epoch until then)
        self._dt_ahrs = self._dt_dvl = p.epoch_s
        self._q_psi_rate = self._var_r * self._dt_ahrs + self._q_hfloor
        # DVL lock and gate
        self._lock = False
        self._t_valid = -math.inf
        self._u_acc = self._v_acc = 0.0     # last accepted valid sample
        self._dvl_var = p.dvl_sigma_floor_m_s ** 2
        self._dropout = False                # lock lost after it was had
        self._b_saved: tuple[float, float, np.ndarray] | None = None
        self._dvl_run = 0
        # smoothing of what the laws see (raw values; biases subtracted on output)
        self._us = self._vs = self._rs = 0.0
        self._alpha_dt = -1.0
        self._alpha_u = self._alpha_v = self._alpha_r = 1.0
        self._alpha_c = 0.0
        self._cn = self._ce = self._cpsi = 0.0     # corrections not yet shown to the laws
        # pending samples and fixes
        self._new_dvl: list[DvlSample] = []
        self._new_ahrs: list[AhrsSample] = []
        self._pending: list[PositionFix] = []
        # counters and last ratios
        self.fixes_accepted = self.fixes_refused = self.fixes_out_of_window = 0
        self.fixes_dropped = self.position_resets = 0
        self.heading_refused = self.dvl_refused = 0
        self._fix_run = 0
        self._t_fix = -math.inf
        self._last_fix_refused = False
        self._pos_ratio = self._head_ratio = 0.0
        self._vel_d2 = 0.0
        # the running epoch (set by _start_epoch): its start state and partial sums
        self._n0 = self._e0 = self._psi0 = 0.0
        self._c0, self._s0 = 1.0, 0.0
        self._epoch_end = t0_s + p.epoch_s - _EPS_S
        self._dvl_timeout_s = p.dvl_timeout_s
        self._smooth_corrections = p.correction_tau_s > 0.0
        self._bg = self._bu = self._bv = 0.0
        self._phi = self._dn = self._de = self._cc = self._cs = 0.0
        self._q_pos = self._q_psi = self._q_b = 0.0
        self._hn = 0
        self._h0 = self._hsum = self._htau = 0.0
        self._start_epoch()

    # ---------------------------------------------------------------- inputs
    def add_dvl(self, sample: DvlSample) -> None:
        """A DVL sample (used from the next :meth:`step`)."""
        self._new_dvl.append(sample)

    def add_ahrs(self, sample: AhrsSample) -> None:
        """A heading and yaw-rate sample (used from the next :meth:`step`)."""
        self._new_ahrs.append(sample)

    def add_fix(self, fix: PositionFix) -> None:
        """A position fix (fused at its time of validity at the next epoch boundary)."""
        pending = self._pending
        if len(pending) >= MAX_PENDING_FIXES:
            pending.pop(0)
            self.fixes_dropped += 1
        pending.append(fix)

    # ---------------------------------------------------------------- the step
    def step(self, t: float) -> Estimate:
        """Advance to time ``t`` (s; a time before the last one is taken as the last) and
        return the estimate ``(N_m, E_m, psi_rad, u_m_s, v_m_s, r_rad_s)`` the laws see."""
        dt = t - self._t
        if dt > 0.0:
            self._integrate(dt)
            self._t = t
            a = self._alpha_c
            self._cn *= a
            self._ce *= a
            self._cpsi *= a
        if self._new_dvl:
            self._take_dvl()
        if self._new_ahrs:
            self._take_ahrs()
        if self._lock and self._t - self._t_valid > self._dvl_timeout_s:
            self._lose_lock()
        if self._t >= self._epoch_end:
            self._end_epoch_smoothed()
        return self.estimate()

    def _end_epoch_smoothed(self) -> None:
        """:meth:`_end_epoch`, its jump in position and heading kept from the laws' view."""
        before = self.filter_estimate()
        self._end_epoch()
        if self._smooth_corrections:
            after = self.filter_estimate()
            self._cn += before[0] - after[0]
            self._ce += before[1] - after[1]
            self._cpsi += before[2] - after[2]

    def estimate(self) -> Estimate:
        """What the laws see at the time of the last :meth:`step`: :meth:`filter_estimate`
        with its position and heading corrections spread over ``correction_tau_s``."""
        tau = self._t - self._t0
        bg, bu, bv, cc, cs = self._bg, self._bu, self._bv, self._cc, self._cs
        # ekf.displacement, inlined: this runs at every step
        bn = self._dn - (cc * bu - cs * bv)
        be = self._de - (cs * bu + cc * bv)
        k = 0.5 * bg * tau
        bn, be = bn + k * be, be - k * bn
        c0, s0 = self._c0, self._s0
        return (self._n0 + c0 * bn - s0 * be + self._cn, self._e0 + s0 * bn + c0 * be + self._ce,
                self._psi0 + self._phi - bg * tau + self._cpsi,
                self._us - bu, self._vs - bv, self._rs - bg)

    def filter_estimate(self) -> Estimate:
        """The filter's estimate at the time of the last :meth:`step`: its state at the last
        epoch boundary carried forward by the inputs since; the velocity and yaw rate
        smoothed (module text)."""
        tau = self._t - self._t0
        dn, de = ekf.displacement(self._psi0, self._bg, self._bu, self._bv, tau, self._dn,
                                  self._de, self._cc, self._cs)
        return (self._n0 + dn, self._e0 + de, self._psi0 + self._phi - self._bg * tau,
                self._us - self._bu, self._vs - self._bv, self._rs - self._bg)

    def _integrate(self, dt: float) -> None:
        """The inputs held over ``dt`` (s): the epoch sums of :class:`EpochInputs`, the
        input-noise variances and the laws' smoothing."""
        r, u, v = self._r, self._u, self._v
        phi = self._phi
        ph = phi + 0.5 * r * dt
        c, s = math.cos(ph), math.sin(ph)
        self._dn += (c * u - s * v) * dt
        self._de += (s * u + c * v) * dt
        self._cc += c * dt
        self._cs += s * dt
        self._phi = phi + r * dt
        if self._lock:
            self._q_pos += self._q_pos_rate * dt
        else:
            self._q_pos += self._q_pfloor * dt
            if self._dropout:
                self._q_b += self._q_drop * dt
        self._q_psi += self._q_psi_rate * dt
        if abs(dt - self._alpha_dt) > 1e-9:         # steps of k dt differ by rounding
            self._set_alphas(dt)
        if self._lock:
            self._us += self._alpha_u * (u - self._us)
            self._vs += self._alpha_v * (v - self._vs)
        self._rs += self._alpha_r * (r - self._rs)

    def _set_alphas(self, dt: float) -> None:
        """The smoothing factors of a step of ``dt`` s (first-order, exact discretisation)."""
        p = self.params
        self._alpha_dt = dt
        self._alpha_u = 1.0 - math.exp(-dt / p.surge_tau_s) if p.surge_tau_s else 1.0
        self._alpha_v = 1.0 - math.exp(-dt / p.sway_tau_s) if p.sway_tau_s else 1.0
        self._alpha_r = 1.0 - math.exp(-dt / p.yaw_rate_tau_s) if p.yaw_rate_tau_s else 1.0
        self._alpha_c = math.exp(-dt / p.correction_tau_s) if p.correction_tau_s else 0.0

    # ---------------------------------------------------------------- samples
    def _take_dvl(self) -> None:
        p = self.params
        for s in self._new_dvl:
            t_s = s.t_s
            if t_s <= self._t_dvl:
                continue                                  # stale or repeated
            interval = t_s - self._t_dvl
            self._t_dvl = t_s
            if interval < 1.0:
                self._dt_dvl = interval if interval > 1e-3 else 1e-3
            if not s.valid:
                if self._lock:
                    self._lose_lock()
                continue
            u, v = s.u_m_s, s.v_m_s
            sigma = s.sigma_m_s
            if sigma < p.dvl_sigma_floor_m_s:
                sigma = p.dvl_sigma_floor_m_s
            var = sigma * sigma
            t_valid = self._t_valid
            if t_valid > -math.inf:
                allow = p.dvl_accel_max_m_s2 * (t_s - t_valid)
                du, dv = u - self._u_acc, v - self._v_acc
                d2 = self._vel_d2 = (du * du + dv * dv) / (2.0 * var + allow * allow)
                if d2 > p.dvl_gate_chi2 and self._dvl_run + 1 < p.reset_after:
                    self._dvl_run += 1
                    self.dvl_refused += 1
                    continue
            else:                                         # the first: no smoothing history
                self._us, self._vs = u, v
            if self._dropout:
                self._relock()
            self._dvl_run = 0
            self._dvl_var = var
            self._u_acc = self._u = u
            self._v_acc = self._v = v
            self._t_valid = t_s
            self._lock = True
            self._q_pos_rate = var * self._dt_dvl + self._q_pfloor
        self._new_dvl.clear()

    def _lose_lock(self) -> None:
        """Bottom lock lost: an epoch boundary, the DVL bias saved and widened by the
        held (smoothed) velocity's noise variance, the smoothed velocity held."""
        p = self.params
        tau_v = max(min(p.surge_tau_s, p.sway_tau_s), self._dt_dvl)
        hold_var = self._dvl_var * min(1.0, self._dt_dvl / (2.0 * tau_v))
        self._boundary_with(("lost", hold_var))
        self._lock = False
        self._dropout = True
        self._u, self._v = self._us, self._vs

    def _relock(self) -> None:
        """Bottom lock back: an epoch boundary, the saved DVL bias restored; the smoothed
        velocity moved so that what the laws see does not jump."""
        bu, bv = float(self._x[IBU]), float(self._x[IBV])
        self._boundary_with(("relock", 0.0))
        self._dropout = False
        self._us += float(self._x[IBU]) - bu
        self._vs += float(self._x[IBV]) - bv

    def _boundary_with(self, transition: tuple[str, float]) -> None:
        """End the running epoch now (unless it has just begun) and apply ``transition`` to
        the state at the new boundary, recording it there for replays."""
        if self._t > self._t0:
            self._end_epoch_smoothed()
        rec = self._history[-1]
        rec.transition = transition
        self._apply_transition(self._x, self._P, transition)
        self._start_epoch()

    def _apply_transition(self, x: np.ndarray, P: np.ndarray,
                          transition: tuple[str, float]) -> None:
        kind, hold_var = transition
        b = slice(IBU, IBV + 1)
        if kind == "lost":
            self._b_saved = (float(x[IBU]), float(x[IBV]), P[b, b].copy())
            P[IBU, IBU] += hold_var
            P[IBV, IBV] += hold_var
        elif self._b_saved is not None:
            x[IBU], x[IBV], cov = self._b_saved
            P[b, :] = 0.0
            P[:, b] = 0.0
            P[b, b] = cov

    def _take_ahrs(self) -> None:
        for s in self._new_ahrs:
            t_s = s.t_s
            if t_s <= self._t_ahrs:
                continue
            interval = t_s - self._t_ahrs
            self._t_ahrs = t_s
            if interval < 1.0:
                dt_a = self._dt_ahrs = interval if interval > 1e-4 else 1e-4
                self._q_psi_rate = self._var_r * dt_a + self._q_hfloor
            self._r = s.yaw_rate_rad_s
            if not self._heading_known:
                self._init_heading(s)
                continue
            ref = s.heading_rad - self._phi       # measures psi0 + b_h (epoch start)
            if self._hn == 0:
                self._h0 = ref
                self._hsum = 0.0
            else:
                d = ref - self._h0
                self._hsum += d if -math.pi <= d < math.pi else ekf.wrap(d)
            self._hn += 1
            self._htau += self._t - self._t0
        self._new_ahrs.clear()

    def _init_heading(self, s: AhrsSample) -> None:
        """The first heading: psi = h at the epoch start, b_h = 0 with its prior."""
        self._heading_known = True
        self._rs = s.yaw_rate_rad_s
        var_b, var_h = self._P0_heading
        x, P = self._x, self._P
        x[IPSI] = s.heading_rad - self._phi + self._bg * (self._t - self._t0)
        x[IBH] = 0.0
        P[IPSI, :] = P[:, IPSI] = 0.0
        P[IBH, :] = P[:, IBH] = 0.0
        P[IPSI, IPSI] = var_h + var_b
        P[IPSI, IBH] = P[IBH, IPSI] = -var_b
        P[IBH, IBH] = var_b
        self._psi0 = float(x[IPSI])
        self._c0, self._s0 = math.cos(self._psi0), math.sin(self._psi0)
        # no replay across the heading's start: the boundary before it is the oldest kept
        rec = self._history[-1]
        rec.x, rec.P = x.copy(), P.copy()
        rec.fixes.clear()
        while len(self._history) > 1:
            self._history.popleft()

    # ---------------------------------------------------------------- epochs
    def _start_epoch(self) -> None:
        x = self._x
        self._n0, self._e0, self._psi0 = float(x[IN]), float(x[IE]), float(x[IPSI])
        self._c0, self._s0 = math.cos(self._psi0), math.sin(self._psi0)
        self._bg, self._bu, self._bv = float(x[IBG]), float(x[IBU]), float(x[IBV])
        self._t0 = self._t
        self._epoch_end = self._t + self.params.epoch_s - _EPS_S
        self._phi = self._dn = self._de = self._cc = self._cs = 0.0
        self._q_pos = self._q_psi = self._q_b = 0.0
        self._hn = 0
        self._h0 = self._hsum = self._htau = 0.0

    def _end_epoch(self) -> None:
        T = self._t - self._t0
        if self._hn:
            n = self._hn
            # referred to the epoch's end by the gyro (its bias over hdt is taken at fusion)
            hz = self._h0 + self._hsum / n + self._phi
            hr = self._var_h / n
            hdt = T - self._htau / n
        else:
            hz, hr, hdt = math.nan, 0.0, 0.0
        inp = EpochInputs(T, self._phi, self._dn, self._de, self._cc, self._cs, self._q_pos,
                          self._q_psi, hz, hr, hdt, self._q_b)
        hist = self._history
        hist[-1].inputs = inp
        x, P = ekf.predict(self._x, self._P, inp, self._noise)
        refused = self._heading(x, P, inp, count=True)
        hist.append(_Record(self._t, x.copy(), P.copy(), refused))
        self._x, self._P = x, P
        if self._pending:
            self._fuse_pending()
        self._start_epoch()

    def _heading(self, x: np.ndarray, P: np.ndarray, inp: EpochInputs, count: bool) -> bool:
        """The epoch's heading update in place; True if refused (counted if ``count``)."""
        if not (self._heading_known and inp.hz == inp.hz):
            return False
        z = inp.hz - float(x[IBG]) * inp.hdt
        up = ekf.heading_update(x, P, z, inp.hr, self.params.heading_gate_chi2)
        self._head_ratio = up.ratio
        if not up.accepted and count:
            self.heading_refused += 1
        return not up.accepted

    # ---------------------------------------------------------------- fixes
    def _fuse_pending(self) -> None:
        """Place every pending fix at its boundary and re-run the epochs from the earliest."""
        hist = self._history
        half = 0.5 * self.params.epoch_s
        t_first, t_last = hist[0].t_s, hist[-1].t_s
        placed: dict[int, list[PositionFix]] = {}
        for fix in sorted(self._pending, key=lambda f: f.t_s):
            if not t_first - half <= fix.t_s <= t_last + half:
                self.fixes_out_of_window += 1
                continue
            j = self._nearest(fix.t_s)
            placed.setdefault(j, []).append(fix)
        self._pending.clear()
        if placed:
            self._replay(min(placed), placed)

    def _nearest(self, t: float) -> int:
        hist = self._history
        best, best_d = len(hist) - 1, math.inf
        for j in range(len(hist) - 1, -1, -1):
            d = abs(hist[j].t_s - t)
            if d < best_d:
                best, best_d = j, d
            elif d > best_d:
                break
        return best

    def _replay(self, start: int, placed: dict[int, list[PositionFix]]) -> None:
        """Re-run the boundaries from ``start``: fuse the fixes recorded there and the new
        ones, predict with the recorded inputs, redo the heading update."""
        hist = self._history
        rec = hist[start]
        x, P = rec.x.copy(), rec.P.copy()
        last = len(hist) - 1
        for j in range(start, last + 1):
            rec = hist[j]
            if j > start:
                prev = hist[j - 1].inputs
                assert prev is not None
                x, P = ekf.predict(x, P, prev, self._noise)
                refused = self._heading(x, P, prev, count=False)
                if refused != rec.heading_refused:
                    self.heading_refused += 1 if refused else -1
                rec.heading_refused = refused
                rec.x, rec.P = x.copy(), P.copy()
            for zn, ze, r, reset in rec.fixes:
                if reset:
                    ekf.reset_position(x, P, zn, ze, r)
                else:
                    ekf.fix_update(x, P, zn, ze, r, self.params.fix_gate_chi2, force=True)
            for fix in placed.get(j, ()):
                self._gate_fix(x, P, rec, fix)
            if rec.transition is not None:
                self._apply_transition(x, P, rec.transition)
        self._x, self._P = x, P

    def _gate_fix(self, x: np.ndarray, P: np.ndarray, rec: _Record, fix: PositionFix) -> None:
        """Gate and fuse a new fix at boundary ``rec`` (in place), recording the outcome."""
        p = self.params
        zn, ze = self._refer(rec, fix)
        sigma = max(fix.sigma_m, p.fix_sigma_floor_m)
        r = sigma * sigma
        up = ekf.fix_update(x, P, zn, ze, r, p.fix_gate_chi2)
        self._pos_ratio = up.ratio
        if up.accepted:
            self.fixes_accepted += 1
            self._fix_run = 0
            rec.fixes.append((zn, ze, r, False))
        else:
            self.fixes_refused += 1
            self._fix_run += 1
            if self._fix_run >= p.reset_after:
                ekf.reset_position(x, P, zn, ze, r)
                rec.fixes.append((zn, ze, r, True))
                self.position_resets += 1
                self._fix_run = 0
        self._last_fix_refused = not up.accepted
        if up.accepted or self._fix_run == 0:       # fused, or a reset to it
            self._t_fix = max(self._t_fix, fix.t_s)

    def _refer(self, rec: _Record, fix: PositionFix) -> tuple[float, float]:
        """The fix moved from its time of validity to the boundary ``rec`` by the velocity of
        the epoch that starts (or else ends) there."""
        offset = rec.t_s - fix.t_s
        inp = rec.inputs
        if inp is None:
            hist = self._history
            inp = hist[-2].inputs if len(hist) > 1 else None
        if offset == 0.0 or inp is None or inp.T <= 0.0:
            return fix.north_m, fix.east_m
        x = rec.x
        dn, de = ekf.displacement(float(x[IPSI]), float(x[IBG]), float(x[IBU]),
                                  float(x[IBV]), inp.T, inp.dn, inp.de, inp.cc, inp.cs)
        return fix.north_m + dn / inp.T * offset, fix.east_m + de / inp.T * offset

    # ---------------------------------------------------------------- status
    @property
    def history_length(self) -> int:
        """Epoch boundaries kept for late fixes now (at most
        :attr:`NavParams.history_epochs`)."""
        return len(self._history)

    def state(self) -> np.ndarray:
        """The state at the last epoch boundary (copy, order of
        :data:`autopilot.navigation.ekf.STATE_NAMES`)."""
        return self._x.copy()

    def covariance(self) -> np.ndarray:
        """The covariance at the last epoch boundary (7x7 copy, order of
        :data:`autopilot.navigation.ekf.STATE_NAMES`)."""
        return self._P.copy()

    def position_sigma_m(self) -> float:
        """The horizontal standard deviation ``sqrt(P_NN + P_EE)`` now (m)."""
        P = self._P
        return math.sqrt(float(P[IN, IN]) + float(P[IE, IE]) + 2.0 * self._q_pos)

    def status(self) -> NavStatus:
        """Flags, test ratios, uncertainty and counters at the last :meth:`step`."""
        p = self.params
        P, x = self._P, self._x
        # the covariance grows within the epoch by the integrated input noise
        pnn = float(P[IN, IN]) + self._q_pos
        pee = float(P[IE, IE]) + self._q_pos
        acc = math.sqrt(pnn + pee)
        since = self._t - self._t_fix if self._t_fix > -math.inf else None
        flags = NavFlags(0)
        if self._heading_known:
            flags |= NavFlags.ATTITUDE
        if self._lock:
            flags |= NavFlags.VELOCITY_HORIZ
        good = acc <= p.max_position_sigma_m
        if good and self._heading_known:
            flags |= NavFlags.POS_HORIZ_REL
            if since is not None and since <= p.fix_timeout_s:
                flags |= NavFlags.POS_HORIZ_ABS
        if not self._lock and (since is None or since > p.fix_timeout_s):
            flags |= NavFlags.CONST_POS_MODE
        if self._last_fix_refused:
            flags |= NavFlags.GPS_GLITCH
        return NavStatus(
            self._t, flags, self._pos_ratio, math.sqrt(self._vel_d2 / p.dvl_gate_chi2),
            self._head_ratio, acc,
            (pnn, float(P[IN, IE]), pee),
            math.sqrt(max(float(P[IPSI, IPSI]) + self._q_psi, 0.0)), float(x[IBH]),
            float(x[IBG]), (float(x[IBU]), float(x[IBV])), self.fixes_accepted,
            self.fixes_refused, self.fixes_out_of_window, self.fixes_dropped,
            self.position_resets, self.heading_refused, self.dvl_refused, since)


__all__ = ["MAX_PENDING_FIXES", "Estimate", "NavFlags", "NavStatus", "Navigator"]
