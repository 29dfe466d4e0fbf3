"""What :class:`~reacher_agent.training.trainer.Trainer` needs of its collaborators, as
Protocols, and of the configuration, :class:`TrainSettings`. The makers (the learner, the
policy, the profiler, the sinks) live elsewhere; the trainer and its tests know them by these
alone.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, NamedTuple, Protocol

import numpy as np

from reacher_agent.config import Config
from reacher_agent.consensus import RoundResult


class Stateful(Protocol):
    def state_dict(self) -> dict[str, Any]: ...
    def load_state_dict(self, state: dict[str, Any]) -> None: ...


class LearnerProtocol(Stateful, Protocol):
    updates: int


class PolicyProtocol(Stateful, Protocol):
    def start_episode(self, episode: int, warming_up: bool) -> None: ...
    def reset(self) -> None: ...
    def __call__(self, obs: np.ndarray) -> np.ndarray: ...


class ProfilerProtocol(Stateful, Protocol):
    variant: str

    def due(self, episode: int) -> bool: ...
    def pending(self, episode: int) -> bool: ...
    def run_round(self, episode: int) -> RoundResult: ...


class ConditionsProtocol(Stateful, Protocol):
    """The varying environment parameters (reacher_agent.training.conditions.EnvConditions)."""

    def episode(self, episode: int) -> dict[str, float] | None: ...
    def round(self, round_: int) -> dict[str, float] | None: ...
    def observe(self, episode: int, score: float) -> list[dict[str, Any]]: ...
    def lesson_numbers(self) -> dict[str, int]: ...


class FinalOutcome(Protocol):
    """What the final round did (reacher_agent.deploy.final_round.FinalResult)."""

    decisions: int
    eval_time: float

    def record(self, episode: int) -> dict[str, Any]: ...


class FinalRoundProtocol(Protocol):
    """The run's last round before it deploys (reacher_agent.deploy.final_round.FinalRound)."""

    def run(self, episode: int, last_checkpoint: Path) -> FinalOutcome: ...


class Journal(Protocol):
    lines: int  # lines written to metrics.jsonl so far


class CheckpointsProtocol(Protocol):
    def save(self, episode: int, state: dict[str, Any]) -> Path: ...


class TrainSettings(NamedTuple):
    """What the trainer needs of the configuration."""

    episodes: int  # the budget
    seed: int
    stop_when_solved: bool
    solved_score: float  # trailing mean of the per-episode mean score over arms ...
    solved_window: int  # ... over this many episodes
    checkpoint_every: int  # episodes
    max_restarts: int  # a crashed environment is restarted this often per run
    frames_every: int | None  # decisions between drawn frames (None: no frames)
    draw_every: int  # the first episode and every this many after it are drawn
    pipeline: bool = False  # the environment steps while the learner learns

    @classmethod
    def from_config(cls, config: Config) -> TrainSettings:
        t = config.train
        return cls(
            episodes=t.episodes,
            seed=t.seed,
            stop_when_solved=t.stop_when_solved,
            solved_score=t.solved_score,
            solved_window=t.solved_window,
            checkpoint_every=config.checkpoint.every_episodes,
            max_restarts=config.env.unity.max_restarts,
            frames_every=None if config.rerun.mode == "off" else config.rerun.frames_every,
            draw_every=config.profiling.every_episodes,
            pipeline=config.pipelined,
        )
