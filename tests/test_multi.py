"""Several environments for one learner: the arms of all in one batch, each environment its own
seed and process, a crashed one restarted alone, through reacher-train --num-envs."""

import socket
import subprocess

import numpy as np
import pytest
from helpers import BIN
from ports import free_port

from reacher_agent.metrics.jsonl import read_records
from unity_env.arms import ArmStep
from unity_env.errors import EnvironmentCrashed
from unity_env.player_side.cli import install
from unity_env.standin import StandinReacher
from unity_env.trainer_side.multi import InProcess, InSubprocess, MultiArmsEnv, env_seed


def test_the_arms_of_all_environments_in_one_batch_env_0_as_if_alone():
    multi = MultiArmsEnv([InSubprocess("standin", {"num_arms": 3}, "stand-in 1"),
                          InSubprocess("standin", {"num_arms": 3}, "stand-in 2")])  # fmt: skip
    alone = StandinReacher(3)
    assert (multi.num_arms, multi.obs_dim, multi.act_dim) == (6, 33, 4)
    assert len(set(multi.agent_ids)) == 6 and multi.agent_ids[3].endswith("?env=1")
    obs = multi.reset(seed=5)
    np.testing.assert_array_equal(obs[:3], alone.reset(seed=5))
    assert not np.array_equal(obs[3:, 26:29], obs[:3, 26:29])  # other goals: its own seed
    rng = np.random.default_rng(0)
    for _ in range(1000):
        actions = rng.uniform(-1, 1, (6, 4)).astype(np.float32)
        step, twin = multi.step(actions), alone.step(actions[:3])
        np.testing.assert_array_equal(step.obs[:3], twin.obs)
    assert step.truncated.all() and step.obs.shape == (6, 33)
    assert env_seed(5, 0) == 5 and env_seed(5, 1) != 5 and env_seed(None, 1) is None
    multi.close()


class Flaky:
    """Test double of a build: 2 arms; it crashes on request, and counts its restarts."""

    behavior_name, obs_dim, act_dim, num_arms = "Reacher?team=0", 33, 4, 2
    agent_ids = ("a", "b")
    obs_scale = np.ones(33)

    def __init__(self, crash_at=None):
        self.crash_at, self.t, self.restarts, self.resets = crash_at, 0, 0, 0

    def reset(self, seed=None, options=None):
        self.resets += 1
        return np.zeros((2, 33), np.float32)

    def step(self, actions):
        self.t += 1
        if self.t == self.crash_at:
            raise EnvironmentCrashed("pipe broke")
        return ArmStep(np.zeros((2, 33), np.float32), np.zeros(2, np.float32),
                       np.zeros(2, bool), np.zeros(2, bool))  # fmt: skip

    def restart(self):
        self.restarts += 1
        return "moved to worker id 7"

    def close(self):
        pass


def test_a_crashed_environment_is_named_and_restarted_alone():
    healthy, dying = Flaky(), Flaky(crash_at=3)
    multi = MultiArmsEnv([InProcess(healthy), InProcess(dying)], ["build 1 of 2", "build 2 of 2"])
    multi.reset(seed=0)
    multi.step(np.zeros((4, 4)))
    multi.step(np.zeros((4, 4)))
    with pytest.raises(EnvironmentCrashed, match="build 2 of 2: pipe broke"):
        multi.step(np.zeros((4, 4)))
    assert multi.restart() == "build 2 of 2: moved to worker id 7"
    assert (healthy.restarts, dying.restarts) == (0, 1)
    multi.reset(seed=0)  # the episode is played again by all
    assert healthy.resets == dying.resets == 2


def test_an_environment_that_cannot_start_says_why_from_its_process(tmp_path):
    with pytest.raises(Exception, match="Unity build not found"):
        InSubprocess("unity", {"file_name": tmp_path / "Reacher.x86_64"}, "build 1")


def test_environments_of_different_builds_are_refused():
    other = Flaky()
    other.obs_dim = 99
    with pytest.raises(ValueError, match="env B has behavior .* 99 observations.*must be the same"):
        MultiArmsEnv([InProcess(Flaky()), InProcess(other)], ["env A", "env B"])


FAST = ["--set", "ddpg.actor_hidden=[32]", "--set", "ddpg.critic_hidden=[32]",
        "--set", "ddpg.update_every=100", "--set", "ddpg.buffer_size=50000",
        "--set", "train.torch_threads=1", "--set", "profiling.eval_episodes=1",
        "--set", "profiling.final_episodes=0", "--rerun", "off"]  # fmt: skip


def train(tmp_path, *args):
    cmd = [str(BIN / "reacher-train"), "--results-dir", str(tmp_path), *FAST, *map(str, args)]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600)


def test_reacher_train_steps_two_builds_for_one_learner(tmp_path):
    build = install(tmp_path / "build")
    port = free_port(count=2)
    result = train(tmp_path, "--run-id", "two", "--episodes", "1", "--num-envs", "2",
                   "--unity-binary", build, "--base-port", port)  # fmt: skip
    assert result.returncode == 0, result.stderr
    [episode] = read_records(tmp_path / "two" / "metrics.jsonl", "episode")
    assert len(episode["scores"]) == 40 and episode["transitions"] == 40 * 1000
    assert (tmp_path / "two" / "Player-0.log").exists()
    assert (tmp_path / "two" / "Player-1.log").exists()


def test_a_taken_port_names_the_build_whose_port_it_is(tmp_path):
    build = install(tmp_path / "build")
    port = free_port(count=2)
    with socket.socket() as s:
        s.bind(("127.0.0.1", port + 1))
        s.listen()
        result = train(tmp_path, "--run-id", "taken", "--episodes", "1", "--num-envs", "2",
                       "--unity-binary", build, "--base-port", port)  # fmt: skip
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert f"build 2 of 2 (worker id 1): port {port + 1} is taken" in result.stderr


def test_a_build_that_dies_is_restarted_alone_while_the_other_waits(tmp_path):
    from helpers import dying_build

    port = free_port(count=2)
    build = dying_build(tmp_path, after_steps=300)  # the first launch of the two dies
    flags = ["--num-envs", "2", "--unity-binary", build, "--base-port", port, "--timeout-wait", 20]
    result = train(tmp_path, "--run-id", "one-dies", "--episodes", "1", *flags)
    assert result.returncode == 0, result.stderr
    [note] = [r for r in read_records(tmp_path / "one-dies" / "metrics.jsonl", "note")
              if "restarting" in r["message"]]  # fmt: skip
    assert "build" in note["message"] and "of 2 (worker id" in note["message"]
    assert "restarting it (1/3)" in note["message"]
    assert len(read_records(tmp_path / "one-dies" / "metrics.jsonl", "episode")[0]["scores"]) == 40
