"""Ornstein-Uhlenbeck noise: one independent, seeded process per arm."""

import numpy as np

from reacher_agent.ddpg.noise import OUNoise


def make(seed=0, arms=20, theta=0.15, sigma=0.2):
    return OUNoise(arms, 4, theta, sigma, np.random.default_rng(seed))


def test_shape_and_stationary_spread():
    noise = make(arms=200)
    samples = np.array([noise.sample() for _ in range(3000)])[500:]
    assert samples.shape[1:] == (200, 4)
    # stationary std of x' = (1 - theta) x + sigma e: sigma / sqrt(1 - (1 - theta)^2)
    expected = 0.2 / np.sqrt(1 - 0.85**2)
    assert abs(samples.std() - expected) < 0.02
    assert abs(samples.mean()) < 0.02


def test_arms_are_independent_and_correlated_in_time():
    noise = make(arms=200)
    samples = np.array([noise.sample() for _ in range(2000)])[200:, :, 0]  # [t, arm]
    across_arms = np.corrcoef(samples[:, :2].T)[0, 1]
    lag1 = np.corrcoef(samples[:-1].ravel(), samples[1:].ravel())[0, 1]
    assert abs(across_arms) < 0.1
    assert abs(lag1 - 0.85) < 0.03  # 1 - theta


def test_reset_returns_every_process_to_zero():
    noise = make()
    for _ in range(10):
        noise.sample()
    noise.reset()
    np.testing.assert_array_equal(noise.state, 0.0)


def test_seeded_and_state_round_trip():
    a, b = make(seed=3), make(seed=3)
    np.testing.assert_array_equal(a.sample(), b.sample())
    saved = a.state_dict()
    first = a.sample()
    c = make(seed=99)
    c.load_state_dict(saved)
    np.testing.assert_array_equal(c.sample(), first)
