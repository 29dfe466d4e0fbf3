"""Learning episodes of each update schedule of issue 36, and how the second core serves it
best: two torch threads, or one thread with the environment stepping beside it (pipelining).

    python -m benchmarks.timings.bench_learning_episodes  # as recorded in docs/benchmarks
    python -m benchmarks.timings.bench_learning_episodes --settings 1x1 4x1 --episodes 3 --rounds 3

Each measurement is a ``reacher-train`` of the default configuration with the setting's
``ddpg.update_every``, ``ddpg.gradient_steps`` (and batch: ``4x1-b256``), no profiling rounds
and no sinks, ``--episodes`` learning episodes after the one-episode warm-up, in each mode:

- ``1 thread``: ``train.torch_threads=1``, the environment in the learner's process;
- ``2 threads``: ``train.torch_threads=2``;
- ``pipelined``: one thread, ``train.pipeline=true`` (the stand-in in a process of its own,
  stepping while the learner learns).

Settings and modes alternate, ``--rounds`` times, so that drift on a shared machine cancels. It
prints the median learning episode (every episode after the warm-up) of each, in seconds, and
where it goes: the medians of the episode records' ``time`` (learning: storing the transitions
and the updates; the environment's steps; acting), which do not add up to the episode exactly
(each is its own median, and the loop's own bookkeeping is in none of them). The
study (``benchmarks/studies/trials.py``) gives each setting's solved episode; its wall clock to
solve is about the solved episode times this figure, plus the rounds.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
from pathlib import Path

from benchmarks.runner import Train, setting_values

MODES = {
    "1 thread": ["train.torch_threads=1", "train.pipeline=false"],
    "2 threads": ["train.torch_threads=2", "train.pipeline=false"],
    "pipelined": ["train.torch_threads=1", "train.pipeline=true"],
}


def learning_episodes(folder: Path, setting: str, mode: str, episodes: int) -> list[dict]:
    """The episode records after the warm-up of one run of ``setting`` in ``mode``."""
    sets = [*setting_values(setting), *MODES[mode], "profiling.variant=vanilla",
            "tensorboard.enabled=false", "checkpoint.every_episodes=1000"]  # fmt: skip
    flags = ["--force", "--rerun", "off", "--episodes", episodes + 1]
    run = Train(folder, f"{setting}-{mode.replace(' ', '-')}", flags, sets)
    run.run()
    return run.records("episode")[1:]  # after the warm-up


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    settings = ["1x1", "2x1", "4x1", "8x1", "20x10", "20x5", "4x1-b256"]
    parser.add_argument("--settings", nargs="+", default=settings)
    parser.add_argument("--modes", nargs="+", default=list(MODES), choices=list(MODES))
    parser.add_argument("--episodes", type=int, default=2, help="learning episodes of each run")
    parser.add_argument("--rounds", type=int, default=2)
    args = parser.parse_args()
    times: dict[tuple[str, str], list[dict]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for round_ in range(args.rounds):
            for setting in args.settings:
                for mode in args.modes:
                    records = learning_episodes(Path(tmp), setting, mode, args.episodes)
                    times.setdefault((setting, mode), []).extend(records)
                    episodes = " ".join(f"{r['episode_time']:.2f}" for r in records)
                    print(f"round {round_ + 1} {setting:9s} {mode:9s} {episodes}", flush=True)
    print(f"\nmedian learning episode (s), {args.episodes} a run, {args.rounds} rounds:")
    print("| setting | " + " | ".join(args.modes) + " | best |")
    print("|---" * (len(args.modes) + 2) + "|")
    for setting in args.settings:
        medians = {mode: median(times[setting, mode], "episode_time") for mode in args.modes}
        best = min(medians, key=medians.get)
        print(f"| {setting} | " + " | ".join(f"{medians[m]:.2f}" for m in args.modes)
              + f" | {best} |")  # fmt: skip
    print("\nwhere it goes, medians (s): learning, environment, acting")
    print("| setting | " + " | ".join(args.modes) + " |")
    print("|---" * (len(args.modes) + 1) + "|")
    for setting in args.settings:
        parts = []
        for mode in args.modes:
            split = (median(times[setting, mode], "time", part) for part in ("learn", "env", "act"))
            parts.append(" + ".join(f"{seconds:.2f}" for seconds in split))
        print(f"| {setting} | " + " | ".join(parts) + " |")


def median(records: list[dict], key: str, part: str | None = None) -> float:
    """The median of each record's ``key`` (of ``record[key][part]`` with ``part``)."""
    return statistics.median(r[key] if part is None else r[key][part] for r in records)


if __name__ == "__main__":
    main()
