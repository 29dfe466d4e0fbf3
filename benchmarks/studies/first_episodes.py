"""The first episodes of a lever (issue 59): ``reacher-train`` of the default configuration with
the lever's values, for ``--episodes`` episodes on each seed, the records kept.

    python -m benchmarks.studies.first_episodes --lever tau-0.01 --set ddpg.tau=0.01 --seeds 0 1 2
    python -m benchmarks.studies.first_episodes --summary  # every lever's, a line each

"Solved" (the mean of 100 episode scores reaching 30) can come at episode 100 only if the arms
score about 30 by episode 25-30; what a lever does to those episodes is the screen, long before
a trial until solved. Each run: no profiling round before ``--episodes`` (rounds come every 50),
no final round, no sinks but the records; one torch thread (the curve does not depend on the
load, so runs go side by side). Its ``config.yaml`` and ``metrics.jsonl`` are copied to
``--keep/<lever>_seed-<seed>/`` as it finishes.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
from pathlib import Path

from benchmarks.report.first_episodes import first_episodes

BIN = Path(sys.executable).parent
KEEP = ("config.yaml", "metrics.jsonl")


def run(lever: str, seed: int, sets: list[str], args: argparse.Namespace) -> None:
    run_id = f"{lever}_seed-{seed}"
    kept = args.keep / run_id
    if (kept / "metrics.jsonl").exists():
        return
    all_sets = ["train.torch_threads=1", "profiling.final_episodes=0",
                "tensorboard.enabled=false", "checkpoint.every_episodes=1000",
                "train.stop_when_solved=false", *sets]  # fmt: skip
    cmd = [str(BIN / "reacher-train"), "--results-dir", str(args.results), "--run-id", run_id,
           "--rerun", "off", "--seed", str(seed), "--episodes", str(args.episodes), "--force",
           *[x for s in all_sets for x in ("--set", s)]]  # fmt: skip
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    kept.mkdir(parents=True, exist_ok=True)
    for name in KEEP:
        shutil.copyfile(args.results / run_id / name, kept / name)
    print(run_id, json.dumps(first_episodes(kept)), flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--lever", help="the lever's name (the records' folder)")
    parser.add_argument("--set", action="append", default=[], help="the lever's config values")
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--episodes", type=int, default=40)
    parser.add_argument("--results", type=Path, default=Path("results/first-episodes"))
    parser.add_argument("--keep", type=Path, default=Path("benchmarks/study/first-episodes"))
    parser.add_argument("--summary", action="store_true")
    args = parser.parse_args()
    if not args.summary:
        for seed in args.seeds:
            run(args.lever, seed, args.set, args)
        return
    for folder in sorted(args.keep.glob("*_seed-*")):
        print(folder.name, json.dumps(first_episodes(folder)))


if __name__ == "__main__":
    main()
