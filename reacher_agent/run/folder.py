"""A run's folder, the way ``mlagents-learn`` users expect it: where everything lives
(:class:`RunPaths`, the one place that knows the layout), and who holds it (:class:`RunLock`;
:func:`prepare_run` checks it against ``--resume`` and ``--force``)::

    results/<run-id>/
        config.yaml            the fully resolved configuration
        metrics.jsonl          one JSON object per line (episode, profiling, solved, ...)
        <run-id>.rrd           the Rerun recording
        Reacher.onnx           the policy as an ML-Agents model (named after the behavior)
        selection.json         what reacher-select scored, and which model it deployed
        Reacher/               the behavior's folder, as mlagents-learn has one:
            events.out.tfevents.*         TensorBoard summaries (tensorboard.enabled)
            Reacher-episode-000050.onnx   (checkpoint.keep_models) every checkpoint's model,
                                          as mlagents-learn keeps Reacher-<step>.onnx
        Player-<worker>.log    a Unity build's log
        trial.json             a sweep's trial, once it has finished (reacher_agent.sweeps)
        checkpoints/
            episode-000050/    state.pt + replay.npz (training.checkpoint) + Reacher.onnx
"""

from __future__ import annotations

import os
import re
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Literal, NamedTuple

_CHECKPOINT = re.compile(r"^episode-(\d{6,})$")
_KEPT = re.compile(r"^(?P<behavior>.+)-episode-(?P<episode>\d{6,})\.onnx$")


@dataclass(frozen=True)
class RunPaths:
    root: Path

    @classmethod
    def of(cls, results_dir: Path, run_id: str) -> RunPaths:
        return cls(Path(results_dir) / run_id)

    @classmethod
    def of_checkpoint(cls, checkpoint: Path) -> RunPaths:
        """The run a checkpoint folder (``<run>/checkpoints/episode-NNNNNN``) belongs to."""
        return cls(Path(checkpoint).parent.parent)

    @classmethod
    def holding(cls, file: Path) -> RunPaths | None:
        """The run a file in its folder, in one of its checkpoints or among its kept models
        belongs to, if any."""
        file = Path(file).resolve()
        for candidate in (
            cls(file.parent),
            cls.of_checkpoint(file.parent),
            cls(file.parent.parent),
        ):
            if candidate.config.exists():
                return candidate
        return None

    @property
    def run_id(self) -> str:
        return self.root.name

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

    def model(self, behavior_name: str) -> Path:
        """The policy's ML-Agents model, as ``mlagents-learn`` names it: ``Reacher.onnx`` for
        the behavior ``Reacher?team=0``."""
        return self.root / model_file_name(behavior_name)

    def behavior(self, behavior_name: str) -> Path:
        """The behavior's own folder, as ``mlagents-learn`` has one: ``Reacher/`` (its
        TensorBoard events, and the models ``checkpoint.keep_models`` keeps)."""
        return self.root / behavior_name.split("?", 1)[0]

    def kept_model(self, behavior_name: str, episode: int) -> Path:
        """Where ``checkpoint.keep_models`` keeps the model of episode ``episode``'s checkpoint:
        ``Reacher/Reacher-episode-000050.onnx``."""
        folder = self.behavior(behavior_name)
        return folder / f"{folder.name}-episode-{episode:06d}.onnx"

    def kept_models(self) -> list[tuple[int, Path]]:
        """The models ``checkpoint.keep_models`` kept, ``(episode, path)``, oldest first."""
        found = []
        for path in self.root.glob("*/*-episode-*.onnx"):
            match = _KEPT.match(path.name)
            if match and match["behavior"] == path.parent.name:
                found.append((int(match["episode"]), path))
        return sorted(found)

    @property
    def selection(self) -> Path:
        """Written by ``reacher-select``: the kept models' scores and the one deployed."""
        return self.root / "selection.json"

    @property
    def lock(self) -> Path:
        """Held by the process that runs it (reacher_agent.run.folder.RunLock)."""
        return self.root / ".lock"

    @property
    def trial(self) -> Path:
        """Written by ``reacher-sweep`` when the run, as one of its trials, has finished."""
        return self.root / "trial.json"

    @property
    def logs(self) -> Path:
        """Where a Unity build writes ``Player-<worker-id>.log``."""
        return self.root


class NoSuchTarget(FileNotFoundError):
    """A path a command was given that holds no run, checkpoint or model it can use."""


def model_file_name(behavior_name: str) -> str:
    """``Reacher?team=0`` -> ``Reacher.onnx``."""
    return behavior_name.split("?", 1)[0] + ".onnx"


def checkpoint_name(episode: int) -> str:
    """A checkpoint's folder name: ``episode-000050``."""
    return f"episode-{episode:06d}"


def list_checkpoints(directory: Path) -> list[Path]:
    """Complete checkpoints in ``directory`` (a run's ``checkpoints/``), oldest first."""
    directory = Path(directory)
    if not directory.is_dir():
        return []
    found = [p for p in directory.iterdir() if p.is_dir() and _CHECKPOINT.match(p.name)]
    return sorted(found, key=lambda p: int(_CHECKPOINT.match(p.name).group(1)))


class RunError(RuntimeError):
    """A run that cannot start as asked; the message says what to do instead."""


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
