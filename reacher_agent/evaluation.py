"""Deterministic rollouts of given parameters: no exploration noise, never any learning (reward
profiling's rollouts may store their transitions in the replay for later training)."""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np
import torch

from reacher_agent.ddpg import Learner, NoisyPolicy, ReplayBuffer
from reacher_agent.loop import Learning, run_episode
from unity_env.arms import ArmsEnv

Params = dict[str, torch.Tensor]
ActWith = Callable[[Params, np.ndarray], np.ndarray]  # (parameters, obs [n, obs_dim]) -> actions


def evaluate(env: ArmsEnv, learner: Learner, episodes: int, seed: int) -> np.ndarray:
    """Per-arm returns ``[episodes, n_arms]`` of the learner's deterministic policy."""
    policy = NoisyPolicy(learner, noise=None)
    scores = [
        run_episode(env, policy, seed=seed + episode).scores.copy() for episode in range(episodes)
    ]
    return np.array(scores)


class EvaluationPlan(NamedTuple):
    """Which candidate each arm runs in each evaluation episode.

    ``candidate[j, a]`` is the index of the candidate arm ``a`` runs in episode ``j``;
    ``counted[j, a]`` says whether that return counts (every voter and candidate pair gets
    exactly ``per_pair`` counted returns, from the voter's own arms; spare slots still run,
    and their transitions still feed the replay).
    """

    candidate: np.ndarray  # [episodes, n_arms] int
    counted: np.ndarray  # [episodes, n_arms] bool
    voter_of_arm: np.ndarray  # [n_arms] int

    @property
    def episodes(self) -> int:
        return self.candidate.shape[0]


def plan_evaluation(voter_arms: list[np.ndarray], candidates: int, per_pair: int) -> EvaluationPlan:
    """All candidates at once across the arms: within each voter, slot ``s`` (episode ``j``,
    the voter's ``i``-th of ``m`` arms, ``s = j * m + i``) runs candidate ``s % candidates``,
    so each candidate is spread over the voter's arms and goals. A round takes
    ``max(ceil(candidates * per_pair / m))`` episodes: 4 for 20 arms, 5 voters, 3 candidates
    and ``per_pair = 5``, where scoring candidates one after the other would take 15."""
    n_arms = sum(len(arms) for arms in voter_arms)
    needed = candidates * per_pair
    episodes = max(-(-needed // len(arms)) for arms in voter_arms)
    candidate = np.zeros((episodes, n_arms), dtype=np.int64)
    counted = np.zeros((episodes, n_arms), dtype=bool)
    voter_of_arm = np.zeros(n_arms, dtype=np.int64)
    for v, arms in enumerate(voter_arms):
        voter_of_arm[arms] = v
        m = len(arms)
        for j in range(episodes):
            slots = j * m + np.arange(m)
            candidate[j, arms] = slots % candidates
            counted[j, arms] = slots < needed
    return EvaluationPlan(candidate, counted, voter_of_arm)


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


class CandidateReturns(NamedTuple):
    returns: dict[str, list[list[float]]]  # candidate -> per voter -> its counted returns
    episodes: int  # environment episodes run
    decisions: int  # environment decisions taken


def evaluate_candidates(
    env: ArmsEnv,
    act_with: ActWith,
    candidates: dict[str, Params],
    plan: EvaluationPlan,
    seeds: list[int],
    store: ReplayBuffer | None = None,
) -> CandidateReturns:
    """Run the plan, deterministically (no noise); every voter and candidate pair gets its
    counted returns. With ``store``, every evaluation transition goes into the replay (nothing
    learns here: the paper reuses its check samples for training)."""
    names = list(candidates)
    params = [candidates[name] for name in names]
    n_voters = int(plan.voter_of_arm.max()) + 1
    returns: dict[str, list[list[float]]] = {name: [[] for _ in range(n_voters)] for name in names}
    storing = Learning(None, store, None, None) if store is not None else None
    decisions = 0
    for j in range(plan.episodes):
        policy = _AssignedPolicy(act_with, params, plan.candidate[j])
        result = run_episode(env, policy, seed=seeds[j], learning=storing)
        decisions += result.decisions
        for arm in np.flatnonzero(plan.counted[j]):
            name = names[plan.candidate[j, arm]]
            returns[name][plan.voter_of_arm[arm]].append(float(result.scores[arm]))
    return CandidateReturns(returns, plan.episodes, decisions)
