"""The batched array interface that learners use: every arm in one array, in a fixed order.

Both the MuJoCo stand-in and the Unity adapter implement :class:`ArmsEnv`; the PettingZoo interface
(:class:`unity_env.parallel.ArmsParallelEnv`) is a thin layer of dicts over it. A learner's hot
loop looks like this::

    obs = env.reset(seed=0)                      # [n_arms, obs_dim] float32
    while True:
        step = env.step(policy(obs))             # actions [n_arms, act_dim]
        store(obs, step)                         # step.obs is the observation after the step
        if (step.terminated | step.truncated).all():
            break
        obs = step.obs

``step`` is also ``step_async`` then ``step_wait`` (as Stable-Baselines3's ``VecEnv.step``):
what the environment does between the two (a build in another process steps) runs beside
whatever the caller does meanwhile (the learner's updates). An environment of this process
steps at once (:class:`StepsAtOnce`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, NamedTuple, Protocol, runtime_checkable

import numpy as np

# the errors every environment shares, re-exported from their module
from unity_env.errors import EnvironmentCrashed, EnvironmentFault, UnityBuildError


class ArmStep(NamedTuple):
    """What one decision step returns, one row per arm in :attr:`ArmsEnv.agent_ids` order."""

    obs: np.ndarray  # [n_arms, obs_dim] float32, the observation after the step
    reward: np.ndarray  # [n_arms] float32, reward earned during the step
    terminated: np.ndarray  # [n_arms] bool, the episode ended in a terminal state
    truncated: np.ndarray  # [n_arms] bool, the episode was cut off (max step): bootstrap


@runtime_checkable
class ArmsEnv(Protocol):
    """A multi-arm environment with array inputs and outputs.

    Attributes:
        behavior_name: the build's behavior (``Reacher?team=0``); a trained model is named
            after it.
        agent_ids: agent names, one per arm, in the row order of every array.
        obs_dim: observation size per arm (33 for Reacher, 99 with stacking 3).
        act_dim: continuous action size per arm (4 for Reacher), each in [-1, 1].
        obs_scale: ``[obs_dim]`` typical magnitude of each observation (not a bound), for
            learners that scale their inputs to about 1.
    """

    behavior_name: str
    agent_ids: tuple[str, ...]
    obs_dim: int
    act_dim: int
    obs_scale: np.ndarray

    @property
    def num_arms(self) -> int: ...

    def reset(
        self, seed: int | None = None, options: Mapping[str, Any] | None = None
    ) -> np.ndarray:
        """Start a new episode for every arm; returns observations ``[n_arms, obs_dim]``."""
        ...

    def step(self, actions: np.ndarray) -> ArmStep:
        """Apply ``actions`` ``[n_arms, act_dim]`` for one decision."""
        ...

    def step_async(self, actions: np.ndarray) -> None:
        """Start the decision of ``actions``; :meth:`step_wait` gives its step."""
        ...

    def step_wait(self) -> ArmStep:
        """The step that :meth:`step_async` started."""
        ...

    def close(self) -> None: ...

    def restart(self) -> str | None:
        """Bring a crashed environment back; the next call must be ``reset()``. Returns a note
        for the run's records if the environment had to change something (its port)."""
        ...


class StepsAtOnce:
    """``step_async`` and ``step_wait`` for an environment of this process: the step is taken at
    once, in ``step_async``, and ``step_wait`` hands it over."""

    _stepped: ArmStep | None = None

    def step_async(self, actions: np.ndarray) -> None:
        self._stepped = self.step(actions)  # type: ignore[attr-defined]

    def step_wait(self) -> ArmStep:
        step, self._stepped = self._stepped, None
        if step is None:
            raise RuntimeError("step_wait() without step_async() before it")
        return step


__all__ = [
    "ArmStep", "ArmsEnv", "EnvironmentCrashed", "EnvironmentFault", "StepsAtOnce",
    "UnityBuildError", "check_actions",
]  # fmt: skip


def check_actions(actions: Any, agent_ids: tuple[str, ...], act_dim: int) -> np.ndarray:
    """``actions`` as a float64 array ``[n_arms, act_dim]``, or a ``ValueError`` naming the agent.

    Finite values outside [-1, 1] are allowed here: the environments clip them as the build does.
    """
    actions = np.asarray(actions, dtype=np.float64)
    if actions.shape != (len(agent_ids), act_dim):
        raise ValueError(
            f"actions must have shape ({len(agent_ids)}, {act_dim}) "
            f"(one row of {act_dim} per arm), got {actions.shape}"
        )
    # One reduction for the common case; the per-row search only runs when something is wrong
    # (a finite but huge sum can overflow to inf, so the search decides).
    if not math.isfinite(actions.sum()):
        bad_rows = np.flatnonzero(~np.isfinite(actions).all(axis=1))
        if bad_rows.size:
            row = int(bad_rows[0])
            raise ValueError(
                f"action for agent {agent_ids[row]!r} contains NaN or Inf: {actions[row].tolist()}"
            )
    return actions
