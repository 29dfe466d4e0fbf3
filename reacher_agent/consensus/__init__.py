"""Reward profiling with consensus voting: candidates, votes and the profiler. Pure logic over
parameter snapshots: no DDPG class, no environment."""

from reacher_agent.consensus.candidates import (
    VARIANT_CANDIDATES,
    MixLambda,
    Snapshot,
    mix,
    snapshot,
)
from reacher_agent.consensus.plan import EvaluationPlan, plan_evaluation, plan_round
from reacher_agent.consensus.profiler import RewardProfiler, Rollouts, RoundResult, Scored
from reacher_agent.consensus.voting import Vote, split_voters, vote

__all__ = [
    "VARIANT_CANDIDATES",
    "EvaluationPlan",
    "MixLambda",
    "RewardProfiler",
    "Rollouts",
    "RoundResult",
    "Scored",
    "Snapshot",
    "Vote",
    "mix",
    "plan_evaluation",
    "plan_round",
    "snapshot",
    "split_voters",
    "vote",
]
