"""The navigation filter against known answers: exact tracks, a heading bias it must find,
the analytic covariance of dead reckoning, late fixes, gating, the status it reports, and no
NaN over seeded random cases (kinematic tracks, no plant and no laws)."""

from __future__ import annotations

import math
import random

import numpy as np
import pytest
from nav_tracks import DT, fly, track
from pymavlink.dialects.v20 import common as mavlink

from autopilot.navigation import (
    AhrsSample,
    DvlSample,
    NavFlags,
    Navigator,
    NavParams,
    PositionFix,
)
from autopilot.navigation.ekf import IBH, IBU, IE, IN, IPSI
from sim.truth import SensorParams

TYPICAL = dict(position_sigma_m=0.5, position_fix_period_s=1.0, velocity_sigma_m_s=0.01,
               heading_sigma_deg=0.5, heading_bias_deg=1.0, yaw_rate_sigma_deg_s=0.1)


def _err(nav: Navigator, truth) -> tuple[float, float]:
    n, e, psi = nav.filter_estimate()[:3]
    dpsi = (psi - truth[2] + math.pi) % (2 * math.pi) - math.pi
    return math.hypot(n - truth[0], e - truth[1]), dpsi


# ----------------------------------------------------------------------------- exact tracks
@pytest.mark.parametrize("yaw_rate", [0.0, 0.05, -0.12])
@pytest.mark.slow
def test_exact_sensors_give_the_track(yaw_rate):
    # Exact DVL, AHRS and fixes: every innovation is zero and the mean integration is the
    # track's own midpoint rule, so the estimate is the truth to rounding (a straight
    # line and two circles of 26 m and 11 m radius, 120 s).
    worst = [0.0, 0.0]

    def check(nav, t, x):
        pos, dpsi = _err(nav, x)
        worst[0] = max(worst[0], pos)
        worst[1] = max(worst[1], abs(dpsi))
        est = nav.estimate()
        assert est[3:] == pytest.approx(x[3:], abs=1e-9)

    fly(SensorParams(position_fix_period_s=1.0), duration_s=120.0, psi0=0.3,
        yaw_rate=lambda t: yaw_rate, every=check)
    assert worst[0] < 1e-6 and worst[1] < 1e-9


def test_exact_sensors_with_late_fixes_and_slow_rates():
    # DVL at 5 Hz, AHRS at 20 Hz (held between samples, as the track's constant velocity
    # and yaw rate are), fixes 0.7 s late: still the track.
    nav, truth = fly(SensorParams(position_fix_period_s=2.0, position_fix_latency_s=0.7,
                                  dvl_rate_hz=5.0, ahrs_rate_hz=20.0),
                     duration_s=60.0, yaw_rate=lambda t: 0.04)
    pos, dpsi = _err(nav, truth)
    assert pos < 1e-6 and abs(dpsi) < 1e-9
    assert nav.fixes_accepted == 30 and nav.fixes_refused == 0


# ----------------------------------------------------------------------------- bias found
@pytest.mark.parametrize("bias_deg", [2.0, -1.5])
@pytest.mark.slow
def test_the_filter_finds_the_heading_bias(bias_deg):
    # A constant AHRS heading bias is observable from the fixes once the vehicle moves (the
    # cross-track drift of the DVL track): after 300 s with a turn every 60 s the estimate
    # is within 3 sigma of the truth and sigma is below 0.25 deg (measured: about 0.1 deg).
    sensors = SensorParams(**{**TYPICAL, "heading_bias_deg": bias_deg, "seed": 4})
    nav, truth = fly(sensors, duration_s=300.0,
                     yaw_rate=lambda t: 0.1 if t % 60.0 >= 50.0 else 0.0)
    bh = math.degrees(nav.state()[IBH])
    sigma = math.degrees(math.sqrt(nav.covariance()[IBH, IBH]))
    assert sigma < 0.25
    assert abs(bh - bias_deg) <= 3 * sigma
    pos, dpsi = _err(nav, truth)
    assert abs(math.degrees(dpsi)) <= 3 * math.degrees(nav.status().heading_sigma_rad)


