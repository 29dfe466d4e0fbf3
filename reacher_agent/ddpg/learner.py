"""DDPG (Lillicrap et al. 2016) and TD3 (Fujimoto et al. 2018) updates.

One learner for all arms: the arms act on their own observations with the shared actor (and
their own noise, see :mod:`reacher_agent.ddpg.noise`), and all their transitions feed one
replay buffer and one set of networks. The update reads as in the papers:

    q_target = reward + gamma * (1 - terminated) * Q_target(next_obs, actor_target(next_obs))

With ``n_step`` (the replay's), ``reward`` is r_t + gamma r_t+1 + ... + gamma^(k-1) r_t+k-1 over a
window of k <= n decisions that never crosses the arm's episode end, ``next_obs`` the state after
it, and gamma^k discounts the bootstrap.
    critic_loss = mse(Q(obs, action), q_target)
    actor_loss = -Q(obs, actor(obs)).mean()

TD3 adds twin critics (the smaller target Q), target policy smoothing (clipped noise on the
target action) and delayed actor and target updates. The gradients are autograd's: gradients
written out by hand saved 1.6% of a learning episode at [400, 300] and nothing at [256, 128]
or [128, 128] (issue 48's rule kept them only for 5% or more; docs/benchmarks, "The update").
It knows no environment and no logging backend: :meth:`Learner.update` returns its metrics as
a dict.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import torch
from torch import nn

from reacher_agent.config import DDPGConfig
from reacher_agent.ddpg.adam import FusedAdam
from reacher_agent.ddpg.networks import Actor, Critic, ObsNormalizer
from reacher_agent.ddpg.profiled import Profiled, Tensors
from reacher_agent.ddpg.replay import Batch

SCOPES = ("actor", "actor_critic")  # what reward profiling compares
RESTORES = ("parameters", "full")  # what a round loads with the winner


def soft_update(
    targets: Sequence[torch.Tensor], sources: Sequence[torch.Tensor], tau: float
) -> None:
    """``target <- tau * source + (1 - tau) * target`` for each pair of parameters."""
    # one call for every pair (the same lerp_ per tensor, without 12 calls' overhead)
    with torch.no_grad():
        torch._foreach_lerp_(list(targets), list(sources), tau)


class Learner:
    """Networks, targets, optimizers and the update of DDPG or TD3.

    Args:
        config: the ``ddpg`` section.
        obs_dim: observation size, from the environment.
        act_dim: action size, from the environment.
        obs_scale: ``[obs_dim]`` typical observation magnitudes, from the environment.
        device: where the networks live.
        seed: seeds network initialisation and TD3's target noise.
    """

    def __init__(
        self,
        config: DDPGConfig,
        obs_dim: int,
        act_dim: int,
        obs_scale: np.ndarray,
        device: torch.device,
        seed: int,
    ) -> None:
        self.config = config
        self.device = device
        self.td3 = config.algorithm == "td3"
        # the networks' initialisation, seeded without touching the process's generator
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(seed)
            self.normalizer = ObsNormalizer(obs_scale, config.obs_normalization).to(device)
            self.actor = Actor(obs_dim, act_dim, config.actor_hidden).to(device)
            self.critics = nn.ModuleList(
                Critic(obs_dim, act_dim, config.critic_hidden).to(device)
                for _ in range(2 if self.td3 else 1)
            )
        self.target_actor = copy.deepcopy(self.actor).requires_grad_(False)
        self.target_critics = copy.deepcopy(self.critics).requires_grad_(False)
        # the soft updates' parameters, listed once (Module.parameters() walks the modules
        # each time: 0.05 ms an update)
        self.soft_targets = [*self.target_actor.parameters(), *self.target_critics.parameters()]
        self.soft_sources = [*self.actor.parameters(), *self.critics.parameters()]
        # torch.optim.Adam(fused=True)'s arithmetic, without its start-up and step overhead
        self.actor_optimizer = FusedAdam(self.actor.parameters(), lr=config.actor_lr)
        self.critic_optimizer = FusedAdam(self.critics.parameters(), lr=config.critic_lr)
        self.generator = torch.Generator(device=device).manual_seed(seed)
        self.updates = 0

    @torch.no_grad()
    def act(self, obs: np.ndarray) -> np.ndarray:
        """Deterministic actions ``[n, act_dim]`` for raw observations ``[n, obs_dim]``."""
        x = torch.as_tensor(obs, dtype=torch.float32, device=self.device)
        return self.actor(self.normalizer(x)).cpu().numpy()

    def observe(self, obs: np.ndarray) -> None:
        """Fold newly seen raw observations ``[n, obs_dim]`` into the normalizer."""
        self.normalizer.update(obs)

    def update(self, batch: Batch) -> dict[str, float]:
        """One gradient step on ``batch``: the critics regress on the target, then (every
        ``policy_delay`` steps for TD3) the actor ascends the first critic and the targets
        follow. Returns the losses and the mean Q."""
        obs = self.normalizer(self._tensor(batch.obs))
        action = self._tensor(batch.action)
        q_target = self.target(batch)
        q_values = [critic(obs, action) for critic in self.critics]
        critic_loss = sum(nn.functional.mse_loss(q, q_target) for q in q_values)
        self.critic_optimizer.zero_grad()
        critic_loss.backward()
        self.critic_optimizer.step()
        self.updates += 1
        metrics = {"critic_loss": critic_loss.item(), "q": q_values[0].detach().mean().item()}
        if self.updates % (self.config.policy_delay if self.td3 else 1) == 0:
            actor_loss = self.actor_loss(obs)
            self.actor_optimizer.zero_grad()
            actor_loss.backward()
            self.actor_optimizer.step()
            soft_update(self.soft_targets, self.soft_sources, self.config.tau)
            metrics["actor_loss"] = actor_loss.item()
        return metrics

    @torch.no_grad()
    def target(self, batch: Batch) -> torch.Tensor:
        """``reward + discount * (1 - terminated) * Q'(next_obs, actor'(next_obs))``: a truncated
        transition has ``terminated`` 0 and bootstraps; the discount is gamma, or for an n-step
        window gamma to its length (the batch's ``discount``). TD3: the smaller of the twin
        targets, at a target action smoothed by clipped noise."""
        cfg = self.config
        next_obs = self.normalizer(self._tensor(batch.next_obs))
        next_action = self.target_actor(next_obs)
        if self.td3:
            noise = torch.randn(next_action.shape, generator=self.generator, device=self.device)
            noise = (noise * cfg.target_noise).clamp(-cfg.target_noise_clip, cfg.target_noise_clip)
            next_action = (next_action + noise).clamp(-1.0, 1.0)
        next_q = self.target_critics[0](next_obs, next_action)
        if self.td3:
            next_q = torch.minimum(next_q, self.target_critics[1](next_obs, next_action))
        discount = cfg.gamma if batch.discount is None else self._tensor(batch.discount)
        reward = self._tensor(batch.reward) * cfg.reward_scale
        return reward + discount * (1.0 - self._tensor(batch.terminated)) * next_q

    def actor_loss(self, obs: torch.Tensor) -> torch.Tensor:
        """``-Q(obs, actor(obs)).mean()`` under the first critic, whose own parameters get no
        gradient: it flows through the critic's action input to the actor."""
        critic = self.critics[0]
        critic.requires_grad_(False)
        try:
            return -critic(obs, self.actor(obs)).mean()
        finally:
            critic.requires_grad_(True)

    # -- what reward profiling and checkpoints see -------------------------------------------

    def profiled(self, scope: str, restore: str = "parameters") -> Profiled:
        """A copy of what reward profiling compares and loads back: the actor's parameters,
        with scope ``actor_critic`` the critics' too; with restore ``full``, each of those
        networks' target and its optimizer's moments, the learner state that went on with
        them."""
        if scope not in SCOPES:
            raise ValueError(f"unknown profiling scope {scope!r}; use actor or actor_critic")
        if restore not in RESTORES:
            raise ValueError(f"unknown profiling restore {restore!r}; use parameters or full")
        critics, full = scope == "actor_critic", restore == "full"
        return Profiled(
            actor=_copy(self.actor.state_dict()),
            critics=_copy(self.critics.state_dict()) if critics else None,
            target_actor=_copy(self.target_actor.state_dict()) if full else None,
            target_critics=_copy(self.target_critics.state_dict()) if full and critics else None,
            actor_moments=_copy(self.actor_optimizer.moments()) if full else None,
            critic_moments=_copy(self.critic_optimizer.moments()) if full and critics else None,
        )

    def load_profiled(self, state: Profiled) -> None:
        """Load what :meth:`profiled` gave; what it did not hold (the targets and optimizers,
        unless restored in full) goes on as it is."""
        self.actor.load_state_dict(state.actor)
        if state.critics is not None:
            self.critics.load_state_dict(state.critics)
        if state.target_actor is not None:
            self.target_actor.load_state_dict(state.target_actor)
        if state.target_critics is not None:
            self.target_critics.load_state_dict(state.target_critics)
        if state.actor_moments is not None:
            self.actor_optimizer.load_moments(state.actor_moments)
        if state.critic_moments is not None:
            self.critic_optimizer.load_moments(state.critic_moments)

    def policy_with(self, params: Profiled) -> Callable[[np.ndarray], np.ndarray]:
        """The deterministic policy of the actor in ``params`` (see :meth:`profiled`): raw
        observations ``[n, obs_dim]`` to actions, through this learner's normalizer. It
        acts with a copy of the actor that holds those parameters: the same arithmetic as
        :meth:`act`, without ``torch.func.functional_call``'s reparametrization at every
        call, which took half of a profiling round (docs/benchmarks, reward profiling)."""
        actor = copy.deepcopy(self.actor).requires_grad_(False)
        actor.load_state_dict(params.actor)
        normalizer, device = self.normalizer, self.device

        @torch.no_grad()
        def act(obs: np.ndarray) -> np.ndarray:
            x = torch.as_tensor(obs, dtype=torch.float32, device=device)
            return actor(normalizer(x)).cpu().numpy()

        return act

    def state_dict(self) -> dict[str, Any]:
        """Everything the learner needs to continue, as copies (optimizers hand out their live
        moment tensors, which a later update would change under a saved state)."""
        return copy.deepcopy(
            {
                "normalizer": self.normalizer.state_dict(),
                "actor": self.actor.state_dict(),
                "critics": self.critics.state_dict(),
                "target_actor": self.target_actor.state_dict(),
                "target_critics": self.target_critics.state_dict(),
                "actor_optimizer": self.actor_optimizer.state_dict(),
                "critic_optimizer": self.critic_optimizer.state_dict(),
                "generator": self.generator.get_state(),
                "updates": self.updates,
            }
        )

    def networks(self) -> dict[str, nn.Module]:
        """The networks, by their names in :meth:`state_dict`: the observation scaling, the
        actor, the critics and their targets (what a run can start from)."""
        return {
            "normalizer": self.normalizer,
            "actor": self.actor,
            "critics": self.critics,
            "target_actor": self.target_actor,
            "target_critics": self.target_critics,
        }

    def network_shapes(self) -> dict[str, dict[str, list[int]]]:
        """Each network's parameter shapes, by name (what a checkpoint must fit)."""
        return {name: {k: list(v.shape) for k, v in net.state_dict().items()}
                for name, net in self.networks().items()}  # fmt: skip

    def load_networks(self, state: dict[str, Any]) -> None:
        """Start from another run's networks (``state_dict()``'s, :meth:`networks`); the
        optimizers, the sampling generator and the update count stay this learner's (a run
        initialized from another starts fresh)."""
        for name, net in self.networks().items():
            net.load_state_dict(state[name])

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.normalizer.load_state_dict(state["normalizer"])
        self.actor.load_state_dict(state["actor"])
        self.critics.load_state_dict(state["critics"])
        self.target_actor.load_state_dict(state["target_actor"])
        self.target_critics.load_state_dict(state["target_critics"])
        self.actor_optimizer.load_state_dict(state["actor_optimizer"])
        self.critic_optimizer.load_state_dict(state["critic_optimizer"])
        self.generator.set_state(state["generator"])
        self.updates = int(state["updates"])

    def _tensor(self, array: np.ndarray) -> torch.Tensor:
        return torch.as_tensor(array, device=self.device)


def _copy(tensors: Tensors) -> Tensors:
    return {name: tensor.detach().clone() for name, tensor in tensors.items()}
