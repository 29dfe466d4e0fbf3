"""Reward profiling: voting and tie rules (property tests), the evaluation assignment, the
mixing weight, and profiling rounds with a fake evaluator (what the learner's snapshots hold:
test_profiled)."""

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from reacher_agent.consensus import (
    VARIANT_CANDIDATES,
    EvaluationPlan,
    MixLambda,
    RewardProfiler,
    Scored,
    plan_evaluation,
    plan_round,
    split_voters,
    vote,
)
from reacher_agent.ddpg import Profiled

# -- voting ---------------------------------------------------------------------------------

returns_strategy = st.integers(min_value=1, max_value=7).flatmap(
    lambda voters: st.dictionaries(
        st.sampled_from(["old", "new", "mix"]),
        st.lists(
            st.lists(st.sampled_from([0.0, 1.0, 2.0, 35.5]), min_size=1, max_size=3),
            min_size=voters,
            max_size=voters,
        ),
        min_size=1,
    )
)


def best_of_voter(returns, v):
    means = {c: np.mean(returns[c][v]) for c in returns}
    top = max(means.values())
    tied = [c for c in returns if means[c] == top]
    return "old" if "old" in tied else tied[0]


@settings(max_examples=300, deadline=None)
@given(returns_strategy)
def test_every_voter_casts_exactly_one_ballot_for_its_best(returns):
    result = vote(returns)
    voters = len(next(iter(returns.values())))
    assert sum(result.ballots.values()) == voters
    expected = {c: 0 for c in returns}
    for v in range(voters):
        expected[best_of_voter(returns, v)] += 1
    assert result.ballots == expected


@settings(max_examples=300, deadline=None)
@given(returns_strategy)
def test_winner_has_the_most_ballots_and_ties_follow_the_rule(returns):
    result = vote(returns)
    most = max(result.ballots.values())
    assert result.ballots[result.winner] == most
    tied = [c for c in returns if result.ballots[c] == most]
    if "old" in tied:
        assert result.winner == "old"
    else:
        top = max(result.overall_means[c] for c in tied)
        assert result.overall_means[result.winner] == top


@settings(max_examples=200, deadline=None)
@given(returns_strategy)
def test_old_wins_whenever_nothing_beats_it(returns):
    if "old" not in returns:
        returns = {"old": next(iter(returns.values())), **returns}
    flat = {c: max(r for per_voter in returns[c] for r in per_voter) for c in returns}
    if all(flat[c] <= min(r for pv in returns["old"] for r in pv) for c in returns):
        assert vote(returns).winner == "old"


def test_tie_in_ballots_without_old_goes_to_the_higher_overall_mean():
    returns = {
        "old": [[0.0], [0.0], [9.0]],
        "new": [[5.0], [1.0], [0.0]],
        "mix": [[1.0], [6.0], [0.0]],
    }
    # ballots: voter 0 new, voter 1 mix, voter 2 old -> three-way tie, old among them
    assert vote(returns).winner == "old"
    returns["old"] = [[0.0], [0.0], [0.0]]
    returns["new"][2] = [3.0]  # now new has 2 ballots
    assert vote(returns).winner == "new"
    two_way = {"new": [[5.0], [0.0]], "mix": [[0.0], [9.0]]}  # 1 ballot each
    assert vote(two_way).winner == "mix"  # higher overall mean (4.5 > 2.5)


def test_voters_split_the_arms_and_need_enough_of_them():
    parts = split_voters(20, 5)
    assert [len(p) for p in parts] == [4] * 5
    assert sorted(np.concatenate(parts).tolist()) == list(range(20))
    assert [len(p) for p in split_voters(7, 3)] == [3, 2, 2]
    with pytest.raises(ValueError, match="5 voters need at least 5 arms, one of their own each; "
                       "the environment has 4"):  # fmt: skip
        split_voters(4, 5)


# -- the evaluation assignment --------------------------------------------------------------


