"""Runs episodes between an environment and a policy; counts, times and, on schedule, learns.

The loop only moves data: observations to the policy, actions to the environment, and each
decision's transitions to ``learning``, which is one of two explicit kinds:

- :class:`StoreOnly`: the transitions go into the replay and nothing learns (reward
  profiling's evaluation rollouts: the paper reuses its check samples for training);
- :class:`StoreAndLearn`: they go into the replay, and the learner updates on schedule.

It is one loop, with the environment's step in two halves (``step_async``, ``step_wait``: an
environment of this process steps at once, in the first), and two schedules of the updates.
Unpipelined, decision t's transitions are stored and the updates due after it made once its
step is back. Pipelined (``train.pipeline``), they are stored and made between decision t+1's
two halves, while the environment (a build, or a process of its own) steps, with the actions
the actor chose before them: one update of policy lag, as ``mlagents-learn``'s threaded
trainers and asynchronous actor-learner designs have (and a running observation normalization
counts decision t's observations after the actor used them). It is a schedule, not a race:
which parameters act at each decision and which transitions each update may sample are fixed
(the replay holds exactly what it holds without the pipeline), so a seed still gives one curve.
Every decision waits for its step and its updates; an episode ends with its last transitions
stored and its updates done, so what happens between episodes (profiling rounds, checkpoints)
sees the same state either way.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable, Mapping
from contextlib import AbstractContextManager
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from reacher_agent.ddpg.policy import Policy
from reacher_agent.ddpg.replay import ReplayBuffer
from unity_env.arms import ArmsEnv, ArmStep

if TYPE_CHECKING:  # for the annotations only
    from reacher_agent.ddpg.learner import Learner


class UpdateSchedule(NamedTuple):
    """``gradient_steps`` updates every ``every`` decisions, once the replay holds
    ``learning_starts`` transitions; every ``early_every`` decisions instead while the policy
    is poor (its last training episode scored below ``early_score``), if that is set."""

    every: int
    gradient_steps: int
    learning_starts: int
    batch_size: int
    early_every: int | None = None
    early_score: float = 30.0

    def started(self, replay_size: int) -> bool:
        """Whether learning has begun (before, the policy warms up with random actions)."""
        return replay_size >= self.learning_starts

    def updates_due(self, decisions_done: int, replay_size: int, poor: bool = True) -> int:
        every = self.early_every if poor and self.early_every is not None else self.every
        if replay_size == 0 or not self.started(replay_size) or decisions_done % every:
            return 0
        return self.gradient_steps


class StoreOnly:
    """Every transition into ``replay``; nothing learns."""

    def __init__(self, replay: ReplayBuffer) -> None:
        self.replay = replay

    def begin_episode(self) -> None:
        """A new episode begins: what the replay holds of every arm's last one has ended."""
        self.replay.end_episodes()

    def store(self, obs: np.ndarray, actions: np.ndarray, step: ArmStep) -> int:
        """Store one decision's transitions ``[n_arms, ...]``; no update is ever due."""
        _store(self.replay, obs, actions, step)
        return 0

    def learn(self, due: int) -> list[dict]:
        return []


@dataclass
class StoreAndLearn:
    """Every transition into ``replay``; ``learner`` updates on ``schedule`` with batches drawn
    by ``rng``. Each round of updates runs inside ``around_updates()`` (what the composition
    root wraps them in: the thread governor, which sets torch's threads for them)."""

    learner: Learner
    replay: ReplayBuffer
    schedule: UpdateSchedule
    rng: np.random.Generator
    around_updates: Callable[[], AbstractContextManager[Any]] = contextlib.nullcontext
    decisions_done: int = 0  # training decisions over the whole run; the schedule counts them
    poor: bool = True  # the last training episode scored below the schedule's early_score

    @property
    def warming_up(self) -> bool:
        """Whether learning has not begun (the policy then acts at random)."""
        return not self.schedule.started(len(self.replay))

    def begin_episode(self) -> None:
        """A new episode begins: what the replay holds of every arm's last one has ended."""
        self.replay.end_episodes()

    def episode_scored(self, score: float) -> None:
        """A training episode ended with this mean score over the arms (the schedule's early
        updates last while it is below ``early_score``)."""
        self.poor = score < self.schedule.early_score

    def store(self, obs: np.ndarray, actions: np.ndarray, step: ArmStep) -> int:
        """Store one decision's transitions; the number of updates now due."""
        _store(self.replay, obs, actions, step)
        self.learner.observe(step.obs)
        self.decisions_done += 1
        return self.schedule.updates_due(self.decisions_done, len(self.replay), self.poor)

    def learn(self, due: int) -> list[dict]:
        """Make ``due`` updates; their losses."""
        if not due:
            return []
        with self.around_updates():
            return [self.learner.update(self.replay.sample(self.schedule.batch_size, self.rng))
                    for _ in range(due)]  # fmt: skip

    def state_dict(self) -> dict[str, Any]:
        return {"rng": self.rng.bit_generator.state, "decisions_done": self.decisions_done,
                "poor": self.poor}  # fmt: skip

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.rng.bit_generator.state = state["rng"]
        self.decisions_done = int(state["decisions_done"])
        self.poor = bool(state.get("poor", True))  # checkpoints before the early schedule


