"""Reward profiling's rollouts (reacher_agent.training.rollouts): every arm acts with the
candidate the plan assigns it, deterministically; each voter and candidate pair gets exactly
its counted returns; the transitions go into the replay, and nothing else changes."""

import numpy as np

from reacher_agent.consensus import plan_evaluation, split_voters
from reacher_agent.ddpg import ReplayBuffer
from reacher_agent.training.rollouts import CandidateRollouts
from unity_env.spec import MAX_DECISIONS
from unity_env.standin import StandinReacher

ARMS = 4


class Constant:
    """A candidate that pushes every joint by its own amount, and remembers the arms' rows it
    was asked for (by the rows of their observations)."""

    def __init__(self, value):
        self.value, self.rows_seen = value, set()

    def __call__(self, obs):
        self.rows_seen.add(len(obs))
        return np.full((len(obs), 4), self.value, dtype=np.float32)


def rollouts_of(candidates, store=None, seed=0):
    env = StandinReacher(ARMS)
    policies = {}

    def policy_with(params):  # the candidates' "parameters" here are their names
        policies[params] = candidates[params]
        return candidates[params]

    return CandidateRollouts(env, policy_with, seed, store=store), env, policies


def test_each_voter_and_candidate_pair_gets_its_counted_returns_from_its_own_arms():
    candidates = {"old": Constant(0.0), "new": Constant(1.0)}
    rollouts, _, _ = rollouts_of(candidates)
    plan = plan_evaluation(split_voters(ARMS, 2), 2, 3)  # 2 voters of 2 arms, E = 3
    scored = rollouts({name: name for name in candidates}, plan, 1)
    assert scored.episodes == plan.episodes == 3 and scored.decisions == 3 * MAX_DECISIONS
    for name in candidates:
        assert [len(per_voter) for per_voter in scored.returns[name]] == [3, 3]
    # each ran on half the arms of each episode: two rows of observations per call
    assert candidates["old"].rows_seen == {2} == candidates["new"].rows_seen


def test_a_round_is_deterministic_and_its_transitions_go_into_the_replay():
    replay = ReplayBuffer(50_000, 33, 4)
    plan = plan_evaluation(split_voters(ARMS, 2), 2, 2)
    first, _, _ = rollouts_of({"old": Constant(0.3), "new": Constant(-0.7)}, store=replay)
    a = first({"old": "old", "new": "new"}, plan, 1)
    assert len(replay) == plan.episodes * MAX_DECISIONS * ARMS
    # every evaluation episode ended: the replay knows where (an n-step window stops there)
    assert replay.ended[: len(replay)].reshape(-1, ARMS)[MAX_DECISIONS - 1 :: MAX_DECISIONS].all()
    again, _, _ = rollouts_of({"old": Constant(0.3), "new": Constant(-0.7)})
    assert again({"old": "old", "new": "new"}, plan, 1).returns == a.returns
    # another round of the same run meets other goals
    other = again({"old": "old", "new": "new"}, plan, 2).returns
    assert other != a.returns
