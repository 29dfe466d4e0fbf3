"""A build, or the stand-in, that misbehaves: each fault gets its documented exit code and one
message that names what failed, never a traceback; what can be replayed is replayed, what
cannot stops with a checkpoint that loads, and the same command with --resume continues.

The misbehaving builds are test doubles around the real stand-in build (a protocol-speaking
player): its step is replaced, in some of its launches, by one that sends NaN, exits, sends no
agents, or comes back as another build."""

import math
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from helpers import BIN, FAST, SINKS_OFF, records
from ports import free_port

from reacher_agent.run.checkpoint import list_checkpoints, load_checkpoint

# a 4-arm build; the fault comes at decision 300 of the first episode of a faulty launch
AT = 300


def faulty_build(tmp_path: Path, fault: str, launches: str = "launch == 1") -> Path:
    """A player around the real stand-in build (4 arms) whose launches for which ``launches``
    holds (``launch`` counts from 1) do ``fault`` at step :data:`AT`: Python run in place of the
    step, with ``self`` (the player), ``rl_input`` and ``step`` (the real step) at hand, which
    returns the step's groups of ``(obs, reward, done)`` or exits."""
    counter = tmp_path / "launches"
    script = tmp_path / "Faulty.x86_64"
    body = "\n".join(f"        {line}" for line in fault.splitlines())
    script.write_text(
        f"#!{sys.executable}\n"
        "import os, sys\n"
        "import numpy as np\n"
        "from unity_env.player_side import api1, cli\n"
        f"counter = {str(counter)!r}\n"
        "launch = int(open(counter).read()) + 1 if os.path.exists(counter) else 1\n"
        "open(counter, 'w').write(str(launch))\n"
        f"if {launches}:\n"
        "    step, steps = api1.Api1Player._step, [0]\n"
        "    def faulty(self, rl_input):\n"
        "        steps[0] += 1\n"
        f"        if steps[0] < {AT}:\n"
        "            return step(self, rl_input)\n"
        f"{body}\n"
        "    api1.Api1Player._step = faulty\n"
        "sys.exit(cli.main([*sys.argv[1:], '--num-arms', '4']))\n"
    )
    script.chmod(0o755)
    return script


def heal(build: Path) -> None:
    """Put a working build at the faulty one's path (the user fixed it)."""
    build.write_text(
        f"#!{sys.executable}\n"
        "import sys\n"
        "from unity_env.player_side import api1, cli\n"
        "sys.exit(cli.main([*sys.argv[1:], '--num-arms', '4']))\n"
    )


def train(tmp_path, build, *args, run_id="r", env=None):
    cmd = [str(BIN / "reacher-train"), "--results-dir", str(tmp_path), "--run-id", run_id,
           *FAST, *SINKS_OFF, *([] if build is None else
                                ["--unity-binary", str(build), "--base-port", str(free_port())]),
           "--set", "checkpoint.every_episodes=1", "--timeout-wait", "20", *args]  # fmt: skip
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600,
                          env=None if env is None else {**os.environ, **env})  # fmt: skip


def error_line(result) -> str:
    assert "Traceback" not in result.stderr, result.stderr
    [line] = [x for x in result.stderr.splitlines() if x.startswith("error:")]
    return line


def assert_saved_and_resumes(tmp_path, build, episodes=2, run_id="r", env=None):
    """The last checkpoint loads (every tensor finite), and the same command with --resume
    continues to the budget."""
    last = list_checkpoints(tmp_path / run_id / "checkpoints")[-1]
    state = load_checkpoint(last)
    tensors = [t for part in ("actor", "critics") for t in state["learner"][part].values()]
    assert tensors and all(torch.isfinite(t).all() for t in tensors)
    resumed = train(tmp_path, build, "--episodes", str(episodes), "--resume", run_id=run_id,
                    env=env)  # fmt: skip
    assert resumed.returncode == 0, resumed.stderr
    assert f"resumed from {last}" in resumed.stderr
    done = [r["episode"] for r in records(tmp_path / run_id)]
    assert done == list(range(1, episodes + 1))


