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
from typing import NamedTuple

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


class Prepared(NamedTuple):
    paths: RunPaths
    resume: bool  # continue from the last checkpoint
    note: str | None  # what the run should say it did about its folder


def prepare_run(results_dir: Path, run_id: str, resume: bool, force: bool) -> Prepared:
    """The run's folder, checked against ``--resume`` and ``--force``. A run folder without a
    checkpoint (stopped before its first) resumes by starting over: nothing learned was saved."""
    paths = RunPaths.of(results_dir, run_id)
    has_data = paths.metrics.exists() or paths.checkpoints.exists()
    checkpointed = bool(ckpt.list_checkpoints(paths.checkpoints))
    note = None
    if resume and not has_data:
        raise RunError(f"nothing to resume: {paths.root} holds no run. Start it without --resume.")
    if resume and not checkpointed:
        note = (
            f"{paths.root} has no checkpoint yet (the run stopped before its first): "
            "starting it over, as nothing it learned was saved"
        )
        _clear(paths)
        resume = False
    elif has_data and not resume:
        if not force:
            what = "Use --resume to continue it" if checkpointed else (
                "It has no checkpoint yet: use --resume to start it over")  # fmt: skip
            raise RunError(
                f"previous data from run {run_id!r} was found in {paths.root}. {what}, "
                f"--force to overwrite it, or another --run-id."
            )
        _clear(paths)
    paths.root.mkdir(parents=True, exist_ok=True)
    return Prepared(paths, resume, note)


def _clear(paths: RunPaths) -> None:
    """Remove a run's previous results (the folder itself stays, with its lock)."""
    if paths.root.is_dir():
        for entry in paths.root.iterdir():
            if entry.is_dir() and not entry.is_symlink():
                shutil.rmtree(entry)
            else:
                entry.unlink()