# ----------------------------------------------------------------------------- covariance
def test_dead_reckoning_covariance_along_track_is_analytic():
    # Due north at 1.3 m/s with exact sensors and no fix after t = 0: the along-track (north)
    # variance is the launch variance, the DVL noise the filter assumes (its floor, the
    # samples claim none) integrated as a random walk, the surge-bias prior times t^2 and
    # the bias random walk summed over the epochs. Heading errors do not enter along track
    # (the Jacobian dN/dpsi = -dE is zero due north). Discrete sums, rounding only.
    p = NavParams()
    K = 2400                                        # 120 s of 0.05 s epochs
    nav, _ = fly(SensorParams(position_fix_period_s=1e6), p, duration_s=K * p.epoch_s)
    T = p.epoch_s
    q_pos = (p.dvl_sigma_floor_m_s ** 2 * DT + p.position_walk_m_sqrt_s ** 2) * T
    q_b = p.dvl_bias_walk_m_s_sqrt_s ** 2
    expected = ((K * T) ** 2 * p.dvl_bias_sigma_m_s ** 2
                + q_b * T ** 3 * (K - 1) * K * (2 * K - 1) / 6 + K * q_pos)
    # until the second DVL sample tells the interval the filter takes one epoch for it
    expected += p.dvl_sigma_floor_m_s ** 2 * (T - DT) * DT
    # the fix at t = 0 replaced the launch prior: its variance is the fix floor's combined
    # with the prior's
    s0, sf = p.initial_position_sigma_m ** 2, p.fix_sigma_floor_m ** 2
    expected += s0 * sf / (s0 + sf)
    P = nav.covariance()
    assert P[IN, IN] == pytest.approx(expected, rel=1e-9)
    assert P[IN, IE] == pytest.approx(0.0, abs=1e-12)


def test_dead_reckoning_covariance_across_track_is_the_heading_prior():
    # Across track the heading measurement pins psi + b_h, so the heading is known as well
    # as the bias prior: the east variance grows as (U t)^2 sigma_h^2 + t^2 sigma_bv^2 plus
    # the random-walk terms (leading order; the Gauss-Markov decay of b_h over 120 s, 3 %
    # of its variance, and the gyro-bias terms make up the 5 % allowed).
    p = NavParams()
    duration = 120.0
    nav, _ = fly(SensorParams(position_fix_period_s=1e6), p, duration_s=duration)
    var_h = math.radians(p.heading_bias_sigma_deg) ** 2
    s0, sf = p.initial_position_sigma_m ** 2, p.fix_sigma_floor_m ** 2
    expected = (s0 * sf / (s0 + sf) + (1.3 * duration) ** 2 * var_h
                + duration ** 2 * p.dvl_bias_sigma_m_s ** 2)
    assert nav.covariance()[IE, IE] == pytest.approx(expected, rel=0.05)


@pytest.mark.slow
def test_dead_reckoning_error_and_its_covariance_over_seeded_runs():
    # 120 s at cruise with no fix after the start, heading bias 1 deg, DVL noise 0.01 m/s:
    # the position error is at most 3 % of the distance run (1 deg of bias alone gives
    # 1.75 %) and the truth is inside the 3-sigma ellipse (squared Mahalanobis distance
    # <= 9) in at least 95 % of the runs (measured: all of them).
    inside, worst = 0, 0.0
    seeds = range(40)
    for seed in seeds:
        sensors = SensorParams(velocity_sigma_m_s=0.01, heading_sigma_deg=0.5,
                               heading_bias_deg=1.0, yaw_rate_sigma_deg_s=0.1,
                               position_fix_period_s=1e6, seed=seed)
        nav, truth = fly(sensors, duration_s=120.0, speed=1.5, psi0=0.7)
        n, e = nav.filter_estimate()[:2]
        err = np.array([n - truth[0], e - truth[1]])
        worst = max(worst, float(np.hypot(*err)) / (1.5 * 120.0))
        P = nav.covariance()[:2, :2]
        inside += float(err @ np.linalg.solve(P, err)) <= 9.0
    assert worst <= 0.03
    assert inside >= 0.95 * len(seeds)


