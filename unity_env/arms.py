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
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any, NamedTuple, Protocol, TypeVar, runtime_checkable

import numpy as np


class UnityBuildError(RuntimeError):
    """The build cannot be started or talked to; the message says what to do. (Here, not in
    unity_env.unity, so that catching it does not load mlagents-envs.)"""


class EnvironmentCrashed(RuntimeError):
    """The environment died or misbehaved mid-episode in a way a restart may mend (a build that
    exits or stops answering, NaN in what it sends); ``restart()`` brings it back and the
    episode is played again."""


class EnvironmentFault(RuntimeError):
    """The environment misbehaved in a way a restart cannot mend (another build at the same
    path, a player closed by hand, an unstable simulation, a build that cannot be brought
    back): a run saves a checkpoint and stops with this message, which says what to do."""


class RestartBudget:
    """How often a crashed environment may be restarted over a run (``env.unity.max_restarts``,
    as ``mlagents-learn --max-lifetime-restarts``)."""

    def __init__(self, limit: int) -> None:
        self.limit = limit
        self.used = 0

    def spend(self, error: EnvironmentCrashed) -> int:
        """Take one restart for ``error``; the number taken so far. When none is left, raises
        :class:`EnvironmentCrashed` saying so."""
        if self.used >= self.limit:
            raise EnvironmentCrashed(
                f"the environment crashed again ({error}); it was restarted {self.used} times "
                f"already (env.unity.max_restarts). Resume with --resume once it is fixed."
            ) from None
        self.used += 1
        return self.used


T = TypeVar("T")


class Restarts:
    """Crash recovery beside the environment (as ML-Agents' environment manager restarts its
    workers): :meth:`run` does a piece of work on the environment (an episode, a profiling
    round) and, when the environment crashes in it, restarts the environment within the run's
    budget and does the work again from its start.

    Args:
        env: the environment (its ``restart()`` brings it back).
        limit: restarts allowed over the run (``env.unity.max_restarts``).
        note: what is said of each restart, for the run's records: ``note(message, **fields)``.
    """

    def __init__(self, env: ArmsEnv, limit: int, note: Callable[..., None]) -> None:
        self.env, self.budget, self.note = env, RestartBudget(limit), note

    def run(self, work: Callable[[], T], again: str) -> T:
        """``work()``, done again after each crash; ``again`` says so in the note ("playing
        episode 3 again"). What a restart cannot mend (the budget spent, a relaunch that
        fails) raises :class:`EnvironmentFault`."""
        while True:
            try:
                return work()
            except EnvironmentCrashed as error:
                self._restart(error, again)

    def _restart(self, error: EnvironmentCrashed, again: str) -> None:
        try:
            count = self.budget.spend(error)
            self.note(f"environment crashed ({error}); restarting it ({count}/"
                      f"{self.budget.limit}) and {again}", restarts=count)  # fmt: skip
            moved = self.env.restart()
        except EnvironmentFault:
            raise
        except Exception as failure:  # the budget is spent, or the relaunch failed
            raise EnvironmentFault(
                f"the environment could not be brought back: {failure}"
            ) from None
        if moved:
            self.note(moved)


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

    def close(self) -> None: ...

    def restart(self) -> str | None:
        """Bring a crashed environment back; the next call must be ``reset()``. Returns a note
        for the run's records if the environment had to change something (its port)."""
        ...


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
