"""The run folder, the way ``mlagents-learn`` users expect it; the one place that knows its
layout::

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
        trial.json             a sweep's trial, once it has finished (reacher_agent.sweep)
        checkpoints/
            episode-000050/    state.pt + replay.npz (reacher_agent.checkpoint) + Reacher.onnx
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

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
        """Held by the process that runs it (reacher_agent.run.RunLock)."""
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
