"""Decentralized acting: every arm maps its own observation through the shared actor and adds
its own exploration noise."""

from __future__ import annotations

from typing import Protocol

import numpy as np

from reacher_agent.ddpg.noise import OUNoise


class ActsOnArrays(Protocol):
    def act(self, obs: np.ndarray) -> np.ndarray: ...


class NoisyPolicy:
    """``clip(actor(obs_i) + noise_i, -1, 1)`` for each arm ``i``; or, while ``uniform`` is
    set (the warm-up before learning starts), uniformly random actions.

    Args:
        learner: anything with ``act(obs [n, obs_dim]) -> actions [n, act_dim]``.
        noise: one noise process per arm; ``None`` acts deterministically (evaluation).
        rng: draws the warm-up's uniform actions.
    """

    def __init__(
        self, learner: ActsOnArrays, noise: OUNoise | None, rng: np.random.Generator | None = None
    ) -> None:
        self.learner = learner
        self.noise = noise
        self.rng = rng
        self.uniform = False

    def reset(self) -> None:
        if self.noise is not None:
            self.noise.reset()

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        if self.uniform:  # the warm-up, a training mode: there is a noise process per arm
            assert self.rng is not None and self.noise is not None
            return self.rng.uniform(-1.0, 1.0, size=self.noise.state.shape).astype(np.float32)
        actions = self.learner.act(obs)
        if self.noise is None:
            return actions
        return np.clip(actions + self.noise.sample(), -1.0, 1.0).astype(np.float32)
