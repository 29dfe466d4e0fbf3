"""What the hand-written gradients save of a learning episode (issue 48's rule: they stay only if
they save 5% or more of one, measured side by side): one default run of each setting built in
this process (``reacher_agent.training.wiring.build_run``), whose episodes alternate between
``Learner.update`` as it is and the same update taken by autograd
(``reacher_agent.ddpg.autograd.autograd_update``). The two give the same bits, so the run's
curve is the same either way and every episode does the same work: side by side within one
run, the machine's drift falls on both alike.

    python benchmarks/bench_gradients.py                         # today's default
    python benchmarks/bench_gradients.py --settings 4x1-b256-h256x128-n3 4x1-b256-h128x128-n3

``--episodes`` learning episodes each way after a two-episode warm-up, on one torch thread, no
profiling, no sinks (a setting is ``update_budget.py``'s). It prints each setting's median
learning episode and the learner's part of it both ways, and the hand-written path's saving as a
share of autograd's.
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


class _Alternate:
    """The run's console: after each episode's record, the next episode's update changes hands."""

    def __init__(self) -> None:
        self.by_autograd = False

    def write(self, record) -> None:
        if record.get("event") == "episode":
            self.by_autograd = not self.by_autograd

    def close(self) -> None:
        pass


WARM_UP = 2  # episodes before the measured ones (the first one mostly fills the replay)


def alternating(folder: Path, setting: str, episodes: int) -> dict[bool, list[tuple[float, float]]]:
    """(episode time, learning time) of each learning episode, by hand (False) or by autograd."""
    sets = [*overrides(setting), *QUIET, f"train.episodes={WARM_UP + 2 * episodes}"]
    config = build_config(apply_overrides({}, sets))
    paths = RunPaths(folder / setting)
    paths.root.mkdir(parents=True, exist_ok=True)
    console, original = _Alternate(), Learner.update

    def update(learner, batch):
        return (autograd_update if console.by_autograd else original)(learner, batch)

    Learner.update = update
    try:
        with wiring.build_run(config, paths, console=console) as run:
            run.train()
    finally:
        Learner.update = original
    times: dict[bool, list[tuple[float, float]]] = {False: [], True: []}
    for r in read_records(paths.metrics, "episode")[WARM_UP:]:
        # episode 1 ran by hand, 2 by autograd, ...
        times[r["episode"] % 2 == 0].append((r["episode_time"], r["time"]["learn"]))
    return times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--settings", nargs="+", default=["4x1-b256"])
    parser.add_argument("--episodes", type=int, default=6, help="learning episodes each way")
    args = parser.parse_args()
    set_up_torch_for_training()  # as reacher-train runs
    print(f"median of {args.episodes} learning episodes each way, alternating within one run (s)")
    with tempfile.TemporaryDirectory() as tmp:
        for setting in args.settings:
            times = alternating(Path(tmp), setting, args.episodes)
            (hand, hand_learn), (auto, auto_learn) = (
                (
                    statistics.median(t for t, _ in times[k]),
                    statistics.median(x for _, x in times[k]),
                )
                for k in (False, True)
            )
            print(f"{setting:24s} episode: by hand {hand:6.2f}, autograd {auto:6.2f}, saved "
                  f"{100 * (auto - hand) / auto:5.1f}%;  learning: {hand_learn:6.2f} against "
                  f"{auto_learn:6.2f}", flush=True)  # fmt: skip
    sys.stdout.flush()


if __name__ == "__main__":
    main()
