"""An ML-Agents 0.4 player (API-4) behind the part of mlagents-envs' low-level API that
:class:`unity_env.trainer_side.unity.UnityReacher` uses: ``behavior_specs``, ``get_steps``,
``set_actions``, ``step``, ``reset``, and
:class:`~unity_env.trainer_side.api1.ReacherUnityEnvironment`'s ``set_parameters``,
``shut_down`` and ``process``.

The 0.4 exchange, as ``unityagents`` 0.4.0 (the Python side of ML-Agents 0.4) speaks it:

- **Handshake.** The player's first message carries the academy's name, its version
  ("API-4"), its brains (observation and action sizes, which brains take decisions from Python:
  ``brain_type`` External) and its reset parameters with their values. The trainer answers with
  the seed; the player's second message is empty, and the answer to it is the first command.
- **RESET** carries ``is_training`` (``train_mode``: the build runs at the time scale and
  quality of its own Training Configuration; 0.4 takes no engine settings from Python) and the
  reset parameters, which the academy reads as it resets. It is sent at every episode's start,
  as every ``unityagents`` user's loop does. The first one, the answer to the handshake, is
  answered but its parameters are not applied (0.4's first ``FixedUpdate`` resets with the
  scene's own): when the run asks for other values than the scene's, a second RESET follows at
  once, so that the first episode plays under them too.
- **STEP** carries one ``AgentActionProto`` per agent of the brain, in the order of the last
  message's agents; the answer has one ``AgentInfoProto`` per agent: its stacked observation,
  reward, ``done``, ``max_step_reached`` (a truncation) and id. An agent that is done has reset
  already: its observation is its next episode's first. With the Reacher's ``maxStep`` 4000
  and a decision every 4 physics steps, done comes in the answer to the 1001st STEP.
- **Close**: the trainer answers with status 400, which the player obeys by quitting.

Agents are numbered in the order the player first lists them (0.4's ids are Unity instance ids,
which change from launch to launch), so arm ``k`` is the same arm after a restart.
"""

from __future__ import annotations

import math
import subprocess
from collections.abc import Mapping

import numpy as np
from mlagents_envs.base_env import (
    ActionSpec,
    BehaviorSpec,
    DecisionSteps,
    DimensionProperty,
    ObservationSpec,
    ObservationType,
    TerminalSteps,
)
from mlagents_envs.exception import UnityCommunicatorStoppedException, UnityEnvironmentException

from unity_env.errors import BadValues, UnknownParameters
from unity_env.spec import EnvParams
from unity_env.trainer_side.port import PlayerPort
from unity_env.trainer_side.steps import AgentInfos, api4_infos
from unity_env.wire import api4, encode


