"""Deterministic rollouts of a trained policy: no exploration noise, never any learning."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from reacher_agent.ddpg.policy import Policy
from reacher_agent.training.episode import run_episode
from reacher_agent.training.rollouts import AssignedPolicy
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


def can_play_together(env: ArmsEnv, policies: int) -> bool:
    """Whether :func:`evaluate_together` can give ``policies`` policies arms of their own."""
    return 1 < policies <= env.num_arms


def evaluate_together(
    env: ArmsEnv,
    policies: Sequence[Policy],
    episodes: int,
    options: Mapping[str, float] | None = None,
) -> list[np.ndarray]:
    """Per policy, ``episodes * n_arms`` returns as :func:`evaluate` gives them (shaped
    ``[episodes, n_arms]``), where the same episodes cannot be replayed for each (a Unity build
    takes its seed once, at launch): the policies play at once, each on its own group of the
    arms, the groups handed on to the next policy every episode. ``len(policies) * episodes``
    episodes, as one after the other would take; each policy plays every group of arms
    ``episodes`` times, and in every episode all of them meet the same draw of goals, so their
    difference is not the episodes'."""
    k, n = len(policies), env.num_arms
    if not can_play_together(env, k):
        raise ValueError(f"{k} policies cannot play at once on {n} arms")
    groups = np.array_split(np.arange(n), k)
    returns: list[list[np.ndarray]] = [[] for _ in range(k)]
    for episode in range(k * episodes):
        assignment = np.empty(n, dtype=np.int64)
        for c in range(k):
            assignment[groups[(c + episode) % k]] = c
        scores = run_episode(env, AssignedPolicy(policies, assignment), seed=None,
                             options=options).scores  # fmt: skip
        for c in range(k):
            returns[c].append(scores[assignment == c].copy())
    return [np.concatenate(r).reshape(episodes, n) for r in returns]
