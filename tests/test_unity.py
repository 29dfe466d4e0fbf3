"""The Unity path, for real: mlagents-envs' UnityEnvironment launches the stand-in build (a
program speaking the ML-Agents wire protocol), through the adapter and through reacher-train."""

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
from helpers import BIN, dying_build
from ports import free_port

from unity_env import make_env
from unity_env.player_side.cli import install
from unity_env.spec import MAX_DECISIONS
from unity_env.standin import StandinReacher
from unity_env.trainer_side.unity import BuildCrashed, UnityBuildError, UnityReacher


@pytest.fixture(scope="module")
def build(tmp_path_factory):
    return install(tmp_path_factory.mktemp("standin-build"))


@pytest.fixture
def unity(build, tmp_path):
    env = UnityReacher(build, base_port=free_port(), seed=7, log_folder=tmp_path)
    yield env
    env.close()


def test_behavior_spec_comes_from_the_build(unity, tmp_path):
    assert unity.behavior_name == "Reacher?team=0"
    assert (unity.num_arms, unity.obs_dim, unity.act_dim) == (20, 33, 4)
    assert unity.agent_ids[3] == "Reacher?team=0?agent_id=3"
    log = (tmp_path / "Player-0.log").read_text()
    assert "-nographics" in log and "-batchmode" in log and "time_scale = 20.0" in log


def test_episodes_are_1000_decisions_ending_in_truncation_as_the_direct_standin(unity):
    direct = StandinReacher(20)
    rng = np.random.default_rng(0)
    for episode in range(2):  # the second begins with the build's automatic restart
        obs = unity.reset()
        np.testing.assert_array_equal(obs, direct.reset(seed=7 if episode == 0 else None))
        for t in range(MAX_DECISIONS):
            actions = rng.uniform(-1, 1, (20, 4)).astype(np.float32)
            step, twin = unity.step(actions), direct.step(actions)
            np.testing.assert_array_equal(step.obs, twin.obs)
            np.testing.assert_array_equal(step.reward, twin.reward)
            assert step.obs.dtype == np.float32
            counts = step.reward / 0.01
            np.testing.assert_allclose(counts, np.round(counts), atol=1e-4)
            if t < MAX_DECISIONS - 1:
                assert not step.truncated.any()
        assert step.truncated.all() and not step.terminated.any()
        with pytest.raises(RuntimeError, match="call reset"):
            unity.step(actions)


def test_an_environment_parameter_changes_what_the_build_does(build):
    env = UnityReacher(build, base_port=free_port(), env_params={"goal_speed": 0.0})
    try:
        assert np.all(env.reset()[:, 32] == 0.0)  # goals stand still
        obs = env.reset(options={"goal_size": 40.0})  # per reset, as with the stand-in
        step = env.step(np.zeros((20, 4), dtype=np.float32))
        assert np.all(obs[:, 32] == 0.0) and np.allclose(step.reward, 0.04)  # all in the goal
    finally:
        env.close()


def test_pettingzoo_face_over_the_build(build):
    env = make_env("unity", file_name=build, base_port=free_port())
    try:
        obs, _ = env.reset()
        assert set(obs) == set(env.possible_agents) and len(obs) == 20
        out = env.step({a: env.action_space(a).sample() for a in env.agents})
        assert all(isinstance(r, float) for r in out[1].values())
    finally:
        env.close()


def test_a_killed_build_raises_and_restarts(unity):
    unity.reset()
    unity.step(np.zeros((20, 4), dtype=np.float32))
    os.kill(unity._env.process.pid, signal.SIGKILL)
    with pytest.raises(BuildCrashed, match="stopped answering"):
        for _ in range(5):
            unity.step(np.zeros((20, 4), dtype=np.float32))
    unity.restart()
    assert unity.reset().shape == (20, 33)
    assert unity.step(np.zeros((20, 4), dtype=np.float32)).obs.shape == (20, 33)


def test_missing_or_not_executable_build_fails_before_launch(tmp_path):
    with pytest.raises(UnityBuildError, match="Unity build not found: .*nowhere.x86_64"):
        UnityReacher(tmp_path / "nowhere.x86_64")
    plain = tmp_path / "Reacher.x86_64"
    plain.write_text("#!/bin/sh\n")
    with pytest.raises(UnityBuildError, match="not executable; make it so with: chmod \\+x"):
        UnityReacher(plain)


def test_a_unity_player_without_its_data_folder_fails_before_launch(tmp_path):
    player = tmp_path / "Reacher.x86_64"  # a compiled program, as a Unity player is
    shutil.copyfile("/bin/true", player)
    player.chmod(0o755)
    with pytest.raises(UnityBuildError, match="Reacher_Data/ is not beside .*Unzip the whole"):
        UnityReacher(player, base_port=free_port())


def test_a_taken_port_names_the_port_and_the_flag(build):
    port = free_port()
    with socket.socket() as s:
        s.bind(("localhost", port))
        s.listen()
        with pytest.raises(UnityBuildError, match=f"port {port} is taken.*--base-port"):
            UnityReacher(build, base_port=port)


