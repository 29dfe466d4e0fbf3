"""Deterministic rollouts of a trained policy: no exploration noise, never any learning."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from reacher_agent.ddpg.policy import Policy
from reacher_agent.training.episode import run_episode
from unity_env.arms import ArmsEnv


def evaluate(
    env: ArmsEnv,
    policy: Policy,
    episodes: int,
    seed: int,
    options: Mapping[str, float] | None = None,
) -> np.ndarray:
    """Per-arm returns ``[episodes, n_arms]`` of a deterministic policy (a learner's
    :class:`~reacher_agent.ddpg.GreedyPolicy`, or an exported model's), episode ``e`` seeded
    with ``seed + e``; ``options`` sets environment parameters at each reset."""
    scores = [
        run_episode(env, policy, seed=seed + episode, options=options).scores.copy()
        for episode in range(episodes)
    ]
    return np.array(scores)
