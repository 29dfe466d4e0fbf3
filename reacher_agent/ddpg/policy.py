"""Decentralized acting: every arm maps its own observation through the shared actor and adds
its own exploration noise; the policy owns its warm-up and its noise schedule."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, NamedTuple, Protocol

import numpy as np

from reacher_agent.ddpg.noise import OUNoise

if TYPE_CHECKING:
    from reacher_agent.ddpg.learner import Learner


class Policy(Protocol):
    """What acts in an episode, for every arm at once: observations ``[n_arms, obs_dim]`` to
    actions ``[n_arms, act_dim]`` in [-1, 1] (:class:`ExplorationPolicy` in training,
    :class:`GreedyPolicy`, an exported model's, the profiling candidates'); ``reset()`` at each
    episode's start."""

    def reset(self) -> None: ...
    def __call__(self, obs: np.ndarray) -> np.ndarray: ...


class NoiseSchedule(NamedTuple):
    """The noise scale of training episode ``episode`` (1-based): ``start``, shrinking by
    ``decay`` per episode down to ``floor``."""

    start: float
    decay: float
    floor: float

    def sigma(self, episode: int) -> float:
        return max(self.floor, self.start * self.decay ** (episode - 1))


class ExplorationPolicy:
    """``clip(actor(obs_i) + noise_i, -1, 1)`` for each arm ``i``; during the warm-up (before
    learning starts), uniformly random actions.

    Args:
        learner: what acts deterministically: ``act(obs [n, obs_dim]) -> actions [n, act_dim]``.
        noise: one noise process per arm.
        schedule: the noise scale per episode.
        rng: draws the warm-up's uniform actions.

    Call :meth:`start_episode` before each training episode.
    """

    def __init__(
        self,
        learner: Learner,
        noise: OUNoise,
        schedule: NoiseSchedule,
        rng: np.random.Generator,
    ) -> None:
        self.learner = learner
        self.noise = noise
        self.schedule = schedule
        self.rng = rng
        self.warming_up = False

    def start_episode(self, episode: int, warming_up: bool) -> None:
        """Set up training episode ``episode`` (1-based): its noise scale, and whether it is
        played with random actions (``warming_up``: learning has not started)."""
        self.noise.sigma = self.schedule.sigma(episode)
        self.warming_up = warming_up

    def reset(self) -> None:
        self.noise.reset()

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        if self.warming_up:
            return self.rng.uniform(-1.0, 1.0, size=self.noise.state.shape).astype(np.float32)
        actions = self.learner.act(obs)
        return np.clip(actions + self.noise.sample(), -1.0, 1.0).astype(np.float32)

    def state_dict(self) -> dict[str, Any]:
        return {"noise": self.noise.state_dict(), "warmup_rng": self.rng.bit_generator.state}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.noise.load_state_dict(state["noise"])
        self.rng.bit_generator.state = state["warmup_rng"]


class GreedyPolicy:
    """The learner's deterministic actions, no noise (evaluation)."""

    def __init__(self, learner: Learner) -> None:
        self.learner = learner

    def reset(self) -> None:
        pass

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return self.learner.act(obs)