def test_dvl_dropout_holds_the_velocity_and_grows_the_covariance():
    # A 30 s loss of bottom lock on a straight leg: the velocity the laws see stays the held
    # one (never zero), the VELOCITY_HORIZ flag drops and returns, and the position variance
    # grows faster than with lock (no fixes, so only the covariance tells).
    sensors = SensorParams(velocity_sigma_m_s=0.01, position_fix_period_s=1e6,
                           dvl_dropouts=((20.0, 30.0),))
    ref, _ = fly(SensorParams(velocity_sigma_m_s=0.01, position_fix_period_s=1e6),
                 duration_s=50.0)
    seen = []

    def watch(nav, t, x):
        if 25.0 <= t < 49.0:
            est = nav.estimate()
            seen.append((est[3], bool(nav.status().flags & NavFlags.VELOCITY_HORIZ)))

    nav, truth = fly(sensors, duration_s=50.0, every=watch)
    assert all(abs(u - 1.3) < 0.01 and not lock for u, lock in seen)
    assert ref.covariance()[IN, IN] < nav.covariance()[IN, IN]
    pos, _ = _err(nav, truth)
    assert pos < 3 * math.sqrt(nav.covariance()[IN, IN] + nav.covariance()[IE, IE])
    nav2, _ = fly(sensors, duration_s=52.0)
    assert nav2.status().flags & NavFlags.VELOCITY_HORIZ


def test_a_bogus_zero_velocity_is_refused():
    # The failure ArduSub saw: a DVL that loses lock and sends (0, 0) as if valid. At
    # cruise speed that is a jump no vehicle makes in one sample: refused, counted.
    nav = Navigator()
    for k in range(400):
        t = k * DT
        nav.add_ahrs(AhrsSample(t, 0.0, 0.0))
        nav.add_dvl(DvlSample(t, 0.0 if k == 300 else 1.3, 0.0, True, 0.01))
        est = nav.step(t)
    assert nav.dvl_refused == 1
    assert est[3] == pytest.approx(1.3, abs=1e-6)


# ----------------------------------------------------------------------------- late fixes
def _feed_with_fix_latency(latency: float, stop_s: float, dropouts=()) -> Navigator:
    sensors = SensorParams(**{**TYPICAL, "position_fix_latency_s": latency, "seed": 11,
                              "dvl_dropouts": dropouts})
    nav, _ = fly(sensors, duration_s=stop_s, yaw_rate=lambda t: 0.08 if t > 20 else 0.0)
    return nav


@pytest.mark.parametrize("dropouts", [(), ((39.9, 0.4),), ((35.0, 20.0),)],
                         ids=["lock", "lock lost and back within the delay", "lock lost"])
@pytest.mark.slow
def test_a_late_fix_gives_what_it_gives_on_time(dropouts):
    # The same fixes arriving 0.8 s late: once a fix has arrived the filter holds the
    # state and covariance it holds with it on time (the epochs since its time of validity
    # re-run from their recorded inputs and lock changes: the same operations). At 40.8 s
    # both have the fixes up to t = 40 s.
    on_time = _feed_with_fix_latency(0.0, 40.8, dropouts)
    late = _feed_with_fix_latency(0.8, 40.8, dropouts)
    np.testing.assert_allclose(late.state(), on_time.state(), rtol=0, atol=1e-12)
    np.testing.assert_allclose(late.covariance(), on_time.covariance(), rtol=0, atol=1e-15)
    assert late.fixes_accepted == on_time.fixes_accepted == 41
    # before the fix of 40 s arrives, the late filter is without it and differs
    late_early = _feed_with_fix_latency(0.8, 40.5, dropouts)
    on_time_early = _feed_with_fix_latency(0.0, 40.5, dropouts)
    assert late_early.fixes_accepted == 40
    assert np.abs(late_early.state()[:2] - on_time_early.state()[:2]).max() > 1e-4


