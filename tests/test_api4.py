"""ML-Agents 0.4 players (API-4, the 2018 Udacity Reacher): 0.4's own message definitions on
today's protobuf, and the exchange for real, with the stand-in build speaking 0.4
(``reacher-standin-build --protocol api4``) through the adapter and through reacher-train."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest
from helpers import BIN
from mlagents_envs.communicator_objects.agent_info_pb2 import AgentInfoProto as CurrentInfo
from ports import free_port

from unity_env.errors import UnityBuildError
from unity_env.player_side.cli import install
from unity_env.spec import MAX_DECISIONS
from unity_env.standin import StandinReacher
from unity_env.trainer_side.unity import UnityReacher
from unity_env.wire import api4

DECISIONS = MAX_DECISIONS + 1  # an ML-Agents 0.4 player's episode

# -- the definitions ------------------------------------------------------------------------

# the fields of 0.4's messages that its exchange carries, as unityagents 0.4.0 reads them
FIELDS = {
    api4.UnityMessage: {"header": 1, "unity_output": 2, "unity_input": 3},
    api4.AgentInfoProto: {"stacked_vector_observation": 1, "reward": 7, "done": 8,
                          "max_step_reached": 9, "id": 10},
    api4.AgentActionProto: {"vector_actions": 1, "text_actions": 2, "memories": 3},
    api4.UnityRLInput: {"agent_actions": 1, "environment_parameters": 2, "is_training": 3,
                        "command": 4},
    api4.UnityRLOutput: {"global_done": 1, "agentInfos": 2},
    api4.BrainParametersProto: {"vector_observation_size": 1,
                                "num_stacked_vector_observations": 2, "vector_action_size": 3,
                                "vector_action_space_type": 6, "brain_name": 8,
                                "brain_type": 9},
}  # fmt: skip


@pytest.mark.parametrize("message", FIELDS, ids=lambda m: m.DESCRIPTOR.name)
def test_the_messages_have_ml_agents_0_4s_fields(message):
    numbers = {f.name: f.number for f in message.DESCRIPTOR.fields}
    assert {name: numbers.get(name) for name in FIELDS[message]} == FIELDS[message]


def test_the_initialization_names_its_version_brains_and_reset_parameters():
    fields = api4.UnityOutput.DESCRIPTOR.fields_by_name["rl_initialization_output"].message_type
    numbers = {f.name: f.number for f in fields.fields}
    assert numbers == {"name": 1, "version": 2, "log_path": 3, "brain_parameters": 5,
                       "environment_parameters": 6}  # fmt: skip
    assert (api4.STEP, api4.RESET, api4.QUIT, api4.CONTINUOUS, api4.EXTERNAL) == (0, 1, 2, 1, 2)


def test_the_wire_bytes_are_the_proto3_encoding_of_0_4s_fields():
    info = api4.AgentInfoProto(stacked_vector_observation=[1.0], reward=0.5, done=True, id=-3)
    data = info.SerializeToString()
    # field 1 packed floats (1.0), field 7 float (0.5), field 8 bool, field 10 varint (-3)
    assert data.startswith(b"\x0a\x04\x00\x00\x80\x3f\x3d\x00\x00\x00\x3f\x40\x01\x50")
    assert api4.AgentInfoProto.FromString(data) == info


def test_0_4s_messages_live_beside_mlagents_envs_own_of_the_same_names():
    # both define communicator_objects.AgentInfoProto, with other fields
    assert "stacked_vector_observation" in api4.AgentInfoProto.DESCRIPTOR.fields_by_name
    assert "observations" in CurrentInfo.DESCRIPTOR.fields_by_name
    assert api4.AgentInfoProto.DESCRIPTOR.full_name == CurrentInfo.DESCRIPTOR.full_name


# -- the exchange, with the stand-in build speaking 0.4 ---------------------------------------


@pytest.fixture(scope="module")
def build(tmp_path_factory):
    return install(tmp_path_factory.mktemp("standin-api4"), protocol="api4")


@pytest.fixture(scope="module")
def current_build(tmp_path_factory):
    return install(tmp_path_factory.mktemp("standin-api1"))


def shuffling_build(tmp_path):
    """A test double around the 0.4 stand-in: after its first message (whose order numbers the
    arms) it lists its agents in a new order in every message and reads the actions in that
    order, so that only their ids tell the arms apart."""
    script = tmp_path / "Shuffling.x86_64"
    script.write_text(
        f"#!{sys.executable}\n"
        "import sys\n"
        "import numpy as np\n"
        "from unity_env.player_side import api1, cli\n"
        "from unity_env.wire import api4\n"
        "from unity_env.player_side.api4 import Api4Player as P\n"
        "rng = np.random.default_rng(5)\n"
        "message, step = P._agents_message, P._step\n"
        "def shuffled(self, *groups):\n"
        "    first = not hasattr(self, 'order')\n"
        "    ids, n = self.ids, len(self.ids)\n"
        "    self.order = np.arange(n) if first else rng.permutation(n)\n"
        "    self.ids = [ids[k] for k in self.order]\n"
        "    out = message(self, *[(o[self.order], r[self.order], d) for o, r, d in groups])\n"
        "    self.ids = ids\n"
        "    return out\n"
        "def in_order(self, rl_input):\n"
        "    listed = rl_input.agent_actions['ReacherBrain'].value\n"
        "    by_arm = [None] * len(listed)\n"
        "    for k, arm in enumerate(self.order):\n"
        "        by_arm[arm] = list(listed[k].vector_actions)\n"
        "    fixed = api4.UnityRLInput(command=rl_input.command)\n"
        "    for row in by_arm:\n"
        "        fixed.agent_actions['ReacherBrain'].value.add(vector_actions=row)\n"
        "    self.received = fixed.SerializeToString()  # where the player reads actions\n"
        "    return step(self, fixed)\n"
        "P._agents_message, P._step = shuffled, in_order\n"
        "sys.exit(cli.main([*sys.argv[1:], '--protocol', 'api4']))\n"
    )
    script.chmod(0o755)
    return script


def test_a_0_4_build_is_read_for_its_brain_and_arms(build, tmp_path):
    env = UnityReacher(build, base_port=free_port(), seed=7, log_folder=tmp_path)
    try:
        assert env.behavior_name == "ReacherBrain"
        assert (env.num_arms, env.obs_dim, env.act_dim) == (20, 33, 4)
        assert env.agent_ids[3] == "ReacherBrain?agent_id=3"  # in the order the build lists
        assert env.about["protocol"] == "api4" and env.about["version"] == "API-4"
        assert env.about["reset_parameters"] == {"goal_size": 5.0, "goal_speed": 1.0}
        assert "takes no engine settings" in env.about["message"]
        log = (tmp_path / "Player-0.log").read_text()
        assert "--port" in log and "-nographics" in log and "train mode: True" in log
    finally:
        env.close()


@pytest.mark.parametrize("which", ["in order", "shuffled in every message"])
def test_an_episode_maps_actions_and_rewards_arm_by_arm_as_the_direct_standin(
    build, tmp_path, which
):
    player = build if which == "in order" else shuffling_build(tmp_path)
    env = UnityReacher(player, base_port=free_port(), seed=7)
    # Unity's float gravity, as the build's; a 0.4 episode: done in the 1001st STEP's answer
    direct = StandinReacher(20, gravity=float(np.float32(9.81)), max_decisions=DECISIONS)
    rng = np.random.default_rng(0)
    try:
        np.testing.assert_array_equal(env.reset(), direct.reset(seed=7))
        for t in range(DECISIONS):
            actions = rng.uniform(-1, 1, (20, 4)).astype(np.float32)
            step, twin = env.step(actions), direct.step(actions)
            np.testing.assert_array_equal(step.reward, twin.reward)
            if t < DECISIONS - 1:
                np.testing.assert_array_equal(step.obs, twin.obs)
                assert not step.truncated.any()
        assert step.truncated.all() and not step.terminated.any()
        # 0.4's agents reset before they report done: the last observation is the next
        # episode's first, and the adapter starts that episode with a RESET of its own
        assert not np.array_equal(step.obs, twin.obs)
        np.testing.assert_array_equal(step.obs[:, :26], env.reset()[:, :26])  # the arms
    finally:
        env.close()


def test_reset_parameters_reach_the_build_and_one_it_lacks_is_named(build):
    env = UnityReacher(build, base_port=free_port(), env_params={"goal_speed": 0.0})
    try:
        assert np.all(env.reset()[:, 32] == 0.0)  # goals stand still
        env.reset(options={"goal_size": 40.0})
        assert np.allclose(env.step(np.zeros((20, 4), np.float32)).reward, 0.04)
    finally:
        env.close()
    # the spec's other keys at their defaults are what a build without them does
    UnityReacher(build, base_port=free_port(), env_params={"gravity": 9.81}).close()
    port = free_port()
    with pytest.raises(UnityBuildError) as error:
        UnityReacher(build, base_port=port, env_params={"gravity": 12.0})
    assert "has no environment parameter gravity" in str(error.value)
    assert "its reset parameters: goal_size, goal_speed" in str(error.value)
    # the build it cannot train on was told to quit, and did
    left = subprocess.run(["pgrep", "-f", "--", f"--port {port}"], capture_output=True)
    assert left.returncode == 1, left.stdout


# -- through reacher-train -----------------------------------------------------------------


def records(run_dir, event):
    lines = (run_dir / "metrics.jsonl").read_text().splitlines()
    return [r for r in map(json.loads, lines) if r["event"] == event]


def train(tmp_path, *args, timeout=600):
    cmd = [str(BIN / "reacher-train"), "--results-dir", str(tmp_path), *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)


def test_reacher_train_trains_on_a_0_4_build_with_nothing_set(build, tmp_path):
    result = train(tmp_path, "--run-id", "udacity", "--unity-binary", str(build),
                   "--episodes", "2", "--base-port", str(free_port()))  # fmt: skip
    assert result.returncode == 0, result.stderr
    run = tmp_path / "udacity"
    episodes = records(run, "episode")
    assert [e["episode"] for e in episodes] == [1, 2]
    assert all(len(e["scores"]) == 20 for e in episodes)
    [spoken] = records(run, "environment")
    assert (spoken["protocol"], spoken["version"]) == ("api4", "API-4")
    assert "speaks ML-Agents 0.4 (API-4)" in result.stderr
    assert (run / "ReacherBrain.onnx").exists()  # named after the build's brain


def test_the_first_episode_scores_arm_by_arm_as_through_api_1_with_its_1001st_decision(
    build, current_build, tmp_path
):
    fast = ["--episodes", "1", "--rerun", "off", "--set", "profiling.final_episodes=0",
            "--set", "tensorboard.enabled=false"]  # fmt: skip
    episodes = {}
    for name, player in (("api4", build), ("api1", current_build)):
        result = train(tmp_path, "--run-id", name, "--unity-binary", str(player),
                       "--base-port", str(free_port()), *fast)  # fmt: skip
        assert result.returncode == 0, result.stderr
        [episodes[name]] = records(tmp_path / name, "episode")
    assert (episodes["api4"]["decisions"], episodes["api1"]["decisions"]) == (1001, 1000)
    # the same 1000 decisions (the same warm-up actions, the same physics), then one more
    extra = np.subtract(episodes["api4"]["scores"], episodes["api1"]["scores"])
    assert np.all((extra > -1e-4) & (extra < 0.04 + 1e-4)) and max(episodes["api1"]["scores"]) > 0


def recording_build(tmp_path):
    """A test double around the 0.4 stand-in that writes down, as JSON lines in the file named by
    $RECORD_TO, every answer it sends: the command answered, the goal_speed its physics runs
    under, the rewards and whether the agents were done."""
    script = tmp_path / "Recording.x86_64"
    script.write_text(
        f"#!{sys.executable}\n"
        "import json, os, sys\n"
        "from unity_env.player_side import api1, cli\n"
        "from unity_env.wire import api4\n"
        "from unity_env.player_side.api4 import Api4Player as P\n"
        "out = open(os.environ['RECORD_TO'], 'a')\n"
        "answer = P._answer\n"
        "def recorded(self, unity_input):\n"
        "    message = answer(self, unity_input)\n"
        "    parsed = api4.UnityMessage.FromString(message)  # the bytes the player sends\n"
        "    infos = parsed.unity_output.rl_output.agentInfos['ReacherBrain'].value\n"
        "    command = {api4.STEP: 'step', api4.RESET: 'reset'}[unity_input.rl_input.command]\n"
        "    out.write(json.dumps({'command': command, 'goal_speed': self.env.params.goal_speed,\n"
        "                          'rewards': [i.reward for i in infos],\n"
        "                          'done': infos[0].done}) + '\\n')\n"
        "    out.flush()\n"
        "    return message\n"
        "P._answer = recorded\n"
        "sys.exit(cli.main([*sys.argv[1:], '--protocol', 'api4']))\n"
    )
    script.chmod(0o755)
    return script


def test_every_decision_plays_under_the_parameters_asked_for_and_scores_its_step_rewards(
    tmp_path,
):
    player, answers = recording_build(tmp_path), tmp_path / "answers.jsonl"
    user = tmp_path / "user"  # where the user runs the command
    user.mkdir()
    result = subprocess.run(
        [str(BIN / "reacher-train"), "--results-dir", str(tmp_path / "results"), "--run-id", "g2",
         "--unity-binary", str(player), "--base-port", str(free_port()), "--episodes", "2",
         "--env-param", "goal_speed=2", "--rerun", "off"],
        cwd=user, capture_output=True, text=True, timeout=600,
        env={**os.environ, "RECORD_TO": str(answers)},
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    sent = [json.loads(line) for line in answers.read_text().splitlines()]
    steps = [a for a in sent if a["command"] == "step"]
    # 2 training episodes, then the final round's 2: every decision under goal_speed 2
    assert len(steps) == 4 * DECISIONS and {a["goal_speed"] for a in steps} == {2.0}
    assert [i for i, a in enumerate(steps) if a["done"]] == [
        DECISIONS * k - 1 for k in (1, 2, 3, 4)
    ]
    for episode in records(tmp_path / "results" / "g2", "episode"):
        k = episode["episode"] - 1
        rewards = np.array([a["rewards"] for a in steps[k * DECISIONS : (k + 1) * DECISIONS]])
        # the arm scores are exactly the STEP answers' rewards (no RESET answer's among them)
        assert episode["scores"] == [round(float(s), 4) for s in rewards.sum(axis=0)]
    assert "a second one set them before the first episode" in result.stderr
    assert list(user.iterdir()) == []  # nothing in the user's folder
    assert (tmp_path / "results" / "g2" / "Player-0" / "unity-environment.log").exists()


def test_a_build_of_the_other_protocol_than_asked_for_is_named(build, tmp_path):
    result = train(tmp_path, "--unity-binary", str(build), "--base-port", str(free_port()),
                   "--set", "env.unity.protocol=api1", timeout=60)  # fmt: skip
    assert result.returncode == 2
    assert "speaks ML-Agents 0.4 (API-4), but env.unity.protocol is api1" in result.stderr
    assert "set it to auto (the default) or api4" in result.stderr


def test_the_one_arm_udacity_reacher_trains_with_the_defaults(tmp_path):
    one_arm = install(tmp_path / "one-arm", protocol="api4", num_arms=1)
    result = train(tmp_path, "--run-id", "one", "--unity-binary", str(one_arm), "--episodes", "2",
                   "--base-port", str(free_port()), "--rerun", "off")  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert [len(e["scores"]) for e in records(tmp_path / "one", "episode")] == [1, 1]
    assert "5 voters and 1 arm, so the voters take turns (5 of them)" in result.stderr
    assert "75 evaluation episodes a round" in result.stderr


def test_several_0_4_players_of_one_run_each_run_in_a_folder_of_their_own(build, tmp_path):
    result = train(tmp_path, "--run-id", "two", "--unity-binary", str(build), "--num-envs", "2",
                   "--episodes", "1", "--base-port", str(free_port(2)), "--rerun", "off",
                   "--set", "profiling.final_episodes=0")  # fmt: skip
    assert result.returncode == 0, result.stderr
    for worker in (0, 1):
        assert (tmp_path / "two" / f"Player-{worker}" / "unity-environment.log").exists()
