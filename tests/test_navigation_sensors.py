"""The sensor models the navigation filter is fed by: each sensor at its own rate, fix
latency, DVL dropouts that read invalid (never zero), fix outliers, heading-bias drift; and
today's options unchanged (checked against the previous implementation, kept here)."""

from __future__ import annotations

import math
import random
from collections import deque

import numpy as np
import pytest

from autopilot.validation import ParameterError
from sim.truth import SensorModel, SensorParams, SensorSuite

DT = 0.005


def states(n, seed=0):
    """A random walk of plausible states (x, y, psi, u, v, r)."""
    rng = random.Random(seed)
    x = [0.0, 0.0, 0.3, 1.0, 0.0, 0.0]
    out = []
    for _ in range(n):
        x = [x[0] + 0.005 * x[3], x[1] + 0.005, x[2] + rng.gauss(0, 1e-3),
             x[3] + rng.gauss(0, 1e-3), rng.gauss(0, 0.01), rng.gauss(0, 0.02)]
        out.append(tuple(x))
    return out


class PreviousSensorModel:
    """The sensor model as it was before the sensors had their own rates (reference)."""

    def __init__(self, p: SensorParams) -> None:
        self._gauss = random.Random(p.seed).gauss
        self._sig = (p.position_sigma_m, p.velocity_sigma_m_s,
                     math.radians(p.heading_sigma_deg), math.radians(p.yaw_rate_sigma_deg_s))
        self._bias = (p.position_bias_north_m, p.position_bias_east_m,
                      math.radians(p.heading_bias_deg), p.velocity_bias_surge_m_s,
                      p.velocity_bias_sway_m_s, math.radians(p.yaw_rate_bias_deg_s))
        self._period = p.position_fix_period_s
        self._next_fix = -math.inf
        self._fix = (0.0, 0.0)
        self._queue: deque = deque(maxlen=p.latency_steps + 1)

    def _noise(self, sigma):
        return sigma * self._gauss(0.0, 1.0) if sigma > 0.0 else 0.0

    def measure(self, t, x):
        sp, sv, sh, sr = self._sig
        bx, by, bh, bu, bv, br = self._bias
        if self._period is None or t >= self._next_fix - 1e-9:
            self._fix = (x[0] + bx + self._noise(sp), x[1] + by + self._noise(sp))
            if self._period is not None:
                self._next_fix = (math.floor(t / self._period + 1e-9) + 1) * self._period
        meas = (self._fix[0], self._fix[1], x[2] + bh + self._noise(sh),
                x[3] + bu + self._noise(sv), x[4] + bv + self._noise(sv),
                x[5] + br + self._noise(sr))
        q = self._queue
        q.append(meas)
        return q[0]


def test_todays_options_give_todays_measurements_to_the_bit():
    # Over seeded random settings of the options that existed before: every output equal.
    traj = states(3000, seed=7)
    for seed in range(40):
        rng = random.Random(seed)
        p = SensorParams(
            position_sigma_m=rng.choice([0.0, 0.5]), velocity_sigma_m_s=rng.choice([0.0, 0.01]),
            heading_sigma_deg=rng.choice([0.0, 0.5]),
            yaw_rate_sigma_deg_s=rng.choice([0.0, 0.1]),
            position_bias_north_m=rng.uniform(-1, 1), position_bias_east_m=rng.uniform(-1, 1),
            velocity_bias_surge_m_s=rng.choice([0.0, 0.02]), heading_bias_deg=rng.uniform(-2, 2),
            yaw_rate_bias_deg_s=rng.choice([0.0, 0.05]),
            position_fix_period_s=rng.choice([None, 0.5, 1.0, 3.3]),
            latency_steps=rng.choice([0, 1, 4]), seed=seed)
        new, old = SensorModel(p), PreviousSensorModel(p)
        for k, x in enumerate(traj):
            assert new.measure(k * DT, x) == old.measure(k * DT, x)


def test_each_sensor_at_its_own_rate():
    p = SensorParams(dvl_rate_hz=10.0, ahrs_rate_hz=50.0, position_fix_period_s=2.0)
    suite = SensorSuite(p)
    dvl_t, ahrs_t, fix_t = [], [], []
    for k, x in enumerate(states(1201)):
        t = k * DT
        dvl, ahrs, fixes = suite.measure(t, x)
        if dvl is not None:
            dvl_t.append(dvl.t_s)
            assert (dvl.u_m_s, dvl.v_m_s) == (x[3], x[4])
        if ahrs is not None:
            ahrs_t.append(ahrs.t_s)
            assert (ahrs.heading_rad, ahrs.yaw_rate_rad_s) == (x[2], x[5])
        fix_t += [f.t_s for f in fixes]
    np.testing.assert_allclose(dvl_t, np.arange(61) * 0.1, atol=1e-9)
    np.testing.assert_allclose(ahrs_t, np.arange(301) * 0.02, atol=1e-9)
    np.testing.assert_allclose(fix_t, [0.0, 2.0, 4.0, 6.0], atol=1e-9)