class Api4Environment:
    """A connected 0.4 player.

    Args:
        port: the trainer's port; ``first`` is the player's first message on it.
        process: the player's process, if the trainer launched it (``None``: the Editor).
        timeout_wait: seconds to wait for each of the player's messages.
        seed: the player's random seed (sent in the handshake).
        train_mode: ``is_training`` of every RESET.
    """

    def __init__(
        self,
        port: PlayerPort,
        first: api4.UnityMessage,
        process: subprocess.Popen | None,
        timeout_wait: float,
        seed: int,
        train_mode: bool = True,
    ) -> None:
        self.port, self.process = port, process
        self.timeout_wait, self.train_mode = timeout_wait, train_mode
        init = first.unity_output.rl_initialization_output
        self.academy_name, self.version, self.log_path = init.name, init.version, init.log_path
        self.reset_parameters = dict(init.environment_parameters.float_parameters)
        self._specs = {
            brain.brain_name: _spec(brain)
            for brain in init.brain_parameters
            if brain.brain_type == api4.EXTERNAL
        }
        self._positions: dict[str, dict[int, int]] = {name: {} for name in self._specs}
        self._infos: dict[str, list] = {name: [] for name in self._specs}
        self._parameters: dict[str, float] = {}
        self.resets = 0  # RESETs sent since the handshake
        answer = api4.UnityMessage()
        answer.header.status = 200
        answer.unity_input.rl_initialization_input.seed = seed
        self.port.send(answer)
        self.port.receive(timeout_wait, self._poll)  # the handshake's second, empty message

    # -- mlagents-envs' low-level API -------------------------------------------------------

    @property
    def behavior_specs(self) -> Mapping[str, BehaviorSpec]:
        return dict(self._specs)

    def reset(self) -> None:
        rl_input = api4.UnityRLInput(command=api4.RESET, is_training=self.train_mode)
        rl_input.environment_parameters.float_parameters.update(self._parameters)
        self._exchange(rl_input)
        self.resets += 1
        if self.resets == 1 and self.start_up_ignores_parameters:
            self._exchange(rl_input)  # the player applies the start-up RESET's none
            self.resets += 1

    @property
    def start_up_ignores_parameters(self) -> bool:
        """Whether the parameters asked for differ from the scene's own, which a 0.4 player
        plays its first episode under whatever its start-up RESET carried."""
        return any(
            np.float32(value) != np.float32(self.reset_parameters[key])
            for key, value in self._parameters.items()
        )

    # -- a step in two halves, each decision's messages as their bytes (wire/encode.py) ------

    def send_actions(self, behavior: str, actions: np.ndarray) -> None:
        """STEP, with continuous ``actions`` ``[n, k]``, one row per agent of the last message
        in its order (a done agent's too: 0.4 applies actions by index); :meth:`receive_step`
        reads the answer."""
        self.port.send_bytes(encode.api4_step(behavior, actions, self.train_mode))

    def receive_step(self, behavior: str, obs_dim: int) -> AgentInfos:
        """The player's answer to :meth:`send_actions`: ``behavior``'s agent infos as arrays,
        its agents numbered in the order first seen."""
        data = self.port.receive_bytes(self.timeout_wait, self._poll)
        answer = api4.UnityMessage.FromString(data)
        if answer.header.status != 200:
            raise UnityCommunicatorStoppedException("Communicator has exited.")
        output = answer.unity_output.rl_output
        infos = list(output.agentInfos[behavior].value) if behavior in output.agentInfos else []
        self._infos[behavior] = infos
        positions = self._positions[behavior]
        ids = np.array([positions.setdefault(info.id, len(positions)) for info in infos],
                       dtype=np.int64)  # fmt: skip
        return api4_infos(infos, obs_dim, ids, behavior, data)

    def get_steps(self, behavior_name: str) -> tuple[DecisionSteps, TerminalSteps]:
        spec, infos = self._specs[behavior_name], self._infos[behavior_name]
        n_obs = spec.observation_specs[0].shape[0]
        obs = np.array([info.stacked_vector_observation for info in infos], dtype=np.float32)
        obs = obs.reshape(len(infos), n_obs)
        reward = np.array([info.reward for info in infos], dtype=np.float32)
        done = np.array([info.done for info in infos], dtype=bool)
        interrupted = np.array([info.max_step_reached for info in infos], dtype=bool)
        positions = self._positions[behavior_name]
        agent_id = np.array([positions[info.id] for info in infos], dtype=np.int32)
        d, t = ~done, done
        zeros = np.zeros(len(infos), dtype=np.float32)
        groups = np.zeros(len(infos), dtype=np.int32)
        decision = DecisionSteps([obs[d]], reward[d], agent_id[d], None, groups[d], zeros[d])
        terminal = TerminalSteps([obs[t]], reward[t], interrupted[t], agent_id[t], groups[t],
                                 zeros[t])  # fmt: skip
        return decision, terminal

    # -- what UnityReacher adds -------------------------------------------------------------

    def set_parameters(self, values: Mapping[str, float]) -> None:
        """Reset parameters, sent with every RESET from now on. A 0.4 build has only those it
        lists: one of the spec's it lacks is left out at the spec's default (the build behaves
        so anyway), and raises :class:`UnknownParameters` at any other value."""
        defaults = EnvParams().as_dict()
        unknown = sorted(k for k, v in values.items()
                         if k not in self.reset_parameters and v != defaults.get(k))  # fmt: skip
        if unknown:
            has = ", ".join(sorted(self.reset_parameters)) or "none"
            raise UnknownParameters(
                f"(ML-Agents 0.4) has no environment parameter {', '.join(unknown)} (its reset "
                f"parameters: {has}): leave env.params at the defaults for the keys it lacks, "
                "or train on a build that has them"
            )
        self._parameters.update(
            {k: float(v) for k, v in values.items() if k in self.reset_parameters}
        )

    def shut_down(self, timeout: float) -> None:
        """Close the port (status 400: the player quits), then wait up to ``timeout`` seconds
        for the player's process before killing it."""
        self.port.close()
        if self.process is not None:
            try:
                self.process.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
            self.process = None

    # -- internals ------------------------------------------------------------------------

    def _poll(self) -> None:
        if self.process is not None and self.process.poll() is not None:
            raise UnityEnvironmentException(
                f"Environment shut down with return code {self.process.returncode}."
            )

    def _exchange(self, rl_input: api4.UnityRLInput) -> None:
        message = api4.UnityMessage()
        message.header.status = 200
        message.unity_input.rl_input.CopyFrom(rl_input)
        self.port.send(message)
        answer = self.port.receive(self.timeout_wait, self._poll)
        if answer.header.status != 200:
            raise UnityCommunicatorStoppedException("Communicator has exited.")
        output = answer.unity_output.rl_output
        for name in self._specs:
            infos = list(output.agentInfos[name].value) if name in output.agentInfos else []
            positions = self._positions[name]
            for info in infos:
                positions.setdefault(info.id, len(positions))
                _check_finite(name, positions[info.id], info)
            self._infos[name] = infos


def _spec(brain: api4.BrainParametersProto) -> BehaviorSpec:
    size = brain.vector_observation_size * max(brain.num_stacked_vector_observations, 1)
    observation = ObservationSpec(
        (size,), (DimensionProperty.NONE,), ObservationType.DEFAULT, "stacked_vector_observation"
    )
    if brain.vector_action_space_type == api4.CONTINUOUS:
        actions = ActionSpec(brain.vector_action_size, ())
    else:
        actions = ActionSpec(0, (brain.vector_action_size,))
    return BehaviorSpec([observation], actions)


def _check_finite(brain: str, position: int, info: api4.AgentInfoProto) -> None:
    where = f"agent {brain}?agent_id={position}"
    if not math.isfinite(info.reward):
        raise BadValues(f"{info.reward} in the reward of {where}")
    values = np.asarray(info.stacked_vector_observation, dtype=np.float64)
    bad = np.flatnonzero(~np.isfinite(values))
    if bad.size:
        raise BadValues(f"{values[bad[0]]} in observation {bad[0]} of {where}")