def test_a_fix_older_than_the_history_is_refused_and_counted():
    p = NavParams(history_s=1.0)
    nav = Navigator(p)
    for k in range(801):
        t = k * DT
        nav.add_ahrs(AhrsSample(t, 0.0, 0.0))
        nav.add_dvl(DvlSample(t, 1.0, 0.0, True, 0.01))
        if k == 600:                           # t = 3 s: a fix of t = 1.5 s, 1.5 s late
            nav.add_fix(PositionFix(1.5, 3.0, 1.5, 0.0, 0.5))
        if k == 700:                           # t = 3.5 s: a fix of t = 2.9 s
            nav.add_fix(PositionFix(2.9, 3.5, 2.9, 0.0, 0.5))
        nav.step(t)
    assert nav.fixes_out_of_window == 1 and nav.fixes_accepted == 1


# ----------------------------------------------------------------------------- gating
@pytest.mark.slow
def test_outliers_are_refused_and_counted():
    # 5 % of the fixes 10 m off (a random direction each): none is fused, each is counted;
    # the genuine ones are all fused (the gate at p = 1e-4 of a consistent filter).
    sensors = SensorParams(**{**TYPICAL, "fix_outlier_share": 0.05, "fix_outlier_m": 10.0,
                              "seed": 2})
    decisions = []
    counts = [0, 0]

    def watch(nav, t, x):
        if nav.fixes_accepted + nav.fixes_refused > sum(counts):
            decisions.append((nav.fixes_accepted - counts[0], nav.fixes_refused - counts[1]))
            counts[:] = [nav.fixes_accepted, nav.fixes_refused]

    from sim.truth import SensorSuite
    suite = SensorSuite(sensors)
    outliers = []
    truth_at: dict[float, tuple] = {}
    nav = Navigator()
    for t, x in track(600.0, yaw_rate=lambda t: 0.1 if t % 60.0 >= 50.0 else 0.0):
        truth_at[round(t, 6)] = x
        dvl, ahrs, fixes = suite.measure(t, x)
        nav.add_dvl(dvl)
        nav.add_ahrs(ahrs)
        for f in fixes:
            tx = truth_at[round(f.t_s, 6)]
            outliers.append(math.hypot(f.north_m - tx[0], f.east_m - tx[1]) > 5.0)
            nav.add_fix(f)
        nav.step(t)
        watch(nav, t, x)
    assert sum(outliers) >= 20                         # about 5 % of 601
    assert len(decisions) == len(outliers)
    for was_outlier, (acc, ref) in zip(outliers, decisions, strict=True):
        assert (acc, ref) == ((0, 1) if was_outlier else (1, 0))
    assert nav.position_resets == 0
    assert nav.status().fixes_refused == sum(outliers)


def test_fixes_refused_in_a_row_reset_the_position():
    # A vehicle that really is 20 m from its estimate (a launch position wrong by 20 m):
    # the gate refuses the first reset_after - 1 fixes, the next resets the position to it.
    p = NavParams(reset_after=4)
    nav = Navigator(p, north_m=20.0, east_m=0.0)
    flags = []
    for k in range(2001):
        t = k * DT
        nav.add_ahrs(AhrsSample(t, 0.0, 0.0))
        nav.add_dvl(DvlSample(t, 0.0, 0.0, True, 0.01))
        if k % 200 == 0:
            nav.add_fix(PositionFix(t, t, 0.0, 0.0, 0.3))
        nav.step(t)
        if k % 200 == 10:
            flags.append(bool(nav.status().flags & NavFlags.GPS_GLITCH))
    assert nav.fixes_refused == 4 and nav.position_resets == 1
    assert flags[:4] == [True, True, True, True] and not any(flags[5:])
    assert abs(nav.filter_estimate()[0]) < 0.3


