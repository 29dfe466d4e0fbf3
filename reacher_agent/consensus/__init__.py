"""Reward profiling with consensus voting: candidates, votes and the profiler. Pure logic over
parameter snapshots: no DDPG class, no environment."""

from reacher_agent.consensus.candidates import VARIANT_CANDIDATES, MixLambda, mix, snapshot
from reacher_agent.consensus.profiler import RewardProfiler, RoundResult, Scored
from reacher_agent.consensus.voting import Vote, split_voters, vote

__all__ = [
    "VARIANT_CANDIDATES",
    "MixLambda",
    "RewardProfiler",
    "RoundResult",
    "Scored",
    "Vote",
    "mix",
    "snapshot",
    "split_voters",
    "vote",
]
