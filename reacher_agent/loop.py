"""Runs episodes between an environment and a policy; counts, times and learns on schedule.

The loop only moves data: observations to the policy, actions to the environment, transitions
to the replay, and, when the schedule says so, batches to the learner.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import NamedTuple, Protocol

import numpy as np

from reacher_agent.ddpg.replay import Batch, ReplayBuffer
from unity_env.arms import ArmsEnv


class Policy(Protocol):
    def reset(self) -> None: ...
    def __call__(self, obs: np.ndarray) -> np.ndarray: ...


class Learns(Protocol):
    def observe(self, obs: np.ndarray) -> None: ...
    def update(self, batch: Batch) -> dict[str, float]: ...


class Ticks(Protocol):
    def tick(self) -> None: ...


class UpdateSchedule(NamedTuple):
    """``gradient_steps`` updates every ``every`` decisions, once the replay holds
    ``learning_starts`` transitions."""

    every: int
    gradient_steps: int
    learning_starts: int
    batch_size: int

    def updates_due(self, decisions_done: int, replay_size: int) -> int:
        if replay_size < max(self.learning_starts, 1) or decisions_done % self.every:
            return 0
        return self.gradient_steps


@dataclass
class Learning:
    """What the loop needs to store and learn while it acts (absent when it only acts).

    With ``schedule`` None the loop only stores transitions (reward profiling's evaluation
    rollouts feed the replay without updating anything).
    """

    learner: Learns | None
    replay: ReplayBuffer
    schedule: UpdateSchedule | None
    rng: np.random.Generator | None  # draws the replay batches
    decisions_done: int = 0  # training decisions over the whole run; the schedule counts them
    threads: Ticks | None = None  # told after each round of updates (adapts torch's threads)


@dataclass
class EpisodeResult:
    """One episode: per-arm returns, counts, where the time went and the mean losses."""

    scores: np.ndarray  # [n_arms] undiscounted return per arm
    decisions: int
    env_time: float = 0.0
    act_time: float = 0.0
    learn_time: float = 0.0
    updates: int = 0
    losses: dict[str, float] = field(default_factory=dict)


def run_episode(
    env: ArmsEnv,
    policy: Policy,
    seed: int | None,
    learning: Learning | None = None,
    on_step: Callable[[np.ndarray], None] | None = None,
) -> EpisodeResult:
    """Play one episode of every arm; with ``learning``, store and learn as it goes.

    ``on_step`` sees each observation ``[n_arms, obs_dim]`` (for example to draw it).
    """
    clock = time.perf_counter
    obs = env.reset(seed=seed)
    policy.reset()
    scores = np.zeros(env.num_arms)
    result = EpisodeResult(scores=scores, decisions=0)
    loss_sums: dict[str, float] = {}
    loss_counts: dict[str, int] = {}
    while True:
        t0 = clock()
        actions = policy(obs)
        t1 = clock()
        step = env.step(actions)
        t2 = clock()
        result.act_time += t1 - t0
        result.env_time += t2 - t1
        result.decisions += 1
        scores += step.reward
        if on_step is not None:
            on_step(step.obs)

        if learning is not None:
            learning.replay.add(obs, actions, step.reward, step.obs, step.terminated)
        if learning is not None and learning.schedule is not None:
            learning.learner.observe(step.obs)
            learning.decisions_done += 1
            due = learning.schedule.updates_due(learning.decisions_done, len(learning.replay))
            for _ in range(due):
                batch = learning.replay.sample(learning.schedule.batch_size, learning.rng)
                for key, value in learning.learner.update(batch).items():
                    loss_sums[key] = loss_sums.get(key, 0.0) + value
                    loss_counts[key] = loss_counts.get(key, 0) + 1
            result.updates += due
            if due and learning.threads is not None:
                learning.threads.tick()
            result.learn_time += clock() - t2

        if (step.terminated | step.truncated).all():
            break
        obs = step.obs
    result.losses = {key: loss_sums[key] / loss_counts[key] for key in loss_sums}
    return result
