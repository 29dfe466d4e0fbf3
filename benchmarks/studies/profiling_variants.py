"""The paper's table for DDPG on the 20-arm stand-in: vanilla, lookback, mixup, three_points.

    python -m benchmarks.studies.profiling_variants --seeds 0 1 2 --every 50 --episodes 150 --jobs 2
    python -m benchmarks.studies.profiling_variants --seeds 0 1 2 --every 10 --episodes 100 --jobs 2
    python -m benchmarks.studies.profiling_variants --summary-only --every 50 --episodes 150 \\
        --plot p.png

Every run is ``reacher-train`` with the default configuration, a fixed episode budget (no stop
when solved) and ``profiling.variant`` / ``profiling.every_episodes`` set. Vanilla runs do no
profiling, so one set of them serves both schedules (a shorter budget reads their first
episodes). With ``--jobs 2`` two runs share the machine, one torch thread each; overheads are
read from each run's own timings (evaluation time against training time), so they stay side by
side. The table is :mod:`reacher_agent.sweeps.study`'s (``reacher-sweep summarize`` prints the same
for a sweep); ``reacher-sweep`` is the tool for new studies.
"""

from __future__ import annotations

import argparse
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from benchmarks.runner import Train
from reacher_agent.sweeps.report import format_table, plot
from reacher_agent.sweeps.study import load_run, summarize_groups

VARIANTS = ("vanilla", "lookback", "mixup", "three_points")


def run_id(variant: str, every: int, seed: int) -> str:
    return f"prof-{variant}-s{seed}" if variant == "vanilla" else f"prof-{variant}-e{every}-s{seed}"


def launch(args: argparse.Namespace, variant: str, seed: int) -> None:
    sets = ["train.stop_when_solved=false", f"profiling.variant={variant}",
            f"profiling.every_episodes={args.every}",
            f"train.torch_threads={1 if args.jobs > 1 else 0}", *args.overrides]  # fmt: skip
    flags = ["--seed", seed, "--episodes", args.episodes, "--force"]
    run = Train(args.results_dir, run_id(variant, args.every, seed), flags, sets)
    print("$", " ".join(run.command()), flush=True)
    run.run()


def summarize(args: argparse.Namespace) -> dict[str, dict]:
    # vanilla is the baseline of every comparison, so it is always read
    variants = ["vanilla", *(v for v in args.variants if v != "vanilla")]
    groups = {
        v: [
            load_run(args.results_dir / run_id(v, args.every, s), args.episodes) for s in args.seeds
        ]
        for v in variants
    }
    return summarize_groups(groups, baseline="vanilla")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--every", type=int, default=50, help="profiling.every_episodes")
    parser.add_argument("--episodes", type=int, default=150, help="the same budget for all")
    parser.add_argument("--jobs", type=int, default=1, help="runs at once (1 thread each if > 1)")
    parser.add_argument("--results-dir", type=Path, default=Path("results/bench-profiling"))
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=VARIANTS)
    parser.add_argument("--set", dest="overrides", action="append", default=[])
    parser.add_argument("--summary-only", action="store_true")
    parser.add_argument("--runs-only", action="store_true", help="train, print no summary")
    parser.add_argument("--plot", type=Path, help="write a PNG of mean +- std curves")
    args = parser.parse_args()

    if not args.summary_only:
        todo = [(v, s) for v in args.variants for s in args.seeds]
        with ThreadPoolExecutor(args.jobs) as pool:
            list(pool.map(lambda vs: launch(args, *vs), todo))
    if args.runs_only:
        return

    table = summarize(args)
    print(f"DDPG, 20-arm stand-in, seeds {args.seeds}, {args.episodes} episodes, "
          f"profiling every {args.every} episodes")  # fmt: skip
    print(format_table(table))
    if args.plot:
        plot(table, args.plot, f"DDPG on the stand-in, profiling every {args.every} episodes")
        print(f"plot: {args.plot}")


if __name__ == "__main__":
    main()