def _store(replay: ReplayBuffer, obs: np.ndarray, actions: np.ndarray, step: ArmStep) -> None:
    ended = step.terminated | step.truncated
    replay.add(obs, actions, step.reward, step.obs, step.terminated, ended)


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
    pipelined: bool = False,
) -> EpisodeResult:
    """Play one episode of every arm; with ``learning``, store (and learn) as it goes.

    ``on_step`` sees each observation ``[n_arms, obs_dim]`` (for example to draw it);
    ``options`` sets environment parameters for this episode (``env.reset``'s); ``pipelined``,
    each decision is stored and its updates made while the next one steps (the module's
    docstring has the schedule). ``env_time`` is the time spent in the step's two halves, the
    updates between them not counted.
    """
    clock = time.perf_counter
    obs, result = _start_episode(env, policy, seed, options, learning)
    scores = result.scores
    losses: list[dict] = []
    pending: tuple[np.ndarray, np.ndarray, ArmStep] | None = None  # pipelined: not stored yet
    while True:
        t0 = clock()
        actions = policy(obs)  # pipelined: before the decision before is stored and learned
        t1 = clock()
        env.step_async(actions)
        t2 = clock()
        if pending is not None:  # pipelined: the decision before, beside the step
            try:
                losses += learning.learn(learning.store(*pending))
            except BaseException:  # a stop signal: collect the step first, its result is not kept
                with contextlib.suppress(Exception):
                    env.step_wait()
                raise
            pending = None
            result.learn_time += clock() - t2
        t3 = clock()
        step = env.step_wait()
        t4 = clock()
        result.act_time += t1 - t0
        result.env_time += (t2 - t1) + (t4 - t3)
        result.decisions += 1
        scores += step.reward
        if on_step is not None:
            on_step(step.obs)
        if learning is not None and pipelined:
            pending = (obs, actions, step)
        elif learning is not None:
            t5 = clock()
            losses += learning.learn(learning.store(obs, actions, step))
            if isinstance(learning, StoreAndLearn):  # learning's time: storing and updating
                result.learn_time += clock() - t5
        if (step.terminated | step.truncated).all():
            break
        obs = step.obs
    if pending is not None:
        t6 = clock()
        losses += learning.learn(learning.store(*pending))  # the episode ends with all stored
        result.learn_time += clock() - t6
    result.updates = len(losses)
    result.losses = _mean_losses(losses)
    return result


def _start_episode(
    env: ArmsEnv,
    policy: Policy,
    seed: int | None,
    options: Mapping[str, float] | None,
    learning: StoreOnly | StoreAndLearn | None,
) -> tuple[np.ndarray, EpisodeResult]:
    """Reset the environment (with the episode's parameters, if any) and the policy, and tell
    ``learning`` that an episode begins; the first observations and an empty result."""
    obs = env.reset(seed=seed) if options is None else env.reset(seed=seed, options=options)
    policy.reset()
    if learning is not None:
        learning.begin_episode()
    return obs, EpisodeResult(scores=np.zeros(env.num_arms), decisions=0)


def _mean_losses(losses: list[dict]) -> dict[str, float]:
    """Each loss's mean over the updates that report it (TD3's actor loss: the delayed ones)."""
    sums: dict[str, float] = {}
    counts: dict[str, int] = {}
    for update in losses:
        for key, value in update.items():
            sums[key] = sums.get(key, 0.0) + value
            counts[key] = counts.get(key, 0) + 1
    return {key: sums[key] / counts[key] for key in sums}
