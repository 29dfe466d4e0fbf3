"""The task is solvable from the observations alone, and a random policy scores near zero."""

import numpy as np

from unity_env.scripted import ReachController
from unity_env.spec import MAX_DECISIONS
from unity_env.standin import StandinReacher


def episode_scores(env, policy, seed):
    obs = env.reset(seed=seed)
    total = np.zeros(env.num_arms)
    for _ in range(MAX_DECISIONS):
        step = env.step(policy(obs))
        total += step.reward
        obs = step.obs
    return total


def test_scripted_controller_on_the_observations_scores_at_least_30_per_arm():
    env = StandinReacher(num_arms=20)
    scores = np.concatenate([episode_scores(env, ReachController(), seed) for seed in (0, 1)])
    assert scores.mean() >= 30.0, scores
    assert scores.max() <= 40.0


def test_random_policy_scores_near_zero():
    env = StandinReacher(num_arms=20)
    rng = np.random.default_rng(0)
    scores = episode_scores(env, lambda obs: rng.uniform(-1, 1, (20, 4)), seed=0)
    assert scores.mean() < 2.0  # recorded in docs/benchmarks; the Udacity build gives 0.1-0.4
