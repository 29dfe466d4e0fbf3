"""The PettingZoo ``ParallelEnv`` interface over any :class:`ArmsEnv`.

Agents are named as ML-Agents' own PettingZoo wrapper names them (``Reacher?team=0?agent_id=3``).
This layer only converts between per-agent dicts and the arrays of the environment beneath,
which stays reachable as :attr:`ArmsParallelEnv.arms` for learners that want arrays.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from unity_env.arms import ArmsEnv, check_actions


class ArmsParallelEnv(ParallelEnv):
    """PettingZoo parallel environment, one agent per arm.

    Args:
        arms: the environment beneath, with the batched array interface.
        name: the ``metadata["name"]`` PettingZoo tools show.
    """

    def __init__(self, arms: ArmsEnv, name: str = "reacher") -> None:
        self.arms = arms
        self.metadata = {"name": name, "render_modes": []}
        self.render_mode = None
        self.possible_agents = list(arms.agent_ids)
        self.agents: list[str] = []
        self._row = {agent: i for i, agent in enumerate(self.possible_agents)}
        # PettingZoo wants the same space object on every call (so that seeding sticks).
        self._observation_spaces = {
            agent: spaces.Box(-np.inf, np.inf, shape=(arms.obs_dim,), dtype=np.float32)
            for agent in self.possible_agents
        }
        self._action_spaces = {
            agent: spaces.Box(-1.0, 1.0, shape=(arms.act_dim,), dtype=np.float32)
            for agent in self.possible_agents
        }

    def observation_space(self, agent: str) -> spaces.Box:
        self._check_known(agent)
        return self._observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Box:
        self._check_known(agent)
        return self._action_spaces[agent]

    def reset(
        self, seed: int | None = None, options: Mapping[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, dict]]:
        obs = self.arms.reset(seed=seed, options=options)
        self.agents = list(self.possible_agents)
        return self._per_agent(obs), {agent: {} for agent in self.agents}

    def step(self, actions: Mapping[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        if not self.agents:
            raise RuntimeError("no agent is live: call reset() first")
        for agent in actions:
            if agent not in self._row:
                raise ValueError(f"action for unknown agent {agent!r}")
            if agent not in self.agents:
                raise ValueError(f"action for agent {agent!r}, whose episode has ended")
        missing = [agent for agent in self.agents if agent not in actions]
        if missing:
            raise ValueError(f"no action for agent {missing[0]!r} (every live agent needs one)")

        batch = np.zeros((len(self.possible_agents), self.arms.act_dim))
        for agent, action in actions.items():
            action = np.asarray(action, dtype=np.float64)
            if action.shape != (self.arms.act_dim,):
                raise ValueError(
                    f"action for agent {agent!r} must have shape ({self.arms.act_dim},), "
                    f"got {action.shape}"
                )
            batch[self._row[agent]] = action
        check_actions(batch, tuple(self.possible_agents), self.arms.act_dim)  # NaN, Inf

        result = self.arms.step(batch)
        live = self.agents
        obs = {a: result.obs[self._row[a]] for a in live}
        rewards = {a: float(result.reward[self._row[a]]) for a in live}
        terminations = {a: bool(result.terminated[self._row[a]]) for a in live}
        truncations = {a: bool(result.truncated[self._row[a]]) for a in live}
        infos = {a: {} for a in live}
        self.agents = [a for a in live if not (terminations[a] or truncations[a])]
        return obs, rewards, terminations, truncations, infos

    def close(self) -> None:
        self.arms.close()

    def _per_agent(self, array: np.ndarray) -> dict[str, np.ndarray]:
        return {agent: array[self._row[agent]] for agent in self.agents}

    def _check_known(self, agent: str) -> None:
        if agent not in self._row:
            raise ValueError(f"unknown agent {agent!r}; agents are {self.possible_agents}")
