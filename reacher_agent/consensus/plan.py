"""Which candidate each arm runs in each evaluation episode of a profiling round, and for which
voter: pure voter logic, no environment."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from reacher_agent.consensus.voting import split_voters


class EvaluationPlan(NamedTuple):
    """Which candidate each arm runs in each evaluation episode, and whose return it is.

    ``candidate[j, a]`` is the index of the candidate arm ``a`` runs in episode ``j``,
    ``voter[j, a]`` the voter whose rollout it is, and ``counted[j, a]`` whether that return
    counts (every voter and candidate pair gets exactly ``per_pair`` counted returns, from the
    voter's own arms; spare slots still run, and their transitions still feed the replay).
    """

    candidate: np.ndarray  # [episodes, n_arms] int
    counted: np.ndarray  # [episodes, n_arms] bool
    voter: np.ndarray  # [episodes, n_arms] int

    @property
    def episodes(self) -> int:
        return self.candidate.shape[0]

    @property
    def voters(self) -> int:
        return int(self.voter.max()) + 1

    @property
    def turns(self) -> int:
        """How many groups of voters take their turn on the arms, one after the other (1 when
        every voter has arms of its own in every episode)."""
        firsts = self.voter.min(axis=1)
        return int(np.count_nonzero(np.diff(firsts)) + 1)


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
    voter = np.zeros((episodes, n_arms), dtype=np.int64)
    for v, arms in enumerate(voter_arms):
        voter[:, arms] = v
        m = len(arms)
        for j in range(episodes):
            slots = j * m + np.arange(m)
            candidate[j, arms] = slots % candidates
            counted[j, arms] = slots < needed
    return EvaluationPlan(candidate, counted, voter)


def plan_round(num_arms: int, voters: int, candidates: int, per_pair: int) -> EvaluationPlan:
    """A round's plan on ``num_arms`` arms. With at least one arm per voter, the voters split
    the arms (:func:`split_voters`) and run at once (:func:`plan_evaluation`). With fewer arms
    than voters (the one-arm Udacity Reacher), the voters take turns, the paper's number of
    them and of their rollouts kept: the first ``num_arms`` voters split the arms for as many
    episodes as they need, then the next ``num_arms``, and so on; each voter's returns are
    its own arms' in its turn, as the paper's agents each run their own rollouts. One arm, 5
    voters, 3 candidates and ``per_pair = 5``: 5 turns of 15 episodes."""
    if voters <= num_arms:
        return plan_evaluation(split_voters(num_arms, voters), candidates, per_pair)
    parts = []
    for first in range(0, voters, num_arms):
        group = min(num_arms, voters - first)
        turn = plan_evaluation(split_voters(num_arms, group), candidates, per_pair)
        parts.append(turn._replace(voter=turn.voter + first))
    return EvaluationPlan(*(np.concatenate(fields) for fields in zip(*parts, strict=True)))