def test_a_heading_outlier_is_refused():
    nav = Navigator()
    for k in range(2001):
        t = k * DT
        # the heading samples of one epoch (those after its start, up to its end) 40 deg off
        h = math.radians(40.0) if 1000 < k <= 1010 else 0.0
        nav.add_ahrs(AhrsSample(t, h, 0.0))
        nav.add_dvl(DvlSample(t, 1.0, 0.0, True, 0.01))
        nav.step(t)
    assert nav.heading_refused == 1
    assert abs(nav.filter_estimate()[2]) < 1e-6


# ----------------------------------------------------------------------------- status
def test_status_flags_are_mavlinks_estimator_status_flags():
    for flag in NavFlags:
        assert flag.value == getattr(mavlink, f"ESTIMATOR_{flag.name}")


def test_status_reports_the_uncertainty_bound():
    # Without fixes the horizontal sigma grows past max_position_sigma_m: the position is
    # then not good (POS_HORIZ_REL off), and never absolute without a recent fix.
    p = NavParams(max_position_sigma_m=0.5, fix_timeout_s=10.0)
    seen = []

    def watch(nav, t, x):
        if abs(t % 5.0) < 1e-9:
            s = nav.status()
            seen.append((t, s.pos_horiz_accuracy_m, s.flags))

    fly(SensorParams(position_fix_period_s=1e6, velocity_sigma_m_s=0.01), p,
        duration_s=120.0, every=watch)
    for t, acc, flags in seen:
        assert bool(flags & NavFlags.POS_HORIZ_REL) == (acc <= 0.5)
        assert bool(flags & NavFlags.POS_HORIZ_ABS) == (acc <= 0.5 and t <= 10.0)
    assert seen[-1][1] > 0.5 and seen[1][1] <= 0.5      # seen[0]: before the first fix


# ----------------------------------------------------------------------------- robustness
@pytest.mark.slow
def test_no_nan_over_seeded_random_cases():
    # Random noise levels, rates, latencies, dropouts, outliers, drift and tracks: every
    # estimate and status finite, the covariance symmetric positive definite.
    for seed in range(30):
        rng = random.Random(seed)
        sensors = SensorParams(
            position_sigma_m=rng.choice([0.0, 0.2, 2.0]),
            position_fix_period_s=rng.choice([None, 0.5, 3.0, 20.0]),
            velocity_sigma_m_s=rng.choice([0.0, 0.005, 0.05]),
            heading_sigma_deg=rng.choice([0.0, 0.5, 3.0]),
            heading_bias_deg=rng.uniform(-3, 3), yaw_rate_sigma_deg_s=rng.choice([0.0, 0.5]),
            yaw_rate_bias_deg_s=rng.uniform(-0.05, 0.05),
            velocity_bias_surge_m_s=rng.uniform(-0.02, 0.02),
            dvl_rate_hz=rng.choice([None, 3.0, 10.0]), ahrs_rate_hz=rng.choice([None, 25.0]),
            position_fix_latency_s=rng.choice([0.0, 0.3, 2.0]),
            dvl_dropouts=((rng.uniform(0, 20), rng.uniform(1, 15)),),
            fix_outlier_share=rng.choice([0.0, 0.2]), fix_outlier_m=30.0,
            heading_bias_drift_deg=rng.choice([0.0, 2.0]), heading_bias_tau_s=100.0,
            seed=seed)
        omega = rng.uniform(-0.3, 0.3)

        def check(nav, t, x):
            assert all(math.isfinite(v) for v in nav.estimate())

        nav, _ = fly(sensors, duration_s=40.0, speed=rng.uniform(0.0, 2.0),
                     psi0=rng.uniform(-4, 4),
                     yaw_rate=lambda t, w=omega: w * math.sin(0.2 * t),
                     sway=rng.uniform(-0.1, 0.1), every=check)
        P = nav.covariance()
        assert np.all(np.isfinite(P)) and np.allclose(P, P.T, rtol=0, atol=1e-12)
        assert np.linalg.eigvalsh(P).min() > 0
        s = nav.status()
        assert all(math.isfinite(v) for v in (s.pos_horiz_ratio, s.vel_ratio,
                                              s.heading_ratio, s.pos_horiz_accuracy_m))


