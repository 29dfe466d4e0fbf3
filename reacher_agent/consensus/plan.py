"""Which candidate each arm runs in each evaluation episode of a profiling round: pure voter
logic, no environment."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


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

    @property
    def voters(self) -> int:
        return int(self.voter_of_arm.max()) + 1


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
