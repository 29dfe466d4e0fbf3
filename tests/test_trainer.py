"""The Trainer in-process, with a small environment: the schedule of episodes, rounds and
checkpoints, the solved test, resuming from its state, crash recovery and Ctrl-C."""

import copy
from pathlib import Path

import numpy as np
import pytest
import torch

from reacher_agent.config import DDPGConfig
from reacher_agent.consensus import MixLambda, RewardProfiler
from reacher_agent.ddpg import (
    ExplorationPolicy,
    Learner,
    NoiseSchedule,
    OUNoise,
    Profiled,
    ReplayBuffer,
)
from reacher_agent.metrics import Sinks
from reacher_agent.metrics.jsonl import JsonlSink
from reacher_agent.training.episode import StoreAndLearn, UpdateSchedule
from reacher_agent.training.rollouts import CandidateRollouts
from reacher_agent.training.streams import Stream, rng
from reacher_agent.training.trainer import Trainer, TrainSettings
from unity_env.arms import ArmStep, StepsAtOnce
from unity_env.errors import EnvironmentCrashed, EnvironmentFault

ARMS, OBS, ACT, LENGTH = 4, 3, 2, 10


class ToyEnv(StepsAtOnce):
    """Test double: 4 arms, 10 decisions an episode, observations from the seed and the
    actions, a fixed reward per decision; it can crash (or be interrupted) on request."""

    behavior_name = "Toy?team=0"
    agent_ids = tuple(f"arm{i}" for i in range(ARMS))
    obs_dim, act_dim, num_arms = OBS, ACT, ARMS
    obs_scale = np.ones(OBS, dtype=np.float32)

    def __init__(self, reward=0.01, fail=None):
        self.reward, self.fail = reward, dict(fail or {})  # reset count -> exception at step 5
        self.moved_note = None
        self.resets = self.restarts = 0

    def reset(self, seed=None, options=None):
        self.resets += 1
        self.t = 0
        self.state = np.random.default_rng(seed).standard_normal((ARMS, OBS)).astype(np.float32)
        return self.state.copy()

    def step(self, actions):
        self.t += 1
        if self.t == 5 and self.resets in self.fail:
            raise self.fail.pop(self.resets)
        self.state = (0.9 * self.state + 0.1 * actions.sum(1, keepdims=True)).astype(np.float32)
        reward = np.full(ARMS, self.reward, dtype=np.float32)
        done = np.full(ARMS, self.t == LENGTH)
        return ArmStep(self.state.copy(), reward, np.zeros(ARMS, bool), done)

    def restart(self):
        self.restarts += 1
        return self.moved_note if self.restarts == 1 else None

    def close(self):
        pass


class ListSink:
    def __init__(self):
        self.records = []

    def write(self, record):
        self.records.append(dict(record))

    def close(self):
        pass

    def of(self, event):
        return [r for r in self.records if r["event"] == event]


class MemoryCheckpoints:
    """Test double of the checkpoint writer: keeps copies of the states (and the replay)."""

    def __init__(self, replay):
        self.replay, self.saved = replay, {}

    def save(self, episode, state):
        self.saved[episode] = (copy.deepcopy(state), copy.deepcopy(self.replay))
        return Path(f"memory/episode-{episode}")


def settings(**changes):
    base = dict(episodes=6, seed=3, stop_when_solved=False, solved_score=1e9, solved_window=3,
                checkpoint_every=3, max_restarts=2, frames_every=None, draw_every=2)  # fmt: skip
    return TrainSettings(**{**base, **changes})


SEED = 3  # the trainer's settings' seed: every stream is seeded from it, as a run's are


