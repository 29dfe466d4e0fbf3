"""Command lines: ``reacher-train`` and ``reacher-eval``. Parses arguments, builds a config,
calls into :mod:`reacher_agent.train` or :mod:`reacher_agent.evaluation`; builds nothing else.

Flags follow ``mlagents-learn``. A flag that is not given leaves the configuration's value alone
(the defaults live in the configuration, not in the parser).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from reacher_agent.checkpoint import CheckpointError
from reacher_agent.config import Config, ConfigError, apply_overrides, build_config, read_yaml

EXIT_OK, EXIT_FAILED, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130


def _fail(message: str, code: int) -> int:
    print(f"error: {message}", file=sys.stderr)
    return code


def train_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="reacher-train",
        description="Train decentralized multi-arm DDPG/TD3 on the Reacher (stand-in by default).",
    )
    parser.add_argument(
        "--config",
        type=Path,
        help="YAML config (default: built-in defaults, the same as configs/reacher.yaml)",
    )
    parser.add_argument("--run-id", default="reacher", help="name of the run (default: reacher)")
    parser.add_argument(
        "--results-dir",
        type=Path,
        default=Path("results"),
        help="where runs are kept (default: results)",
    )
    parser.add_argument("--episodes", type=int, help="episode budget (train.episodes)")
    parser.add_argument("--seed", type=int, help="random seed (train.seed)")
    parser.add_argument("--device", help="auto, cpu, cuda or cuda:N (ddpg.device)")
    parser.add_argument(
        "--resume", action="store_true", help="continue the run from its last checkpoint"
    )
    parser.add_argument("--force", action="store_true", help="overwrite the run's previous results")
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="SECTION.KEY=VALUE",
        help="set any config value (repeatable)",
    )
    return parser


def _flag_overrides(args: argparse.Namespace) -> list[str]:
    flags = {"train.episodes": args.episodes, "train.seed": args.seed, "ddpg.device": args.device}
    return [f"{key}={value}" for key, value in flags.items() if value is not None]


def resolve_train_config(args: argparse.Namespace) -> Config:
    """The config a run uses: a resumed run starts from its saved ``config.yaml``."""
    if args.resume:
        saved = args.results_dir / args.run_id / "config.yaml"
        base = read_yaml(saved) if saved.exists() else {}
        if args.config is not None:
            print(
                f"note: --resume uses {saved}; --config {args.config} is ignored", file=sys.stderr
            )
    else:
        base = read_yaml(args.config) if args.config is not None else {}
    return build_config(apply_overrides(base, [*args.overrides, *_flag_overrides(args)]))


def train_main(argv: Sequence[str] | None = None) -> int:
    args = train_parser().parse_args(argv)
    from reacher_agent.train import RunError, prepare_run, train  # torch loads here, not for --help

    try:
        config = resolve_train_config(args)
        paths = prepare_run(args.results_dir, args.run_id, args.resume, args.force)
    except (ConfigError, RunError) as error:
        return _fail(str(error), EXIT_USAGE)
    print(f"run {args.run_id!r}: results in {paths.root}", file=sys.stderr)
    try:
        summary = train(config, paths, resume=args.resume)
    except CheckpointError as error:
        return _fail(str(error), EXIT_FAILED)
    except RunError as error:
        return _fail(str(error), EXIT_USAGE)
    solved = (
        f"solved at episode {summary.solved_episode}"
        if summary.solved_episode is not None
        else "not solved"
    )
    print(
        f"{summary.episodes} episodes, {solved}. Results in {paths.root}: config.yaml, "
        f"metrics.jsonl, checkpoints/ (last: {summary.last_checkpoint.name})",
        file=sys.stderr,
    )
    return EXIT_INTERRUPTED if summary.interrupted else EXIT_OK


def eval_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="reacher-eval",
        description="Run a trained policy deterministically (no noise, no learning).",
    )
    parser.add_argument(
        "target",
        type=Path,
        metavar="RUN_DIR_OR_CHECKPOINT",
        help="a run folder (its last checkpoint) or a checkpoint folder",
    )
    parser.add_argument("--episodes", type=int, default=1, help="episodes to run (default: 1)")
    parser.add_argument("--seed", type=int, default=12345, help="environment seed")
    parser.add_argument("--device", help="auto, cpu, cuda or cuda:N")
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="env.KEY=VALUE",
        help="change the environment (repeatable)",
    )
    return parser


def eval_main(argv: Sequence[str] | None = None) -> int:
    args = eval_parser().parse_args(argv)
    from reacher_agent.evaluation import evaluate_checkpoint, find_checkpoint

    if args.episodes < 1:
        return _fail("--episodes must be at least 1", EXIT_USAGE)
    try:
        checkpoint, config_path = find_checkpoint(args.target)
        flags = [f"ddpg.device={args.device}"] if args.device else []
        bad = [o for o in args.overrides if not o.startswith("env.")]
        if bad:
            raise ConfigError(f"reacher-eval only changes the env section, not {bad[0]!r}")
        config = build_config(apply_overrides(read_yaml(config_path), [*args.overrides, *flags]))
        scores = evaluate_checkpoint(config, checkpoint, args.episodes, args.seed)
    except (ConfigError, FileNotFoundError) as error:
        return _fail(str(error), EXIT_USAGE)
    except CheckpointError as error:
        return _fail(str(error), EXIT_FAILED)
    print(f"checkpoint {checkpoint}")
    for episode, per_arm in enumerate(scores, start=1):
        arms = " ".join(f"{s:.2f}" for s in per_arm)
        print(f"episode {episode}: mean {per_arm.mean():.2f}  per arm: {arms}")
    print(f"mean over {len(scores)} episodes and {scores.shape[1]} arms: {scores.mean():.2f}")
    return EXIT_OK


def _entry(main) -> None:
    sys.exit(main())


def train_entry() -> None:
    _entry(train_main)


def eval_entry() -> None:
    _entry(eval_main)
