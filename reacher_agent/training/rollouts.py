"""Reward profiling's rollouts: the candidates' parameters run deterministically on the run's
environment, every arm with its assigned candidate; their transitions may go into the replay
(the paper reuses its check samples for training), nothing learns."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import numpy as np

from reacher_agent.consensus import EvaluationPlan, Scored, Snapshot
from reacher_agent.ddpg import ReplayBuffer
from reacher_agent.training.episode import StoreOnly, run_episode
from reacher_agent.training.streams import eval_seed
from unity_env.arms import ArmsEnv

Acts = Callable[[np.ndarray], np.ndarray]  # obs [n, obs_dim] -> actions [n, act_dim]
PolicyWith = Callable[[Snapshot], Acts]  # the deterministic actions of given parameters


class AssignedPolicy:
    """Each arm acts with its assigned candidate's policy (``assignment[arm]`` indexes
    ``policies``, deterministic actions ``[n, obs_dim] -> [n, act_dim]``); no noise."""

    def __init__(self, policies: Sequence[Acts], assignment: np.ndarray) -> None:
        self.policies = policies
        self.groups = [(policies[c], np.flatnonzero(assignment == c)) for c in range(len(policies))]

    def reset(self) -> None:
        for policy in self.policies:  # an exported model's has a reset(); a function none
            getattr(policy, "reset", lambda: None)()

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        actions = None
        for policy, rows in self.groups:
            if rows.size:
                part = policy(obs[rows])
                if actions is None:
                    actions = np.zeros((len(obs), part.shape[1]), dtype=np.float32)
                actions[rows] = part
        return actions


class CandidateRollouts:
    """Reward profiling's rollouts: runs a plan deterministically (no noise), so that every
    voter and candidate pair gets its counted returns.

    Args:
        env: the environment (its arms are the voters' arms).
        policy_with: the deterministic policy of given parameters.
        seed: the run's seed (each round's episodes get seeds of their own from it).
        store: where every evaluation transition goes (nothing learns here: the paper reuses
            its check samples for training); None keeps nothing.
        conditions: the values of the varying environment parameters for round ``r``
            (one set for all its episodes: every candidate meets the same), if any vary.
    """

    def __init__(
        self,
        env: ArmsEnv,
        policy_with: PolicyWith,
        seed: int,
        store: ReplayBuffer | None = None,
        conditions: Callable[[int], Mapping[str, float] | None] | None = None,
    ) -> None:
        self.env = env
        self.policy_with = policy_with
        self.seed = seed
        self.storing = StoreOnly(store) if store is not None else None
        self.conditions = conditions

    def __call__(
        self, candidates: dict[str, Snapshot], plan: EvaluationPlan, round_: int
    ) -> Scored:
        names = list(candidates)
        policies = [self.policy_with(candidates[name]) for name in names]
        returns: dict[str, list[list[float]]] = {n: [[] for _ in range(plan.voters)] for n in names}
        decisions = 0
        options = self.conditions(round_) if self.conditions is not None else None
        for j in range(plan.episodes):
            policy = AssignedPolicy(policies, plan.candidate[j])
            seed = eval_seed(self.seed, round_, j)
            result = run_episode(self.env, policy, seed=seed, learning=self.storing,
                                 options=options)  # fmt: skip
            decisions += result.decisions
            for arm in np.flatnonzero(plan.counted[j]):
                name = names[plan.candidate[j, arm]]
                returns[name][plan.voter[j, arm]].append(float(result.scores[arm]))
        return Scored(returns, plan.episodes, decisions)
