"""Reward profiling: voting and tie rules (property tests), snapshots, mixing, the evaluation
assignment and profiling rounds with a fake evaluator."""

import io

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from test_learner import OBS, batch

from reacher_agent.config import DDPGConfig
from reacher_agent.consensus import (
    VARIANT_CANDIDATES,
    MixLambda,
    RewardProfiler,
    Scored,
    mix,
    plan_evaluation,
    snapshot,
    split_voters,
    vote,
)
from reacher_agent.ddpg.learner import Learner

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
        assert np.all(plan.voter_of_arm[own] == v)
    # candidates run at once: an episode mixes them across the arms
    if arms >= candidates * voters:
        assert all(len(set(row)) == candidates for row in plan.candidate.tolist())


def test_a_round_with_20_arms_costs_4_episodes_not_15():
    plan = plan_evaluation(split_voters(20, 5), 3, 5)
    assert plan.episodes == 4 < 3 * 5


# -- snapshots and mixing on real networks ---------------------------------------------------


def learner():
    config = DDPGConfig(actor_hidden=[8], critic_hidden=[8])
    return Learner(config, 5, 2, np.ones(5, dtype=np.float32), torch.device("cpu"), seed=0)


def test_snapshots_are_copies_the_learner_cannot_change():
    live = learner()
    old = snapshot(live.profiled_parameters("actor"))
    frozen = {k: v.clone() for k, v in old.items()}
    with torch.no_grad():
        for p in live.actor.parameters():
            p.add_(1.0)
    for name, tensor in old.items():
        assert torch.equal(tensor, frozen[name])
    # and the learner's own copy method hands out copies too
    copy = live.profiled_parameters("actor")
    with torch.no_grad():
        next(live.actor.parameters()).mul_(0)
    assert not torch.equal(copy["actor.net.0.weight"], live.actor.net[0].weight)


def test_mix_is_lambda_new_plus_one_minus_lambda_old_on_real_networks():
    a, b = learner(), learner()
    with torch.no_grad():
        for p in b.actor.parameters():
            p.add_(torch.randn_like(p))
    old, new = a.profiled_parameters("actor"), b.profiled_parameters("actor")
    mixed = mix(new, old, 0.8)
    for name in old:
        torch.testing.assert_close(mixed[name], 0.8 * new[name] + 0.2 * old[name])
    torch.testing.assert_close(mix(new, old, 1.0)["actor.net.0.weight"], new["actor.net.0.weight"])
    # the mixed actor acts like a real network
    obs = np.random.default_rng(0).standard_normal((3, 5)).astype(np.float32)
    assert a.policy_with(mixed)(obs).shape == (3, 2)
    assert np.array_equal(a.policy_with(old)(obs), a.act(obs))  # the same bits
    with pytest.raises(ValueError, match="different networks"):
        mix(new, a.profiled_parameters("actor_critic"), 0.5)


def test_actor_critic_scope_covers_both_and_loads_back():
    live = learner()
    both = live.profiled_parameters("actor_critic")
    assert any(k.startswith("actor.") for k in both) and any(k.startswith("critics.") for k in both)
    other = learner()
    with torch.no_grad():
        for p in [*other.actor.parameters(), *other.critics.parameters()]:
            p.mul_(3.0)
    other.load_profiled_parameters(both)
    for k, v in other.profiled_parameters("actor_critic").items():
        assert torch.equal(v, both[k])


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
            name: [[float(params["w"][0])] * self.e for _ in range(plan.voters)]
            for name, params in candidates.items()
        }
        return Scored(returns, episodes=plan.episodes, decisions=1000 * plan.episodes)


def make_profiler(variant, start, lam=0.5, arms=20, voters=5):
    box = {"params": {"w": torch.tensor([start])}}
    rollouts = FakeRollouts()
    profiler = RewardProfiler(
        variant, 50, num_arms=arms, voters=voters, eval_episodes=5,
        mix_lambda=MixLambda(fixed=lam), rng=np.random.default_rng(0),
        get_params=lambda: box["params"],
        set_params=lambda p: box.__setitem__("params", snapshot(p)),
        rollouts=rollouts,
    )  # fmt: skip
    return profiler, box, rollouts


