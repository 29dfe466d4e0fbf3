"""Runs episodes between an environment and a policy; counts, times and, on schedule, learns.

The loop only moves data: observations to the policy, actions to the environment, and each
decision's transitions to ``learning``, which is one of two explicit kinds:

- :class:`StoreOnly`: the transitions go into the replay and nothing learns (reward
  profiling's evaluation rollouts: the paper reuses its check samples for training);
- :class:`StoreAndLearn`: they go into the replay, and the learner updates on schedule.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, NamedTuple, Protocol

import numpy as np

from reacher_agent.ddpg.replay import Batch, ReplayBuffer
from unity_env.arms import ArmsEnv, ArmStep


class Policy(Protocol):
    def reset(self) -> None: ...
    def __call__(self, obs: np.ndarray) -> np.ndarray: ...


class Learns(Protocol):
    def observe(self, obs: np.ndarray) -> None: ...
    def update(self, batch: Batch) -> dict[str, float]: ...


class Ticks(Protocol):
    threads: int  # torch's thread count now

    def tick(self) -> None: ...


class UpdateSchedule(NamedTuple):
    """``gradient_steps`` updates every ``every`` decisions, once the replay holds
    ``learning_starts`` transitions."""

    every: int
    gradient_steps: int
    learning_starts: int
    batch_size: int

    def started(self, replay_size: int) -> bool:
        """Whether learning has begun (before, the policy warms up with random actions)."""
        return replay_size >= self.learning_starts

    def updates_due(self, decisions_done: int, replay_size: int) -> int:
        if replay_size == 0 or not self.started(replay_size) or decisions_done % self.every:
            return 0
        return self.gradient_steps


class StoreOnly:
    """Every transition into ``replay``; nothing learns."""

    def __init__(self, replay: ReplayBuffer) -> None:
        self.replay = replay

    def record(self, obs: np.ndarray, actions: np.ndarray, step: ArmStep) -> list[dict]:
        """Store one decision's transitions ``[n_arms, ...]``; the losses of updates made."""
        self.replay.add(obs, actions, step.reward, step.obs, step.terminated)
        return []


@dataclass
class StoreAndLearn:
    """Every transition into ``replay``; ``learner`` updates on ``schedule`` with batches drawn
    by ``rng``. ``threads`` is told after each round of updates (it adapts torch's threads)."""

    learner: Learns
    replay: ReplayBuffer
    schedule: UpdateSchedule
    rng: np.random.Generator
    threads: Ticks | None = None
    decisions_done: int = 0  # training decisions over the whole run; the schedule counts them

    def record(self, obs: np.ndarray, actions: np.ndarray, step: ArmStep) -> list[dict]:
        self.replay.add(obs, actions, step.reward, step.obs, step.terminated)
        self.learner.observe(step.obs)
        self.decisions_done += 1
        due = self.schedule.updates_due(self.decisions_done, len(self.replay))
        losses = []
        for _ in range(due):
            batch = self.replay.sample(self.schedule.batch_size, self.rng)
            losses.append(self.learner.update(batch))
        if due and self.threads is not None:
            self.threads.tick()
        return losses

    def state_dict(self) -> dict[str, Any]:
        return {"rng": self.rng.bit_generator.state, "decisions_done": self.decisions_done}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.rng.bit_generator.state = state["rng"]
        self.decisions_done = int(state["decisions_done"])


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
    learning: StoreOnly | StoreAndLearn | None = None,
    on_step: Callable[[np.ndarray], None] | None = None,
    options: Mapping[str, float] | None = None,
) -> EpisodeResult:
    """Play one episode of every arm; with ``learning``, store (and learn) as it goes.

    ``on_step`` sees each observation ``[n_arms, obs_dim]`` (for example to draw it);
    ``options`` sets environment parameters for this episode (``env.reset``'s).
    """
    clock = time.perf_counter
    obs = env.reset(seed=seed) if options is None else env.reset(seed=seed, options=options)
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
            losses = learning.record(obs, actions, step)
            for update in losses:
                for key, value in update.items():
                    loss_sums[key] = loss_sums.get(key, 0.0) + value
                    loss_counts[key] = loss_counts.get(key, 0) + 1
            result.updates += len(losses)
            if isinstance(learning, StoreAndLearn):
                result.learn_time += clock() - t2

        if (step.terminated | step.truncated).all():
            break
        obs = step.obs
    result.losses = {key: loss_sums[key] / loss_counts[key] for key in loss_sums}
    return result
