"""What :class:`~reacher_agent.trainer.Trainer` needs of its collaborators: their faces, as
protocols. The makers (the learner, the policy, the profiler, the sinks) live elsewhere; the
trainer and its tests know them by these alone.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Protocol

import numpy as np

from reacher_agent.consensus import RoundResult


class Stateful(Protocol):
    def state_dict(self) -> dict[str, Any]: ...
    def load_state_dict(self, state: dict[str, Any]) -> None: ...


class LearnerFace(Stateful, Protocol):
    updates: int


class PolicyFace(Stateful, Protocol):
    def start_episode(self, episode: int, warming_up: bool) -> None: ...
    def reset(self) -> None: ...
    def __call__(self, obs: np.ndarray) -> np.ndarray: ...


class ProfilerFace(Stateful, Protocol):
    variant: str

    def due(self, episode: int) -> bool: ...
    def pending(self, episode: int) -> bool: ...
    def run_round(self, episode: int) -> RoundResult: ...


class ConditionsFace(Stateful, Protocol):
    """The varying environment parameters (reacher_agent.conditions.EnvConditions)."""

    def episode(self, episode: int) -> dict[str, float] | None: ...
    def round(self, round_: int) -> dict[str, float] | None: ...
    def observe(self, episode: int, score: float) -> list[dict[str, Any]]: ...
    def lesson_numbers(self) -> dict[str, int]: ...


class Journal(Protocol):
    lines: int  # lines written to metrics.jsonl so far


class CheckpointsFace(Protocol):
    def save(self, episode: int, state: dict[str, Any]) -> Path: ...
