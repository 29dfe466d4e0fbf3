"""A run: its folder under the results directory, its counters, and its seeds.

Every seed is a pure function of ``train.seed`` and a position (episode, round), so a resumed
run replays the same goals without saving the environment's random state.
"""

from __future__ import annotations

import shutil
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from reacher_agent import checkpoint as ckpt
from reacher_agent.config import Config
from reacher_agent.metrics.jsonl import VISUAL_ONLY


class RunError(RuntimeError):
    """A run that cannot start as asked; the message says what to do instead."""


@dataclass(frozen=True)
class RunPaths:
    root: Path

    @property
    def config(self) -> Path:
        return self.root / "config.yaml"

    @property
    def metrics(self) -> Path:
        return self.root / "metrics.jsonl"

    @property
    def checkpoints(self) -> Path:
        return self.root / "checkpoints"

    @property
    def rerun(self) -> Path:
        return self.root / f"{self.root.name}.rrd"


def prepare_run(results_dir: Path, run_id: str, resume: bool, force: bool) -> RunPaths:
    """The run's folder, checked against ``--resume`` and ``--force``."""
    paths = RunPaths(Path(results_dir) / run_id)
    has_data = paths.metrics.exists() or paths.checkpoints.exists()
    if resume:
        if not ckpt.list_checkpoints(paths.checkpoints):
            raise RunError(
                f"nothing to resume: {paths.root} has no checkpoint. "
                f"Start it without --resume (add --force to overwrite what is there)."
            )
    elif has_data:
        if not force:
            raise RunError(
                f"previous data from run {run_id!r} was found in {paths.root}. "
                f"Use --resume to continue it, --force to overwrite it, or another --run-id."
            )
        shutil.rmtree(paths.root)
    paths.root.mkdir(parents=True, exist_ok=True)
    return paths


def episode_seed(seed: int, episode: int) -> int:
    """The environment seed of episode ``episode`` (1-based): a pure function of the run seed,
    so a resumed run replays the same goals without saving the environment's RNG."""
    return int(np.random.SeedSequence([seed, 3, episode]).generate_state(1)[0])


def exploration_sigma(config: Config, episode: int) -> float:
    """The OU noise scale of training episode ``episode`` (1-based)."""
    d = config.ddpg
    return max(d.ou_sigma_min, d.ou_sigma * d.ou_sigma_decay ** (episode - 1))


def eval_seed(seed: int, round_: int, episode: int) -> int:
    """The environment seed of evaluation episode ``episode`` of profiling round ``round_``."""
    return int(np.random.SeedSequence([seed, 4, round_, episode]).generate_state(1)[0])


@dataclass
class Progress:
    """Counters that a checkpoint carries over."""

    episode: int = 0  # completed episodes
    decisions: int = 0
    wall_time: float = 0.0
    solved_episode: int | None = None
    metrics_lines: int = 0

    def __post_init__(self) -> None:
        self.score_means: list[float] = []


@dataclass
class TrainSummary:
    paths: RunPaths
    episodes: int
    solved_episode: int | None
    interrupted: bool
    last_checkpoint: Path | None


class LineCounter:
    """Counts the lines written to metrics.jsonl, so a checkpoint knows where it stands."""

    def __init__(self, progress: Progress) -> None:
        self.progress = progress

    def write(self, record: Mapping[str, Any]) -> None:
        if record.get("event") not in VISUAL_ONLY:
            self.progress.metrics_lines += 1

    def close(self) -> None:
        pass