def test_time_going_backwards_is_taken_as_the_last_time():
    nav = Navigator()
    nav.add_ahrs(AhrsSample(0.0, 0.1, 0.0))
    nav.add_dvl(DvlSample(0.0, 1.0, 0.0))
    first = nav.step(1.0)
    assert nav.step(0.5) == first


# ----------------------------------------------------------------------------- records
@pytest.mark.parametrize("make, field", [
    (lambda: DvlSample(0.0, math.nan, 0.0), "u_m_s"),
    (lambda: DvlSample(0.0, 1.0, 99.0), "v_m_s"),
    (lambda: DvlSample(0.0, 0.0, 0.0, False), "u_m_s"),        # a lost lock is NaN, not 0
    (lambda: DvlSample(-1.0, 1.0, 0.0), "t_s"),
    (lambda: DvlSample(0.0, 1.0, 0.0, 1), "valid"),             # type: ignore[arg-type]
    (lambda: DvlSample(0.0, 1.0, 0.0, True, -0.1), "sigma_m_s"),
    (lambda: AhrsSample(0.0, math.inf, 0.0), "heading_rad"),
    (lambda: AhrsSample(0.0, 0.0, 50.0), "yaw_rate_rad_s"),
    (lambda: PositionFix(2.0, 1.0, 0.0, 0.0), "arrival_s"),
    (lambda: PositionFix(0.0, 0.0, math.nan, 0.0), "north_m"),
    (lambda: PositionFix(0.0, 0.0, 0.0, 1e9), "east_m"),
    (lambda: PositionFix(0.0, 0.0, 0.0, 0.0, math.nan), "sigma_m"),
])
def test_bad_records_are_refused_with_the_field_named(make, field):
    from autopilot.validation import ParameterError
    with pytest.raises(ParameterError, match=f"'{field}'"):
        make()


def test_a_lost_lock_reads_invalid():
    s = DvlSample.lost(3.0, 0.01)
    assert not s.valid and math.isnan(s.u_m_s) and math.isnan(s.v_m_s)


@pytest.mark.parametrize("field, value", [
    ("epoch_s", 0.0), ("epoch_s", 2.0), ("history_s", -1.0), ("history_s", math.nan),
    ("heading_sigma_deg", 0.0), ("fix_gate_chi2", 0.5), ("max_position_sigma_m", math.inf),
    ("sway_tau_s", -0.1), ("correction_tau_s", 1e4), ("reset_after", 1),
    ("reset_after", True), ("reset_after", 2.5), ("dvl_timeout_s", "1"),
])
def test_bad_parameters_are_refused_with_the_field_named(field, value):
    from autopilot.validation import ParameterError
    with pytest.raises(ParameterError, match=f"'{field}'"):
        NavParams(**{field: value})


def test_parameters_load_from_yaml_naming_file_and_field(tmp_path):
    from autopilot.navigation import load_nav_params
    from autopilot.validation import ParameterError
    good = tmp_path / "nav.yaml"
    good.write_text("fix_gate_chi2: 25.0\nhistory_s: 2\n")
    p = load_nav_params(good)
    assert p.fix_gate_chi2 == 25.0 and p.history_s == 2.0 and p.epoch_s == NavParams().epoch_s
    bad = tmp_path / "bad.yaml"
    bad.write_text("fix_gate: 25.0\n")
    with pytest.raises(ParameterError, match=r"bad\.yaml.*'fix_gate'"):
        load_nav_params(bad)
    bad.write_text("epoch_s: 0\n")
    with pytest.raises(ParameterError, match=r"bad\.yaml.*'epoch_s'"):
        load_nav_params(bad)


def test_history_is_bounded():
    p = NavParams(history_s=2.0, epoch_s=0.05)
    nav, _ = fly(SensorParams(position_fix_period_s=1.0), p, duration_s=30.0)
    assert nav.history_length == p.history_epochs == 41
    assert IPSI == 2 and IBU == 5        # the order the docs and the status use
