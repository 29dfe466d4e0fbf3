"""Why TD3 takes off later than DDPG on the stand-in: short runs with one setting changed each.

    python -m benchmarks.studies.td3_early --jobs 2
    python -m benchmarks.studies.td3_early --summary-only

Every run is ``reacher-train --seed 0 --episodes 22`` with one torch thread, no profiling and
no Rerun recording: the algorithm the setting's name starts with (``ddpg`` is the reference),
with the rest of the name changed from the defaults. A run solves by episode 110 only if it
scores well in its first 20-40 episodes (the trailing window is 100 episodes), so the first 22
tell the settings apart at a fifth of a full run's cost. With one thread a run's curve does not
depend on what else runs beside it, so ``--jobs`` only changes the time. The summary gives
the training score at episodes 10, 15, 18 and 22 and the mean Q of the first critic on replay
batches (divided by ``reward_scale``, so runs compare).
"""

from __future__ import annotations

import argparse
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from benchmarks.runner import Train
from reacher_agent.config import load_config

SETTINGS: dict[str, list[str]] = {
    "ddpg": [],
    "td3": [],
    "td3 policy_delay=1": ["ddpg.policy_delay=1"],
    "td3 policy_delay=1 target_noise=0": ["ddpg.policy_delay=1", "ddpg.target_noise=0"],
    "td3 target_noise=0": ["ddpg.target_noise=0"],
    "td3 target_noise=0.05": ["ddpg.target_noise=0.05"],
    "td3 critic_lr=2e-3": ["ddpg.critic_lr=0.002"],
    "td3 policy_delay=1 tau=0.01": ["ddpg.policy_delay=1", "ddpg.tau=0.01"],
    "td3 reward_scale=10": ["ddpg.reward_scale=10"],
    "td3 reward_scale=30": ["ddpg.reward_scale=30"],
    "td3 gamma=0.98": ["ddpg.gamma=0.98"],
    "td3 gamma=0.95": ["ddpg.gamma=0.95"],
    "td3 gradient_steps=2": ["ddpg.gradient_steps=2"],
    "td3 gradient_steps=4": ["ddpg.gradient_steps=4"],
}
EPISODES = (10, 15, 18, 22)


def run_id(name: str) -> str:
    return name.replace(" ", "-").replace("=", "")


def trial(args: argparse.Namespace, name: str) -> Train:
    sets = [f"ddpg.algorithm={name.split()[0]}", "train.torch_threads=1",
            "profiling.variant=vanilla", "rerun.mode=off", *SETTINGS[name]]  # fmt: skip
    flags = ["--seed", args.seed, "--episodes", max(EPISODES), "--force"]
    return Train(args.results_dir, run_id(name), flags, sets)


def launch(args: argparse.Namespace, name: str) -> None:
    run = trial(args, name)
    print("$", " ".join(run.command()), flush=True)
    run.run()


def summarize(run: Train) -> str:
    scale = load_config(run.folder / "config.yaml").ddpg.reward_scale
    episodes = {r["episode"]: r for r in run.records("episode")}
    scores = " ".join(f"{episodes[e]['score_mean']:5.1f}" for e in EPISODES)
    qs = " ".join(f"{episodes[e]['losses']['q'] / scale:6.3f}" for e in (10, 15))
    return f"score at {EPISODES}: {scores}   Q at (10, 15): {qs}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--jobs", type=int, default=1, help="runs at once")
    parser.add_argument("--results-dir", type=Path, default=Path("results/bench-td3-early"))
    parser.add_argument("--settings", nargs="+", default=list(SETTINGS), choices=SETTINGS)
    parser.add_argument("--summary-only", action="store_true")
    args = parser.parse_args()
    if not args.summary_only:
        with ThreadPoolExecutor(args.jobs) as pool:
            list(pool.map(lambda name: launch(args, name), args.settings))
    for name in args.settings:
        print(f"{name:36s} {summarize(trial(args, name))}")


if __name__ == "__main__":
    main()
