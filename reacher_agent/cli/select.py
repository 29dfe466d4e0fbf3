"""``reacher-select``: a run's saved models scored, the best deployed."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from reacher_agent.cli import (
    EVAL_SEED,
    EXIT_OK,
    add_env_arguments,
    add_env_set_argument,
    env_overrides,
    env_set_overrides,
    report,
    reproducibility_of,
    run_entry,
    set_up_process,
)
from reacher_agent.config import ConfigError, apply_overrides, build_config, read_run_config


def select_parser() -> argparse.ArgumentParser:
    from reacher_agent.deploy.selection import SELECT_EPISODES, SELECT_SEED  # no heavy imports

    parser = argparse.ArgumentParser(
        prog="reacher-select",
        description="Score a run's saved policies (checkpoint.keep_models keeps every "
        "checkpoint's; the last checkpoints' count too) on the same deterministic episodes, "
        "and deploy the best as the run's Reacher.onnx; selection.json keeps every score.",
    )
    parser.add_argument("run", type=Path, metavar="RUN_DIR", help="a run folder")
    parser.add_argument(
        "--episodes",
        type=int,
        default=SELECT_EPISODES,
        help=f"episodes of all the arms per model (default: {SELECT_EPISODES})",
    )
    parser.add_argument(
        "--seed",
        type=int,
        default=SELECT_SEED,
        help=f"environment seed (default: {SELECT_SEED}; reacher-eval's default, {EVAL_SEED}, "
        "then judges the choice on other goals)",
    )
    parser.add_argument(
        "--every", type=int, help="only the models of episodes that are multiples of this"
    )
    parser.add_argument(
        "--dry-run", action="store_true", help="print the scores; leave Reacher.onnx as it is"
    )
    add_env_set_argument(parser)
    add_env_arguments(parser)
    return parser


def select_main(argv: Sequence[str] | None = None) -> int:
    args = select_parser().parse_args(argv)
    from reacher_agent.host import stopping

    stop = stopping.install()
    set_up_process(reproducibility_of(args.run))
    from reacher_agent.deploy import selection
    from reacher_agent.deploy.policies import evaluate_models
    from reacher_agent.run.folder import RunPaths, held_by

    run = RunPaths(args.run)
    try:
        if args.episodes < 1 or (args.every is not None and args.every < 1):
            raise ConfigError("--episodes and --every must be at least 1")
        if not run.config.is_file():
            raise ConfigError(f"{args.run} is not a run folder (it has no config.yaml)")
        env_set = env_set_overrides(args, "reacher-select")
        holder = held_by(run)
        if holder is not None and not args.dry_run:
            raise ConfigError(
                f"{run.root} is still training (process {holder}), and will write its own "
                "Reacher.onnx when it ends: select after that, or score with --dry-run"
            )
        config = build_config(
            apply_overrides(read_run_config(run.config), [*env_set, *env_overrides(args)])
        )
        saved = selection.saved_models(run, args.every)
        if not saved:
            every = f" at multiples of {args.every} episodes" if args.every else ""
            raise selection.SelectionError(
                f"{run.root} has no saved model{every}: train it with "
                "--set checkpoint.keep_models=true to keep every checkpoint's"
            )
        print(f"scoring {len(saved)} models of {run.root}, {args.episodes} episodes each "
              f"(seed {args.seed})", file=sys.stderr)  # fmt: skip

        def score(models: list[Path]) -> list[float]:
            means = evaluate_models(config, models, args.episodes, args.seed)
            return [float(m.mean()) for m in means]

        chosen = selection.select(saved, score)
    except KeyboardInterrupt:
        print(f"{stop.name}: selection stopped; Reacher.onnx is unchanged", file=sys.stderr)
        return stop.exit_code
    except Exception as error:
        return report(error, "reacher-select")
    print(selection.format_table(chosen))
    best = f"episode {chosen.best.episode} ({chosen.best_score:.2f})"
    if args.dry_run:
        print(f"best: {best}; nothing written (--dry-run)")
        return EXIT_OK
    settings = {"episodes": args.episodes, "seed": args.seed, "every": args.every}
    target = selection.deploy(run, chosen, settings)
    print(
        f"deployed {target}: the model of {best}; scores in {run.selection}. This score is the "
        f"best of {len(saved)}: judge it on other goals with reacher-eval {target} --episodes 5"
    )
    return EXIT_OK


def entry() -> None:
    run_entry(select_main)
