"""Trials of settings, each until solved (as a user's ``reacher-train`` runs), then on for a while
to see what happens after solving: the update budget's (issue 36) and the size and n-step
study's (issue 48).

    python -m benchmarks.studies.trials --settings 1x1 2x1 4x1 20x10 20x5 --seeds 0 1 2
    python -m benchmarks.studies.trials --summary-only          # the table of what is done
    python -m benchmarks.studies.trials --settings 4x1 --seeds 0 1 2 --set env.params.goal_speed=2

A setting is ``EVERYxSTEPS`` (``ddpg.update_every`` x ``ddpg.gradient_steps``), optionally with
``-bBATCH`` (``ddpg.batch_size``), ``-hSIZES`` (the hidden layers of actor and critic,
``ddpg.actor_hidden`` and ``ddpg.critic_hidden``, e.g. ``h256x128``) and ``-nN``
(``ddpg.n_step``): ``4x1``, ``20x10``, ``4x1-b256``, ``4x1-b256-h256x128-n3`` (issue 48).
Every other value is the default configuration's (learning rates, tau, gamma, replay and noise;
profiling every 50 episodes). Each trial, in ``--results/<setting>_seed-<seed>/``:

1. ``reacher-train`` until solved, keeping every 5th episode's model
   (``checkpoint.every_episodes=5``, ``checkpoint.keep_models=true``), on ``--threads`` torch
   threads, ``--workers`` trials side by side;
2. ``reacher-eval`` of the model it deployed (``Reacher.onnx``, after its final round), 5
   episodes on reacher-eval's default seeds: the final policy's score; and of the policy the
   run ended with (its kept model), the last policy's score, which the final round weighed
   against the last accepted one (issue 40);
3. the same run resumed with ``train.stop_when_solved=false`` for ``--after`` more episodes:
   the worst drop after solving;
4. ``reacher-select --dry-run --every 5 --episodes 2``: the kept models' deterministic scores,
   for the first episode whose policy scores 30 or more.

``trial.json`` in each folder holds the figures (a trial with one is skipped when the script
runs again; a trial cut short continues with ``--resume auto``). The records are what is kept:
``python -m benchmarks.studies.trials --summary-only --keep benchmarks/study/update-budget``
copies each finished trial's ``config.yaml``, ``metrics.jsonl`` and ``trial.json`` there.
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from benchmarks.report.trial_tables import against, deployed_minus_last, final_rounds, trial_table
from benchmarks.report.update_budget import quiet_figures
from benchmarks.runner import BIN, Train, run_logged, setting_values
from reacher_agent.metrics.jsonl import read_records
from reacher_agent.sweeps.curves import trailing_mean

KEEP = ("config.yaml", "metrics.jsonl", "until-solved.json", "trial.json")


def trial(results: Path, setting: str, seed: int, args: argparse.Namespace) -> dict:
    run_id = f"{setting}_seed-{seed}"
    folder = results / run_id
    summary = folder / "trial.json"
    if summary.exists():
        return json.loads(summary.read_text())
    folder.mkdir(parents=True, exist_ok=True)
    log = folder / "study.log"
    sets = [
        *setting_values(setting),
        "checkpoint.every_episodes=5",
        "checkpoint.keep_models=true",
        f"train.torch_threads={args.threads}",
        *args.set,
    ]
    started = time.time()
    first = folder / "until-solved.json"  # phase 1 done: what the run deployed, and its score
    if not first.exists():
        flags = ["--rerun", "off", "--seed", seed, "--episodes", args.budget, "--resume", "auto"]
        Train(results, run_id, flags, sets).run(log=log)
        records = read_records(folder / "metrics.jsonl")
        first.write_text(json.dumps({
            "solved": next((r for r in records if r["event"] == "solved"), None),
            "final": next((r for r in records if r["event"] == "final"), None),
            "final_eval": score(folder / "Reacher.onnx", log),
            "last_episode": [r for r in records if r["event"] == "episode"][-1]["episode"],
        }))  # fmt: skip
    phase = json.loads(first.read_text())
    solved, final, final_eval = phase["solved"], phase["final"], phase["final_eval"]
    last_episode = phase["last_episode"]
    if solved is not None and args.after:
        flags = ["--rerun", "off", "--resume", "--episodes", last_episode + args.after]
        Train(results, run_id, flags, [*sets, "train.stop_when_solved=false"]).run(log=log)
    select = [BIN / "reacher-select", folder, "--dry-run", "--every", 5, "--episodes", 2]
    selection = checked(run_logged(select, log))
    kept = [(int(m["episode"]), float(m["score"])) for m in re.finditer(
        r"^\s*(?P<episode>\d+)\s+(?P<score>-?[\d.]+)\s", selection.stdout, re.M)]  # fmt: skip
    records = read_records(folder / "metrics.jsonl")
    episodes = [r for r in records if r["event"] == "episode"]
    scores = [r["score_mean"] for r in episodes]
    out = {
        "setting": setting,
        "seed": seed,
        "overrides": sets,
        "solved_episode": solved["episode"] if solved else None,
        "wall_time_to_solve": solved["wall_time"] if solved else None,
        "first_deterministic_30": next((e for e, s in sorted(kept) if s >= 30.0), None),
        "kept_scores": kept,
        "final_eval": final_eval,
        "last_eval": last_policy_score(folder, last_episode, log),
        "final_round": None if final is None else {
            "winner": final["winner"], "winner_episode": final["winner_episode"],
            "candidates": [{k: c[k] for k in ("name", "episode", "score")}
                           for c in final["candidates"]],
            "eval_time": final["eval_time"]},
        "episodes": len(episodes),
        "profiling_time": sum(r["eval_time"] for r in records if r["event"] == "profiling"),
        "train_time": sum(r["episode_time"] for r in episodes),
        "study_seconds": time.time() - started,
        "side_by_side": args.workers,  # trials at once: 1 is a quiet clock
        "eval_seed": args.eval_seed,  # reacher-eval's --seed of the scores (None: its default)
        **after_solving(scores, solved["episode"] if solved else None),
    }  # fmt: skip
    summary.write_text(json.dumps(out, indent=1) + "\n")
    return out


EVAL_SEED: list[int] = []  # --eval-seed: reacher-eval's --seed for every score (none: its default)


def score(model: Path, log: Path) -> float:
    """``reacher-eval``'s score of an ONNX model: 5 episodes on its default seeds (or
    ``--eval-seed``'s)."""
    seed = ["--seed", EVAL_SEED[0]] if EVAL_SEED else []
    out = checked(run_logged([BIN / "reacher-eval", model, "--episodes", 5, *seed], log)).stdout
    return float(out.strip().splitlines()[-1].rsplit(":", 1)[1])


