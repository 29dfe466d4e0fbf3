"""The run folder, the way ``mlagents-learn`` users expect it; the one place that knows its
layout::

    results/<run-id>/
        config.yaml            the fully resolved configuration
        metrics.jsonl          one JSON object per line (episode, profiling, solved, ...)
        <run-id>.rrd           the Rerun recording
        Reacher.onnx           the policy as an ML-Agents model (named after the behavior)
        Player-<worker>.log    a Unity build's log
        trial.json             a sweep's trial, once it has finished (reacher_agent.sweep)
        checkpoints/
            episode-000050/    state.pt + replay.npz (reacher_agent.checkpoint) + Reacher.onnx
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path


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
        """The run a file in its folder or in one of its checkpoints belongs to, if any."""
        file = Path(file).resolve()
        for candidate in (cls(file.parent), cls.of_checkpoint(file.parent)):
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


def model_file_name(behavior_name: str) -> str:
    """``Reacher?team=0`` -> ``Reacher.onnx``."""
    return behavior_name.split("?", 1)[0] + ".onnx"
