"""The stand-in build as an ML-Agents 0.4 player (``reacher-standin-build --protocol api4``), as
the 2018 Udacity Reacher is one: the exchange of :mod:`unity_env.trainer_side.api4`, from the
player's side, over the MuJoCo stand-in.

It behaves as ML-Agents 0.4.0's own C# does (``Academy.cs``, ``Batcher.cs``,
``RpcCommunicator.cs``, ``Agent.cs`` at tag 0.4.0), wherever the trainer could tell:

- **Start-up.** ``Initialize`` makes two calls: the first (the academy, its brains and reset
  parameters) is made once, without waiting for a server: a player started before the trainer
  listens fails at once and never retries. The second's answer is the first command; a 400
  there leaves the player alive (the Batcher reads the missing input outside its ``try``): only
  a kill ends it.
- **The start-up RESET's parameters are not applied.** The first ``FixedUpdate`` sees message
  counter 0 and resets with the scene's own reset parameters (``!firstAcademyReset``); only
  that RESET's ``is_training`` is read. Later RESETs apply theirs.
- **A RESET's answer** carries the reward of the one physics step between the command and the
  reset (never an episode's): the agents act on with their last actions meanwhile.
- **Episodes.** ``maxStep`` 4000 with a decision every 4 physics steps, the max-step check after
  the action: done comes in the answer to the 1001st STEP. An agent resets before it reports,
  so that answer carries the next episode's first observation, the last step's reward and
  ``max_step_reached``; the agents' actions are zeros until the next STEP.
- **Actions** go to the agents of the last message by index; fewer than agents throws in the
  Batcher (the exception is logged, the agents past it keep their actions), more are ignored.
- **Agent ids** are Unity instance ids: negative, new at every launch.
- **A reply other than 200** mid-run ends the communicator; the player quits after one more
  physics step.
- It writes ``unity-environment.log`` in its working directory, overwritten at each launch, with
  what it logs (Unity's ``HandleLog``).
"""

from __future__ import annotations

import datetime
import logging
import random
import threading
from pathlib import Path

import numpy as np

from unity_env.player_side.loop import PlayerLoop, log
from unity_env.spec import ACT_DIM, MAX_DECISIONS, EnvParams
from unity_env.wire import api4, encode

BRAIN = "ReacherBrain"  # the Udacity build's brain and reset parameters, with their defaults
RESET_PARAMETERS = {"goal_size": 5.0, "goal_speed": 1.0}
ENVIRONMENT_LOG = "unity-environment.log"  # Academy.cs: Path.GetFullPath(".") + "/unity-..."
NOT_CONNECTED = (
    "UnityAgentsException: The Communicator was unable to connect. Please make sure the "
    "External process is ready to accept communication with Unity."
)


