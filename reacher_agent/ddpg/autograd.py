"""The learner's update as autograd takes it: the definition that
:meth:`reacher_agent.ddpg.learner.Learner.update`, whose gradients are written out by hand
(:mod:`reacher_agent.ddpg.backprop`), must equal bit for bit on the CPU (tests/test_backprop.py
checks whole DDPG and TD3 updates; ``benchmarks/bench_update.py`` measures what the hand-written
gradients save against it). It reads as CleanRL's update does.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import torch
from torch import nn

from reacher_agent.ddpg.replay import Batch

if TYPE_CHECKING:
    from reacher_agent.ddpg.learner import Learner


def autograd_update(learner: Learner, batch: Batch) -> dict[str, float]:
    """One gradient step of ``learner`` on ``batch`` by ``loss.backward()``; its metrics."""
    from reacher_agent.ddpg.learner import soft_update

    cfg = learner.config
    obs = learner.normalizer(learner._tensor(batch.obs))
    next_obs = learner.normalizer(learner._tensor(batch.next_obs))
    action, terminated = learner._tensor(batch.action), learner._tensor(batch.terminated)
    reward = learner._tensor(batch.reward) * cfg.reward_scale
    with torch.no_grad():
        next_action = learner.target_actor(next_obs)
        if learner.td3:
            noise = torch.randn(next_action.shape, generator=learner.generator,
                                device=learner.device)  # fmt: skip
            noise = (noise * cfg.target_noise).clamp(-cfg.target_noise_clip, cfg.target_noise_clip)
            next_action = (next_action + noise).clamp(-1.0, 1.0)
        next_q = learner.target_critics[0](next_obs, next_action)
        if learner.td3:
            next_q = torch.minimum(next_q, learner.target_critics[1](next_obs, next_action))
        discount = cfg.gamma if batch.discount is None else learner._tensor(batch.discount)
        q_target = reward + discount * (1.0 - terminated) * next_q
    q_values = [critic(obs, action) for critic in learner.critics]
    critic_loss = sum(nn.functional.mse_loss(q, q_target) for q in q_values)
    learner.critic_optimizer.zero_grad()
    critic_loss.backward()
    learner.critic_optimizer.step()
    learner.updates += 1
    metrics = {"critic_loss": critic_loss.item(), "q": q_values[0].detach().mean().item()}
    if learner.updates % (cfg.policy_delay if learner.td3 else 1) == 0:
        learner.critics[0].requires_grad_(False)
        actor_loss = -learner.critics[0](obs, learner.actor(obs)).mean()
        learner.actor_optimizer.zero_grad()
        actor_loss.backward()
        learner.actor_optimizer.step()
        learner.critics[0].requires_grad_(True)
        soft_update(learner.soft_targets, learner.soft_sources, cfg.tau)
        metrics["actor_loss"] = actor_loss.item()
    return metrics
