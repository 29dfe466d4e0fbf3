"""``reacher-select``: deploy the best of a run's saved policies as its ``Reacher.onnx``.

A run ends with the policy it ends with; a run with ``checkpoint.keep_models`` also keeps every
checkpoint's model (``Reacher/Reacher-episode-000050.onnx``, ...). Selection scores each of
them deterministically, through onnxruntime as Unity would run it, on the same evaluation
episodes (the same goals for every model), and copies the best over the run's ``Reacher.onnx``;
``selection.json`` keeps every score. The last checkpoints' own models count too, so a run
that kept none can still choose among its last ``checkpoint.keep_last``.

The score of the chosen model is the best of several noisy scores, so it flatters the model:
judge it with ``reacher-eval`` on other episodes (its default seed differs from selection's).
"""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import NamedTuple

from reacher_agent.run.folder import RunPaths, list_checkpoints

SELECT_SEED = 777  # the environment seeds of selection's episodes: SELECT_SEED + episode
SELECT_EPISODES = 5  # episodes of all the arms per model


class SelectionError(RuntimeError):
    """A run that cannot be selected from; the message says what to do."""


class Saved(NamedTuple):
    """A saved policy of a run: the checkpoint episode it is from, and its model file."""

    episode: int
    model: Path


class Selection(NamedTuple):
    scored: list[tuple[Saved, float]]  # every candidate and its mean score, oldest first
    best: Saved
    best_score: float


def saved_models(run: RunPaths, every: int | None = None) -> list[Saved]:
    """The run's kept models and its checkpoints' (one per episode, the kept one first),
    oldest first; with ``every``, only those of episodes that are multiples of it."""
    found = dict(run.kept_models())
    for checkpoint in list_checkpoints(run.checkpoints):
        episode = int(checkpoint.name.rsplit("-", 1)[1])
        models = sorted(checkpoint.glob("*.onnx"))
        if models and episode not in found:
            found[episode] = models[0]
    return [Saved(e, m) for e, m in sorted(found.items()) if every is None or e % every == 0]


def select(saved: Sequence[Saved], score: Callable[[list[Path]], list[float]]) -> Selection:
    """Score every saved model (``score`` maps model files to their mean scores, on the same
    episodes) and pick the best; of equal scores, the earliest."""
    if not saved:
        raise SelectionError("no saved model to select from")
    scores = score([s.model for s in saved])
    best = max(range(len(saved)), key=scores.__getitem__)  # max keeps the first of equals
    return Selection(list(zip(saved, scores, strict=True)), saved[best], scores[best])


def deployed_path(run: RunPaths, model: Path) -> Path:
    """Where the run's deployed model lives (``Reacher.onnx``), for one of its saved models."""
    kept = dict((p, e) for e, p in run.kept_models())
    name = f"{model.parent.name}.onnx" if model in kept else model.name
    return run.root / name


def deploy(run: RunPaths, selection: Selection, settings: dict) -> Path:
    """Copy the chosen model over the run's deployed model and record the selection."""
    target = deployed_path(run, selection.best.model)
    partial = target.with_name(target.name + ".partial")
    shutil.copyfile(selection.best.model, partial)
    os.replace(partial, target)
    record = {
        **settings,
        "scores": {str(s.episode): round(score, 4) for s, score in selection.scored},
        "selected_episode": selection.best.episode,
        "selected_score": round(selection.best_score, 4),
        "selected_model": str(selection.best.model.relative_to(run.root)),
        "deployed": target.name,
    }
    run.selection.write_text(json.dumps(record, indent=1) + "\n")
    return target


def format_table(selection: Selection) -> str:
    lines = ["episode   score  model"]
    for saved, score in selection.scored:
        mark = "  <- best" if saved == selection.best else ""
        lines.append(f"{saved.episode:7d}  {score:6.2f}  {saved.model.name}{mark}")
    return "\n".join(lines)