@pytest.mark.parametrize(
    ("arms", "voters", "candidates", "per_pair", "episodes"),
    [
        (20, 5, 3, 5, 4),
        (20, 5, 2, 5, 3),
        (10, 5, 3, 5, 8),
        (7, 3, 3, 5, 8),
        (33, 4, 3, 2, 1),
        (5, 5, 3, 5, 15),
    ],
)
def test_every_voter_candidate_pair_gets_exactly_e_returns_from_its_own_arms(
    arms, voters, candidates, per_pair, episodes
):
    voter_arms = split_voters(arms, voters)
    plan = plan_evaluation(voter_arms, candidates, per_pair)
    assert plan.episodes == episodes
    for v, own in enumerate(voter_arms):
        for c in range(candidates):
            slots = plan.counted[:, own] & (plan.candidate[:, own] == c)
            assert slots.sum() == per_pair
        assert np.all(plan.voter[:, own] == v)
    # candidates run at once: an episode mixes them across the arms
    if arms >= candidates * voters:
        assert all(len(set(row)) == candidates for row in plan.candidate.tolist())


def test_a_round_with_20_arms_costs_4_episodes_not_15():
    plan = plan_evaluation(split_voters(20, 5), 3, 5)
    assert plan.episodes == 4 < 3 * 5


def test_with_an_arm_per_voter_a_round_is_the_voters_split_of_the_arms():
    for arms, voters in ((20, 5), (5, 5), (7, 3)):
        planned = plan_round(arms, voters, 3, 5)
        split = plan_evaluation(split_voters(arms, voters), 3, 5)
        for field in EvaluationPlan._fields:
            np.testing.assert_array_equal(getattr(planned, field), getattr(split, field))
        assert planned.turns == 1


@pytest.mark.parametrize(
    ("arms", "voters", "episodes", "turns"),
    [(1, 5, 75, 5), (4, 5, 15 + 4, 2), (2, 5, 15 + 15 + 8, 3), (3, 4, 15 + 5, 2)],
)
def test_with_fewer_arms_than_voters_the_voters_take_turns_with_their_e_returns(
    arms, voters, episodes, turns
):
    plan = plan_round(arms, voters, 3, 5)
    assert (plan.episodes, plan.turns, plan.voters) == (episodes, turns, voters)
    for v in range(voters):
        mine = plan.voter == v
        episodes_of_v = np.flatnonzero(mine.any(axis=1))
        # a voter's episodes are one block, a turn, and its returns there its own
        assert np.array_equal(episodes_of_v, np.arange(episodes_of_v[0], episodes_of_v[-1] + 1))
        for c in range(3):
            assert (mine & plan.counted & (plan.candidate == c)).sum() == 5


def test_lambda_fixed_or_beta_clipped():
    rng = np.random.default_rng(0)
    assert MixLambda(fixed=0.8).draw(rng) == 0.8
    draws = [MixLambda(alpha=2, beta=2, clip=(0.75, 0.9)).draw(rng) for _ in range(2000)]
    assert min(draws) == 0.75 and max(draws) == 0.9
    assert 0.75 < np.mean(draws) < 0.8  # Beta(2, 2) mostly below 0.75: about 0.76


# -- profiling rounds with a fake evaluator --------------------------------------------------


class FakeRollouts:
    """Scores a candidate by its first weight, so the tests decide who should win."""

    def __init__(self, e=5):
        self.e, self.calls = e, []

    def __call__(self, candidates, plan, round_):
        self.calls.append((round_, sorted(candidates), plan.episodes))
        returns = {
            name: [[float(params.actor["w"][0])] * self.e for _ in range(plan.voters)]
            for name, params in candidates.items()
        }
        return Scored(returns, episodes=plan.episodes, decisions=1000 * plan.episodes)


def weights(w):
    """Parameters of one weight, as the learner's snapshots hold them."""
    return Profiled(actor={"w": torch.tensor([w])})


def make_profiler(variant, start, lam=0.5, arms=20, voters=5):
    box = {"params": weights(start)}
    rollouts = FakeRollouts()
    profiler = RewardProfiler(
        variant, 50, num_arms=arms, voters=voters, eval_episodes=5,
        mix_lambda=MixLambda(fixed=lam), rng=np.random.default_rng(0),
        get_params=lambda: box["params"].copy(),
        set_params=lambda p: box.__setitem__("params", p.copy()),
        from_state_dict=Profiled.from_state_dict, rollouts=rollouts,
    )  # fmt: skip
    return profiler, box, rollouts


