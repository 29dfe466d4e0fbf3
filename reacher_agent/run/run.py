"""One training run, once built: :func:`reacher_agent.run.wiring.build_run` makes it from a
configuration and a run folder; :meth:`Run.train` runs the trainer and deploys the policy it
ends with; :meth:`Run.close` closes what it opened (the environment first)::

    with build_run(config, paths, resume=True) as run:
        summary = run.train()
"""

from __future__ import annotations

import os
import shutil
from dataclasses import dataclass
from pathlib import Path

from reacher_agent.metrics import Sinks
from reacher_agent.run.folder import RunPaths
from reacher_agent.training.trainer import Trainer, TrainSummary
from unity_env.arms import ArmsEnv


@dataclass
class Run:
    """A built run: its trainer, the environment and sinks it owns, its folder, and its model
    (``Reacher.onnx``: what it deploys)."""

    trainer: Trainer
    env: ArmsEnv
    sinks: Sinks
    paths: RunPaths
    model: Path

    def train(self) -> TrainSummary:
        """Train until the budget (or solved); a run whose final round did not deploy (it was
        stopped, or has none) deploys the policy of its last checkpoint."""
        summary = self.trainer.run()
        if summary.final is None:
            copy_atomically(summary.last_checkpoint / self.model.name, self.model)
            self.paths.selection.unlink(missing_ok=True)  # what reacher-select chose is replaced
        return summary

    def close(self) -> None:
        try:
            self.env.close()  # first: a build is never left running, whatever the sinks do
        finally:
            self.sinks.close()

    def __enter__(self) -> Run:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def copy_atomically(source: Path, target: Path) -> None:
    partial = target.with_name(target.name + ".partial")
    shutil.copyfile(source, partial)
    os.replace(partial, target)
