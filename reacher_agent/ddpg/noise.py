"""Ornstein-Uhlenbeck exploration noise, one independent process per arm."""

from __future__ import annotations

from typing import Any

import numpy as np


class OUNoise:
    """``x += theta * (mu - x) * dt + sigma * sqrt(dt) * N(0, 1)``, for every arm and action
    dimension, with ``mu = 0`` and ``dt = 1`` (one decision), as in the DDPG paper.

    Every arm has its own process (its own row): arms explore independently even though they
    share one policy. :meth:`reset` puts every process back to 0 at the start of an episode.

    Args:
        num_arms: number of independent processes (rows).
        act_dim: action size (columns).
        theta: mean reversion rate per decision.
        sigma: scale of the random increment.
        rng: the generator drawn from; seeded by the caller, saved in checkpoints.
    """

    def __init__(
        self, num_arms: int, act_dim: int, theta: float, sigma: float, rng: np.random.Generator
    ) -> None:
        self.theta = theta
        self.sigma = sigma
        self.rng = rng
        self.state = np.zeros((num_arms, act_dim))

    def reset(self) -> None:
        self.state[:] = 0.0

    def sample(self) -> np.ndarray:
        """The next noise ``[num_arms, act_dim]``."""
        self.state += -self.theta * self.state + self.sigma * self.rng.standard_normal(
            self.state.shape
        )
        return self.state.copy()

    def state_dict(self) -> dict[str, Any]:
        return {"state": self.state.tolist(), "rng": self.rng.bit_generator.state}

    def load_state_dict(self, data: dict[str, Any]) -> None:
        state = np.asarray(data["state"], dtype=np.float64)
        if state.shape != self.state.shape:
            raise ValueError(f"noise state has shape {state.shape}, expected {self.state.shape}")
        self.state[:] = state
        self.rng.bit_generator.state = data["rng"]
