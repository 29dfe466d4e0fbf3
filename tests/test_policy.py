"""Acting: exploration with every arm's own noise, the warm-up, the noise schedule, and the
greedy policy of evaluation."""

import numpy as np

from reacher_agent.config import Config
from reacher_agent.ddpg import ExplorationPolicy, GreedyPolicy, NoiseSchedule, OUNoise


class HalfLearner:
    def act(self, obs):
        return np.full((len(obs), 2), 0.5, dtype=np.float32)


def policy(seed=0, arms=3):
    noise = OUNoise(arms, 2, theta=0.15, sigma=0.2, rng=np.random.default_rng(seed))
    schedule = NoiseSchedule(start=0.2, decay=0.5, floor=0.03)
    return ExplorationPolicy(HalfLearner(), noise, schedule, np.random.default_rng(seed + 100))


def test_noise_decays_per_episode_down_to_its_floor():
    schedule = NoiseSchedule(start=0.2, decay=0.5, floor=0.03)
    assert [schedule.sigma(e) for e in (1, 2, 3, 4)] == [0.2, 0.1, 0.05, 0.03]
    d = Config().ddpg
    defaults = NoiseSchedule(d.ou_sigma, d.ou_sigma_decay, d.ou_sigma_min)
    assert defaults.sigma(1) == 0.2 and defaults.sigma(500) == 0.05  # the paper's, at first


def test_each_arm_adds_its_own_noise_clipped_to_the_action_box():
    p = policy()
    p.start_episode(1, warming_up=False)
    p.reset()
    obs = np.zeros((3, 4), dtype=np.float32)
    actions = np.stack([p(obs) for _ in range(200)])
    assert actions.dtype == np.float32 and actions.min() >= -1 and actions.max() <= 1
    assert not np.allclose(actions[:, 0], actions[:, 1])  # arms explore independently
    assert abs(actions.mean() - 0.5) < 0.15 and p.noise.sigma == 0.2


def test_the_warm_up_plays_uniform_actions_and_the_schedule_sets_sigma():
    p = policy()
    p.start_episode(3, warming_up=True)
    assert p.noise.sigma == 0.05
    actions = np.stack([p(np.zeros((3, 4), np.float32)) for _ in range(500)])
    assert actions.min() < -0.95 and actions.max() > 0.95  # not the learner's 0.5
    assert abs(actions.mean()) < 0.05
    p.start_episode(4, warming_up=False)
    assert abs(p(np.zeros((3, 4), np.float32)).mean() - 0.5) < 0.2


def test_state_round_trip_continues_the_same_noise_and_warm_up():
    first, second = policy(seed=1), policy(seed=2)
    first.start_episode(1, warming_up=False)
    first(np.zeros((3, 4), np.float32))
    second.load_state_dict(first.state_dict())
    for p in (first, second):
        p.start_episode(2, warming_up=False)
    obs = np.zeros((3, 4), np.float32)
    np.testing.assert_array_equal(first(obs), second(obs))
    for p in (first, second):
        p.start_episode(3, warming_up=True)
    np.testing.assert_array_equal(first(obs), second(obs))


def test_greedy_policy_is_the_learners_action():
    greedy = GreedyPolicy(HalfLearner())
    greedy.reset()
    np.testing.assert_array_equal(greedy(np.zeros((2, 4))), np.full((2, 2), 0.5))
