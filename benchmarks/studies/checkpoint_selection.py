"""Vanilla plus checkpoint selection: the rival a profiled run's final policy should beat.

At the rounds' schedule (every 50 episodes), reward profiling scores the old, new and mixed
actors deterministically and keeps the best. A user can get the same kind of selection without
changing training at all: run vanilla, score its policy deterministically at the same episodes,
and deploy the best snapshot. This script measures that rival on a study's trials, paired by
seed with three_points' final policy (issue 17).

A run with ``checkpoint.keep_models`` keeps every checkpoint's model itself, and
``reacher-select`` is this selection as a feature; this script applies the same functions
(reacher_agent.deploy.selection) to a study's trials. The study's trials ran without keep_models,
and a run keeps only its last 3 checkpoints (their replay makes each about 280 MB), so for them:

    # beside the sweep, while it runs: keep every checkpoint's Reacher.onnx (530 KiB) and the
    # trial's config.yaml under SNAPSHOTS/<trial>/, laid out as keep_models keeps them
    # (Reacher/Reacher-episode-000050.onnx); copies only, the trials are untouched
    python -m benchmarks.studies.checkpoint_selection keep \\
        benchmarks/study/profiling-goal-speed-2 SNAPSHOTS

    # afterwards: score them and compare, for the trials the sweep has finished (trials scored
    # into an earlier --json file whose snapshots are gone are taken from it; a trial that ran
    # with keep_models is read from its own folder when SNAPSHOTS has none of it)
    python -m benchmarks.studies.checkpoint_selection score \\
        benchmarks/study/profiling-goal-speed-2 SNAPSHOTS \\
        --json benchmarks/study/profiling-goal-speed-2.selection-every50.json

Scoring, all through onnxruntime (the exported model a Unity user deploys), on the trial's own
environment (its config.yaml):

- selection: each vanilla snapshot at episodes 50, 100, ..., 300 over ``--select-episodes`` (2)
  deterministic episodes of 20 arms with seed ``--select-seed`` (777), the same goals for every
  snapshot; 40 arm-episodes each, more than the 25 (5 voters x E = 5) a round gives a candidate;
- the deployed policy: the best selected snapshot over ``--final-episodes`` (5) episodes with
  reacher-eval's default seed (12345), the sweep's ``final_eval`` measure, on goals the selection
  did not see. The last snapshot of every trial (vanilla and three_points) is scored the same
  way, so all figures compared come from the same episodes.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
from pathlib import Path

from benchmarks.runner import choose_cpu_paths

if __name__ == "__main__":  # the program's code paths, before torch loads
    choose_cpu_paths()

import torch

from reacher_agent.cli import EVAL_SEED
from reacher_agent.config import build_config, read_yaml
from reacher_agent.deploy.policies import evaluate_models
from reacher_agent.deploy.selection import saved_models, select
from reacher_agent.run.folder import RunPaths
from reacher_agent.sweeps.study import paired

MODEL = "Reacher.onnx"
FINAL_SEED = EVAL_SEED  # reacher-eval's default, which the sweep's final_eval uses
SETTINGS = ("every", "select_episodes", "select_seed", "final_episodes")


def keep(study: Path, snapshots: Path, poll: float) -> None:
    """Copy each new checkpoint's model of every trial under ``study`` until interrupted."""
    while True:
        for trial in sorted(p for p in study.iterdir() if (p / "checkpoints").is_dir()):
            out = RunPaths(snapshots / trial.name)
            out.root.mkdir(parents=True, exist_ok=True)
            if not out.config.exists() and (trial / "config.yaml").exists():
                shutil.copy(trial / "config.yaml", out.config)
            for checkpoint in sorted((trial / "checkpoints").glob("episode-??????")):
                target = out.kept_model(MODEL.removesuffix(".onnx"), int(checkpoint.name[8:]))
                if (checkpoint / MODEL).is_file() and not target.exists():
                    target.parent.mkdir(exist_ok=True)
                    partial = target.with_name(target.name + ".partial")  # whole or absent
                    shutil.copy(checkpoint / MODEL, partial)
                    partial.rename(target)
        time.sleep(poll)


def models_of(args: argparse.Namespace, trial: str) -> RunPaths:
    """Where a trial's kept models are: its snapshots, or its own folder (keep_models)."""
    snapshots = RunPaths(args.snapshots / trial)
    return snapshots if snapshots.root.is_dir() else RunPaths(args.study / trial)


def scorer(run: RunPaths, episodes: int, seed: int):
    config = build_config(read_yaml(run.config))
    return lambda models: [float(m.mean()) for m in evaluate_models(config, models, episodes,
                                                                    seed)]  # fmt: skip


def model_at(run: RunPaths, episode: int) -> Path:
    found = dict(saved_models(run))
    if episode not in found:
        raise SystemExit(f"{run.root} has no model of episode {episode}: was `keep` running "
                         "for the whole trial?")  # fmt: skip
    return found[episode]