def test_a_build_that_never_connects_times_out_with_its_log(tmp_path):
    silent = tmp_path / "Silent.x86_64"
    silent.write_text("#!/bin/sh\nsleep 30\n")
    silent.chmod(0o755)
    with pytest.raises(UnityBuildError, match="did not connect within 2 s; its log: .*Player-0"):
        UnityReacher(silent, base_port=free_port(), timeout_wait=2, log_folder=tmp_path)


# -- through reacher-train ------------------------------------------------------------------

FAST = ["--set", "ddpg.update_every=100", "--set", "ddpg.buffer_size=50000",
        "--set", "train.torch_threads=1", "--set", "profiling.eval_episodes=1",
        "--set", "profiling.final_episodes=0"]  # fmt: skip


def train(tmp_path, *args):
    cmd = [str(BIN / "reacher-train"), "--results-dir", str(tmp_path), *FAST, *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600)


def episodes(run_dir):
    lines = (run_dir / "metrics.jsonl").read_text().splitlines()
    return [r for r in map(json.loads, lines) if r["event"] == "episode"]


def test_reacher_train_on_a_unity_binary(build, tmp_path):
    result = train(
        tmp_path, "--run-id", "u", "--episodes", "1", "--unity-binary", str(build),
        "--base-port", str(free_port()), "--env-param", "goal_speed=1.5",
        "--set", "profiling.final_episodes=1",
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    run = tmp_path / "u"
    assert len(episodes(run)) == 1 and len(episodes(run)[0]["scores"]) == 20
    # the final round scores the model it deploys on the build too
    [final] = [r for r in map(json.loads, (run / "metrics.jsonl").read_text().splitlines())
               if r["event"] == "final"]  # fmt: skip
    assert final["winner"] == "last" and final["eval_episodes"] == 1
    assert result.stderr.strip().splitlines()[-1].startswith("Reacher.onnx: the policy the run")
    assert "environment parameter goal_speed = 1.5" in (run / "Player-0.log").read_text()
    assert "kind: unity" in (run / "config.yaml").read_text()


def test_reacher_train_restarts_a_build_that_dies_and_carries_on(tmp_path):
    # the build comes back on its own port (the restart reuses it at once)
    result = train(
        tmp_path, "--run-id", "flaky", "--episodes", "1",
        "--unity-binary", str(dying_build(tmp_path, after_steps=300)),
        "--base-port", str(free_port()), "--timeout-wait", "20",
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert "environment crashed" in result.stderr and "restarting it (1/3)" in result.stderr
    assert [r["episode"] for r in episodes(tmp_path / "flaky")] == [1]


def crash(env):
    """Kill the build mid-episode, as a crash does, and let the adapter notice."""
    env.reset()
    os.kill(env._env.process.pid, signal.SIGKILL)
    with pytest.raises(BuildCrashed):
        for _ in range(5):
            env.step(np.zeros((20, 4), dtype=np.float32))
    env._env.shut_down(0)  # what restart() does first: the trainer's port is free now
    env._env = None


def squat(port):
    s = socket.socket()
    s.bind(("127.0.0.1", port))  # free: the trainer's server is stopped when close() returns
    s.listen()
    return s


def test_a_restart_whose_port_was_taken_meanwhile_waits_then_moves_to_a_free_worker_id(
    build, tmp_path, monkeypatch
):
    monkeypatch.setattr("unity_env.trainer_side.launch.PORT_WAIT", 2.0)
    port = free_port(count=2)
    env = UnityReacher(build, base_port=port, log_folder=tmp_path)
    try:
        crash(env)
        with squat(port):  # another process took it while the build was down
            note = env.restart()
        assert note == (f"port {port} was taken by another process while the build was down; "
                        f"moved to worker id 1 (port {port + 1})")  # fmt: skip
        assert env.reset().shape == (20, 33) and (tmp_path / "Player-1.log").exists()
    finally:
        env.close()


def test_a_restart_gets_its_own_port_back_when_it_is_freed_in_time(build, tmp_path):
    port = free_port()
    env = UnityReacher(build, base_port=port, log_folder=tmp_path)
    try:
        crash(env)
        squatter = squat(port)
        threading.Timer(1.0, squatter.close).start()  # gone within PORT_WAIT
        assert env.restart() is None and env.worker_id == 0
        assert env.reset().shape == (20, 33)
    finally:
        env.close()


def non_loopback_address():
    """An IPv4 address of this machine that is not loopback (None if it has none)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.connect(("192.0.2.1", 9))  # TEST-NET-1: nothing is sent, a route is looked up
            address = s.getsockname()[0]
        except OSError:
            return None
    return None if address.startswith("127.") else address


def answers(address, port):
    try:
        socket.create_connection((address, port), timeout=2).close()
        return True
    except OSError:
        return False


def test_the_trainer_listens_on_loopback_unless_told_otherwise(build):
    address = non_loopback_address()
    if address is None:
        pytest.skip("this machine has no non-loopback IPv4 address")
    port = free_port()
    env = UnityReacher(build, base_port=port)
    try:
        assert answers("127.0.0.1", port) and not answers(address, port)
    finally:
        env.close()
    wide = UnityReacher(build, base_port=port, bind="0.0.0.0")  # the documented opt-in
    try:
        assert answers(address, port)
    finally:
        wide.close()


def test_reacher_train_with_a_missing_binary_exits_2_with_a_message(tmp_path):
    result = train(tmp_path, "--unity-binary", str(tmp_path / "Reacher.x86_64"))
    assert result.returncode == 2
    assert "Unity build not found" in result.stderr and "Traceback" not in result.stderr


def test_standin_build_without_a_port_says_so():
    result = subprocess.run(
        [str(BIN / "reacher-standin-build")], capture_output=True, text=True, timeout=60
    )
    assert result.returncode == 2 and "--mlagents-port is required" in result.stderr


# -- what the adapter reads from a behavior spec (a fake UnityEnvironment: builds of other
# shapes than the stand-in's) -----------------------------------------------------------------


class FakeUnity:
    """Test double of UnityEnvironment's spec and steps, for builds we cannot launch here."""

    def __init__(self, specs, n_agents=3):
        self.behavior_specs = specs
        self.n = n_agents

    def get_steps(self, name):
        from mlagents_envs.base_env import DecisionSteps, TerminalSteps

        spec = self.behavior_specs[name]
        obs = [np.zeros((self.n, *o.shape), np.float32) for o in spec.observation_specs]
        ids = np.array([7, 3, 5][: self.n], dtype=np.int32)
        zeros = np.zeros(self.n, np.float32)
        decision = DecisionSteps(obs, zeros, ids, None, np.zeros(self.n, np.int32), zeros)
        return decision, TerminalSteps.empty(spec)


def spec(obs_sizes, continuous=4, discrete=()):
    from mlagents_envs.base_env import (
        ActionSpec,
        BehaviorSpec,
        DimensionProperty,
        ObservationSpec,
        ObservationType,
    )

    observations = [
        ObservationSpec((n,), (DimensionProperty.NONE,), ObservationType.DEFAULT, f"obs{n}")
        for n in obs_sizes
    ]
    return BehaviorSpec(observations, ActionSpec(continuous, tuple(discrete)))


def adapter_over(specs):
    env = UnityReacher.__new__(UnityReacher)  # no launch: only the spec reading is tested
    env._env, env.file_name, env.worker_id, env.launches = FakeUnity(specs), "Fake.x86_64", 0, 1
    env.editor = False
    env._read_spec()
    return env


def test_stacked_observations_size_the_learner_and_arms_are_ordered_by_agent_id():
    env = adapter_over({"Reacher?team=0": spec([99])})
    assert (env.obs_dim, env.act_dim, env.num_arms) == (99, 4, 3)
    assert env.agent_ids == tuple(f"Reacher?team=0?agent_id={i}" for i in (3, 5, 7))
    assert env.obs_scale.shape == (99,) and env.obs_scale[33] == env.obs_scale[0]


def test_several_behaviors_or_discrete_actions_are_refused():
    with pytest.raises(UnityBuildError, match="2 behaviors .*the Reacher has exactly one"):
        adapter_over({"A?team=0": spec([33]), "B?team=0": spec([33])})
    with pytest.raises(UnityBuildError, match="0 continuous and 1 discrete actions"):
        adapter_over({"Reacher?team=0": spec([33], continuous=0, discrete=(3,))})


# -- players of other ML-Agents versions --------------------------------------------------


def reporting_build(tmp_path, version, protocol="api1"):
    """The stand-in build reporting another communication version (or 0.4's service with
    another API-N), as a player of another ML-Agents release does."""
    script = tmp_path / "Other.x86_64"
    script.write_text(
        f"#!/bin/sh\nexec {sys.executable} -m unity_env.player_side.cli --protocol {protocol} "
        f'--report-version {version} "$@"\n'
    )
    script.chmod(0o755)
    return script


@pytest.mark.parametrize(
    "version, protocol",
    [("API-4", "api1"), ("0.15.0", "api1"), ("2.0.0", "api1"), ("API-5", "api4")],
)
def test_a_player_of_another_version_ends_the_run_at_once_naming_its_version(
    tmp_path, version, protocol
):
    port = free_port()
    started = time.monotonic()
    result = train(tmp_path, "--unity-binary", str(reporting_build(tmp_path, version, protocol)),
                   "--base-port", str(port))  # fmt: skip
    assert time.monotonic() - started < 30
    assert result.returncode == 2
    line = result.stderr.strip().splitlines()[-1]
    assert f"reports ML-Agents communication version {version!r}" in line
    assert "speaks API-4 (ML-Agents 0.4 players" in line and "communication API 1.x" in line
    assert "com.unity.ml-agents 1.0 or later" in line
    assert "Traceback" not in result.stderr and "bug" not in result.stderr
    # the player was told to quit, and did: nothing is left on the port
    found = subprocess.run(["pgrep", "-f", "--", f"--mlagents-port {port}"], capture_output=True)
    assert found.returncode == 1, found.stdout
