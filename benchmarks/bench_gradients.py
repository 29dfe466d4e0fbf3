"""What the hand-written gradients save of a learning episode (issue 48's rule: they stay only if
they save 5% or more of one, measured side by side): default runs built in this process
(``reacher_agent.training.wiring.build_run``), one with ``Learner.update`` as it is, one with
the same update taken by autograd (``reacher_agent.ddpg.autograd.autograd_update``, the same
bits), alternating, ``--rounds`` times.

    python benchmarks/bench_gradients.py                         # today's default
    python benchmarks/bench_gradients.py --settings 4x1-b256-h256x128-n3 4x1-b256-h128x128-n3

Each measurement is ``--episodes`` learning episodes after the one-episode warm-up, on one torch
thread, no profiling, no sinks (a setting is ``update_budget.py``'s). It prints each setting's
median learning episode both ways, and the hand-written path's saving as a share of autograd's.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
from pathlib import Path

from reacher_agent.training import cpu_paths

if __name__ == "__main__":  # the program chooses the code paths, before torch loads
    cpu_paths.choose("machine")

from update_budget import overrides  # this folder's study script: the settings

from reacher_agent.cli import set_up_torch_for_training
from reacher_agent.config import apply_overrides, build_config
from reacher_agent.ddpg.autograd import autograd_update
from reacher_agent.ddpg.learner import Learner
from reacher_agent.metrics.jsonl import read_records
from reacher_agent.training import wiring
from reacher_agent.training.folder import RunPaths

QUIET = ["profiling.variant=vanilla", "tensorboard.enabled=false", "rerun.mode=off",
         "checkpoint.every_episodes=1000", "profiling.final_episodes=0",
         "train.torch_threads=1", "train.pipeline=false"]  # fmt: skip


class _Silent:
    def write(self, record) -> None:
        pass

    def close(self) -> None:
        pass


def learning_episodes(folder: Path, setting: str, by_autograd: bool, episodes: int) -> list[float]:
    config = build_config(apply_overrides({}, [*overrides(setting), *QUIET,
                                               f"train.episodes={episodes + 1}"]))  # fmt: skip
    paths = RunPaths(folder / f"{setting}-{'autograd' if by_autograd else 'by-hand'}")
    paths.root.mkdir(parents=True, exist_ok=True)
    for old in (paths.metrics, paths.config):
        old.unlink(missing_ok=True)
    original = Learner.update
    if by_autograd:
        Learner.update = autograd_update
    try:
        with wiring.build_run(config, paths, console=_Silent()) as run:
            run.train()
    finally:
        Learner.update = original
    return [r["episode_time"] for r in read_records(paths.metrics, "episode")[1:]]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--settings", nargs="+", default=["4x1-b256"])
    parser.add_argument("--episodes", type=int, default=3)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    set_up_torch_for_training()  # as reacher-train runs
    times: dict[tuple[str, bool], list[float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(args.rounds):
            for setting in args.settings:
                for by_autograd in (False, True):
                    times.setdefault((setting, by_autograd), []).extend(
                        learning_episodes(Path(tmp), setting, by_autograd, args.episodes)
                    )
    print(f"median learning episode (s), {args.rounds} x {args.episodes} each, alternating")
    for setting in args.settings:
        hand = statistics.median(times[setting, False])
        auto = statistics.median(times[setting, True])
        print(f"{setting:28s} by hand {hand:6.2f}   autograd {auto:6.2f}   saved "
              f"{100 * (auto - hand) / auto:5.1f}% of autograd's")  # fmt: skip
    sys.stdout.flush()


if __name__ == "__main__":
    main()