NAN_OBSERVATION = """out = step(self, rl_input)
obs, reward, done = out[0]
obs = obs.copy()
obs[2, 7] = float('nan')
return [(obs, reward, done), *out[1:]]"""


def test_nan_in_an_observation_is_replayed_on_a_restarted_build(tmp_path):
    build = faulty_build(tmp_path, NAN_OBSERVATION)
    result = train(tmp_path, build, "--episodes", "1")
    assert result.returncode == 0, result.stderr
    [note] = [r for r in records(tmp_path / "r", "note") if "restarting" in r["message"]]
    assert "sent nan in observation 7 of agent Reacher?team=0?agent_id=2" in note["message"]
    assert f"the build {build} (worker id 0) sent" in note["message"]
    assert f"at decision {AT} of its episode" in note["message"]
    assert "restarting it (1/3) and playing episode 1 again" in note["message"]
    assert [r["episode"] for r in records(tmp_path / "r")] == [1]


def test_nan_every_time_stops_with_a_checkpoint_and_resumes_once_the_build_is_fixed(tmp_path):
    build = faulty_build(tmp_path, NAN_OBSERVATION.replace("float('nan')", "float('inf')"),
                         launches="True")  # fmt: skip
    result = train(tmp_path, build, "--episodes", "2", "--set", "env.unity.max_restarts=1")
    assert result.returncode == 1
    line = error_line(result)
    assert "could not be brought back" in line and "restarted 1 times already" in line
    assert "sent inf in observation 7 of agent Reacher?team=0?agent_id=2" in line
    assert "The run saved " in line and "--resume" in line
    heal(build)
    assert_saved_and_resumes(tmp_path, build)


def test_nan_in_a_reward_is_named_and_replayed(tmp_path):
    fault = """out = step(self, rl_input)
obs, reward, done = out[0]
reward = reward.copy()
reward[1] = float('nan')
return [(obs, reward, done), *out[1:]]"""
    result = train(tmp_path, faulty_build(tmp_path, fault), "--episodes", "1")
    assert result.returncode == 0, result.stderr
    assert "sent nan in the reward of agent Reacher?team=0?agent_id=1" in result.stderr


def test_a_build_that_comes_back_as_another_stops_naming_both(tmp_path):
    # its first launch dies mid-episode; the one that comes back has another behavior
    build = faulty_build(tmp_path, "os._exit(1)", launches="launch == 1")
    text = build.read_text().replace(
        "sys.exit(cli.main(",
        "if launch > 1:\n    api1.BEHAVIOR_NAME = 'Other?team=0'\n"
        "sys.exit(cli.main(",
    )  # fmt: skip
    build.write_text(text)
    result = train(tmp_path, build, "--episodes", "2")
    assert result.returncode == 1
    line = error_line(result)
    assert "came back as another build: behavior 'Other?team=0', 4 arms" in line
    assert "where the run trained on behavior 'Reacher?team=0', 4 arms, 33 observations" in line
    assert "--resume" in line
    heal(build)
    assert_saved_and_resumes(tmp_path, build)


def test_a_player_closed_mid_episode_stops_and_is_not_launched_again(tmp_path):
    build = faulty_build(tmp_path, "os._exit(0)")
    result = train(tmp_path, build, "--episodes", "2")
    assert result.returncode == 1
    line = error_line(result)
    assert f"the build {build} (worker id 0) exited by itself (status 0)" in line
    assert "its window was closed, or it quit" in line and "--resume" in line
    assert int((tmp_path / "launches").read_text()) == 1  # not launched again
    assert_saved_and_resumes(tmp_path, build)  # the player is opened again: it continues


