"""Checkpoint files: tensors and plain data only (loaded with ``weights_only=True``).

Layout, under ``results/<run-id>/checkpoints/``::

    episode-000050/
        state.pt      the run's components' state dicts (reacher_agent.training.trainer.Trainer)
        replay.npz    the replay buffer (optional: checkpoint.save_replay)

A checkpoint is written into ``episode-000050.partial/`` and renamed into place, so a run
killed while writing leaves no half checkpoint behind; only the last ``keep_last`` are kept.
"""

from __future__ import annotations

import io
import os
import pickle
import shutil
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import torch

from reacher_agent.ddpg.replay import ReplayBuffer
from reacher_agent.host import stopping
from reacher_agent.run.folder import NoSuchTarget, RunPaths, checkpoint_name, list_checkpoints

FORMAT = "reacher-agent-checkpoint"
# 3: the profiler's accepted snapshot by part (reacher_agent.ddpg.Profiled); 2 (read and
# upgraded): one state dict per component, the snapshot one flat dict; 1: one flat dict
VERSION = 3
STATE_FILE = "state.pt"
REPLAY_FILE = "replay.npz"


class CheckpointError(RuntimeError):
    """A checkpoint that cannot be used; the message says which file and what to do."""


def save_checkpoint(
    directory: Path,
    episode: int,
    state: dict[str, Any],
    replay: ReplayBuffer | None,
    keep_last: int,
    extras: Callable[[Path], object] | None = None,
) -> Path:
    """Write a checkpoint for ``episode``; returns its folder. ``extras`` writes more files
    into the folder before it is renamed into place (the policy's ONNX model). A stop signal
    that arrives meanwhile waits until it is written (:mod:`reacher_agent.host.stopping`)."""
    with stopping.protected():
        try:
            return _save(directory, episode, state, replay, keep_last, extras)
        except OSError as error:
            raise _write_failed(Path(directory), episode, state, replay, error) from None


def _write_failed(
    directory: Path, episode: int, state: dict[str, Any], replay: ReplayBuffer | None, error
) -> CheckpointError:
    """What could not be written, what it needs, where to go on from; the half checkpoint
    removed."""
    partial = directory / (checkpoint_name(episode) + ".partial")
    shutil.rmtree(partial, ignore_errors=True)
    buffer = io.BytesIO()
    torch.save(state, buffer)
    needed = buffer.tell() + (replay.filled_bytes() if replay is not None else 0)
    try:
        free = shutil.disk_usage(directory).free
    except OSError:
        free = 0
    earlier = list_checkpoints(directory)
    last = (
        f"the last good checkpoint is {earlier[-1]}: free some space, then continue with "
        "--resume" if earlier else "no checkpoint was written yet: free some space and start "
        "the run again (--resume starts it over)"
    )  # fmt: skip
    what = error.filename or partial
    return CheckpointError(
        f"could not write {what} ({error.strerror or error}): a checkpoint needs about "
        f"{needed / 2**20:.0f} MB and {free / 2**20:.0f} MB are free in {directory}; {last}"
    )


def _save(directory, episode, state, replay, keep_last, extras) -> Path:
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    final = directory / checkpoint_name(episode)
    partial = directory / (final.name + ".partial")
    shutil.rmtree(partial, ignore_errors=True)
    partial.mkdir()
    payload = {"format": FORMAT, "version": VERSION, **state, "has_replay": replay is not None}
    torch.save(payload, partial / STATE_FILE)
    if replay is not None:
        replay.save(partial / REPLAY_FILE)
    if extras is not None:
        extras(partial)
    if final.exists():
        shutil.rmtree(final)
    os.replace(partial, final)
    for old in list_checkpoints(directory)[:-keep_last]:
        shutil.rmtree(old, ignore_errors=True)
    return final


class CheckpointWriter:
    """A run's checkpoints: ``save(episode, state)`` writes the state (and the replay buffer,
    and what ``extras`` writes into the folder, if given) under ``directory``, keeping the last
    ``keep_last``; then ``keep(episode, folder)``, if given, copies what should outlive the
    checkpoint (``checkpoint.keep_models``), as protected from a stop signal as the write."""

    def __init__(
        self,
        directory: Path,
        keep_last: int,
        replay: ReplayBuffer | None,
        extras: Callable[[Path], object] | None = None,
        keep: Callable[[int, Path], object] | None = None,
    ) -> None:
        self.directory = Path(directory)
        self.keep_last = keep_last
        self.replay = replay
        self.extras = extras
        self.keep = keep

    def save(self, episode: int, state: dict[str, Any]) -> Path:
        with stopping.protected():
            folder = save_checkpoint(
                self.directory, episode, state, self.replay, self.keep_last, self.extras
            )
            if self.keep is not None:
                self.keep(episode, folder)
        return folder


