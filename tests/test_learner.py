"""DDPG and TD3 updates: targets, soft updates, truncation, delays, copies and round trips."""

import numpy as np
import pytest
import torch
from helpers import ACT, OBS, random_batch, small_learner

from reacher_agent.ddpg.learner import soft_update
from reacher_agent.ddpg.networks import Actor, ObsNormalizer

SCALE = np.full(OBS, 2.0, dtype=np.float32)
make, batch = small_learner, random_batch


def test_soft_update_moves_targets_by_tau():
    source, target = Actor(OBS, ACT, [8]), Actor(OBS, ACT, [8])
    before = [p.clone() for p in target.parameters()]
    soft_update(list(target.parameters()), list(source.parameters()), 0.25)
    for t, b, s in zip(target.parameters(), before, source.parameters(), strict=True):
        torch.testing.assert_close(t, 0.75 * b + 0.25 * s)


def td_target(learner, b):
    """The target the update should regress on, computed by hand."""
    with torch.no_grad():
        nxt = learner.normalizer(torch.as_tensor(b.next_obs))
        q = learner.target_critics[0](nxt, learner.target_actor(nxt))
        return torch.as_tensor(b.reward) + 0.99 * (1 - torch.as_tensor(b.terminated)) * q


@pytest.mark.parametrize("terminated", [0.0, 1.0])
def test_critic_regresses_on_the_td_target_bootstrapping_unless_terminated(terminated):
    learner = make(critic_lr=1e-2)
    b = batch(terminated=terminated)
    target = td_target(learner, b)
    if terminated:
        torch.testing.assert_close(target, torch.as_tensor(b.reward))  # no bootstrap
    obs = learner.normalizer(torch.as_tensor(b.obs))
    act = torch.as_tensor(b.action)
    first_loss = learner.update(b)["critic_loss"]
    with torch.no_grad():
        expected = torch.nn.functional.mse_loss(learner.critics[0](obs, act), td_target(learner, b))
    assert first_loss > 0
    for _ in range(200):
        learner.update(b)
    with torch.no_grad():
        final = torch.nn.functional.mse_loss(learner.critics[0](obs, act), td_target(learner, b))
    assert final < 0.1 * expected


def test_an_n_step_batch_discounts_its_bootstrap_by_its_own_gamma_power():
    # the replay gives each n-step transition gamma^k, k its window; the update regresses
    # Q(obs, action) on reward + gamma^k (1 - terminated) Q'(next_obs, mu'(next_obs))
    learner, b = make(critic_lr=1e-2), batch()
    discount = np.array([0.99**k for k in (1, 2, 3, 5)] * 8, dtype=np.float32)
    n_step = b._replace(discount=discount)
    with torch.no_grad():
        nxt = learner.normalizer(torch.as_tensor(b.next_obs))
        q = learner.target_critics[0](nxt, learner.target_actor(nxt))
        target = torch.as_tensor(b.reward) + torch.as_tensor(discount) * q
        obs = learner.normalizer(torch.as_tensor(b.obs))
        expected = torch.nn.functional.mse_loss(
            learner.critics[0](obs, torch.as_tensor(b.action)), target
        )
    assert learner.update(n_step)["critic_loss"] == pytest.approx(expected.item(), rel=1e-5)
    # a discount of gamma everywhere is the one-step update, bit for bit
    one, same = make(), make()
    one_step = one.update(b)
    as_n_step = same.update(b._replace(discount=np.full(32, 0.99, np.float32)))
    assert one_step == as_n_step


def test_truncated_transitions_bootstrap_from_next_obs():
    learner = make()
    cut = batch(terminated=0.0)
    next_q_part = td_target(learner, cut) - torch.as_tensor(cut.reward)
    assert torch.all(next_q_part != 0)  # the next state's value counts


