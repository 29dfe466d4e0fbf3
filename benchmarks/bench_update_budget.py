"""Learning episodes of each update schedule of issue 36, and how the second core serves it
best: two torch threads, or one thread with the environment stepping beside it (pipelining).

    python benchmarks/bench_update_budget.py                     # as recorded in docs/benchmarks
    python benchmarks/bench_update_budget.py --settings 1x1 4x1 --episodes 3 --rounds 3

Each measurement is a ``reacher-train`` of the default configuration with the setting's
``ddpg.update_every``, ``ddpg.gradient_steps`` (and batch: ``4x1-b256``), no profiling rounds
and no sinks, ``--episodes`` learning episodes after the one-episode warm-up, in each mode:

- ``1 thread``: ``train.torch_threads=1``, the environment in the learner's process;
- ``2 threads``: ``train.torch_threads=2``;
- ``pipelined``: one thread, ``train.pipeline=true`` (the stand-in in a process of its own,
  stepping while the learner learns).

Settings and modes alternate, ``--rounds`` times, so that drift on a shared machine cancels. It
prints the median learning episode (every episode after the warm-up) of each, in seconds. The
study (``benchmarks/update_budget.py``) gives each setting's solved episode; its wall clock to
solve is about the solved episode times this figure, plus the rounds.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from update_budget import overrides  # this folder's study script: the settings' flags

from reacher_agent.metrics.jsonl import read_records

BIN = Path(sys.executable).parent
MODES = {
    "1 thread": ["train.torch_threads=1", "train.pipeline=false"],
    "2 threads": ["train.torch_threads=2", "train.pipeline=false"],
    "pipelined": ["train.torch_threads=1", "train.pipeline=true"],
}


def learning_episodes(folder: Path, setting: str, mode: str, episodes: int) -> list[float]:
    sets = [*overrides(setting), *MODES[mode], "profiling.variant=vanilla",
            "tensorboard.enabled=false", "checkpoint.every_episodes=1000"]  # fmt: skip
    run_id = f"{setting}-{mode.replace(' ', '-')}"
    cmd = [str(BIN / "reacher-train"), "--results-dir", str(folder), "--run-id", run_id,
           "--force", "--rerun", "off", "--episodes", str(episodes + 1),
           *[x for s in sets for x in ("--set", s)]]  # fmt: skip
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    records = read_records(folder / run_id / "metrics.jsonl", "episode")
    return [r["episode_time"] for r in records[1:]]  # after the warm-up


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    settings = ["1x1", "2x1", "4x1", "8x1", "20x10", "20x5", "4x1-b256"]
    parser.add_argument("--settings", nargs="+", default=settings)
    parser.add_argument("--modes", nargs="+", default=list(MODES), choices=list(MODES))
    parser.add_argument("--episodes", type=int, default=2, help="learning episodes of each run")
    parser.add_argument("--rounds", type=int, default=2)
    args = parser.parse_args()
    times: dict[tuple[str, str], list[float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for round_ in range(args.rounds):
            for setting in args.settings:
                for mode in args.modes:
                    t = learning_episodes(Path(tmp), setting, mode, args.episodes)
                    times.setdefault((setting, mode), []).extend(t)
                    print(f"round {round_ + 1} {setting:9s} {mode:9s} "
                          + " ".join(f"{x:.2f}" for x in t), flush=True)  # fmt: skip
    print(f"\nmedian learning episode (s), {args.episodes} a run, {args.rounds} rounds:")
    print("| setting | " + " | ".join(args.modes) + " | best |")
    print("|---" * (len(args.modes) + 2) + "|")
    for setting in args.settings:
        medians = {mode: statistics.median(times[setting, mode]) for mode in args.modes}
        best = min(medians, key=medians.get)
        print(f"| {setting} | " + " | ".join(f"{medians[m]:.2f}" for m in args.modes)
              + f" | {best} |")  # fmt: skip


if __name__ == "__main__":
    main()