def test_fixes_arrive_late_with_their_time_of_validity():
    p = SensorParams(position_fix_period_s=1.0, position_fix_latency_s=0.73, seed=3)
    suite = SensorSuite(p)
    traj = states(1000)
    got = []
    for k, x in enumerate(traj):
        got += [(k * DT, f) for f in suite.measure(k * DT, x).fixes]
    assert [round(f.t_s, 9) for _, f in got] == [0.0, 1.0, 2.0, 3.0, 4.0]
    for t, f in got:
        assert t == pytest.approx(f.t_s + 0.73, abs=DT)     # the first sample after
        assert f.arrival_s == t and f.latency_s == pytest.approx(0.73, abs=DT)
        k = int(round(f.t_s / DT))
        assert (f.north_m, f.east_m) == (traj[k][0], traj[k][1])   # no noise configured
    # the direct model holds the launch position until the first fix arrives
    # (the launch position is the first fix's here: no noise configured)
    model = SensorModel(p)
    out = [model.measure(k * DT, x) for k, x in enumerate(traj[:400])]
    assert all(o[:2] == traj[0][:2] for o in out[:346])
    assert out[346][:2] == traj[200][:2] and out[399][:2] == traj[200][:2]


def test_a_dropout_reads_invalid_never_zero():
    p = SensorParams(dvl_dropouts=((1.0, 0.5),), velocity_sigma_m_s=0.01, seed=1)
    suite = SensorSuite(p)
    traj = states(600)
    lost = []
    for k, x in enumerate(traj):
        dvl = suite.measure(k * DT, x).dvl
        assert dvl is not None
        if not dvl.valid:
            lost.append(k)
            assert math.isnan(dvl.u_m_s) and math.isnan(dvl.v_m_s)
    assert lost == list(range(200, 300))
    # the state the laws read directly holds the last valid velocity through the dropout
    model = SensorModel(p)
    out = [model.measure(k * DT, x) for k, x in enumerate(traj)]
    for k in range(200, 300):
        assert out[k][3:5] == out[199][3:5] and out[k][3] != 0.0
    assert out[300][3:5] != out[199][3:5]


