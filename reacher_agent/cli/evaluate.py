"""``reacher-eval``: a trained policy run deterministically."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from reacher_agent.cli import (
    EVAL_SEED,
    EXIT_FAILED,
    EXIT_OK,
    EXIT_USAGE,
    add_env_arguments,
    env_overrides,
    fail,
    run_entry,
)
from reacher_agent.config import ConfigError, apply_overrides, build_config, read_yaml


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
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="env.KEY=VALUE",
        help="change the environment (repeatable)",
    )
    add_env_arguments(parser)
    return parser


def eval_main(argv: Sequence[str] | None = None) -> int:
    args = eval_parser().parse_args(argv)
    if args.episodes < 1:
        return fail("--episodes must be at least 1", EXIT_USAGE)
    from reacher_agent import stopping

    stop = stopping.install()
    from reacher_agent.checkpoint import CheckpointError, find_checkpoint
    from reacher_agent.onnx_model import ExportError
    from reacher_agent.paths import RunPaths
    from reacher_agent.train import evaluate_checkpoint, evaluate_model
    from unity_env.arms import EnvironmentCrashed, UnityBuildError

    try:
        flags = [f"ddpg.device={args.device}"] if args.device else []
        bad = [o for o in args.overrides if not o.startswith("env.")]
        if bad:
            raise ConfigError(f"reacher-eval only changes the env section, not {bad[0]!r}")
        overrides = [*args.overrides, *env_overrides(args), *flags]
        if args.target.suffix == ".onnx":
            if not args.target.is_file():
                raise FileNotFoundError(f"{args.target} does not exist")
            run = RunPaths.holding(args.target)
            base = read_yaml(run.config) if run is not None else {}
            config = build_config(apply_overrides(base, overrides))
            scores = evaluate_model(config, args.target, args.episodes, args.seed)
            what = f"model {args.target}"
        else:
            checkpoint, run = find_checkpoint(args.target)
            config = build_config(apply_overrides(read_yaml(run.config), overrides))
            scores = evaluate_checkpoint(config, checkpoint, args.episodes, args.seed)
            what = f"checkpoint {checkpoint}"
    except KeyboardInterrupt:
        print(f"{stop.name}: evaluation stopped", file=sys.stderr)
        return stop.exit_code
    except (ConfigError, FileNotFoundError, UnityBuildError) as error:
        return fail(str(error), EXIT_USAGE)
    except (CheckpointError, EnvironmentCrashed, ExportError) as error:
        return fail(str(error), EXIT_FAILED)
    print(what)
    for episode, per_arm in enumerate(scores, start=1):
        arms = " ".join(f"{s:.2f}" for s in per_arm)
        print(f"episode {episode}: mean {per_arm.mean():.2f}  per arm: {arms}")
    print(f"mean over {len(scores)} episodes and {scores.shape[1]} arms: {scores.mean():.2f}")
    return EXIT_OK


def entry() -> None:
    run_entry(eval_main)