def checked(result: subprocess.CompletedProcess) -> subprocess.CompletedProcess:
    if result.returncode != 0:
        raise RuntimeError(f"{result.args[0]} failed ({result.returncode}): {result.stderr[-500:]}")
    return result


def last_policy_score(folder: Path, last_episode: int, log: Path) -> float:
    """The score of the policy the run ended with at phase 1 (its model, kept as
    ``Reacher/Reacher-episode-<episode>.onnx``), beside the one it deployed (issue 40)."""
    return score(folder / "Reacher" / f"Reacher-episode-{last_episode:06d}.onnx", log)


def after_solving(scores: list[float], solved: int | None) -> dict:
    """After the solved episode: the worst drop of the trailing 10-episode mean from its best
    so far, and the lowest raw episode score."""
    if solved is None or len(scores) <= solved:
        return {"worst_drop_after_solving": None, "lowest_after_solving": None}
    smooth = trailing_mean(scores[solved - 10 :] if solved >= 10 else scores)
    best = [max(smooth[: i + 1]) for i in range(len(smooth))]
    return {
        "worst_drop_after_solving": float(max(b - s for b, s in zip(best, smooth, strict=True))),
        "lowest_after_solving": float(min(scores[solved:])),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--settings", nargs="+", default=["1x1", "2x1", "4x1", "20x10", "20x5"])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--results", type=Path, default=Path("results/update-budget"))
    parser.add_argument("--workers", type=int, default=2, help="trials side by side")
    parser.add_argument("--threads", type=int, default=1, help="torch threads of each trial")
    parser.add_argument("--budget", type=int, default=300, help="episodes if never solved")
    parser.add_argument("--after", type=int, default=40, help="episodes after solving")
    parser.add_argument("--set", action="append", default=[], help="more config values")
    parser.add_argument("--eval-seed", type=int, help="reacher-eval's --seed for the scores")
    parser.add_argument("--episode-seconds", nargs="*", default=[], metavar="SETTING=S",
                        help="a quiet learning episode of each setting (bench_learning_episodes), "
                             "for the estimated wall clock to solve")  # fmt: skip
    parser.add_argument(
        "--round-seconds",
        type=float,
        help="a quiet profiling round (bench_round); by default the one the update budget recorded",
    )
    parser.add_argument(
        "--against",
        metavar="SETTING",
        help="paired differences of every other setting against this one",
    )
    parser.add_argument("--final-rounds", metavar="SETTING", help="its trials' final rounds")
    parser.add_argument("--summary-only", action="store_true")
    parser.add_argument("--keep", type=Path, help="copy the finished trials' records here")
    args = parser.parse_args()
    if args.eval_seed is not None:
        EVAL_SEED.append(args.eval_seed)
    if not args.summary_only:
        todo = [(s, seed) for seed in args.seeds for s in args.settings]
        with ThreadPoolExecutor(args.workers) as pool:
            futures = {pool.submit(trial, args.results, s, seed, args): (s, seed)
                       for s, seed in todo}  # fmt: skip
            for future, (s, seed) in futures.items():
                r = future.result()
                print(f"{s} seed {seed}: solved at {r['solved_episode']}, final policy "
                      f"{r['final_eval']:.2f}", flush=True)  # fmt: skip
    rows = []
    for path in sorted(args.results.glob("*/trial.json")):
        row = json.loads(path.read_text())
        if "last_eval" not in row:  # trials made before the figure was recorded
            phase = json.loads((path.parent / "until-solved.json").read_text())
            row["last_eval"] = last_policy_score(path.parent, phase["last_episode"],
                                                 path.parent / "study.log")  # fmt: skip
            path.write_text(json.dumps(row, indent=1) + "\n")
        rows.append(row)
    episode_s = {k: float(v) for k, v in (x.split("=", 1) for x in args.episode_seconds)}
    if args.round_seconds is None:
        args.round_seconds = quiet_figures()[1]
    print(trial_table(rows, episode_s, args.round_seconds))
    print(deployed_minus_last(rows))
    if args.against:
        print(against(rows, args.against))
    if args.final_rounds:
        print(final_rounds(rows, args.final_rounds))
    if args.keep is not None:
        for r in rows:
            source = args.results / f"{r['setting']}_seed-{r['seed']}"
            target = args.keep / source.name
            target.mkdir(parents=True, exist_ok=True)
            for name in KEEP:
                shutil.copyfile(source / name, target / name)


if __name__ == "__main__":
    main()
