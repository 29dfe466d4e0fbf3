"""The episode loop moves data between env, policy, replay and learner, on schedule."""

import numpy as np

from reacher_agent.ddpg.replay import ReplayBuffer
from reacher_agent.loop import StoreAndLearn, StoreOnly, UpdateSchedule, run_episode
from unity_env.arms import ArmStep


class CountingEnv:
    """Test double: 3 arms, 2-d observations that count the decisions; ends after 5."""

    agent_ids = ("a", "b", "c")
    obs_dim, act_dim = 2, 1
    obs_scale = np.ones(2, dtype=np.float32)
    num_arms = 3

    def reset(self, seed=None, options=None):
        self.t = 0
        self.seeds = [*getattr(self, "seeds", []), seed]
        return np.zeros((3, 2), dtype=np.float32)

    def step(self, actions):
        assert actions.shape == (3, 1)
        self.t += 1
        obs = np.full((3, 2), self.t, dtype=np.float32)
        reward = np.array([0.01, 0.02, 0.03], dtype=np.float32)
        done = np.full(3, self.t == 5)
        return ArmStep(obs, reward, np.zeros(3, bool), done)


class ConstantPolicy:
    resets = 0

    def reset(self):
        self.resets += 1

    def __call__(self, obs):
        return np.full((len(obs), 1), 0.5, dtype=np.float32)


class Ticks:
    threads = 1
    count = 0

    def tick(self):
        self.count += 1


class RecordingLearner:
    def __init__(self):
        self.seen, self.batches = [], []

    def observe(self, obs):
        self.seen.append(obs.copy())

    def update(self, batch):
        self.batches.append(batch)
        return {"critic_loss": 1.0, "q": 2.0}


def test_schedule():
    schedule = UpdateSchedule(every=2, gradient_steps=3, learning_starts=10, batch_size=4)
    assert schedule.updates_due(decisions_done=2, replay_size=9) == 0  # not enough data
    assert not schedule.started(9) and schedule.started(10)
    assert schedule.updates_due(decisions_done=3, replay_size=50) == 0  # not on the beat
    assert schedule.updates_due(decisions_done=4, replay_size=50) == 3
    at_once = UpdateSchedule(every=1, gradient_steps=1, learning_starts=0, batch_size=4)
    assert at_once.started(0) and at_once.updates_due(1, replay_size=0) == 0  # nothing to draw


def test_episode_without_learning_only_acts():
    env, policy = CountingEnv(), ConstantPolicy()
    result = run_episode(env, policy, seed=42)
    assert result.decisions == 5 and policy.resets == 1 and env.seeds == [42]
    np.testing.assert_allclose(result.scores, [0.05, 0.10, 0.15], rtol=1e-6)
    assert result.updates == 0 and result.losses == {}


def test_episode_with_learning_stores_every_arm_and_updates_on_schedule():
    env, learner = CountingEnv(), RecordingLearner()
    replay = ReplayBuffer(100, 2, 1)
    learning = StoreAndLearn(
        learner,
        replay,
        UpdateSchedule(every=2, gradient_steps=1, learning_starts=6, batch_size=4),
        np.random.default_rng(0),
        threads=(ticks := Ticks()),
    )
    result = run_episode(env, ConstantPolicy(), seed=0, learning=learning)
    assert len(replay) == 15  # 5 decisions x 3 arms
    # transition t: obs counts t - 1, next_obs counts t
    np.testing.assert_array_equal(replay.next_obs[:15, 0] - replay.obs[:15, 0], 1.0)
    assert replay.terminated[:15].sum() == 0  # truncation is not stored as termination
    # updates at decisions 2 and 4 (replay has 6 and 12 >= 6)
    assert result.updates == 2 and len(learner.batches) == 2
    assert all(len(b.obs) == 4 for b in learner.batches)
    assert len(learner.seen) == 5 and learning.decisions_done == 5
    assert result.losses == {"critic_loss": 1.0, "q": 2.0}
    assert ticks.count == 2  # told after each round of updates
    assert result.learn_time > 0


def test_store_only_keeps_the_transitions_and_learns_nothing():
    replay = ReplayBuffer(100, 2, 1)
    result = run_episode(CountingEnv(), ConstantPolicy(), seed=0, learning=StoreOnly(replay))
    assert len(replay) == 15 and result.updates == 0 and result.losses == {}
    assert result.learn_time == 0.0


def test_learning_state_round_trip():
    make = lambda: StoreAndLearn(  # noqa: E731
        RecordingLearner(), ReplayBuffer(100, 2, 1),
        UpdateSchedule(1, 1, 1, 4), np.random.default_rng(3),
    )  # fmt: skip
    first = make()
    first.rng.random(5)
    first.decisions_done = 17
    second = make()
    second.load_state_dict(first.state_dict())
    assert second.decisions_done == 17 and second.rng.random() == first.rng.random()
