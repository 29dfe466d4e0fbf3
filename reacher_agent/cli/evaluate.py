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
    parser.add_argument(
        "--seed",
        type=int,
        default=EVAL_SEED,
        help="environment seed: on the stand-in, episode e is seeded with SEED + e; a Unity "
        "build is launched with it (it takes one seed, at launch)",
    )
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
    from reacher_agent.host import stopping

    stop = stopping.install()
    set_up_process(reproducibility_of(args.target))
    from reacher_agent.deploy import robustness

    try:
        flags = [f"ddpg.device={args.device}"] if args.device else []
        overrides = [*env_set_overrides(args, "reacher-eval"), *env_overrides(args), *flags]
        what, rows = robustness.score(args.target, overrides, points, args.episodes, args.seed)
    except KeyboardInterrupt:
        print(f"{stop.name}: evaluation stopped", file=sys.stderr)
        return stop.exit_code
    except Exception as error:
        return report(error, "reacher-eval")
    print(robustness.format_report(what, rows, args.episodes, args.seed))
    if args.json is not None:
        robustness.write_json(args.json, what, rows, args.episodes, args.seed)
    return EXIT_OK


def entry() -> None:
    run_entry(eval_main)
