"""Consensus voting over candidate policies: pure logic, no networks, no environment.

Every voter scores every candidate by the mean return of its own evaluation rollouts and casts
one ballot for its best candidate; ties within a voter go to ``old``. The candidate with the
most ballots wins; a tie in ballots goes to ``old`` if ``old`` is among the tied, else to the
tied candidate with the higher mean over all rollouts (then to the earlier in order).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import NamedTuple

import numpy as np

OLD = "old"


class Vote(NamedTuple):
    winner: str
    ballots: dict[str, int]  # candidate -> ballots (every candidate present, maybe 0)
    voter_means: dict[str, list[float]]  # candidate -> mean return per voter
    overall_means: dict[str, float]  # candidate -> mean over all its rollouts


def split_voters(num_arms: int, voters: int) -> list[np.ndarray]:
    """Arm indices of each voter: contiguous, as equal as possible (sizes differ by at most 1)."""
    if voters < 1:
        raise ValueError(f"need at least one voter, got {voters}")
    if voters > num_arms:
        raise ValueError(
            f"{voters} voters need at least {voters} arms, one of their own each; "
            f"the environment has {num_arms}"
        )
    return [np.asarray(part) for part in np.array_split(np.arange(num_arms), voters)]


def _best(candidates: Sequence[str], value: Mapping[str, float], old_margin: float = 0.0) -> str:
    """The highest value; ties go to ``old``, then to the earlier candidate. With
    ``old_margin`` > 0, ``old`` is kept only if it beats every other by at least that much."""
    others = [c for c in candidates if c != OLD]
    if OLD in candidates and (not others or value[OLD] >= max(value[c] for c in others)
                              + old_margin):  # fmt: skip
        return OLD
    top = max(value[c] for c in others)
    return next(c for c in others if value[c] == top)


def vote(returns: Mapping[str, Sequence[Sequence[float]]], old_margin: float = 0.0) -> Vote:
    """Decide among candidates.

    Args:
        returns: candidate -> per voter, that voter's evaluation returns of the candidate
            (``returns[c][v]`` is a list of episode returns). Candidates are taken in order.
        old_margin: how much better than every other candidate ``old`` must score (a voter's
            mean return) to be kept; 0, the paper's rule, keeps it on a tie. Then also a tie in
            ballots goes to ``old`` only if it scores that much better overall.
    """
    candidates = list(returns)
    if not candidates:
        raise ValueError("no candidates to vote on")
    n_voters = {len(per_voter) for per_voter in returns.values()}
    if len(n_voters) != 1 or 0 in n_voters:
        raise ValueError("every candidate needs returns from the same, non-zero number of voters")
    voters = n_voters.pop()
    voter_means = {c: [float(np.mean(returns[c][v])) for v in range(voters)] for c in candidates}
    ballots = dict.fromkeys(candidates, 0)
    for v in range(voters):
        ballots[_best(candidates, {c: voter_means[c][v] for c in candidates}, old_margin)] += 1
    overall = {
        c: float(np.mean([r for per_voter in returns[c] for r in per_voter])) for c in candidates
    }
    most = max(ballots.values())
    tied = [c for c in candidates if ballots[c] == most]
    if old_margin == 0 and OLD in tied:
        winner = OLD
    else:
        winner = _best(tied, overall, old_margin)
    return Vote(winner, ballots, voter_means, overall)