def test_random_dropouts_at_their_rate_and_duration():
    # 20 losses per hour of 10 s each over 50 h of DVL samples at 1 Hz: the count of onsets
    # is Poisson (mean 20 / h over the time with lock), within 4 standard deviations.
    # Sampled every 0.5 s, a loss reads as 20 samples, or as 40 and more when the next one
    # starts less than a sample after it ended (exponential gaps: rare).
    p = SensorParams(dvl_rate_hz=2.0, dvl_dropout_rate_per_h=20.0, dvl_dropout_s=10.0, seed=5)
    suite = SensorSuite(p)
    hours = 50.0
    lock = [suite.bottom_lock(0.5 * k) for k in range(int(hours * 7200))]
    runs, n = [], 0
    for v in lock:
        if not v:
            n += 1
        elif n:
            runs.append(n)
            n = 0
    assert all(r == 20 or r >= 40 for r in runs)
    onsets = sum(r // 20 for r in runs)
    assert sum(r >= 40 for r in runs) <= 0.02 * len(runs)
    mean = 20.0 * (hours - onsets * 10.0 / 3600.0)
    assert abs(onsets - mean) <= 4 * math.sqrt(mean)


def test_outliers_are_the_share_configured_and_their_size():
    p = SensorParams(position_fix_period_s=1.0, fix_outlier_share=0.05, fix_outlier_m=10.0,
                     seed=8)
    suite = SensorSuite(p)
    x = (3.0, -2.0, 0.0, 0.0, 0.0, 0.0)
    errors = []
    for k in range(4000 * 200):
        if k % 200:
            continue
        for f in suite.sample(k * DT, x).fixes:
            errors.append(math.hypot(f.north_m - 3.0, f.east_m + 2.0))
    n = len(errors)
    out = [e for e in errors if e > 1e-9]
    assert all(e == pytest.approx(10.0, rel=1e-12) for e in out)
    assert abs(len(out) - 0.05 * n) <= 4 * math.sqrt(n * 0.05 * 0.95)


def test_switching_outliers_on_leaves_the_other_noise_unchanged():
    base = dict(position_sigma_m=0.5, velocity_sigma_m_s=0.01, heading_sigma_deg=0.5,
                yaw_rate_sigma_deg_s=0.1, position_fix_period_s=1.0, seed=4)
    a = SensorSuite(SensorParams(**base))
    b = SensorSuite(SensorParams(**base, fix_outlier_share=0.3, heading_bias_drift_deg=0.0,
                                 dvl_dropouts=((0.5, 0.2),)))
    for k, x in enumerate(states(400)):
        ra, rb = a.measure(k * DT, x), b.measure(k * DT, x)
        assert ra.ahrs == rb.ahrs
        if rb.dvl.valid:
            assert ra.dvl == rb.dvl


@pytest.mark.slow
def test_heading_bias_drift_is_gauss_markov():
    # Stationary standard deviation 2 deg, correlation time 20 s, sampled at 10 Hz for
    # 20000 s (1000 correlation times): the sample std within 10 % of 2 deg, the
    # autocorrelation at one correlation time within 0.1 of exp(-1); it starts at 0.
    p = SensorParams(ahrs_rate_hz=10.0, heading_bias_drift_deg=2.0, heading_bias_tau_s=20.0,
                     seed=6)
    suite = SensorSuite(p)
    x = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    d = np.array([math.degrees(suite.sample(k * 0.1, x).ahrs.heading_rad)
                  for k in range(200_000)])
    assert d[0] == 0.0
    assert d[1000:].std() == pytest.approx(2.0, rel=0.10)
    lag = 200
    z = d[1000:] - d[1000:].mean()
    rho = float(np.dot(z[:-lag], z[lag:]) / np.dot(z, z))
    assert rho == pytest.approx(math.exp(-1.0), abs=0.1)


@pytest.mark.parametrize("field, value", [
    ("dvl_rate_hz", 0.0), ("dvl_rate_hz", 5000.0), ("ahrs_rate_hz", -1.0),
    ("position_fix_latency_s", -0.1), ("position_fix_latency_s", math.nan),
    ("dvl_dropouts", ((1.0, 0.0),)), ("dvl_dropouts", ((-1.0, 2.0),)),
    ("dvl_dropouts", [(1.0, 2.0)]), ("dvl_dropout_rate_per_h", -1.0),
    ("dvl_dropout_s", 0.0), ("fix_outlier_share", 1.5), ("fix_outlier_m", -1.0),
    ("heading_bias_drift_deg", -1.0), ("heading_bias_tau_s", 0.0),
])
def test_bad_sensor_options_are_refused_with_the_field_named(field, value):
    with pytest.raises(ParameterError, match=f"'{field}'"):
        SensorParams(**{field: value})


@pytest.mark.parametrize("field, value", [
    ("dvl_rate_hz", 5.0), ("ahrs_rate_hz", 20.0), ("position_fix_latency_s", 0.5),
    ("dvl_dropouts", ((1.0, 2.0),)), ("dvl_dropout_rate_per_h", 1.0),
    ("fix_outlier_share", 0.05), ("heading_bias_drift_deg", 1.0),
])
def test_every_new_option_makes_the_sensors_inexact(field, value):
    assert SensorParams().exact and not SensorParams(**{field: value}).exact


def test_options_reach_the_sensor_params():
    import argparse

    from sim.options import add_environment_args, sensors_from_args
    ap = argparse.ArgumentParser()
    add_environment_args(ap)
    p = sensors_from_args(ap.parse_args(
        ["--dvl-rate", "8", "--ahrs-rate", "25", "--fix-latency", "0.4", "--dvl-dropout", "30",
         "20", "--dvl-dropout", "100", "5", "--dvl-dropout-rate", "2", "--dvl-dropout-s", "12",
         "--fix-outlier-share", "0.05", "--fix-outlier-m", "15", "--heading-bias-drift", "1",
         "--heading-bias-tau", "300"]))
    assert p == SensorParams(dvl_rate_hz=8.0, ahrs_rate_hz=25.0, position_fix_latency_s=0.4,
                             dvl_dropouts=((30.0, 20.0), (100.0, 5.0)),
                             dvl_dropout_rate_per_h=2.0, dvl_dropout_s=12.0,
                             fix_outlier_share=0.05, fix_outlier_m=15.0,
                             heading_bias_drift_deg=1.0, heading_bias_tau_s=300.0)
    assert sensors_from_args(ap.parse_args([])) is None
    with pytest.raises(ParameterError, match="sensor options.*'fix_outlier_share'"):
        sensors_from_args(ap.parse_args(["--fix-outlier-share", "2"]))
