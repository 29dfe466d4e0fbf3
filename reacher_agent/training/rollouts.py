"""Reward profiling's rollouts: the candidates' parameters run deterministically on the run's
environment, every arm with its assigned candidate; their transitions may go into the replay
(the paper reuses its check samples for training), nothing learns."""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np
import torch

from reacher_agent.consensus import EvaluationPlan, Scored
from reacher_agent.ddpg import ReplayBuffer
from reacher_agent.training.episode import StoreOnly, run_episode
from reacher_agent.training.streams import eval_seed
from unity_env.arms import ArmsEnv

Params = dict[str, torch.Tensor]
ActWith = Callable[[Params, np.ndarray], np.ndarray]  # (parameters, obs [n, obs_dim]) -> actions


class _AssignedPolicy:
    """Each arm acts with its assigned candidate's parameters; no noise."""

    def __init__(self, act_with: ActWith, params: list[Params], assignment: np.ndarray) -> None:
        self.act_with = act_with
        self.groups = [(params[c], np.flatnonzero(assignment == c)) for c in range(len(params))]

    def reset(self) -> None:
        pass

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        actions = None
        for params, rows in self.groups:
            if rows.size:
                part = self.act_with(params, obs[rows])
                if actions is None:
                    actions = np.zeros((len(obs), part.shape[1]), dtype=np.float32)
                actions[rows] = part
        return actions


class CandidateRollouts:
    """Reward profiling's rollouts: runs a plan deterministically (no noise), so that every
    voter and candidate pair gets its counted returns.

    Args:
        env: the environment (its arms are the voters' arms).
        act_with: actions of given parameters for given observations.
        seed: the run's seed (each round's episodes get seeds of their own from it).
        store: where every evaluation transition goes (nothing learns here: the paper reuses
            its check samples for training); None keeps nothing.
        conditions: the values of the varying environment parameters for round ``r``
            (one set for all its episodes: every candidate meets the same), if any vary.
    """

    def __init__(
        self,
        env: ArmsEnv,
        act_with: ActWith,
        seed: int,
        store: ReplayBuffer | None = None,
        conditions: Callable[[int], Mapping[str, float] | None] | None = None,
    ) -> None:
        self.env = env
        self.act_with = act_with
        self.seed = seed
        self.storing = StoreOnly(store) if store is not None else None
        self.conditions = conditions

    def __call__(self, candidates: dict[str, Params], plan: EvaluationPlan, round_: int) -> Scored:
        names = list(candidates)
        params = [candidates[name] for name in names]
        returns: dict[str, list[list[float]]] = {n: [[] for _ in range(plan.voters)] for n in names}
        decisions = 0
        options = self.conditions(round_) if self.conditions is not None else None
        for j in range(plan.episodes):
            policy = _AssignedPolicy(self.act_with, params, plan.candidate[j])
            seed = eval_seed(self.seed, round_, j)
            result = run_episode(self.env, policy, seed=seed, learning=self.storing,
                                 options=options)  # fmt: skip
            decisions += result.decisions
            for arm in np.flatnonzero(plan.counted[j]):
                name = names[plan.candidate[j, arm]]
                returns[name][plan.voter_of_arm[arm]].append(float(result.scores[arm]))
        return Scored(returns, plan.episodes, decisions)
