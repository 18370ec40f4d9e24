"""Sensor errors on the emitted state: off = exact, seeded noise, bias, fixes, latency."""

import math
import random

import numpy as np
import pytest

from sim.truth import SensorModel, SensorParams


def truth_states(n, seed=0):
    """A random walk of plausible states (x, y, psi, u, v, r)."""
    rng = random.Random(seed)
    x = [0.0, 0.0, 0.3, 1.0, 0.0, 0.0]
    out = []
    for _ in range(n):
        x = [x[0] + 0.005 * x[3], x[1] + 0.005, x[2] + rng.gauss(0, 1e-3),
             x[3] + rng.gauss(0, 1e-3), rng.gauss(0, 0.01), rng.gauss(0, 0.02)]
        out.append(tuple(x))
    return out


def test_off_by_default_is_exact():
    states = truth_states(500)
    model = SensorModel()
    assert model.params.exact
    for k, x in enumerate(states):
        assert model.measure(k * 0.005, x) == x
    # Extra components (the actuator states of a truth plant) are not emitted.
    assert SensorModel().measure(0.0, states[0] + (0.1, 100.0)) == states[0]


def test_seeded_noise_is_reproducible_and_seed_dependent():
    p = SensorParams(position_sigma_m=0.5, velocity_sigma_m_s=0.02, heading_sigma_deg=1.0,
                     yaw_rate_sigma_deg_s=0.2, seed=5)
    states = truth_states(300)
    runs = []
    for params in (p, p, SensorParams(**{**p.__dict__, "seed": 6})):
        model = SensorModel(params)
        runs.append([model.measure(k * 0.005, x) for k, x in enumerate(states)])
    assert runs[0] == runs[1]
    assert runs[0] != runs[2]


def test_bias_and_sigma_as_configured():
    # 20000 samples: sample means within 4 standard errors of the bias, sample standard
    # deviations within 3 % of sigma.
    p = SensorParams(position_sigma_m=0.5, velocity_sigma_m_s=0.02, heading_sigma_deg=1.0,
                     yaw_rate_sigma_deg_s=0.2, position_bias_north_m=1.5,
                     position_bias_east_m=-0.7, velocity_bias_surge_m_s=0.03,
                     velocity_bias_sway_m_s=-0.01, heading_bias_deg=2.0,
                     yaw_rate_bias_deg_s=-0.1, seed=1)
    n = 20_000
    states = truth_states(n, seed=2)
    model = SensorModel(p)
    err = np.array([np.subtract(model.measure(k * 0.005, x), x) for k, x in enumerate(states)])
    bias = [1.5, -0.7, math.radians(2.0), 0.03, -0.01, math.radians(-0.1)]
    sigma = [0.5, 0.5, math.radians(1.0), 0.02, 0.02, math.radians(0.2)]
    for k in range(6):
        assert err[:, k].mean() == pytest.approx(bias[k], abs=4 * sigma[k] / math.sqrt(n))
        assert err[:, k].std() == pytest.approx(sigma[k], rel=0.03)
    # Channels are independent draws.
    assert abs(np.corrcoef(err[:, 0], err[:, 1])[0, 1]) < 0.05


def test_position_fixes_are_held_between_fixes():
    # Fixes every 1 s of sim time, samples every 5 ms: the position output changes only at
    # t = 0, 1, 2, ... and equals the truth (plus noise) at that instant; the other channels
    # are fresh every sample.
    p = SensorParams(position_sigma_m=0.3, position_fix_period_s=1.0, seed=9)
    states = truth_states(1000)
    model = SensorModel(p)
    out = [model.measure(k * 0.005, x) for k, x in enumerate(states)]
    changes = [k for k in range(1, len(out)) if out[k][:2] != out[k - 1][:2]]
    assert changes == [200, 400, 600, 800]
    for k in [0, *changes]:
        err = np.subtract(out[k][:2], states[k][:2])
        assert 0 < np.abs(err).max() < 5 * 0.3
    for k in range(len(out)):
        assert out[k][2:] == states[k][2:]


def test_fixes_without_noise_are_exact_truth_at_fix_time():
    model = SensorModel(SensorParams(position_fix_period_s=0.5))
    states = truth_states(400)
    out = [model.measure(k * 0.01, x) for k, x in enumerate(states)]
    for k, y in enumerate(out):
        assert y[:2] == states[(k // 50) * 50][:2]


def test_latency_of_k_steps():
    k = 3
    states = truth_states(50)
    model = SensorModel(SensorParams(latency_steps=k))
    out = [model.measure(i * 0.005, x) for i, x in enumerate(states)]
    for i, y in enumerate(out):
        assert y == states[max(0, i - k)]