def select_snapshot(args: argparse.Namespace, trial: str, budget: int) -> dict:
    """The vanilla trial's snapshots scored at the rounds' episodes (reacher-select's
    selection), and the best one deployed."""
    run = models_of(args, trial)
    expected = list(range(args.every, budget + 1, args.every))
    saved = [s for s in saved_models(run, args.every) if s.episode <= budget]
    if [s.episode for s in saved] != expected:
        missing = sorted(set(expected) - {s.episode for s in saved})
        raise SystemExit(f"{run.root} lacks the models of episodes {missing}: was `keep` "
                         "running for the whole trial?")  # fmt: skip
    chosen = select(saved, scorer(run, args.select_episodes, args.select_seed))
    final = scorer(run, args.final_episodes, FINAL_SEED)([chosen.best.model])[0]
    return {
        "selection": {s.episode: round(score, 2) for s, score in chosen.scored},
        "selected_episode": chosen.best.episode,
        "selected_final": final,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    commands = parser.add_subparsers(dest="command", required=True)
    k = commands.add_parser("keep", help="copy each checkpoint's model while the sweep runs")
    k.add_argument("study", type=Path)
    k.add_argument("snapshots", type=Path)
    k.add_argument("--poll", type=float, default=20.0, help="seconds between looks")
    s = commands.add_parser("score", help="score the kept models and compare")
    s.add_argument("study", type=Path)
    s.add_argument("snapshots", type=Path)
    s.add_argument("--every", type=int, default=50, help="episodes between selections")
    s.add_argument("--select-episodes", type=int, default=2)
    s.add_argument("--select-seed", type=int, default=777)
    s.add_argument("--final-episodes", type=int, default=5)
    s.add_argument("--json", type=Path, help="also write the figures here")
    args = parser.parse_args()
    if args.command == "keep":
        keep(args.study, args.snapshots, args.poll)
        return
    torch.set_num_threads(1)
    settings = {k: getattr(args, k) for k in SETTINGS}
    # The snapshots are too big to keep with the study's records (30 models of 530 KiB per
    # trial), so a later session has only the new trials' snapshots: the figures of trials
    # scored before, with the same settings, are taken from the earlier --json file.
    earlier = {}
    if args.json and args.json.exists():
        old = json.loads(args.json.read_text())
        if old.get("settings") == settings:
            earlier = old["trials"]
    trials = {}
    for folder in sorted(args.study.iterdir()):
        run = RunPaths(folder)
        if not run.trial.exists():
            continue  # not finished (or not a trial)
        if folder.name in earlier and not models_of(args, folder.name).kept_models():
            trials[folder.name] = earlier[folder.name]
            print(folder.name, f"from {args.json}", flush=True)
            continue
        info = json.loads(run.trial.read_text())
        budget = info["episodes_done"]
        run = models_of(args, folder.name)
        last = model_at(run, budget)
        row = {"point": info["point"], "final_eval": info.get("final_eval"),
               "last_final": scorer(run, args.final_episodes, FINAL_SEED)([last])[0]}  # fmt: skip
        if info["point"].get("profiling.variant") == "vanilla":
            row.update(select_snapshot(args, folder.name, budget))
        trials[folder.name] = row
        print(folder.name, json.dumps({k: v for k, v in row.items() if k != "point"}), flush=True)
    by_seed: dict[str, dict[int, dict]] = {}
    for row in trials.values():
        point = row["point"]
        by_seed.setdefault(point["profiling.variant"], {})[point["train.seed"]] = row
    vanilla, profiled = by_seed.get("vanilla", {}), by_seed.get("three_points", {})
    seeds = sorted(set(vanilla) & set(profiled))
    if not seeds:
        sys.exit("no seed has both a finished vanilla and a finished three_points trial")
    comparisons = {
        "three_points_last - vanilla_selected": paired(
            [profiled[s]["last_final"] - vanilla[s]["selected_final"] for s in seeds]),
        "vanilla_selected - vanilla_last": paired(
            [vanilla[s]["selected_final"] - vanilla[s]["last_final"] for s in seeds]),
        "three_points_last - vanilla_last": paired(
            [profiled[s]["last_final"] - vanilla[s]["last_final"] for s in seeds]),
    }  # fmt: skip
    print(f"\n{len(seeds)} paired seeds {seeds}")
    print("| seed | vanilla last | vanilla selected (episode) | three_points last |")
    print("|---|---|---|---|")
    for s in seeds:
        v, t = vanilla[s], profiled[s]
        print(f"| {s} | {v['last_final']:.2f} | {v['selected_final']:.2f} "
              f"({v['selected_episode']}) | {t['last_final']:.2f} |")  # fmt: skip
    for name, c in comparisons.items():
        ci = "-" if c["ci_t"] is None else f"t [{c['ci_t'][0]:+.2f}, {c['ci_t'][1]:+.2f}]"
        p = "" if c["p_t"] is None else f" (p {c['p_t']:.3f})"
        print(f"{name}: {c['mean']:+.2f}, {ci}{p}")
    if args.json:
        out = {"settings": settings, "trials": trials, "seeds": seeds, "comparisons": comparisons}
        args.json.write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()
