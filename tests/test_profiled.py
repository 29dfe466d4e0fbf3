"""What reward profiling compares and loads back (reacher_agent.ddpg.profiled.Profiled, from
Learner.profiled): copies, mixtures on real networks, the scopes, and what a full restore
rewinds through a profiler's rounds and a checkpoint."""

import io

import numpy as np
import pytest
import torch
from helpers import OBS, assert_same, random_batch

from reacher_agent.config import DDPGConfig
from reacher_agent.consensus import MixLambda, RewardProfiler, Scored
from reacher_agent.ddpg import Learner, Profiled

# -- copies and mixtures on real networks ---------------------------------------------------


def learner():
    config = DDPGConfig(actor_hidden=[8], critic_hidden=[8])
    return Learner(config, 5, 2, np.ones(5, dtype=np.float32), torch.device("cpu"), seed=0)


def test_copies_are_their_own_the_learner_cannot_change():
    live = learner()
    old = live.profiled("actor").copy()
    frozen = {k: v.clone() for k, v in old.actor.items()}
    with torch.no_grad():
        for p in live.actor.parameters():
            p.add_(1.0)
    for name, tensor in old.actor.items():
        assert torch.equal(tensor, frozen[name])
    # what the learner hands out is a copy too
    copy = live.profiled("actor")
    with torch.no_grad():
        next(live.actor.parameters()).mul_(0)
    assert not torch.equal(copy.actor["net.0.weight"], live.actor.net[0].weight)


def test_mixed_is_lambda_new_plus_one_minus_lambda_old_on_real_networks():
    a, b = learner(), learner()
    with torch.no_grad():
        for p in b.actor.parameters():
            p.add_(torch.randn_like(p))
    old, new = a.profiled("actor"), b.profiled("actor")
    mixed = new.mixed(old, 0.8)
    for name in old.actor:
        torch.testing.assert_close(mixed.actor[name], 0.8 * new.actor[name] + 0.2 * old.actor[name])
    assert torch.equal(new.mixed(old, 1.0).actor["net.0.weight"], new.actor["net.0.weight"])
    # the mixed actor acts like a real network
    obs = np.random.default_rng(0).standard_normal((3, 5)).astype(np.float32)
    assert a.policy_with(mixed)(obs).shape == (3, 2)
    assert np.array_equal(a.policy_with(old)(obs), a.act(obs))  # the same bits
    with pytest.raises(ValueError, match="different scopes or restores"):
        new.mixed(a.profiled("actor_critic"), 0.5)


def test_actor_critic_scope_covers_both_and_loads_back():
    live = learner()
    both = live.profiled("actor_critic")
    assert both.critics is not None and both.target_actor is None
    other = learner()
    with torch.no_grad():
        for p in [*other.actor.parameters(), *other.critics.parameters()]:
            p.mul_(3.0)
    other.load_profiled(both)
    assert_same(other.profiled("actor_critic").state_dict(), both.state_dict())


def test_a_state_dict_holds_the_parts_in_scope_and_comes_back():
    live = updated_learner(3)
    state = live.profiled("actor_critic", "full")
    assert set(state.state_dict()) == {
        "actor", "critics", "target_actor", "target_critics", "actor_moments", "critic_moments",
    }  # fmt: skip
    assert set(live.profiled("actor", "full").state_dict()) == {
        "actor", "target_actor", "actor_moments",
    }  # fmt: skip
    buffer = io.BytesIO()
    torch.save(state.state_dict(), buffer)  # tensors and plain dicts: a checkpoint's
    buffer.seek(0)
    back = Profiled.from_state_dict(torch.load(buffer, weights_only=True))
    assert_same(back.state_dict(), state.state_dict())


# -- restore: full (the learner state that went on with the parameters) ---------------------


def updated_learner(steps, algorithm="ddpg", seed=0):
    config = DDPGConfig(algorithm=algorithm, actor_hidden=[8], critic_hidden=[8], policy_delay=2)
    live = Learner(config, OBS, 2, np.ones(OBS, dtype=np.float32), torch.device("cpu"), seed=0)
    train(live, steps, seed)
    return live


def train(live, steps, seed):
    for i in range(steps):
        live.update(random_batch(16, seed=1000 * seed + i))


def rewound(live):
    """What a full restore of scope actor_critic rewinds: the learner's state but for the
    observation statistics, the sampling generator and the update count, which go on."""
    state = live.state_dict()
    return {k: v for k, v in state.items() if k not in ("normalizer", "generator", "updates")}


def profiler_of(live, scope, restore, winners):
    """A three-points profiler over ``live`` whose rollouts let ``winners`` (one a round) win."""
    rounds = iter(winners)

    def rollouts(candidates, plan, number):
        best = next(rounds)
        return Scored({n: [[1.0 if n == best else 0.0]] * plan.voters for n in candidates}, 4, 4000)

    return RewardProfiler(
        "three_points", 50, num_arms=20, voters=5, eval_episodes=5,
        mix_lambda=MixLambda(fixed=0.8), rng=np.random.default_rng(0),
        get_params=lambda: live.profiled(scope, restore), set_params=live.load_profiled,
        from_state_dict=Profiled.from_state_dict, rollouts=rollouts,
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
    a, b = old.profiled("actor_critic", "full"), new.profiled("actor_critic", "full")
    old.load_profiled(b.mixed(a, 0.8))
    after = old.profiled("actor_critic", "full").state_dict()
    for part, tensors in after.items():
        for name, tensor in tensors.items():
            expected = torch.lerp(a.state_dict()[part][name], b.state_dict()[part][name], 0.8)
            assert torch.equal(tensor, expected), (part, name)


def test_the_moments_before_the_first_step_are_the_zeros_it_starts_from():
    fresh, loaded = updated_learner(0), updated_learner(0)
    moments = fresh.profiled("actor_critic", "full")
    assert float(moments.actor_moments["0.step"]) == 0.0
    assert not moments.critic_moments["1.exp_avg_sq"].any()
    loaded.load_profiled(moments)  # a round that keeps the first old
    train(fresh, 3, seed=1)
    train(loaded, 3, seed=1)
    assert_same(fresh.state_dict(), loaded.state_dict())


def test_moments_of_another_network_are_refused():
    live, other = updated_learner(2), Learner(
        DDPGConfig(actor_hidden=[4], critic_hidden=[8]), 5, 2, np.ones(5, dtype=np.float32),
        torch.device("cpu"), seed=0)  # fmt: skip
    moments = other.profiled("actor", "full").actor_moments
    with pytest.raises(ValueError, match="parameter 0 do not fit its shape"):
        live.actor_optimizer.load_moments(moments)
    with pytest.raises(ValueError, match="this optimizer needs 4 parameters"):
        live.actor_optimizer.load_moments({"0.step": moments["0.step"]})
    with pytest.raises(ValueError, match="unknown profiling restore 'all'"):
        live.profiled("actor", "all")
