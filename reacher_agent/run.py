"""A run's folder checked against ``--resume`` and ``--force``, and its random streams.

Every random stream is seeded from ``train.seed`` and a number from one table, :class:`Stream`,
so streams never overlap by accident; the environment seeds are pure functions of the seed and
a position (episode, round), so a resumed run replays the same goals without saving the
environment's random state.
"""

from __future__ import annotations

import os
import shutil
from enum import IntEnum
from pathlib import Path
from typing import Literal, NamedTuple

import numpy as np

from reacher_agent.paths import RunPaths, list_checkpoints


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
    ENV_PARAMS = 7  # a training episode's values of the varying env.params
    ROUND_PARAMS = 8  # a profiling round's values of them (one set for all its episodes)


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


class RunLock:
    """A run folder held by one process for its whole life: an exclusive ``flock`` on its
    ``.lock`` file, which the OS releases when the process ends, however it ends (``kill -9``
    leaves nothing stale). The file holds the holder's process id, for the message of whoever
    finds it held. (``filelock``, the library, does not record who holds a lock.)"""

    def __init__(self, paths: RunPaths) -> None:
        self.paths = paths
        self._file = None

    def acquire(self) -> None:
        import fcntl

        file = open(self.paths.lock, "a+", encoding="utf-8")
        try:
            fcntl.flock(file, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            file.seek(0)
            holder = file.read().strip() or "unknown"
            file.close()
            raise RunError(
                f"{self.paths.root} is in use by process {holder} (a reacher-train of run "
                f"{self.paths.run_id!r}): wait for it to end, stop it (kill {holder}), or use "
                "another --run-id"
            ) from None
        file.seek(0)
        file.truncate()
        file.write(f"{os.getpid()}\n")
        file.flush()
        self._file = file

    def release(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None


def held_by(paths: RunPaths) -> int | None:
    """The process id holding the run's folder, or None if no process does."""
    import fcntl

    if not paths.lock.exists():
        return None
    with open(paths.lock, encoding="utf-8") as file:
        try:
            fcntl.flock(file, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except OSError:
            text = file.read().strip()
            return int(text) if text.isdigit() else -1
        return None


class Prepared(NamedTuple):
    paths: RunPaths
    resume: bool  # continue from the last checkpoint
    note: str | None  # what the run should say it did about its folder
    lock: RunLock  # held until the process ends


Resume = bool | Literal["auto"]  # --resume: no, yes, or auto (continue if it can, else start)


def holds_a_run(paths: RunPaths) -> bool:
    """Whether the folder holds a run, however young: a run killed in its first second has
    only its ``.lock``, one killed a second later its ``config.yaml`` too."""
    return any(p.exists() for p in (paths.lock, paths.config, paths.metrics, paths.checkpoints))


def prepare_run(results_dir: Path, run_id: str, resume: Resume, force: bool) -> Prepared:
    """The run's folder, held for this process and checked against ``--resume`` and
    ``--force``. A run folder without a checkpoint (stopped before its first) resumes by
    starting over: nothing learned was saved. ``resume="auto"`` (a restarted container's one
    command) continues a run that has a checkpoint, starts over one that has none, and starts
    a run that does not exist yet."""
    paths = RunPaths.of(results_dir, run_id)
    existed = holds_a_run(paths)
    if resume is True and not existed:
        raise RunError(
            f"nothing to resume: {paths.root} holds no run. Start it without --resume "
            "(--resume auto does either)."
        )
    try:
        paths.root.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise RunError(
            f"cannot create the run folder {paths.root}: {error.strerror}; pass a --results-dir "
            "you can write to"
        ) from None
    lock = RunLock(paths)
    lock.acquire()  # before looking: two processes never both find the folder free
    has_data = paths.metrics.exists() or paths.checkpoints.exists()
    checkpointed = bool(list_checkpoints(paths.checkpoints))
    auto = "--resume auto: " if resume == "auto" else ""
    note = None
    if resume and checkpointed:
        note = f"{auto}{paths.root} has a checkpoint: continuing the run" if auto else None
        resume = True
    elif resume and existed:
        note = (
            f"{auto}{paths.root} has no checkpoint yet (the run stopped before its first): "
            "starting it over, as nothing it learned was saved"
        )
        _clear(paths)
        resume = False
    elif resume:  # auto, and no run there yet
        note = f"{auto}{paths.root} held no run: starting it"
        resume = False
    elif has_data:
        if not force:
            lock.release()
            what = "Use --resume to continue it" if checkpointed else (
                "It has no checkpoint yet: use --resume to start it over")  # fmt: skip
            raise RunError(
                f"previous data from run {run_id!r} was found in {paths.root}. {what}, "
                f"--force to overwrite it, or another --run-id (--resume auto continues a run "
                "or starts it, whichever it can)."
            )
        _clear(paths)
    return Prepared(paths, resume, note, lock)


def _clear(paths: RunPaths) -> None:
    """Remove a run's previous results (the folder itself stays, with its lock)."""
    if paths.root.is_dir():
        for entry in paths.root.iterdir():
            if entry == paths.lock:
                continue
            if entry.is_dir() and not entry.is_symlink():
                shutil.rmtree(entry)
            else:
                entry.unlink()