class Api4Player(PlayerLoop):
    """The player loop of an ML-Agents 0.4 player (API-4), as the 2018 Udacity Reacher: the
    module's docstring lists what it does as 0.4's C# does."""

    METHOD = f"/{api4.SERVICE}/Exchange"
    Message = api4.UnityMessage
    DECISIONS = MAX_DECISIONS + 1  # done in the answer to the 1001st STEP
    WAITS_FOR_TRAINER = False  # Initialize calls once, without waiting

    def __init__(self, port: int, num_arms: int, version: str | None = None) -> None:
        super().__init__(port, num_arms, version or api4.VERSION)
        self.started = False  # the start-up RESET answered
        self.reset_values = dict(RESET_PARAMETERS)  # the academy's resetParameters
        self.is_training: bool | None = None
        # Unity instance ids, in the order the scene lists the agents: new at every launch
        self.ids = [-i for i in random.sample(range(1_000, 1_000_000), num_arms)]
        self.actions = np.zeros((num_arms, ACT_DIM), dtype=np.float32)  # applied every step

    def _not_connected(self, error: Exception) -> int:
        log.error(NOT_CONNECTED)  # RpcCommunicator.Initialize's first call: once, never again
        return 1

    def _gone(self, error: Exception) -> int:
        if not self.started:  # the second start-up call: the Batcher's catch
            return self._not_connected(error)
        return super()._gone(error)

    def _closed(self, status: int) -> int:
        if not self.started:
            # Batcher.SendAcademyParameters reads the input a 400 does not carry, outside its
            # try: the academy never starts, and the player runs on until it is killed
            log.error("NullReferenceException in Batcher.SendAcademyParameters (status %d)",
                      status)  # fmt: skip
            threading.Event().wait()
        log.info("trainer closed the connection (status %d): one more physics step, then "
                 "Application.Quit", status)  # fmt: skip
        self._physics_step()
        return 0

    def _write_environment_log(self) -> None:
        """Academy.cs: ``unity-environment.log`` in the working directory, overwritten, then
        every message logged (``HandleLog``)."""
        path = Path(ENVIRONMENT_LOG)
        path.write_text(f"{datetime.datetime.now()}\n \n")
        handler = logging.FileHandler(path)
        handler.setFormatter(logging.Formatter("%(levelname)s\n%(message)s\n"))
        log.addHandler(handler)

    def _initialization_message(self) -> api4.UnityMessage:
        message = api4.UnityMessage()
        message.header.status = 200
        init = message.unity_output.rl_initialization_output
        init.name = "Academy"
        init.version = self.version
        brain = init.brain_parameters.add(
            brain_name=BRAIN,
            vector_observation_size=self.env.obs_dim,
            num_stacked_vector_observations=1,
            vector_action_size=ACT_DIM,
            vector_action_space_type=api4.CONTINUOUS,
            vector_observation_space_type=api4.CONTINUOUS,
            brain_type=api4.EXTERNAL,
        )
        brain.vector_action_descriptions.extend([""] * ACT_DIM)
        init.environment_parameters.float_parameters.update(RESET_PARAMETERS)
        return message

    def _initialized(self, unity_input) -> None:
        self.seed = int(unity_input.rl_initialization_input.seed)
        log.info("trainer: seed %d", self.seed)

    def _read_mode(self, rl_input) -> None:
        if self.is_training != rl_input.is_training:
            self.is_training = rl_input.is_training
            log.info("train mode: %s (the Training Configuration's engine settings)",
                     self.is_training)  # fmt: skip

    def _answer(self, unity_input) -> api4.UnityMessage | None:
        rl_input = unity_input.rl_input
        self._read_mode(rl_input)
        if not self.started:  # the answer to the second start-up call: the first command
            self.started = True
            self._write_environment_log()
            # the first FixedUpdate: message counter 0, so the academy resets with the scene's
            # reset parameters, whatever the start-up RESET carried
            return self._agents_message(self._reset())
        if rl_input.command == api4.QUIT:
            return None
        if rl_input.command == api4.RESET:
            reward = self._physics_step()  # between the command and the reset
            for key, value in rl_input.environment_parameters.float_parameters.items():
                self.reset_values[key] = value  # the academy takes every key it is sent
                log.info("reset parameter %s = %s", key, value)
            obs, _, _ = self._reset()
            return self._agents_message((obs, reward, False))
        if rl_input.command == api4.STEP:
            return self._agents_message(*self._step(rl_input))
        log.error("unknown command %d", rl_input.command)
        return None

    def _reset(self) -> tuple[np.ndarray, np.ndarray, bool]:
        self.actions[:] = 0.0  # Agent.ResetData
        return super()._reset()

    def _parameter_values(self) -> dict[str, float]:
        # what the scene has besides its reset parameters, at the spec's defaults as Unity
        # holds them (float32, as every value a current build receives on its side channel)
        unity = {k: float(np.float32(v)) for k, v in EnvParams().as_dict().items()}
        return {**unity, **{k: v for k, v in self.reset_values.items() if k in unity}}

    def _physics_step(self) -> np.ndarray:
        """One physics step with the agents' actions; its reward (no episode under way: none)."""
        try:
            return self.env.physics_step(self.actions)
        except RuntimeError:
            return np.zeros(len(self.ids), dtype=np.float32)

    def _agents_message(self, *groups: tuple[np.ndarray, np.ndarray, bool]) -> bytes:
        """One AgentInfoProto per agent for each ``(obs, reward, done)`` group, as the
        message's bytes (:mod:`unity_env.wire.encode`)."""
        return encode.api4_agents(BRAIN, groups, self.ids)

    def _step(self, rl_input) -> list[tuple[np.ndarray, np.ndarray, bool]]:
        received = rl_input.agent_actions[BRAIN].value
        if len(received):  # Batcher: by index, one per agent of the last message
            values = encode.floats_after(
                self.received, b"\x0a" + encode.varint(4 * ACT_DIM), len(received), ACT_DIM
            )  # vector_actions (1), packed
            if values is None:
                values = np.array([list(a.vector_actions) for a in received], np.float32)
            used = min(len(received), len(self.ids))
            self.actions[:used] = values[:used]
            if used < len(self.ids):
                log.error("ArgumentOutOfRangeException in Batcher.SendBatchedMessageHelper: "
                          "%d actions for %d agents", len(received), len(self.ids))  # fmt: skip
        step = self.env.step(self.actions)
        self.obs = step.obs
        if not step.truncated.any():
            return [(step.obs, step.reward, False)]
        # Max step: each agent resets first (its next episode's goal), then reports done with
        # the step's reward and its new episode's first observation.
        obs, _, _ = self._reset()
        return [(obs, step.reward, True)]