def make_trainer(tmp_path, env=None, variant="three_points", every=2, **changes):
    env = env or ToyEnv()
    torch.set_num_threads(1)
    config = DDPGConfig(actor_hidden=[16], critic_hidden=[16], device="cpu")
    learner = Learner(config, OBS, ACT, env.obs_scale, torch.device("cpu"), seed=SEED)
    noise = OUNoise(ARMS, ACT, 0.15, 0.2, rng(SEED, Stream.NOISE))
    policy = ExplorationPolicy(
        learner, noise, NoiseSchedule(0.2, 0.98, 0.05), rng(SEED, Stream.WARMUP)
    )
    replay = ReplayBuffer(10_000, OBS, ACT)
    learning = StoreAndLearn(
        learner, replay, UpdateSchedule(2, 1, 20, 16), rng(SEED, Stream.REPLAY)
    )
    profiler = RewardProfiler(
        variant, every, num_arms=ARMS, voters=2, eval_episodes=2,
        mix_lambda=MixLambda(fixed=0.5), rng=rng(SEED, Stream.MIX_LAMBDA),
        get_params=lambda: learner.profiled("actor"), set_params=learner.load_profiled,
        from_state_dict=Profiled.from_state_dict,
        rollouts=CandidateRollouts(env, learner.policy_with, seed=SEED, store=replay),
    )  # fmt: skip
    journal, listed = JsonlSink(tmp_path / f"metrics-{id(env)}.jsonl"), ListSink()
    checkpoints = MemoryCheckpoints(replay)
    trainer = Trainer(
        env, learner, policy, learning, profiler, Sinks([journal, listed]), journal,
        checkpoints, settings(**changes), recording_id="toy",
    )  # fmt: skip
    return trainer, listed, checkpoints


def test_episodes_rounds_and_checkpoints_come_on_schedule(tmp_path):
    trainer, sink, checkpoints = make_trainer(tmp_path)
    summary = trainer.run()
    assert summary.episodes == 6 and not summary.interrupted
    assert [r["episode"] for r in sink.of("episode")] == [1, 2, 3, 4, 5, 6]
    assert [r["episode"] for r in sink.of("profiling")] == [2, 4, 6]
    assert sorted(checkpoints.saved) == [3, 6]  # the end's checkpoint is episode 6's
    assert [r["episode"] for r in sink.of("checkpoint")] == [3, 6]
    # evaluation decisions count as environment steps: 2 arms per voter, 3 candidates x 2
    # returns each: 3 episodes per round
    assert sink.of("episode")[-1]["env_steps"] == LENGTH * (6 + 2 * 3)
    # learning starts with 20 transitions (decision 5 of episode 1, played at random)
    assert [r["updates"] for r in sink.of("episode")][:2] == [3, 8]
    assert not trainer.policy.warming_up
    assert trainer.journal.lines == len(sink.records)


def test_solved_when_a_full_window_of_episodes_reaches_the_score(tmp_path):
    trainer, sink, _ = make_trainer(
        tmp_path, env=ToyEnv(reward=0.1), variant="vanilla", solved_score=1.0,
        stop_when_solved=True,
    )  # fmt: skip
    summary = trainer.run()
    assert summary.solved_episode == 3 and summary.episodes == 3  # the window is 3
    [solved] = sink.of("solved")
    assert solved["episode"] == 3 and solved["score_trailing_mean"] == pytest.approx(1.0)
    assert [r["score_trailing_mean"] for r in sink.of("episode")] == pytest.approx([1.0] * 3)
    on, sink2, _ = make_trainer(tmp_path, env=ToyEnv(reward=0.1), variant="vanilla",
                                solved_score=1.0)  # fmt: skip
    assert on.run().episodes == 6 and len(sink2.of("solved")) == 1  # budget, solved once


def test_a_trainer_loaded_with_a_state_continues_exactly(tmp_path):
    straight, sink, _ = make_trainer(tmp_path, episodes=5)
    straight.run()
    stopped, _, checkpoints = make_trainer(tmp_path, episodes=3)
    stopped.run()
    state, replay = checkpoints.saved[3]
    resumed, resumed_sink, _ = make_trainer(tmp_path, episodes=5)
    replay.save(tmp_path / "replay.npz")  # as a checkpoint keeps it
    resumed.learning.replay.load(tmp_path / "replay.npz")
    resumed.load_state_dict(state)
    assert resumed.progress.episode == 3 and resumed.recording_id == "toy"
    resumed.run()

    def curve(records):
        keep = ("episode", "scores", "losses", "env_steps", "updates", "score_trailing_mean")
        return [{k: r[k] for k in keep} for r in records if r["episode"] > 3]

    assert curve(resumed_sink.of("episode")) == curve(sink.of("episode"))
    assert [r["winner"] for r in resumed_sink.of("profiling")] == [
        r["winner"] for r in sink.of("profiling") if r["episode"] > 3
    ]