def test_a_build_that_sends_no_agents_is_restarted(tmp_path):
    build = faulty_build(tmp_path, "return []")
    result = train(tmp_path, build, "--episodes", "1")
    assert result.returncode == 0, result.stderr
    assert "sent no agents (behavior 'Reacher?team=0')" in result.stderr
    assert "restarting it (1/3)" in result.stderr


def test_a_build_that_comes_back_without_agents_stops(tmp_path):
    # the launch that replaces it has no agents at all
    build = faulty_build(tmp_path, "return []")
    text = build.read_text().replace(
        "sys.exit(cli.main(",
        "if launch > 1:\n"
        "    init = api1.Api1Player.__init__\n"
        "    def no_agents(self, *args):\n"
        "        init(self, *args)\n"
        "        self.ids = []\n"
        "    api1.Api1Player.__init__ = no_agents\n"
        "sys.exit(cli.main(",
    )  # fmt: skip
    build.write_text(text)
    result = train(tmp_path, build, "--episodes", "2")
    assert result.returncode == 1
    line = error_line(result)
    assert f"could not be brought back: the build {build} (worker id 0) has no agents" in line
    assert "--resume" in line
    heal(build)
    assert_saved_and_resumes(tmp_path, build)


UNSTABLE = """
from unity_env.standin import env as standin
step = standin.StandinReacher.step
def unstable(self, actions):
    if getattr(self, "_decision", 0) == {at}:
        self.data.qvel[:] = 1e30
    return step(self, actions)
standin.StandinReacher.step = unstable
"""


def test_the_stand_ins_unstable_simulation_stops_with_a_checkpoint(tmp_path):
    # a test double of a blow-up: every joint thrown at 1e30 rad/s, which MuJoCo flags
    patches = tmp_path / "patches"
    patches.mkdir()
    (patches / "sitecustomize.py").write_text(UNSTABLE.format(at=AT))
    env = {"PYTHONPATH": f"{patches}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    result = train(tmp_path, None, "--episodes", "2", env=env)
    assert result.returncode == 1
    line = error_line(result)
    assert (f"the stand-in's MuJoCo simulation became unstable at decision {AT + 1} of its "
            "episode: NaN, Inf or a huge value in the") in line  # fmt: skip
    assert "of arm 'Reacher?team=0?agent_id=" in line
    assert "please report it" in line and "--resume" in line
    assert_saved_and_resumes(tmp_path, None)  # without the blow-up


def test_an_unexpected_error_says_where_to_report_it_and_keeps_its_traceback(tmp_path):
    patches = tmp_path / "patches"
    patches.mkdir()
    (patches / "sitecustomize.py").write_text(
        "from reacher_agent.ddpg import learner\n"
        "def broken(self, batch):\n"
        "    raise ZeroDivisionError('a bug')\n"
        "learner.Learner.update = broken\n"
    )
    env = {"PYTHONPATH": f"{patches}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    result = train(tmp_path, None, "--episodes", "1", env=env)
    assert result.returncode == 1
    line = error_line(result)
    log = tmp_path / "r" / "reacher-train-error.log"
    assert "unexpected error, ZeroDivisionError: a bug" in line and str(log) in line
    assert "Reporting a problem" in line
    assert "Traceback" in log.read_text() and "ZeroDivisionError: a bug" in log.read_text()


@pytest.mark.parametrize("value", [math.nan, math.inf])
def test_find_bad_values_names_the_agent_and_the_element(value):
    from mlagents_envs.communicator_objects.unity_rl_output_pb2 import UnityRLOutputProto

    from unity_env.trainer_side.api1 import find_bad_values

    output = UnityRLOutputProto()
    infos = output.agentInfos["Reacher?team=0"].value
    for agent in range(3):
        info = infos.add(id=agent, reward=0.0)
        info.observations.add().float_data.data.extend([0.0] * 33)
    infos[1].observations[0].float_data.data[5] = value
    assert find_bad_values(output) == f"{value} in observation 5 of agent Reacher?team=0?agent_id=1"
