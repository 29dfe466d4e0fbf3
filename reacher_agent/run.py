"""A run's folder checked against ``--resume`` and ``--force``, and its random streams.

Every random stream is seeded from ``train.seed`` and a number from one table, :class:`Stream`,
so streams never overlap by accident; the environment seeds are pure functions of the seed and
a position (episode, round), so a resumed run replays the same goals without saving the
environment's random state.
"""

from __future__ import annotations

import shutil
from enum import IntEnum
from pathlib import Path

import numpy as np

from reacher_agent import checkpoint as ckpt
from reacher_agent.paths import RunPaths


class RunError(RuntimeError):
    """A run that cannot start as asked; the message says what to do instead."""


class Stream(IntEnum):
    """The run's random streams: ``numpy.random.default_rng([train.seed, stream])``."""

    NOISE = 1  # every arm's exploration noise
    REPLAY = 2  # which transitions a batch holds
    EPISODE_SEEDS = 3  # the environment's seed for each training episode
    EVAL_SEEDS = 4  # the environment's seeds for each profiling round
    MIX_LAMBDA = 5  # profiling's mixing weight
    WARMUP = 6  # the warm-up's uniform actions


def rng(seed: int, stream: Stream) -> np.random.Generator:
    return np.random.default_rng([seed, int(stream)])


def episode_seed(seed: int, episode: int) -> int:
    """The environment seed of training episode ``episode`` (1-based)."""
    sequence = np.random.SeedSequence([seed, int(Stream.EPISODE_SEEDS), episode])
    return int(sequence.generate_state(1)[0])


def eval_seed(seed: int, round_: int, episode: int) -> int:
    """The environment seed of evaluation episode ``episode`` of profiling round ``round_``."""
    sequence = np.random.SeedSequence([seed, int(Stream.EVAL_SEEDS), round_, episode])
    return int(sequence.generate_state(1)[0])


def prepare_run(results_dir: Path, run_id: str, resume: bool, force: bool) -> RunPaths:
    """The run's folder, checked against ``--resume`` and ``--force``."""
    paths = RunPaths.of(results_dir, run_id)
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
