"""Shared experience replay: a numpy ring buffer of float32 transitions from all arms, sampled as
one-step transitions or as n-step ones (``n_step``: D4PG's, RLlib's DDPG ``n_step``,
Stable-Baselines3's n-step replay)."""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import numpy as np


class Batch(NamedTuple):
    obs: np.ndarray  # [batch, obs_dim] float32, raw (not normalized)
    action: np.ndarray  # [batch, act_dim] float32
    reward: np.ndarray  # [batch] float32; n-step: r_t + gamma r_t+1 + ... over the window
    next_obs: np.ndarray  # [batch, obs_dim] float32: the state the target bootstraps from
    terminated: np.ndarray  # [batch] float32, 1 where the episode ended in a terminal state
    # [batch] float32 gamma^k, k the window's length (n-step); None: one step, gamma itself
    discount: np.ndarray | None = None


class ReplayBuffer:
    """Fixed-capacity ring buffer; once full, the oldest transitions are overwritten.

    A truncated transition (max step) is kept with ``terminated = 0`` so that its target
    bootstraps from ``next_obs``; ``ended`` marks the last transition of each arm's episode
    (a termination, a truncation, or an episode cut short), which an n-step window never
    crosses.

    Each :meth:`add` stores one decision of every arm, the same number of rows each time, so
    an arm's next transition is ``stride`` rows on. With ``n_step`` above 1, :meth:`sample`
    gives each drawn transition the discounted reward of its next ``n_step`` decisions and the
    state after them: the window stops early at the arm's episode end (a termination then
    does not bootstrap, a truncation does) and at the newest transition stored, and
    ``Batch.discount`` is ``gamma`` to the window's length.

    Args:
        capacity: most transitions kept (1e6 in the paper's table).
        obs_dim: observation size.
        act_dim: action size.
        n_step: decisions each sampled target looks ahead (1: today's one-step targets).
        gamma: the discount, for the n-step rewards.
    """

    FIELDS = ("obs", "action", "reward", "next_obs", "terminated", "ended")

    def __init__(
        self, capacity: int, obs_dim: int, act_dim: int, n_step: int = 1, gamma: float = 0.99
    ) -> None:
        if n_step < 1:
            raise ValueError(f"n_step must be at least 1, got {n_step}")
        self.capacity = capacity
        self.n_step, self.gamma = n_step, gamma
        self.obs = np.zeros((capacity, obs_dim), dtype=np.float32)
        self.action = np.zeros((capacity, act_dim), dtype=np.float32)
        self.reward = np.zeros(capacity, dtype=np.float32)
        self.next_obs = np.zeros((capacity, obs_dim), dtype=np.float32)
        self.terminated = np.zeros(capacity, dtype=np.float32)
        self.ended = np.zeros(capacity, dtype=np.float32)
        self.position = 0  # where the next transition goes
        self.size = 0
        self.stride: int | None = None  # rows per add: the arms; known from the first add

    def __len__(self) -> int:
        return self.size

    def add(
        self,
        obs: np.ndarray,
        action: np.ndarray,
        reward: np.ndarray,
        next_obs: np.ndarray,
        terminated: np.ndarray,
        ended: np.ndarray | None = None,
    ) -> None:
        """Add one decision's transitions, one row per arm: ``obs`` ``[n, obs_dim]`` and so on;
        ``ended`` ``[n]`` (terminated or truncated) where each arm's episode ended with it
        (default: where it terminated)."""
        n = len(obs)
        if n > self.capacity:
            raise ValueError(f"cannot add {n} transitions to a buffer of {self.capacity}")
        if self.stride is None:
            self.stride = n
        elif n != self.stride and self.n_step > 1:
            raise ValueError(
                f"n-step replay needs one row per arm in every add: {n} rows after {self.stride}"
            )
        idx = (self.position + np.arange(n)) % self.capacity
        self.obs[idx] = obs
        self.action[idx] = action
        self.reward[idx] = reward
        self.next_obs[idx] = next_obs
        self.terminated[idx] = terminated
        self.ended[idx] = terminated if ended is None else ended
        self.position = int((self.position + n) % self.capacity)
        self.size = min(self.size + n, self.capacity)

    def _arrays(self) -> dict[str, np.ndarray]:
        """The stored fields by their names in replay files (:data:`FIELDS`)."""
        return {
            "obs": self.obs,
            "action": self.action,
            "reward": self.reward,
            "next_obs": self.next_obs,
            "terminated": self.terminated,
            "ended": self.ended,
        }

    def end_episodes(self) -> None:
        """Mark the newest transition of every arm as its episode's last: a new episode begins
        (after one that ended, or one cut short by a crash, a stop or an evaluation)."""
        if self.size and self.stride is not None:
            newest = (self.position - 1 - np.arange(min(self.stride, self.size))) % self.capacity
            self.ended[newest] = 1.0

    def sample(self, batch_size: int, rng: np.random.Generator) -> Batch:
        """``batch_size`` transitions drawn uniformly, with replacement (n-step ones with
        ``n_step`` above 1: the class docstring has the window)."""
        if self.size == 0:
            raise ValueError("cannot sample from an empty replay buffer")
        idx = rng.integers(0, self.size, size=batch_size)
        # take() and where() rather than fancy and masked indexing: the same values in about
        # half the time (0.09 ms of 0.18 at batch 256, n_step 3, measured side by side)
        obs, action = self.obs.take(idx, axis=0), self.action.take(idx, axis=0)
        if self.n_step == 1:
            return Batch(obs, action, self.reward[idx], self.next_obs.take(idx, axis=0),
                         self.terminated[idx])  # fmt: skip
        stride = self.stride or 1
        newer = (self.position - 1 - idx) % self.capacity  # rows stored after each drawn one
        reward = self.reward[idx].astype(np.float64)
        discount = np.full(batch_size, self.gamma)
        last = idx
        going = self.ended[idx] == 0  # the window goes on past its current step
        for k in range(1, self.n_step):
            row = (idx + k * stride) % self.capacity
            going &= k * stride <= newer
            reward += np.where(going, discount * self.reward[row], 0.0)
            discount *= np.where(going, self.gamma, 1.0)
            last = np.where(going, row, last)
            going &= self.ended[row] == 0
        return Batch(obs, action, reward.astype(np.float32), self.next_obs.take(last, axis=0),
                     self.terminated[last], discount.astype(np.float32))  # fmt: skip

    def filled_bytes(self) -> int:
        """What :meth:`save` writes, in bytes (about)."""
        return sum(array[: self.size].nbytes for array in self._arrays().values())

    def save(self, path: Path) -> None:
        """Write the filled part to ``path`` (``.npz``, no pickles)."""
        filled = slice(0, self.size)
        with open(path, "wb") as f:
            np.savez(
                f,
                capacity=np.int64(self.capacity),
                position=np.int64(self.position),
                stride=np.int64(self.stride or 0),
                **{name: array[filled] for name, array in self._arrays().items()},
            )

    def load(self, path: Path) -> None:
        """Read what :meth:`save` wrote; the capacity and sizes must match this buffer. A file
        of a version before n-step targets has no ``ended``: its truncations are unknown, and
        only its terminations are taken as episode ends."""
        try:
            with np.load(path, allow_pickle=False) as data:
                arrays = {name: data[name] for name in data.files}
                arrays.setdefault("ended", arrays["terminated"])
                arrays.setdefault("stride", np.int64(0))
                missing = {*self.FIELDS, "capacity", "position"} - set(arrays)
                if missing:
                    raise KeyError(f"no {', '.join(sorted(missing))}")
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
        for name, target in self._arrays().items():
            if arrays[name].shape[1:] != target.shape[1:] or len(arrays[name]) != size:
                raise ValueError(f"{path}: field {name!r} does not fit this run's sizes")
            target[:size] = arrays[name]
        self.size = size
        self.position = int(arrays["position"])
        self.stride = int(arrays["stride"]) or None
