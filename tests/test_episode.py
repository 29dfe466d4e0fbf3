"""The episode loop moves data between env, policy, replay and learner, on schedule."""

import contextlib

import numpy as np
import pytest

from reacher_agent.ddpg.replay import ReplayBuffer
from reacher_agent.training.episode import StoreAndLearn, StoreOnly, UpdateSchedule, run_episode
from unity_env.arms import ArmStep, StepsAtOnce
from unity_env.errors import EnvironmentCrashed
from unity_env.trainer_side.multi import InProcess, MultiArmsEnv


class CountingEnv(StepsAtOnce):
    """Test double: 3 arms, 2-d observations that count the decisions; ends after 5."""

    behavior_name = "Counting?team=0"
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

    def close(self):
        pass


class ConstantPolicy:
    resets = 0

    def reset(self):
        self.resets += 1

    def __call__(self, obs):
        return np.full((len(obs), 1), 0.5, dtype=np.float32)


class Rounds:
    """What the composition root wraps each round of updates in (the thread governor's
    ``round``): counts the rounds and the updates made inside them."""

    def __init__(self, learner):
        self.learner, self.rounds, self.updates_inside = learner, 0, 0

    @contextlib.contextmanager
    def __call__(self):
        before = len(self.learner.batches)
        yield
        self.rounds += 1
        self.updates_inside += len(self.learner.batches) - before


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


def test_early_schedule_updates_more_while_the_policy_is_poor():
    # the default: every 2 decisions while the last episode scored below 30, every 8 after
    schedule = UpdateSchedule(every=8, gradient_steps=1, learning_starts=20_000, batch_size=256,
                              early_every=2, early_score=30.0)  # fmt: skip
    due = lambda poor: [schedule.updates_due(t, 40_000, poor) for t in range(1, 1001)]  # noqa: E731
    # a 1000-decision episode: 500 rounds while poor, 125 after, each on its own beat
    assert sum(due(True)) == 500 and sum(due(False)) == 125
    assert [t for t, n in enumerate(due(True)[:10], 1) if n] == [2, 4, 6, 8, 10]
    assert [t for t, n in enumerate(due(False)[:24], 1) if n] == [8, 16, 24]
    assert schedule.updates_due(2, 19_999, poor=True) == 0  # warm-up still comes first
    # no early_every: the same schedule whatever the score
    plain = schedule._replace(early_every=None)
    assert [plain.updates_due(t, 40_000, True) for t in range(1, 17)] == \
        [plain.updates_due(t, 40_000, False) for t in range(1, 17)]  # fmt: skip


def test_the_score_of_each_training_episode_sets_the_next_ones_schedule():
    learning = StoreAndLearn(
        RecordingLearner(), ReplayBuffer(100, 2, 1),
        UpdateSchedule(every=4, gradient_steps=1, learning_starts=0, batch_size=4,
                       early_every=1, early_score=30.0),
        np.random.default_rng(0),
    )  # fmt: skip
    assert learning.poor  # a run begins poor
    # CountingEnv: 5 decisions of 3 arms. Poor: an update after each of them; then one every
    # 4th decision of the run, which counts on: decisions 6-10 hold one beat, at 8
    assert run_episode(CountingEnv(), ConstantPolicy(), seed=0, learning=learning).updates == 5
    learning.episode_scored(30.0)  # 30 is no longer poor
    assert not learning.poor
    assert run_episode(CountingEnv(), ConstantPolicy(), seed=0, learning=learning).updates == 1
    learning.episode_scored(29.99)
    assert learning.poor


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
        around_updates=(rounds := Rounds(learner)),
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
    assert rounds.rounds == rounds.updates_inside == 2  # each round of updates inside it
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
    first.episode_scored(35.0)
    second = make()
    second.load_state_dict(first.state_dict())
    assert second.decisions_done == 17 and second.rng.random() == first.rng.random()
    assert not second.poor  # a resumed run keeps the schedule it was on
    # a checkpoint from before the early schedule: poor, as those runs' first episodes were
    older = {k: v for k, v in first.state_dict().items() if k != "poor"}
    second.load_state_dict(older)
    assert second.poor


# -- pipelined: each step beside the updates due after the decision before ------------------


class LaggingPolicy:
    """Records how many updates the learner had made when each action was chosen."""

    def __init__(self, learner):
        self.learner, self.seen_updates = learner, []

    def reset(self):
        pass

    def __call__(self, obs):
        self.seen_updates.append(len(self.learner.batches))
        return np.full((len(obs), 1), 0.5, dtype=np.float32)


def pipelined_setup():
    env = MultiArmsEnv([InProcess(CountingEnv())])
    learner = RecordingLearner()
    learning = StoreAndLearn(
        learner, ReplayBuffer(100, 2, 1),
        UpdateSchedule(every=1, gradient_steps=1, learning_starts=3, batch_size=4),
        np.random.default_rng(0),
    )  # fmt: skip
    return env, learner, learning


def play(pipelined):
    """(updates made before each action, updates, the replay's size at each update, its size
    at the end) of one episode."""
    env, learner, learning = pipelined_setup()
    policy = LaggingPolicy(learner)
    sizes, update = [], learner.update

    def sized_update(batch):
        sizes.append(len(learning.replay))
        return update(batch)

    learner.update = sized_update
    result = run_episode(env, policy, seed=0, learning=learning, pipelined=pipelined)
    assert result.losses == {"critic_loss": 1.0, "q": 2.0}
    return policy.seen_updates, result.updates, sizes, len(learning.replay)


def test_pipelined_episode_acts_one_update_behind_and_learns_from_the_same_replay():
    plain, pipelined = play(False), play(True)
    # unpipelined, decision t acts after the update due after t - 1; pipelined, before it
    assert plain[0] == [0, 1, 2, 3, 4] and pipelined[0] == [0, 0, 1, 2, 3]
    # the same updates, on the same data: one per decision, the last at the episode's end
    assert plain[1:] == pipelined[1:] == (5, [3, 6, 9, 12, 15], 15)


def test_a_stop_in_the_middle_of_pipelined_updates_collects_the_step_first():
    env, learner, learning = pipelined_setup()

    def stop(batch):
        raise KeyboardInterrupt

    learner.update = stop
    with pytest.raises(KeyboardInterrupt):
        run_episode(env, ConstantPolicy(), seed=0, learning=learning, pipelined=True)
    assert env._stepping is None  # the step was collected: the environment can go on
    env.reset(seed=1)
    env.step(np.zeros((3, 1), dtype=np.float32))


def test_a_crash_in_a_pipelined_step_is_raised_after_the_updates():
    env, learner, learning = pipelined_setup()
    inner = env.workers[0].env
    step = inner.step

    def crash_at_3(actions):
        if inner.t == 2:
            raise EnvironmentCrashed("gone")
        return step(actions)

    inner.step = crash_at_3
    with pytest.raises(EnvironmentCrashed, match="gone"):
        run_episode(env, ConstantPolicy(), seed=0, learning=learning, pipelined=True)
    assert len(learner.batches) == 2  # the updates due after decision 2 were made meanwhile