@pytest.mark.parametrize("variant", ["lookback", "mixup", "three_points"])
def test_a_better_new_policy_is_taken_and_a_worse_one_refused(variant):
    profiler, box, evaluator = make_profiler(variant, start=10.0)
    assert not profiler.due(49) and profiler.due(50) and not profiler.due(0)
    box["params"] = {"w": torch.tensor([30.0])}  # the learner improved
    result = profiler.run_round(50)
    episodes = {"lookback": 3, "mixup": 3, "three_points": 4}[variant]  # the plan, 20 arms
    assert evaluator.calls[-1] == (1, sorted(VARIANT_CANDIDATES[variant]), episodes)
    expected = {"lookback": "new", "mixup": "mix", "three_points": "new"}[variant]
    assert result.vote.winner == expected
    accepted = float(box["params"]["w"][0])
    assert accepted == {"new": 30.0, "mix": 20.0}[expected]
    box["params"] = {"w": torch.tensor([-5.0])}  # then it collapsed
    result = profiler.run_round(100)
    assert result.vote.winner == "old"
    assert float(box["params"]["w"][0]) == accepted  # the collapse is undone
    assert result.vote.ballots["old"] == 5 and result.eval_episodes == episodes


def test_three_points_takes_the_mix_when_it_is_best():
    profiler, box, _ = make_profiler("three_points", start=10.0, lam=0.5)
    # new is worse than old, the mix is better than both? With a linear score the mix lies
    # between, so make the score peak in the middle.
    profiler.rollouts = lambda c, plan, r: Scored(
        {n: [[-abs(float(p["w"][0]) - 15.0)]] * 5 for n, p in c.items()}, 4, 4000
    )
    box["params"] = {"w": torch.tensor([22.0])}
    assert profiler.run_round(50).vote.winner == "mix"
    assert float(box["params"]["w"][0]) == 16.0


def test_vanilla_never_evaluates_and_needs_no_voters():
    profiler, _, evaluator = make_profiler("vanilla", start=1.0, arms=2, voters=5)
    assert not any(profiler.due(e) for e in range(0, 500, 10))
    assert evaluator.calls == [] and profiler.accepted is None and profiler.plan is None


def test_the_profiler_checks_that_every_voter_has_an_arm_of_its_own():
    with pytest.raises(ValueError, match="5 voters need at least 5 arms.*has 4"):
        make_profiler("three_points", start=1.0, arms=4, voters=5)


def test_profiler_state_round_trip():
    profiler, box, _ = make_profiler("three_points", start=10.0)
    box["params"] = {"w": torch.tensor([30.0])}
    profiler.run_round(50)
    twin, _, _ = make_profiler("three_points", start=0.0)
    twin.load_state_dict(profiler.state_dict())
    assert twin.rounds == 1 and torch.equal(twin.accepted["w"], profiler.accepted["w"])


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


# -- restore: full (the learner state that went on with the parameters) ---------------------


def updated_learner(steps, algorithm="ddpg", seed=0):
    config = DDPGConfig(algorithm=algorithm, actor_hidden=[8], critic_hidden=[8], policy_delay=2)
    live = Learner(config, OBS, 2, np.ones(OBS, dtype=np.float32), torch.device("cpu"), seed=0)
    train(live, steps, seed)
    return live


def train(live, steps, seed):
    for i in range(steps):
        live.update(batch(16, seed=1000 * seed + i))  # test_learner's random transitions


def rewound(live):
    """What a full restore of scope actor_critic rewinds: the learner's state but for the
    observation statistics, the sampling generator and the update count, which go on."""
    state = live.state_dict()
    return {k: v for k, v in state.items() if k not in ("normalizer", "generator", "updates")}


def assert_same(a, b, path="state"):
    if isinstance(a, torch.Tensor):
        assert torch.equal(a, b), path
    elif isinstance(a, dict):
        assert a.keys() == b.keys(), path
        for k in a:
            assert_same(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, list | tuple):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            assert_same(x, y, f"{path}[{i}]")
    else:
        assert a == b, path


def profiler_of(live, scope, restore, winners):
    """A three-points profiler over ``live`` whose rollouts let ``winners`` (one a round) win."""
    rounds = iter(winners)

    def rollouts(candidates, plan, number):
        best = next(rounds)
        return Scored({n: [[1.0 if n == best else 0.0]] * plan.voters for n in candidates}, 4, 4000)

    return RewardProfiler(
        "three_points", 50, num_arms=20, voters=5, eval_episodes=5,
        mix_lambda=MixLambda(fixed=0.8), rng=np.random.default_rng(0),
        get_params=lambda: live.profiled_parameters(scope, restore),
        set_params=live.load_profiled_parameters, rollouts=rollouts,
    )  # fmt: skip