@pytest.mark.parametrize("variant", ["lookback", "mixup", "three_points"])
def test_a_better_new_policy_is_taken_and_a_worse_one_refused(variant):
    profiler, box, evaluator = make_profiler(variant, start=10.0)
    assert not profiler.due(49) and profiler.due(50) and not profiler.due(0)
    box["params"] = weights(30.0)  # the learner improved
    result = profiler.run_round(50)
    episodes = {"lookback": 3, "mixup": 3, "three_points": 4}[variant]  # the plan, 20 arms
    assert evaluator.calls[-1] == (1, sorted(VARIANT_CANDIDATES[variant]), episodes)
    expected = {"lookback": "new", "mixup": "mix", "three_points": "new"}[variant]
    assert result.vote.winner == expected
    accepted = float(box["params"].actor["w"][0])
    assert accepted == {"new": 30.0, "mix": 20.0}[expected]
    box["params"] = weights(-5.0)  # then it collapsed
    result = profiler.run_round(100)
    assert result.vote.winner == "old"
    assert float(box["params"].actor["w"][0]) == accepted  # the collapse is undone
    assert result.vote.ballots["old"] == 5 and result.eval_episodes == episodes


def test_three_points_takes_the_mix_when_it_is_best():
    profiler, box, _ = make_profiler("three_points", start=10.0, lam=0.5)
    # new is worse than old, the mix is better than both? With a linear score the mix lies
    # between, so make the score peak in the middle.
    profiler.rollouts = lambda c, plan, r: Scored(
        {n: [[-abs(float(p.actor["w"][0]) - 15.0)]] * 5 for n, p in c.items()}, 4, 4000
    )
    box["params"] = weights(22.0)
    assert profiler.run_round(50).vote.winner == "mix"
    assert float(box["params"].actor["w"][0]) == 16.0


def test_vanilla_never_evaluates_and_needs_no_voters():
    profiler, _, evaluator = make_profiler("vanilla", start=1.0, arms=2, voters=5)
    assert not any(profiler.due(e) for e in range(0, 500, 10))
    assert evaluator.calls == [] and profiler.accepted is None and profiler.plan is None


def test_with_fewer_arms_than_voters_the_profiler_lets_them_take_turns():
    profiler, _, _ = make_profiler("three_points", start=1.0, arms=4, voters=5)
    assert (profiler.plan.voters, profiler.plan.turns, profiler.plan.episodes) == (5, 2, 19)


def test_profiler_state_round_trip():
    profiler, box, _ = make_profiler("three_points", start=10.0)
    box["params"] = weights(30.0)
    profiler.run_round(50)
    twin, _, _ = make_profiler("three_points", start=0.0)
    twin.load_state_dict(profiler.state_dict())
    assert twin.rounds == 1 and torch.equal(twin.accepted.actor["w"], profiler.accepted.actor["w"])


def test_an_old_margin_keeps_old_only_when_it_is_that_much_better():
    tie = {"old": [[39.4]] * 3, "new": [[39.4]] * 3, "mix": [[39.0]] * 3}
    assert vote(tie).winner == "old"  # the paper's rule: a tie keeps old
    assert vote(tie, old_margin=0.5).winner == "new"
    assert vote(tie, old_margin=0.5).ballots == {"old": 0, "new": 3, "mix": 0}
    clearly = {"old": [[40.0]] * 3, "new": [[39.4]] * 3}
    assert vote(clearly, old_margin=0.5).winner == "old"  # 40 >= 39.4 + 0.5
    split = {"old": [[39.6], [39.6], [30.0], [30.0]], "new": [[39.0], [39.0], [39.5], [39.5]]}
    assert vote(split).winner == "old" and vote(split).ballots == {"old": 2, "new": 2}
    # a tie in ballots: old kept only if it scores the margin better overall
    assert vote(split, old_margin=0.5).winner == "new"
