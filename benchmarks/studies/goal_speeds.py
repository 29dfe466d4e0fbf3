"""Issue 25's robustness benchmark: the final policies of the robustness sweeps (fixed
goal_speed 1, goal_speed ~ uniform(0.5, 3), a goal_speed curriculum) scored over goal_speed
0.25-4, side by side, as ``reacher-eval RUN --env-param goal_speed=0.25,0.5,1,2,3,4`` scores one.

    for k in fixed uniform curriculum; do
      reacher-sweep configs/sweeps/robustness-$k.yaml --results-dir benchmarks/study; done
    python -m benchmarks.studies.goal_speeds \\
        benchmarks/study/robustness-{fixed,uniform,curriculum} \\
        --json benchmarks/study/robustness.json --plot benchmarks/robustness.png

Each finished trial's last checkpoint is scored deterministically on ``--episodes`` (5)
episodes of all its arms at every goal speed, with reacher-eval's default seed, the same
episodes for every policy and speed; the other parameters are the run's own. A run keeps only
its last 3 checkpoints, which the study does not commit: the figures of trials scored into an
earlier ``--json`` file whose checkpoints are gone are taken from it.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from benchmarks.runner import choose_cpu_paths

if __name__ == "__main__":  # the program's code paths, before torch loads
    choose_cpu_paths()

import numpy as np
import torch

from reacher_agent.cli import EVAL_SEED
from reacher_agent.config import apply_overrides, build_config, read_yaml
from reacher_agent.deploy.policies import evaluate_checkpoint
from reacher_agent.run.checkpoint import find_checkpoint
from reacher_agent.run.folder import RunPaths, list_checkpoints
from reacher_agent.sweeps.study import sample_std

SPEEDS = (0.25, 0.5, 1.0, 2.0, 3.0, 4.0)


def report(run: Path, speeds: tuple[float, ...], episodes: int) -> dict[str, dict[str, float]]:
    """The run's last policy at each goal speed: mean and std over arms and episodes."""
    checkpoint, paths = find_checkpoint(run)
    out = {}
    for speed in speeds:
        config = build_config(apply_overrides(read_yaml(paths.config),
                                              [f"env.params.goal_speed={speed}"]))  # fmt: skip
        scores = evaluate_checkpoint(config, checkpoint, episodes, EVAL_SEED)
        out[f"{speed:g}"] = {"mean": float(scores.mean()), "std": sample_std(scores.ravel())}
    return out


def paired(trials: dict[str, dict], b: str, a: str, speed: float) -> str:
    """``b`` minus ``a`` at one goal speed over the seeds both have: mean [95% t interval]."""
    from scipy import stats

    def means(setting: str) -> dict[str, float]:
        return {k.split("/")[1]: t[f"{speed:g}"]["mean"] for k, t in trials.items()
                if k.startswith(setting + "/")}  # fmt: skip

    of_a, of_b = means(a), means(b)
    diff = np.array([of_b[seed] - of_a[seed] for seed in sorted(of_a.keys() & of_b.keys())])
    if len(diff) < 2:
        return f"{speed:g} {diff.mean():+.2f}" if len(diff) else f"{speed:g} -"
    half = stats.t.ppf(0.975, len(diff) - 1) * diff.std(ddof=1) / np.sqrt(len(diff))
    return f"{speed:g} {diff.mean():+.2f} [{diff.mean() - half:+.2f}, {diff.mean() + half:+.2f}]"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sweeps", type=Path, nargs="+", help="results/<sweep name> folders")
    parser.add_argument("--episodes", type=int, default=5)
    parser.add_argument("--json", type=Path, help="the figures (and earlier ones, reused)")
    parser.add_argument("--plot", type=Path, help="a PNG of mean score against goal speed")
    args = parser.parse_args()
    torch.set_num_threads(1)
    earlier = (
        json.loads(args.json.read_text())["trials"] if args.json and args.json.exists() else {}
    )
    trials: dict[str, dict] = {}
    for sweep in args.sweeps:
        for folder in sorted(p for p in sweep.iterdir() if RunPaths(p).trial.exists()):
            key = f"{sweep.name}/{folder.name}"
            if not list_checkpoints(RunPaths(folder).checkpoints) and key in earlier:
                trials[key] = earlier[key]
                continue
            trials[key] = report(folder, SPEEDS, args.episodes)
            print(key, json.dumps(trials[key]), flush=True)
    settings = [s.name for s in args.sweeps if any(k.startswith(s.name + "/") for k in trials)]
    print(f"\n| goal speed | {' | '.join(settings)} |")
    print("|---" * (len(settings) + 1) + "|")
    table = {}
    for speed in SPEEDS:
        cells = []
        for setting in settings:
            means = [t[f"{speed:g}"]["mean"] for k, t in trials.items() if k.startswith(setting)]
            table.setdefault(setting, []).append(means)
            cells.append(f"{np.mean(means):.2f} +- {sample_std(means):.2f} (n={len(means)})")
        print(f"| {speed:g} | {' | '.join(cells)} |")
    print(
        "\npaired by seed (the same train.seed: the same initial networks), the mean "
        "difference and its 95% t interval:"
    )
    for i, a in enumerate(settings):
        for b in settings[i + 1 :]:
            print(f"  {b} - {a}: " + ", ".join(paired(trials, b, a, speed) for speed in SPEEDS))
    if args.json:
        out = {"episodes": args.episodes, "seed": EVAL_SEED, "speeds": SPEEDS, "trials": trials}
        args.json.write_text(json.dumps(out, indent=1) + "\n")
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(7, 4))
        for setting, rows in table.items():
            mean = [np.mean(r) for r in rows]
            std = [sample_std(r) for r in rows]
            ax.errorbar(SPEEDS, mean, yerr=std, marker="o", capsize=3, label=setting)
        ax.axvspan(0.5, 3.0, color="grey", alpha=0.08, label="uniform's training range")
        ax.set_xlabel("goal_speed (evaluation)")
        ax.set_ylabel("final policy's score (mean over seeds)")
        ax.set_title("Robustness of the final policy to the goal speed")
        ax.legend()
        fig.tight_layout()
        fig.savefig(args.plot, dpi=120)


if __name__ == "__main__":
    main()
