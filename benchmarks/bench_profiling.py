"""The paper's table for DDPG on the 20-arm stand-in: vanilla, lookback, mixup, three_points.

    python benchmarks/bench_profiling.py --seeds 0 1 2 --every 50 --episodes 150 --jobs 2
    python benchmarks/bench_profiling.py --seeds 0 1 2 --every 10 --episodes 100 --jobs 2
    python benchmarks/bench_profiling.py --summary-only --every 50 --episodes 150 --plot p.png

Every run is ``reacher-train`` with the default configuration, a fixed episode budget (no stop
when solved) and ``profiling.variant`` / ``profiling.every_episodes`` set. Vanilla runs do no
profiling, so one set of them serves both schedules (a shorter budget reads their first
episodes). With ``--jobs 2`` two runs share the machine, one torch thread each; overheads are
read from each run's own timings (evaluation time against training time), so they stay side by
side.

Metrics (per variant, over seeds):

- final return: mean training score of the last 10 episodes, mean +- std over seeds;
- solved: the episode at which the trailing 100-episode mean first reaches 30 (None when the
  budget is shorter), and the episode at which the trailing 10-episode mean first reaches 30;
- rounds to 0.95 x best: profiling periods until the trailing 10-episode mean first reaches 95%
  of its best (for vanilla, the same periods of episodes);
- variability reduction: 1 - (variance across seeds of the per-episode score, averaged over the
  second half of the budget) / (the same for vanilla), in percent; and the within-run
  fluctuation (std of the episode score over the second half), mean over seeds;
- overhead: profiling evaluation time / training time, and total wall time against vanilla.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from reacher_agent.metrics.jsonl import read_records

VARIANTS = ("vanilla", "lookback", "mixup", "three_points")


def run_id(variant: str, every: int, seed: int) -> str:
    return f"prof-{variant}-s{seed}" if variant == "vanilla" else f"prof-{variant}-e{every}-s{seed}"


def launch(args: argparse.Namespace, variant: str, seed: int) -> None:
    exe = Path(sys.executable).parent / "reacher-train"
    cmd = [
        str(exe), "--run-id", run_id(variant, args.every, seed),
        "--results-dir", str(args.results_dir), "--seed", str(seed),
        "--episodes", str(args.episodes), "--force",
        "--set", "train.stop_when_solved=false",
        "--set", f"profiling.variant={variant}",
        "--set", f"profiling.every_episodes={args.every}",
        "--set", f"train.torch_threads={1 if args.jobs > 1 else 0}",
        *[x for o in args.overrides for x in ("--set", o)],
    ]  # fmt: skip
    print("$", " ".join(cmd), flush=True)
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def load(run_dir: Path, episodes: int) -> dict:
    records = read_records(run_dir / "metrics.jsonl")
    eps = [r for r in records if r["event"] == "episode" and r["episode"] <= episodes]
    rounds = [r for r in records if r["event"] == "profiling" and r["episode"] <= episodes]
    if len(eps) < episodes:
        raise SystemExit(f"{run_dir} has {len(eps)} episodes, fewer than {episodes}")
    scores = np.array([r["score_mean"] for r in eps])
    train_time = sum(r["episode_time"] for r in eps)
    eval_time = sum(r["eval_time"] for r in rounds)
    return {"scores": scores, "train_time": train_time, "eval_time": eval_time, "rounds": rounds}


def solved_episode(scores: np.ndarray, window: int = 100, target: float = 30.0) -> int | None:
    for e in range(window, len(scores) + 1):
        if scores[e - window : e].mean() >= target:
            return e
    return None


def trailing_mean(scores: np.ndarray, window: int = 10) -> np.ndarray:
    """Element i is the mean of episodes i+1 .. i+window (so episode i+window ends it)."""
    return np.convolve(scores, np.ones(window) / window, mode="valid")


def rounds_to_95(scores: np.ndarray, every: int) -> float:
    smooth = trailing_mean(scores)
    first = int(np.argmax(smooth >= 0.95 * smooth.max())) + 10  # episode number
    return first / every


def first_reaching(scores: np.ndarray, target: float = 30.0, window: int = 10) -> int | None:
    """The episode at which the trailing ``window``-episode mean first reaches ``target``."""
    smooth = trailing_mean(scores, window)
    hits = np.flatnonzero(smooth >= target)
    return int(hits[0]) + window if hits.size else None


def summarize(args: argparse.Namespace) -> dict[str, dict]:
    # vanilla is the baseline of every comparison, so it is always read
    variants = ["vanilla", *(v for v in args.variants if v != "vanilla")]
    runs = {
        v: [load(args.results_dir / run_id(v, args.every, s), args.episodes) for s in args.seeds]
        for v in variants
    }
    half = args.episodes // 2
    base_var = np.var([r["scores"] for r in runs["vanilla"]], axis=0)[half:].mean()
    base_time = np.mean([r["train_time"] + r["eval_time"] for r in runs["vanilla"]])
    table = {}
    for variant, rs in runs.items():
        finals = [r["scores"][-10:].mean() for r in rs]
        curves = np.array([r["scores"] for r in rs])
        var = np.var(curves, axis=0)[half:].mean()
        winners: dict[str, int] = {}
        for r in rs:
            for round_ in r["rounds"]:
                winners[round_["winner"]] = winners.get(round_["winner"], 0) + 1
        total = np.mean([r["train_time"] + r["eval_time"] for r in rs])
        table[variant] = {
            "final_mean": float(np.mean(finals)),
            "final_std": float(np.std(finals)),
            "solved": [solved_episode(r["scores"]) for r in rs],
            "reached_30": [first_reaching(r["scores"]) for r in rs],
            "rounds_to_95": [round(rounds_to_95(r["scores"], args.every), 2) for r in rs],
            "variability_reduction_pct": float(100 * (1 - var / base_var)),
            "within_run_std": float(np.mean([r["scores"][half:].std() for r in rs])),
            "overhead_pct": float(100 * np.mean([r["eval_time"] / r["train_time"] for r in rs])),
            "wall_vs_vanilla_pct": float(100 * (total / base_time - 1)),
            "winners": winners,
            "curves": curves,
        }
    return table


def plot(table: dict[str, dict], path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4.5))
    for variant, row in table.items():
        curves = row["curves"]
        x = np.arange(1, curves.shape[1] + 1)
        mean, std = curves.mean(0), curves.std(0)
        ax.plot(x, mean, label=variant)
        ax.fill_between(x, mean - std, mean + std, alpha=0.2)
    ax.axhline(30, color="grey", linestyle="--", linewidth=0.8)
    ax.set_xlabel("training episode")
    ax.set_ylabel("episode score (mean over 20 arms)")
    ax.set_title(title)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)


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
    for variant, row in table.items():
        print(
            f"{variant:13s} final {row['final_mean']:6.2f} +- {row['final_std']:5.2f}  "
            f"solved {row['solved']}  trailing-10 >= 30 at {row['reached_30']}  "
            f"rounds to 0.95 best {row['rounds_to_95']}  "
            f"variability reduction {row['variability_reduction_pct']:6.1f}%  "
            f"within-run std {row['within_run_std']:5.2f}  "
            f"overhead {row['overhead_pct']:5.2f}% (wall {row['wall_vs_vanilla_pct']:+5.1f}% "
            f"vs vanilla)  winners {row['winners']}"
        )
    if args.plot:
        plot(table, args.plot, f"DDPG on the stand-in, profiling every {args.every} episodes")
        print(f"plot: {args.plot}")


if __name__ == "__main__":
    main()
