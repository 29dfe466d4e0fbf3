"""``reacher-eval``: a trained policy run deterministically."""

from __future__ import annotations

import argparse
import itertools
import sys
from collections.abc import Sequence
from pathlib import Path

from reacher_agent.cli import (
    EVAL_SEED,
    EXIT_OK,
    EXIT_USAGE,
    add_env_arguments,
    add_env_set_argument,
    env_overrides,
    env_set_overrides,
    fail,
    report,
    reproducibility_of,
    run_entry,
    set_up_process,
)
from reacher_agent.config import apply_overrides, build_config, read_yaml


def eval_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="reacher-eval",
        description="Run a trained policy deterministically (no noise, no learning).",
    )
    parser.add_argument(
        "target",
        type=Path,
        metavar="RUN_DIR_CHECKPOINT_OR_ONNX",
        help="a run folder (its last checkpoint), a checkpoint folder, or an exported .onnx "
        "model (run by onnxruntime, on its run's environment if it sits in a run folder)",
    )
    parser.add_argument("--episodes", type=int, default=1, help="episodes to run (default: 1)")
    parser.add_argument("--seed", type=int, default=EVAL_SEED, help="environment seed")
    parser.add_argument("--device", help="auto, cpu, cuda or cuda:N")
    parser.add_argument(
        "--json", type=Path, metavar="FILE", help="also write the scores (every row's) as JSON"
    )
    add_env_set_argument(parser)
    add_env_arguments(
        parser,
        env_param_help="an environment parameter, e.g. goal_speed=2 (repeatable); several "
        "values, goal_speed=0.5,1,2,4: a robustness report, a row per combination",
    )
    return parser


def parameter_grid(env_params: list[str]) -> tuple[list[str], list[dict[str, str]]]:
    """``--env-param`` items split into the fixed ones and, from those with several values
    (``goal_speed=0.5,1,2``), every combination of values: the robustness report's rows."""
    fixed, swept = [], {}
    for item in env_params:
        key, sep, value = item.partition("=")
        if sep and key and "," in value:
            swept[key] = [v.strip() for v in value.split(",") if v.strip()]
        else:
            fixed.append(item)
    if not swept:
        return fixed, []
    return fixed, [dict(zip(swept, values, strict=True)) for values in
                   itertools.product(*swept.values())]  # fmt: skip


def eval_main(argv: Sequence[str] | None = None) -> int:
    args = eval_parser().parse_args(argv)
    if args.episodes < 1:
        return fail("--episodes must be at least 1", EXIT_USAGE)
    args.env_params, points = parameter_grid(args.env_params)
    from reacher_agent import stopping

    stop = stopping.install()
    set_up_process(reproducibility_of(args.target))
    from reacher_agent.checkpoint import find_checkpoint
    from reacher_agent.paths import NoSuchTarget, RunPaths
    from reacher_agent.trained import evaluate_checkpoint, evaluate_model

    rows = []
    try:
        flags = [f"ddpg.device={args.device}"] if args.device else []
        env_set = env_set_overrides(args, "reacher-eval")
        overrides = [*env_set, *env_overrides(args), *flags]
        if args.target.suffix == ".onnx":
            if not args.target.is_file():
                raise NoSuchTarget(f"{args.target} does not exist")
            run = RunPaths.holding(args.target)
            base = read_yaml(run.config) if run is not None else {}
            what = f"model {args.target}"

            def scores_at(config):
                return evaluate_model(config, args.target, args.episodes, args.seed)
        else:
            checkpoint, run = find_checkpoint(args.target)
            base = read_yaml(run.config)
            what = f"checkpoint {checkpoint}"

            def scores_at(config):
                return evaluate_checkpoint(config, checkpoint, args.episodes, args.seed)

        configs = [  # every row's configuration checked before the first episode
            build_config(apply_overrides(base, [*overrides, *(f"env.params.{k}={v}"
                                                              for k, v in point.items())]))
            for point in points or [{}]
        ]  # fmt: skip
        for point, config in zip(points or [{}], configs, strict=True):
            rows.append((point, config, scores_at(config)))
    except KeyboardInterrupt:
        print(f"{stop.name}: evaluation stopped", file=sys.stderr)
        return stop.exit_code
    except Exception as error:
        return report(error, "reacher-eval")
    print(what)
    if points:
        print(robustness_table(rows, args.episodes, args.seed))
    else:
        scores = rows[0][2]
        for episode, per_arm in enumerate(scores, start=1):
            arms = " ".join(f"{s:.2f}" for s in per_arm)
            print(f"episode {episode}: mean {per_arm.mean():.2f}  per arm: {arms}")
        print(f"mean over {len(scores)} episodes and {scores.shape[1]} arms: {scores.mean():.2f}")
    if args.json is not None:
        write_json(args.json, what, rows, args.episodes, args.seed)
    return EXIT_OK


def robustness_table(rows, episodes: int, seed: int) -> str:
    """One row per combination of environment parameters: mean and std over the arms and
    episodes (the same episodes, seed and goals, for every row)."""
    keys = list(rows[0][0])
    arms = rows[0][2].shape[1]
    lines = [f"{episodes} episodes x {arms} arms per row (seed {seed}): mean and std over them",
             "  ".join(f"{k:>12}" for k in [*keys, "mean", "std"])]  # fmt: skip
    for point, _, scores in rows:
        cells = [*(point[k] for k in keys), f"{scores.mean():.2f}", f"{scores.std():.2f}"]
        lines.append("  ".join(f"{c:>12}" for c in cells))
    return "\n".join(lines)


def write_json(path: Path, what: str, rows, episodes: int, seed: int) -> None:
    import json

    out = {
        "evaluated": what,
        "episodes": episodes,
        "seed": seed,
        "rows": [
            {
                "env_params": config.env.fixed_params,
                "mean": float(scores.mean()),
                "std": float(scores.std()),
                "episode_means": [float(m) for m in scores.mean(axis=1)],
            }
            for _, config, scores in rows
        ],
    }
    path.write_text(json.dumps(out, indent=1) + "\n")


def entry() -> None:
    run_entry(eval_main)
