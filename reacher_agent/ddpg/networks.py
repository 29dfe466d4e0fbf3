"""Actor and critic MLPs, and the observation normalizer they share."""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np
import torch
from torch import nn

FINAL_LAYER_INIT = 3e-3  # DDPG paper: small final layer so that first actions and Qs are near 0


def mlp(sizes: Sequence[int]) -> nn.Sequential:
    """Linear layers of ``sizes`` with ReLU between; the last layer initialised small."""
    layers: list[nn.Module] = []
    for i, (n_in, n_out) in enumerate(itertools.pairwise(sizes)):
        layers.append(nn.Linear(n_in, n_out))
        if i < len(sizes) - 2:
            layers.append(nn.ReLU(inplace=True))  # no copy: the layer's output is not kept
    last = layers[-1]
    assert isinstance(last, nn.Linear)
    nn.init.uniform_(last.weight, -FINAL_LAYER_INIT, FINAL_LAYER_INIT)
    nn.init.uniform_(last.bias, -FINAL_LAYER_INIT, FINAL_LAYER_INIT)
    return nn.Sequential(*layers)


class Actor(nn.Module):
    """Deterministic policy: normalized observation ``[batch, obs_dim]`` to action in [-1, 1]."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: Sequence[int]) -> None:
        super().__init__()
        self.net = mlp([obs_dim, *hidden, act_dim])

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return torch.tanh(self.net(obs))


class Critic(nn.Module):
    """Q(s, a): normalized observation and action, concatenated at the input, to ``[batch]``."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: Sequence[int]) -> None:
        super().__init__()
        self.net = mlp([obs_dim + act_dim, *hidden, 1])

    def forward(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return self.net(torch.cat([obs, action], dim=-1)).squeeze(-1)


class ObsNormalizer(nn.Module):
    """Scales raw observations for the networks, in one of three modes:

    - ``fixed``: divides by the environment's typical magnitudes (``ArmsEnv.obs_scale``);
    - ``running``: ``clip((obs - mean) / std, -10, 10)`` with the running mean and variance of
      the observations seen (Chan et al.'s parallel update, float64);
    - ``none``: the identity.

    The replay keeps raw observations; they are scaled when a batch is drawn, as
    Stable-Baselines3's VecNormalize does, so the running statistics apply to old data too.
    """

    MODES = ("fixed", "running", "none")

    def __init__(self, obs_scale: np.ndarray, mode: str = "fixed", clip: float = 10.0) -> None:
        super().__init__()
        if mode not in self.MODES:
            raise ValueError(f"unknown observation normalization {mode!r}; use one of {self.MODES}")
        self.mode = mode
        self.clip = clip
        obs_dim = len(obs_scale)
        self.register_buffer("scale", torch.as_tensor(np.asarray(obs_scale), dtype=torch.float32))
        self.register_buffer("mean", torch.zeros(obs_dim, dtype=torch.float64))
        self.register_buffer("var", torch.ones(obs_dim, dtype=torch.float64))
        self.register_buffer("count", torch.zeros((), dtype=torch.float64))

    def update(self, obs: np.ndarray) -> None:
        """Fold a batch ``[n, obs_dim]`` of raw observations into the running statistics."""
        if self.mode != "running":
            return
        batch = torch.as_tensor(obs, dtype=torch.float64, device=self.mean.device)
        n = batch.shape[0]
        batch_mean = batch.mean(dim=0)
        batch_var = batch.var(dim=0, unbiased=False)
        total = self.count + n
        delta = batch_mean - self.mean
        self.var.copy_(
            (self.var * self.count + batch_var * n + delta**2 * self.count * n / total) / total
        )
        self.mean.add_(delta * n / total)
        self.count.copy_(total)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        if self.mode == "fixed":
            return obs / self.scale
        if self.mode == "running":
            inv_std = torch.rsqrt(self.var + 1e-8).float()
            return torch.clamp((obs - self.mean.float()) * inv_std, -self.clip, self.clip)
        return obs