def test_actor_ascends_the_critic():
    learner = make(actor_lr=1e-2)
    b = batch()
    for _ in range(50):
        learner.update(b)
    obs = learner.normalizer(torch.as_tensor(b.obs))
    with torch.no_grad():
        q_before = learner.critics[0](obs, learner.actor(obs)).mean()
    for _ in range(50):
        learner.update(b)
    with torch.no_grad():
        q_after = learner.critics[0](obs, learner.actor(obs)).mean()
    assert q_after > q_before


def test_td3_has_twin_critics_and_delays_the_actor():
    learner = make("td3", policy_delay=2)
    assert len(learner.critics) == 2 and len(learner.target_critics) == 2
    actor_before = learner.profiled("actor").actor
    first = learner.update(batch())
    assert "actor_loss" not in first  # update 1: critics only
    actor = learner.actor.state_dict()
    assert all(torch.equal(v, actor[k]) for k, v in actor_before.items())
    second = learner.update(batch(seed=1))
    assert "actor_loss" in second
    actor = learner.actor.state_dict()
    assert not all(torch.equal(v, actor[k]) for k, v in actor_before.items())


def test_ddpg_updates_the_actor_every_step():
    learner = make()
    assert len(learner.critics) == 1
    assert "actor_loss" in learner.update(batch())


def test_act_is_deterministic_bounded_and_sized_from_the_inputs():
    learner = make()
    obs = np.random.default_rng(0).standard_normal((20, OBS)).astype(np.float32) * 100
    a, b = learner.act(obs), learner.act(obs)
    assert a.shape == (20, ACT) and np.array_equal(a, b)
    assert np.all(np.abs(a) <= 1.0)


def test_the_profiled_actor_is_a_copy_and_loads_back():
    learner = make()
    snapshot = learner.profiled("actor")
    frozen = {k: v.clone() for k, v in snapshot.actor.items()}
    for _ in range(3):
        learner.update(batch())
    for key, value in snapshot.actor.items():
        assert torch.equal(value, frozen[key])  # untouched by later updates
    actor = learner.actor.state_dict()
    assert not all(torch.equal(v, actor[k]) for k, v in snapshot.actor.items())
    learner.load_profiled(snapshot)
    for key, value in learner.actor.state_dict().items():
        assert torch.equal(value, snapshot.actor[key])


def test_state_dict_round_trip_continues_identically():
    a = make("td3")
    for i in range(3):
        a.update(batch(seed=i))
    b = make("td3")
    b.load_state_dict(a.state_dict())
    ma, mb = a.update(batch(seed=9)), b.update(batch(seed=9))
    assert ma == mb
    for (ka, va), (kb, vb) in zip(
        a.actor.state_dict().items(), b.actor.state_dict().items(), strict=True
    ):
        assert ka == kb and torch.equal(va, vb)


def test_obs_normalizer_modes():
    obs = torch.tensor([[2.0, 4.0], [6.0, 8.0]])
    fixed = ObsNormalizer(np.array([2.0, 4.0]), "fixed")
    torch.testing.assert_close(fixed(obs), torch.tensor([[1.0, 1.0], [3.0, 2.0]]))
    assert torch.equal(ObsNormalizer(np.ones(2), "none")(obs), obs)
    running = ObsNormalizer(np.ones(2), "running")
    data = np.random.default_rng(0).normal([5.0, -3.0], [2.0, 0.5], size=(5000, 2))
    for chunk in np.array_split(data, 50):
        running.update(chunk)
    np.testing.assert_allclose(running.mean.numpy(), data.mean(0), rtol=1e-9)
    np.testing.assert_allclose(running.var.numpy(), data.var(0), rtol=1e-9)
    out = running(torch.as_tensor(data, dtype=torch.float32))
    assert abs(out.mean().item()) < 1e-3 and abs(out.std().item() - 1) < 1e-2
    with pytest.raises(ValueError, match="unknown observation normalization"):
        ObsNormalizer(np.ones(2), "whiten")
