"""``reacher-eval``'s work: a checkpoint's policy, or an exported model, scored deterministically
on the same episodes of one environment, or of several (a robustness report: a row for each
combination of ``--env-param`` values); the report as text and JSON."""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np

from reacher_agent.config import Config, apply_overrides, build_config, read_run_config
from reacher_agent.deploy.policies import evaluate_checkpoint, evaluate_model
from reacher_agent.run.checkpoint import find_checkpoint
from reacher_agent.run.folder import NoSuchTarget, RunPaths


class Row(NamedTuple):
    point: dict[str, str]  # this row's values of the parameters that vary, as given
    config: Config
    scores: np.ndarray  # [episodes, n_arms]


def score(
    target: Path,
    overrides: Sequence[str],
    points: Sequence[dict[str, str]],
    episodes: int,
    seed: int,
) -> tuple[str, list[Row]]:
    """What ``target`` is (a run or checkpoint folder: its last or that checkpoint; an ``.onnx``
    model, on its run's environment if it sits in one), and a row for each of ``points`` (one
    row for none), each on ``episodes`` episodes seeded from ``seed``. Every row's configuration
    is checked before the first episode."""
    scores_at: Callable[[Config], np.ndarray]
    if target.suffix == ".onnx":
        if not target.is_file():
            raise NoSuchTarget(f"{target} does not exist")
        run = RunPaths.holding(target)
        base = read_run_config(run.config) if run is not None else {}
        what = f"model {target}"

        def scores_at(config: Config) -> np.ndarray:
            return evaluate_model(config, target, episodes, seed)
    else:
        checkpoint, run = find_checkpoint(target)
        base = read_run_config(run.config)
        what = f"checkpoint {checkpoint}"

        def scores_at(config: Config) -> np.ndarray:
            return evaluate_checkpoint(config, checkpoint, episodes, seed)

    rows = [dict(point) for point in points] or [{}]
    configs = [
        build_config(apply_overrides(base, [*overrides, *(f"env.params.{k}={v}"
                                                          for k, v in point.items())]))
        for point in rows
    ]  # fmt: skip
    return what, [Row(p, c, scores_at(c)) for p, c in zip(rows, configs, strict=True)]


def format_report(what: str, rows: Sequence[Row], episodes: int, seed: int) -> str:
    """One environment: each episode's mean and per-arm scores, then the mean. Several: a row
    per combination of parameters, with the mean and std over the arms and episodes (the same
    episodes, seed and goals, for every row)."""
    lines = [what]
    if len(rows) == 1 and not rows[0].point:
        scores = rows[0].scores
        for episode, per_arm in enumerate(scores, start=1):
            arms = " ".join(f"{s:.2f}" for s in per_arm)
            lines.append(f"episode {episode}: mean {per_arm.mean():.2f}  per arm: {arms}")
        lines.append(f"mean over {len(scores)} episodes and {scores.shape[1]} arms: "
                     f"{scores.mean():.2f}")  # fmt: skip
        return "\n".join(lines)
    keys = list(rows[0].point)
    arms = rows[0].scores.shape[1]
    lines += [f"{episodes} episodes x {arms} arms per row (seed {seed}): mean and std over them",
              "  ".join(f"{k:>12}" for k in [*keys, "mean", "std"])]  # fmt: skip
    for row in rows:
        cells = [*(row.point[k] for k in keys), f"{row.scores.mean():.2f}",
                 f"{row.scores.std():.2f}"]  # fmt: skip
        lines.append("  ".join(f"{c:>12}" for c in cells))
    return "\n".join(lines)


def write_json(path: Path, what: str, rows: Sequence[Row], episodes: int, seed: int) -> None:
    """Every row's parameters (all of them), mean, std and each episode's mean."""
    out = {
        "evaluated": what,
        "episodes": episodes,
        "seed": seed,
        "rows": [
            {
                "env_params": row.config.env.fixed_params,
                "mean": float(row.scores.mean()),
                "std": float(row.scores.std()),
                "episode_means": [float(m) for m in row.scores.mean(axis=1)],
            }
            for row in rows
        ],
    }
    path.write_text(json.dumps(out, indent=1) + "\n")
