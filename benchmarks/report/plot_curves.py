"""The learning curves of runs, from their committed records: each run's episode score (the mean
over its arms) thin, its trailing 100-episode mean bold, the solved line at 30. The README's
picture is made with it:

    python -m benchmarks.report.plot_curves benchmarks/study/update-budget/4x1-b256_seed-* \\
        --out docs/images/default-curve.png --title "The default, 5 seeds"
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from reacher_agent.metrics.jsonl import read_records


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path, help="run folders (their metrics.jsonl)")
    parser.add_argument("--out", type=Path, required=True, help="the PNG to write")
    parser.add_argument("--title", default="")
    parser.add_argument("--solved", type=float, default=30.0)
    args = parser.parse_args()
    fig, ax = plt.subplots(figsize=(8, 3.6), dpi=120)
    for k, run in enumerate(sorted(args.runs)):
        episodes = read_records(run / "metrics.jsonl", "episode")
        x = [r["episode"] for r in episodes]
        color = f"C{k}"
        ax.plot(x, [r["score_mean"] for r in episodes], color=color, alpha=0.3, lw=0.8)
        ax.plot(x, [r["score_trailing_mean"] for r in episodes], color=color, lw=1.8,
                label=run.name)  # fmt: skip
        solved = next((r for r in read_records(run / "metrics.jsonl", "solved")), None)
        if solved is not None:
            ax.plot([solved["episode"]], [solved["score_trailing_mean"]], "o", color=color)
    ax.axhline(args.solved, color="0.4", ls="--", lw=0.8)
    ax.set_xlabel("episode")
    ax.set_ylabel("score (mean over 20 arms)")
    ax.set_ylim(0, 40)
    ax.set_title(args.title)
    ax.legend(fontsize=7, loc="lower right", ncols=2)
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out)
    print(args.out)


if __name__ == "__main__":
    main()
