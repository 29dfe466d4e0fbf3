"""Full training runs through the console script, several seeds per algorithm.

    python -m benchmarks.timings.bench_train --algorithms ddpg td3 --seeds 0 1 2

Each run is ``reacher-train --run-id bench-<algo>-s<seed> --seed <seed>
--set ddpg.algorithm=<algo>`` with the default configuration (it stops once solved: the mean
score of the last 100 episodes reaches 30). The summary gives the episode at which each run
solved, its wall-clock time and where the time went (environment, acting, learning), read back
from ``metrics.jsonl``.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from benchmarks.runner import Train


def summarize(run: Train) -> dict:
    records = run.records()
    episodes = [r for r in records if r["event"] == "episode"]
    solved = next((r for r in records if r["event"] == "solved"), None)
    last = episodes[-1]
    split = {k: sum(e["time"][k] for e in episodes) for k in ("env", "act", "learn")}
    return {
        "episodes": last["episode"],
        "solved_episode": solved["episode"] if solved else None,
        "wall_time_min": last["wall_time"] / 60,
        "final_avg100": last["score_trailing_mean"],
        "best_score": max(e["score_mean"] for e in episodes),
        "first_30": next((e["episode"] for e in episodes if e["score_mean"] >= 30), None),
        "split_min": {k: v / 60 for k, v in split.items()},
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--algorithms", nargs="+", default=["ddpg", "td3"])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--results-dir", type=Path, default=Path("results/bench"))
    parser.add_argument("--episodes", type=int, default=200, help="budget if not solved")
    parser.add_argument("--set", dest="overrides", action="append", default=[])
    parser.add_argument("--summary-only", action="store_true", help="only read existing runs")
    args = parser.parse_args()
    rows = []
    for algorithm in args.algorithms:
        for seed in args.seeds:
            flags = ["--seed", seed, "--episodes", args.episodes, "--force"]
            run = Train(args.results_dir, f"bench-{algorithm}-s{seed}", flags,
                        [f"ddpg.algorithm={algorithm}", *args.overrides])  # fmt: skip
            if not args.summary_only:
                print("$", " ".join(run.command()), flush=True)
                started = time.time()
                run.run()
                print(f"  done in {(time.time() - started) / 60:.1f} min", flush=True)
            s = summarize(run)
            rows.append((algorithm, seed, s))
            split = s["split_min"]
            print(
                f"{algorithm} seed {seed}: solved at episode {s['solved_episode']}, "
                f"{s['episodes']} episodes in {s['wall_time_min']:.1f} min "
                f"(env {split['env']:.1f}, act {split['act']:.1f}, "
                f"learn {split['learn']:.1f} min), "
                f"first episode >= 30: {s['first_30']}, best {s['best_score']:.1f}, "
                f"final avg100 {s['final_avg100']:.2f}",
                flush=True,
            )


if __name__ == "__main__":
    main()
