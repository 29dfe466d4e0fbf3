"""The stand-in build as an ML-Agents 0.4 player (``reacher-standin-build --protocol api4``)
behaves as 0.4.0's C# does (``Academy.cs``, ``Batcher.cs``, ``RpcCommunicator.cs``,
``Agent.cs``), so that the tests of the trainer hold it to a real Udacity player: driven here
message by message through the trainer's own port (:class:`unity_env.trainer_side.port.PlayerPort`).
"""

import subprocess
import time

import numpy as np
import pytest
from helpers import BIN
from ports import free_port

from unity_env.player_side.api4 import ENVIRONMENT_LOG
from unity_env.trainer_side.port import PlayerPort
from unity_env.wire import api4

BRAIN = "ReacherBrain"


class Player:
    """A 0.4 stand-in player started in ``folder`` and the trainer's end of its port."""

    def __init__(self, folder, num_arms=4):
        self.port = PlayerPort(free_port())
        self.process = subprocess.Popen(
            [str(BIN / "reacher-standin-build"), "--protocol", "api4", "--port",
             str(self.port.port), "--num-arms", str(num_arms)],
            cwd=folder, stderr=subprocess.DEVNULL,
        )  # fmt: skip
        self.first = self.port.first_message(30).message
        self.folder = folder

    def handshake(self, seed=0):
        answer = api4.UnityMessage()
        answer.header.status = 200
        answer.unity_input.rl_initialization_input.seed = seed
        self.port.send(answer)
        return self.port.receive(30)  # the second, empty message

    def command(self, command, actions=None, **parameters):
        """Send ``command`` (with one action row per agent, and reset parameters); the answer's
        agent infos."""
        message = api4.UnityMessage()
        message.header.status = 200
        rl_input = message.unity_input.rl_input
        rl_input.command, rl_input.is_training = command, True
        rl_input.environment_parameters.float_parameters.update(parameters)
        for row in [] if actions is None else np.asarray(actions).tolist():
            rl_input.agent_actions[BRAIN].value.add(vector_actions=row)
        self.port.send(message)
        return list(self.port.receive(30).unity_output.rl_output.agentInfos[BRAIN].value)

    def close(self):
        self.port.close()
        if self.process.poll() is None:
            self.process.kill()
        self.process.wait()


@pytest.fixture
def player(tmp_path):
    started = Player(tmp_path)
    yield started
    started.close()


def obs(infos):
    return np.array([i.stacked_vector_observation for i in infos], dtype=np.float32)


def test_it_introduces_itself_as_0_4_with_the_udacity_brain_and_reset_parameters(player):
    init = player.first.unity_output.rl_initialization_output
    assert (init.name, init.version) == ("Academy", "API-4")
    [brain] = init.brain_parameters
    assert (brain.brain_name, brain.vector_observation_size, brain.vector_action_size) == (
        BRAIN, 33, 4)  # fmt: skip
    assert dict(init.environment_parameters.float_parameters) == {"goal_size": 5.0,
                                                                  "goal_speed": 1.0}  # fmt: skip


def test_agent_ids_are_negative_instance_ids_new_at_every_launch(tmp_path):
    ids = []
    for _ in range(2):
        started = Player(tmp_path)
        try:
            started.handshake()
            ids.append([i.id for i in started.command(api4.RESET)])
        finally:
            started.close()
    assert all(i < 0 for i in ids[0] + ids[1]) and len(set(ids[0])) == 4
    assert set(ids[0]).isdisjoint(ids[1])


def test_the_start_up_reset_s_parameters_are_not_applied_a_later_reset_s_are(player):
    player.handshake()
    first = player.command(api4.RESET, goal_speed=0.0)  # the answer to the start-up RESET
    assert np.any(obs(first)[:, 32] != 0.0)  # the scene's goal_speed 1: goals move
    again = player.command(api4.RESET, goal_speed=0.0)
    assert np.all(obs(again)[:, 32] == 0.0)


def test_done_comes_in_the_answer_to_the_1001st_step_with_the_next_episode_s_start(player):
    player.handshake()
    player.command(api4.RESET)
    player.command(api4.RESET, goal_size=40.0)  # every arm's hand always in the goal
    for step in range(1, 1002):
        infos = player.command(api4.STEP, np.zeros((4, 4)))
        rewards = [i.reward for i in infos]
        assert rewards == [pytest.approx(0.04)] * 4  # 4 physics steps in the goal, 0.01 each
        if step < 1001:
            assert not any(i.done for i in infos)
    assert all(i.done and i.max_step_reached for i in infos)
    # the agents reset before they reported: the arms hang at rest again, a new goal drawn
    np.testing.assert_allclose(obs(infos)[:, 0:3], [[0.0, -4.0, 0.0]] * 4, atol=1e-5)
    np.testing.assert_allclose(obs(infos)[:, 7:13], 0.0, atol=1e-6)


def test_a_reset_s_answer_carries_the_reward_of_its_own_physics_step(player):
    player.handshake()
    assert [i.reward for i in player.command(api4.RESET, goal_size=40.0)] == [0.0] * 4
    player.command(api4.RESET, goal_size=40.0)  # applied: every hand in the goal from now on
    # the one physics step between the command and the reset earns 0.01 (a decision's: 0.04)
    answer = player.command(api4.RESET)
    assert [i.reward for i in answer] == [pytest.approx(0.01)] * 4


def test_fewer_actions_than_agents_throw_in_the_batcher_and_the_rest_keep_theirs(player):
    player.handshake()
    player.command(api4.RESET)
    player.command(api4.STEP, np.zeros((3, 4)))
    log = (player.folder / ENVIRONMENT_LOG).read_text()
    assert "ArgumentOutOfRangeException" in log and "3 actions for 4 agents" in log
    player.command(api4.STEP, np.zeros((4, 4)))  # it plays on
    assert log.count("ArgumentOutOfRangeException") == 1


def test_it_writes_unity_environment_log_in_its_working_directory(player):
    player.handshake()
    player.command(api4.RESET)
    assert (player.folder / ENVIRONMENT_LOG).exists()


def test_a_400_answering_the_second_start_up_message_leaves_it_running(player):
    answer = api4.UnityMessage()
    answer.header.status = 200
    player.port.send(answer)
    player.port.receive(30)
    player.port.close()  # the trainer's 400, as the answer to the second message
    time.sleep(2)
    assert player.process.poll() is None  # alive: only a kill ends it


def test_a_400_mid_run_makes_it_quit(player):
    player.handshake()
    player.command(api4.RESET)
    player.port.close()
    assert player.process.wait(timeout=10) == 0


def test_started_before_the_trainer_listens_it_fails_at_once_and_never_retries(tmp_path):
    port = free_port()
    result = subprocess.run(
        [str(BIN / "reacher-standin-build"), "--protocol", "api4", "--port", str(port)],
        cwd=tmp_path, capture_output=True, text=True, timeout=30,
    )  # fmt: skip
    assert result.returncode == 1
    assert "The Communicator was unable to connect" in result.stderr
