"""``reacher-sweep``: a grid of runs on Ray, and ``reacher-sweep summarize``: its table."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from reacher_agent.cli import EXIT_OK, EXIT_USAGE, fail, report, run_entry
from reacher_agent.config import ConfigError


def sweep_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="reacher-sweep",
        description="Run a grid of reacher-train runs on Ray (a local instance by default), or "
        "summarize one: reacher-sweep summarize RESULTS_DIR.",
    )
    parser.add_argument("sweep_file", type=Path, metavar="SWEEP.yaml", help="the sweep file")
    parser.add_argument(
        "--results-dir",
        type=Path,
        default=Path("results"),
        help="trials go to <results-dir>/<sweep name>/<trial>/ (default: results)",
    )
    parser.add_argument(
        "--address",
        help="an existing Ray cluster (ray start --head ...), e.g. 10.0.0.5:6379; "
        "default: a local Ray instance",
    )
    return parser


def summarize_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="reacher-sweep summarize",
        description="The paper's table (and a long run's figures) from a sweep's results.",
    )
    parser.add_argument(
        "results",
        type=Path,
        nargs="+",
        metavar="RESULTS_DIR",
        help="results/<sweep name>; several: one table of their trials (a study's settings run "
        "as sweeps of their own), paired by seed",
    )
    parser.add_argument(
        "--against",
        action="append",
        default=[],
        metavar="GROUP",
        help="also compare every group with this one, paired by seed, as with vanilla "
        "(e.g. 'variant=three_points'; repeatable)",
    )
    parser.add_argument("--episodes", type=int, help="read only the first N episodes of each")
    parser.add_argument("--plot", type=Path, metavar="PNG", help="write the curves' plot")
    parser.add_argument("--title", default=None, help="the plot's title")
    parser.add_argument("--json", type=Path, metavar="FILE", help="write the table as JSON")
    parser.add_argument("--per-seed", action="store_true", help="also a row per run (Markdown)")
    parser.add_argument(
        "--rounds", action="store_true", help="also a row per profiling round (Markdown)"
    )
    return parser


def sweep_main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["summarize"]:
        return summarize_main(argv[1:])
    args = sweep_parser().parse_args(argv)
    from reacher_agent.host import stopping
    from reacher_agent.sweeps.scheduler import run_sweep

    stop = stopping.install()  # the running trials save a checkpoint and stop
    try:
        return run_sweep(args.sweep_file, args.results_dir, args.address)
    except KeyboardInterrupt:
        return stop.exit_code
    except Exception as error:
        return report(error, "reacher-sweep")


def summarize_main(argv: Sequence[str]) -> int:
    args = summarize_parser().parse_args(argv)
    for folder in args.results:
        if not folder.is_dir():
            return fail(f"{folder} is not a folder", EXIT_USAGE)
    import json

    from reacher_agent.sweeps.report import format_rounds, format_seeds, format_table, plot
    from reacher_agent.sweeps.study import summarize, unfinished_trials

    try:
        table = summarize(args.results, args.episodes, args.against)
    except (ValueError, ConfigError) as error:
        return fail(str(error), EXIT_USAGE)
    print(format_table(table))
    left_out = [name for folder in args.results for name in unfinished_trials(folder)]
    if left_out:
        print(f"left out, not finished yet: {', '.join(left_out)}")
    if args.per_seed:
        print(format_seeds(table))
    if args.rounds:
        print(format_rounds(table))
    if args.plot:
        names = " + ".join(folder.name for folder in args.results)
        plot(table, args.plot, args.title or f"{names}: mean +- std over seeds")
        print(f"plot: {args.plot}")
    if args.json:
        plain = {
            k: {key: v for key, v in row.items() if key != "curves"} for k, row in table.items()
        }
        args.json.write_text(json.dumps(plain, indent=1))
    return EXIT_OK


def entry() -> None:
    run_entry(sweep_main)
