"""The stand-in build as an ML-Agents 0.4 player (``reacher-standin-build --protocol api4``), as
the 2018 Udacity Reacher is one: the exchange of :mod:`unity_env.api4.environment`, from the
player's side, over the MuJoCo stand-in."""

from __future__ import annotations

import numpy as np

from unity_env.api4 import messages as api4
from unity_env.spec import ACT_DIM, EnvParams
from unity_env.standin_build import StandinPlayer, log

BRAIN = "ReacherBrain"  # the Udacity build's brain and reset parameters, with their defaults
RESET_PARAMETERS = {"goal_size": 5.0, "goal_speed": 1.0}


class Api4Player(StandinPlayer):
    """The player loop of an ML-Agents 0.4 player (API-4), as the 2018 Udacity Reacher:
    ``unity_env.api4.environment`` describes the exchange."""

    METHOD = f"/{api4.SERVICE}/Exchange"
    Message = api4.UnityMessage

    def __init__(self, port: int, num_arms: int, version: str | None = None) -> None:
        super().__init__(port, num_arms, version or api4.VERSION)
        self.reset_values = dict(RESET_PARAMETERS)
        self.is_training: bool | None = None
        # Unity instance ids, in the order the scene lists the agents
        self.ids = [-(10_000 + 86 * arm) for arm in range(num_arms)]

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
        init.environment_parameters.float_parameters.update(self.reset_values)
        return message

    def _initialized(self, unity_input) -> None:
        self.seed = int(unity_input.rl_initialization_input.seed)
        log.info("trainer: seed %d", self.seed)

    def _answer(self, unity_input) -> api4.UnityMessage | None:
        rl_input = unity_input.rl_input
        if self.is_training != rl_input.is_training:
            self.is_training = rl_input.is_training
            log.info("train mode: %s (the Training Configuration's engine settings)",
                     self.is_training)  # fmt: skip
        if rl_input.command == api4.QUIT:
            return None
        if rl_input.command == api4.RESET:
            for key, value in rl_input.environment_parameters.float_parameters.items():
                if key in self.reset_values:  # the academy reads the parameters it has
                    self.reset_values[key] = value
                    log.info("reset parameter %s = %s", key, value)
            return self._agents_message(self._reset())
        if rl_input.command == api4.STEP:
            return self._agents_message(*self._step(rl_input))
        log.error("unknown command %d", rl_input.command)
        return None

    def _parameter_values(self) -> dict[str, float]:
        # what the scene has besides its reset parameters, at the spec's defaults as Unity
        # holds them (float32, as every value a current build receives on its side channel)
        unity = {k: float(np.float32(v)) for k, v in EnvParams().as_dict().items()}
        return {**unity, **self.reset_values}

    def _agents_message(self, *groups: tuple[np.ndarray, np.ndarray, bool]) -> api4.UnityMessage:
        message = api4.UnityMessage()
        message.header.status = 200
        output = message.unity_output.rl_output
        infos = output.agentInfos[BRAIN].value
        for obs, reward, done in groups:
            rows, rewards = obs.tolist(), reward.tolist()
            for arm, agent_id in enumerate(self.ids):
                infos.add(stacked_vector_observation=rows[arm], reward=rewards[arm], done=done,
                          max_step_reached=done, id=agent_id)  # fmt: skip
        return message

    def _step(self, rl_input) -> list[tuple[np.ndarray, np.ndarray, bool]]:
        actions = np.zeros((len(self.ids), ACT_DIM), dtype=np.float32)
        received = [list(a.vector_actions) for a in rl_input.agent_actions[BRAIN].value]
        if received:  # in the order of the infos sent
            actions[: len(received)] = np.array(received, dtype=np.float32)
        step = self.env.step(actions)
        self.obs = step.obs
        if not step.truncated.any():
            return [(step.obs, step.reward, False)]
        # Max step: each arm resets first (its next episode's goal), then reports done with
        # the step's reward and its new episode's first observation.
        obs, _, _ = self._reset()
        return [(obs, step.reward, True)]