def load_checkpoint(path: Path) -> dict[str, Any]:
    """The state saved in a checkpoint folder (or its ``state.pt``), in this version's layout."""
    path = Path(path)
    state_file = path / STATE_FILE if path.is_dir() else path
    if not state_file.exists():
        raise CheckpointError(f"no checkpoint at {path} ({STATE_FILE} is missing)")
    try:
        state = torch.load(state_file, map_location="cpu", weights_only=True)
    except (pickle.UnpicklingError, zipfile.BadZipFile, RuntimeError, EOFError, OSError) as err:
        raise CheckpointError(
            f"{state_file} is corrupt or not a reacher-agent checkpoint ({err.__class__.__name__}: "
            f"{str(err).splitlines()[0] if str(err) else 'unreadable'}). Delete its folder to "
            f"fall back to an earlier checkpoint, or start the run over with --force."
        ) from None
    if not isinstance(state, dict) or state.get("format") != FORMAT:
        raise CheckpointError(
            f"{state_file} is not a reacher-agent checkpoint (no {FORMAT!r} marker)"
        )
    version = state.get("version")
    if version == 1:
        try:
            state = _from_version_1(state)
        except (KeyError, TypeError) as error:
            raise CheckpointError(
                f"{state_file} is a version-1 checkpoint without {error}; it cannot be resumed. "
                "Start the run over with --force."
            ) from None
        version = 2
    if version == 2:
        return _from_version_2(state)
    if version != VERSION:
        raise CheckpointError(
            f"{state_file} has checkpoint format version {version}; "
            f"this reacher-agent reads versions 1 to {VERSION}"
        )
    return state


def _from_version_1(old: dict[str, Any]) -> dict[str, Any]:
    """A version-1 checkpoint (one flat dict, before the Trainer) in version 2's layout."""
    progress = ("episode", "decisions", "wall_time", "solved_episode", "metrics_lines")
    return {
        "format": FORMAT,
        "version": 2,
        "has_replay": old["has_replay"],
        "trainer": {
            **{key: old[key] for key in progress},
            "score_means": old["score_means"],
            # version 1 kept the recording id in the config
            "recording_id": old["config"].get("rerun", {}).get("recording_id"),
        },
        "learner": old["learner"],
        "policy": {"noise": old["noise"], "warmup_rng": old["warmup_rng"]},
        "learning": {"rng": old["replay_rng"], "decisions_done": old["decisions_done"]},
        "profiler": old["profiler"],
    }


# version 2's key prefixes of the profiled snapshot, and the parts of Profiled they are
_PARTS_OF_VERSION_2 = {
    "actor": "actor", "critics": "critics", "target_actor": "target_actor",
    "target_critics": "target_critics", "actor_optimizer": "actor_moments",
    "critic_optimizer": "critic_moments",
}  # fmt: skip


def _from_version_2(old: dict[str, Any]) -> dict[str, Any]:
    """A version-2 checkpoint in today's layout: its profiler's accepted snapshot, one flat
    dict of ``<part>.<name>`` keys (``actor.net.0.weight``), as a dict of parts."""
    profiler = dict(old["profiler"])
    flat = profiler.get("accepted")
    if flat is not None:
        parts: dict[str, dict[str, Any]] = {}
        for key, tensor in flat.items():
            prefix, _, name = key.partition(".")
            parts.setdefault(_PARTS_OF_VERSION_2[prefix], {})[name] = tensor
        profiler["accepted"] = parts
    return {**old, "version": VERSION, "profiler": profiler}


def replay_file(checkpoint: Path) -> Path | None:
    path = Path(checkpoint) / REPLAY_FILE
    return path if path.exists() else None


def find_checkpoint(target: Path) -> tuple[Path, RunPaths]:
    """``(checkpoint folder, its run's paths)`` for a run folder (its last checkpoint) or a
    checkpoint folder (``<run>/checkpoints/episode-NNNNNN``)."""
    target = Path(target)
    if not target.exists():
        raise NoSuchTarget(f"{target} does not exist")
    if (target / STATE_FILE).exists():
        run = RunPaths.of_checkpoint(target)
        checkpoint = target
    else:
        run = RunPaths(target)
        found = list_checkpoints(run.checkpoints)
        if not found:
            raise NoSuchTarget(f"{target} is neither a checkpoint nor a run with checkpoints")
        checkpoint = found[-1]
    if not run.config.exists():
        raise NoSuchTarget(f"{run.config} is missing: cannot tell how the policy was trained")
    return checkpoint, run
