"""Shared experience replay: a numpy ring buffer of float32 transitions from all arms."""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import numpy as np


class Batch(NamedTuple):
    obs: np.ndarray  # [batch, obs_dim] float32, raw (not normalized)
    action: np.ndarray  # [batch, act_dim] float32
    reward: np.ndarray  # [batch] float32
    next_obs: np.ndarray  # [batch, obs_dim] float32
    terminated: np.ndarray  # [batch] float32, 1 where the episode ended in a terminal state


class ReplayBuffer:
    """Fixed-capacity ring buffer; once full, the oldest transitions are overwritten.

    Only terminations are stored: a truncated transition (max step) is kept with
    ``terminated = 0`` so that its target bootstraps from ``next_obs``.

    Args:
        capacity: most transitions kept (1e6 in the paper's table).
        obs_dim: observation size.
        act_dim: action size.
    """

    FIELDS = ("obs", "action", "reward", "next_obs", "terminated")

    def __init__(self, capacity: int, obs_dim: int, act_dim: int) -> None:
        self.capacity = capacity
        self.obs = np.zeros((capacity, obs_dim), dtype=np.float32)
        self.action = np.zeros((capacity, act_dim), dtype=np.float32)
        self.reward = np.zeros(capacity, dtype=np.float32)
        self.next_obs = np.zeros((capacity, obs_dim), dtype=np.float32)
        self.terminated = np.zeros(capacity, dtype=np.float32)
        self.position = 0  # where the next transition goes
        self.size = 0

    def __len__(self) -> int:
        return self.size

    def add(
        self,
        obs: np.ndarray,
        action: np.ndarray,
        reward: np.ndarray,
        next_obs: np.ndarray,
        terminated: np.ndarray,
    ) -> None:
        """Add one transition per row (one per arm): ``obs`` ``[n, obs_dim]`` and so on."""
        n = len(obs)
        if n > self.capacity:
            raise ValueError(f"cannot add {n} transitions to a buffer of {self.capacity}")
        idx = (self.position + np.arange(n)) % self.capacity
        self.obs[idx] = obs
        self.action[idx] = action
        self.reward[idx] = reward
        self.next_obs[idx] = next_obs
        self.terminated[idx] = terminated
        self.position = int((self.position + n) % self.capacity)
        self.size = min(self.size + n, self.capacity)

    def sample(self, batch_size: int, rng: np.random.Generator) -> Batch:
        """``batch_size`` transitions drawn uniformly, with replacement."""
        if self.size == 0:
            raise ValueError("cannot sample from an empty replay buffer")
        idx = rng.integers(0, self.size, size=batch_size)
        return Batch(*(getattr(self, name)[idx] for name in self.FIELDS))

    def filled_bytes(self) -> int:
        """What :meth:`save` writes, in bytes (about)."""
        return sum(getattr(self, name)[: self.size].nbytes for name in self.FIELDS)

    def save(self, path: Path) -> None:
        """Write the filled part to ``path`` (``.npz``, no pickles)."""
        filled = slice(0, self.size)
        with open(path, "wb") as f:
            np.savez(
                f,
                capacity=np.int64(self.capacity),
                position=np.int64(self.position),
                **{name: getattr(self, name)[filled] for name in self.FIELDS},
            )

    def load(self, path: Path) -> None:
        """Read what :meth:`save` wrote; the capacity and sizes must match this buffer."""
        try:
            with np.load(path, allow_pickle=False) as data:
                arrays = {name: data[name] for name in (*self.FIELDS, "capacity", "position")}
        except (OSError, ValueError, KeyError, EOFError) as error:
            raise ValueError(
                f"{path} is not a replay buffer file this version wrote: {error}"
            ) from None
        if int(arrays["capacity"]) != self.capacity:
            raise ValueError(
                f"{path} holds a replay buffer of capacity {int(arrays['capacity'])}, "
                f"this run's is {self.capacity} (ddpg.buffer_size)"
            )
        size = len(arrays["obs"])
        for name in self.FIELDS:
            target = getattr(self, name)
            if arrays[name].shape[1:] != target.shape[1:] or len(arrays[name]) != size:
                raise ValueError(f"{path}: field {name!r} does not fit this run's sizes")
            target[:size] = arrays[name]
        self.size = size
        self.position = int(arrays["position"])