def test_a_crashed_environment_is_restarted_and_the_episode_played_again(tmp_path):
    env = ToyEnv(fail={2: EnvironmentCrashed("pipe broke")})
    trainer, sink, _ = make_trainer(tmp_path, env=env, episodes=3)
    trainer.run()
    assert env.restarts == 1
    assert [r["episode"] for r in sink.of("episode")] == [1, 2, 3]
    [note] = sink.of("note")
    assert (
        "environment crashed (pipe broke); restarting it (1/2) and playing episode 2"
        in (note["message"])
    )


def test_a_restart_that_had_to_move_says_so(tmp_path):
    env = ToyEnv(fail={2: EnvironmentCrashed("gone")})
    env.moved_note = "port 5005 was taken ...; moved to worker id 1 (port 5006)"
    trainer, sink, _ = make_trainer(tmp_path, env=env, episodes=2)
    trainer.run()
    assert [n["message"] for n in sink.of("note")][1] == env.moved_note


def test_restarts_are_bounded(tmp_path):
    env = ToyEnv(fail={n: EnvironmentCrashed("gone") for n in range(1, 10)})
    trainer, sink, _ = make_trainer(tmp_path, env=env, max_restarts=2)
    with pytest.raises(EnvironmentFault, match="could not be brought back: .*restarted 2 times"):
        trainer.run()
    assert env.restarts == 2 and len(sink.of("note")) == 2
    # what it learned is saved before it stops
    [stopped] = sink.of("interrupted")
    assert "environment failed" in stopped["message"] and "--resume" in stopped["message"]


def test_a_fault_a_restart_cannot_mend_saves_and_stops_saying_how_to_continue(tmp_path):
    env = ToyEnv(fail={3: EnvironmentFault("the build exited by itself (status 0)")})
    trainer, sink, checkpoints = make_trainer(tmp_path, env=env, variant="vanilla")
    with pytest.raises(EnvironmentFault) as fault:
        trainer.run()
    assert env.restarts == 0 and sorted(checkpoints.saved) == [2]  # not restarted: saved
    message = str(fault.value)
    assert message.startswith("the build exited by itself (status 0). The run saved ")
    assert "(2 episodes done)" in message and "--resume" in message
    [stopped] = sink.of("interrupted")
    assert stopped["episode"] == 2


def test_ctrl_c_saves_a_checkpoint_of_the_episodes_done(tmp_path):
    env = ToyEnv(fail={3: KeyboardInterrupt()})
    trainer, sink, checkpoints = make_trainer(tmp_path, env=env, variant="vanilla")
    summary = trainer.run()
    assert summary.interrupted and summary.episodes == 2
    assert sorted(checkpoints.saved) == [2]
    [interrupted] = sink.of("interrupted")
    assert interrupted["episode"] == 2 and "--resume" in interrupted["message"]


def test_the_first_episode_and_every_draw_every_th_are_drawn(tmp_path):
    trainer, sink, _ = make_trainer(tmp_path, variant="vanilla", episodes=4, frames_every=2)
    trainer.run()
    frames = sink.of("frame")
    assert sorted({f["episode"] for f in frames}) == [1, 3]
    assert [f["env_step"] for f in frames if f["episode"] == 1] == [2, 4, 6, 8, 10]
    assert frames[0]["obs"].shape == (ARMS, OBS)


def test_a_round_stopped_midway_is_held_first_when_the_run_resumes(tmp_path):
    env = ToyEnv(fail={3: KeyboardInterrupt()})  # reset 3: the round after episode 2
    trainer, sink, checkpoints = make_trainer(tmp_path, env=env, episodes=4)
    assert trainer.run().interrupted and sink.of("profiling") == []
    state, _ = checkpoints.saved[2]
    resumed, resumed_sink, _ = make_trainer(tmp_path, episodes=4)
    resumed.load_state_dict(state)
    resumed.run()
    order = [(r["event"], r["episode"]) for r in resumed_sink.records
             if r["event"] in ("episode", "profiling")]  # fmt: skip
    assert order[:2] == [("profiling", 2), ("episode", 3)]
    assert [r["episode"] for r in resumed_sink.of("profiling")] == [2, 4]