@pytest.mark.parametrize("algorithm", ["ddpg", "td3"])
def test_after_a_full_restore_that_keeps_old_the_learner_state_is_the_one_of_the_round_before(
    algorithm,
):
    live = updated_learner(5, algorithm)
    profiler = profiler_of(live, "actor_critic", "full", ["new", "old"])
    train(live, 7, seed=1)
    assert profiler.run_round(50).vote.winner == "new"
    at_round = rewound(live)
    updates = live.updates
    train(live, 9, seed=2)
    # a checkpoint between the rounds: what the round restores comes back (weights_only)
    buffer = io.BytesIO()
    torch.save(profiler.state_dict(), buffer)
    buffer.seek(0)
    profiler.load_state_dict(torch.load(buffer, weights_only=True))
    assert profiler.run_round(100).vote.winner == "old"
    assert_same(rewound(live), at_round)  # the actor, the critics, their targets, Adam's moments
    assert live.updates == updates + 9  # time goes on
    # and the learner trains on from it as from the state it restored
    twin = updated_learner(0, algorithm)
    twin.load_state_dict({**live.state_dict()})
    train(live, 3, seed=3)
    train(twin, 3, seed=3)
    assert_same(live.state_dict(), twin.state_dict())


@pytest.mark.parametrize(
    ("scope", "restore", "rewinds"),
    [
        # the parameters alone: the targets and moments go on as they were
        ("actor_critic", "parameters", {"actor", "critics"}),
        # the actor in full: its target and moments too; the critics are not in scope
        ("actor", "full", {"actor", "target_actor", "actor_optimizer"}),
    ],
)
def test_a_round_that_keeps_old_rewinds_what_it_restores_and_nothing_else(scope, restore, rewinds):
    live = updated_learner(5)
    profiler = profiler_of(live, scope, restore, ["old"])
    before = rewound(live)
    train(live, 9, seed=2)
    went_on = rewound(live)
    profiler.run_round(50)
    after = rewound(live)
    for part in after:
        assert_same(after[part], (before if part in rewinds else went_on)[part], part)


def test_a_full_mix_mixes_targets_and_moments_as_the_parameters():
    old, new = updated_learner(4), updated_learner(11, seed=5)
    a = old.profiled_parameters("actor_critic", "full")
    b = new.profiled_parameters("actor_critic", "full")
    assert {k.split(".")[0] for k in a} == {
        "actor", "critics", "target_actor", "target_critics", "actor_optimizer", "critic_optimizer",
    }  # fmt: skip
    mixed = mix(b, a, 0.8)
    old.load_profiled_parameters(mixed)
    for name, tensor in old.profiled_parameters("actor_critic", "full").items():
        assert torch.equal(tensor, torch.lerp(a[name], b[name], 0.8)), name


def test_the_moments_before_the_first_step_are_the_zeros_it_starts_from():
    fresh, loaded = updated_learner(0), updated_learner(0)
    moments = fresh.profiled_parameters("actor_critic", "full")
    assert float(moments["actor_optimizer.0.step"]) == 0.0
    assert not moments["critic_optimizer.1.exp_avg_sq"].any()
    loaded.load_profiled_parameters(moments)  # a round that keeps the first old
    train(fresh, 3, seed=1)
    train(loaded, 3, seed=1)
    assert_same(fresh.state_dict(), loaded.state_dict())


def test_moments_of_another_network_are_refused():
    live, other = updated_learner(2), Learner(
        DDPGConfig(actor_hidden=[4], critic_hidden=[8]), 5, 2, np.ones(5, dtype=np.float32),
        torch.device("cpu"), seed=0)  # fmt: skip
    moments = _moments(other.profiled_parameters("actor", "full"))
    with pytest.raises(ValueError, match="parameter 0 do not fit its shape"):
        live.actor_optimizer.load_moments(moments)
    with pytest.raises(ValueError, match="this optimizer needs 4 parameters"):
        live.actor_optimizer.load_moments({"0.step": moments["0.step"]})
    with pytest.raises(ValueError, match="unknown profiling restore 'all'"):
        live.profiled_parameters("actor", "all")


def _moments(params):
    return {k.removeprefix("actor_optimizer."): v for k, v in params.items()
            if k.startswith("actor_optimizer.")}  # fmt: skip
