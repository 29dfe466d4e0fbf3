"""The update budget, chosen by runs (issue 36): default runs under several update schedules,
each until solved (as a user's ``reacher-train`` runs), then on for a while to see what happens
after solving.

    python benchmarks/update_budget.py --settings 1x1 2x1 4x1 20x10 20x5 --seeds 0 1 2
    python benchmarks/update_budget.py --summary-only          # the table of what is done
    python benchmarks/update_budget.py --settings 4x1 --seeds 0 1 2 --set env.params.goal_speed=2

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
``python benchmarks/update_budget.py --summary-only --keep benchmarks/study/update-budget``
copies each finished trial's ``config.yaml``, ``metrics.jsonl`` and ``trial.json`` there.
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import statistics
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from reacher_agent.metrics.jsonl import read_records
from reacher_agent.sweeps.curves import trailing_mean
from reacher_agent.sweeps.study import paired

BIN = Path(sys.executable).parent
SETTING = re.compile(
    r"^(?P<every>\d+)x(?P<steps>\d+)(?:-b(?P<batch>\d+))?(?:-h(?P<hidden>\d+(?:x\d+)*))?"
    r"(?:-n(?P<n>\d+))?$"
)
KEEP = ("config.yaml", "metrics.jsonl", "until-solved.json", "trial.json")


def overrides(setting: str) -> list[str]:
    match = SETTING.match(setting)
    if match is None:
        raise SystemExit(f"a setting is EVERYxSTEPS[-bBATCH][-hSIZES][-nN], not {setting!r}")
    sets = [f"ddpg.update_every={match['every']}", f"ddpg.gradient_steps={match['steps']}"]
    if match["batch"]:
        sets.append(f"ddpg.batch_size={match['batch']}")
    if match["hidden"]:
        sizes = "[" + match["hidden"].replace("x", ",") + "]"
        sets += [f"ddpg.actor_hidden={sizes}", f"ddpg.critic_hidden={sizes}"]
    if match["n"]:
        sets.append(f"ddpg.n_step={match['n']}")
    return sets


def command(*args: object) -> list[str]:
    return [str(a) for a in args]


def run(cmd: list[str], log: Path) -> subprocess.CompletedProcess:
    with log.open("a") as out:
        out.write(f"$ {' '.join(cmd)}\n")
        out.flush()
        result = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=out, text=True)
        out.write(result.stdout)
    if result.returncode != 0:
        raise RuntimeError(f"{cmd[0]} failed ({result.returncode}); see {log}")
    return result


def trial(results: Path, setting: str, seed: int, args: argparse.Namespace) -> dict:
    run_id = f"{setting}_seed-{seed}"
    folder = results / run_id
    summary = folder / "trial.json"
    if summary.exists():
        return json.loads(summary.read_text())
    folder.mkdir(parents=True, exist_ok=True)
    log = folder / "study.log"
    sets = [*overrides(setting), "checkpoint.every_episodes=5", "checkpoint.keep_models=true",
            f"train.torch_threads={args.threads}", *args.set]  # fmt: skip
    common = ["--results-dir", results, "--run-id", run_id, "--rerun", "off",
              *[x for s in sets for x in ("--set", s)]]  # fmt: skip
    started = time.time()
    first = folder / "until-solved.json"  # phase 1 done: what the run deployed, and its score
    if not first.exists():
        run(command(BIN / "reacher-train", *common, "--seed", seed, "--episodes", args.budget,
                    "--resume", "auto"), log)  # fmt: skip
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
        more = ["--episodes", last_episode + args.after, "--set", "train.stop_when_solved=false"]
        run(command(BIN / "reacher-train", *common, "--resume", *more), log)
    selection = run(command(BIN / "reacher-select", folder, "--dry-run", "--every", 5,
                            "--episodes", 2), log)  # fmt: skip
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
        **after_solving(scores, solved["episode"] if solved else None),
    }  # fmt: skip
    summary.write_text(json.dumps(out, indent=1) + "\n")
    return out


def score(model: Path, log: Path) -> float:
    """``reacher-eval``'s score of an ONNX model: 5 episodes on its default seeds."""
    out = run(command(BIN / "reacher-eval", model, "--episodes", 5), log).stdout
    return float(out.strip().splitlines()[-1].rsplit(":", 1)[1])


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


def estimated_minutes(solved: int | None, episode_s: float | None, round_s: float) -> float | None:
    """Wall clock to solve on a quiet machine: the solved episode times a learning episode
    (``bench_update_budget.py``'s figure for the setting), plus the profiling rounds before it
    and the final round. The trials' own clocks ran side by side and paused, so they say
    nothing of it; their curves do not depend on the load."""
    if solved is None or episode_s is None:
        return None
    return (solved * episode_s + (solved // 50 + 1) * round_s) / 60


def table(rows: list[dict], episode_s: dict[str, float], round_s: float) -> str:
    lines = ["| setting | seeds | solved episode | wall clock to solve, estimated (min) | first "
             "deterministic >= 30 | final policy | last policy | worst drop after solving |",
             "|---|---|---|---|---|---|---|---|"]  # fmt: skip
    by_setting: dict[str, list[dict]] = {}
    for r in rows:
        by_setting.setdefault(r["setting"], []).append(r)

    def cell(values: list, digits: int) -> str:
        shown = [v for v in values if v is not None]
        if not shown:
            return "-"
        each = ", ".join("-" if v is None else f"{v:.{digits}f}" for v in values)
        return f"{statistics.median(shown):.{digits}f} ({each})"

    for setting, rs in by_setting.items():
        rs.sort(key=lambda r: r["seed"])
        wall = [estimated_minutes(r["solved_episode"], episode_s.get(setting), round_s)
                for r in rs]  # fmt: skip
        lines.append(
            f"| {setting} | {','.join(str(r['seed']) for r in rs)} | "
            f"{cell([r['solved_episode'] for r in rs], 0)} | {cell(wall, 1)} | "
            f"{cell([r['first_deterministic_30'] for r in rs], 0)} | "
            f"{cell([r['final_eval'] for r in rs], 2)} | "
            f"{cell([r.get('last_eval') for r in rs], 2)} | "
            f"{cell([r['worst_drop_after_solving'] for r in rs], 2)} |"
        )
    return "\n".join(lines)


def paired_text(p: dict) -> str:
    """``paired()``'s mean, its t interval where there is one, and n: ``+1.23 [-0.5, +3.0] (3)``."""
    if p["mean"] is None:
        return "-"
    interval = "" if p["ci_t"] is None else f" [{p['ci_t'][0]:+.2f}, {p['ci_t'][1]:+.2f}]"
    return f"{p['mean']:+.2f}{interval} ({p['n']})"


def deployed_against_last(rows: list[dict]) -> str:
    """Issue 40's figure per setting: the deployed model's score minus the last policy's, in
    each trial (one run, the same reacher-eval episodes), and how often the two differ."""
    lines = ["the deployed model minus the last policy: mean [95% t interval] (n), how often "
             "the final round deployed another policy than the last"]  # fmt: skip
    for setting in sorted({r["setting"] for r in rows}):
        rs = [r for r in rows if r["setting"] == setting and r.get("last_eval") is not None]
        p = paired([r["final_eval"] - r["last_eval"] for r in rs])
        other = sum(1 for r in rs if r["final_round"] and r["final_round"]["winner"] != "last")
        lines.append(f"  {setting}: {paired_text(p)}, {other} of {len(rs)}")
    return "\n".join(lines)


def final_rounds(rows: list[dict], setting: str) -> str:
    """Issue 40's table for one setting, a trial a line: the final round's two candidates (its own
    2 episodes of every arm), which it deployed, ``reacher-eval``'s 5 episodes of the deployed
    model and of the last policy, and what the round cost."""
    lines = ["| seed | solved at | round: accepted (episode) / last | deployed | deployed, "
             "`reacher-eval` | last, `reacher-eval` | round (s) |",
             "|---|---|---|---|---|---|---|"]  # fmt: skip
    for r in sorted((r for r in rows if r["setting"] == setting), key=lambda r: r["seed"]):
        f = r["final_round"]
        if f is None:  # a run without the round (profiling.final_episodes: 0)
            lines.append(f"| {r['seed']} | {r['solved_episode']} | no final round | | | | |")
            continue
        c = {x["name"]: x for x in f["candidates"]}
        a = c.get("accepted")
        accepted = f"{a['score']:.2f} ({a['episode']})" if a else "-"
        cells = [r["seed"], r["solved_episode"], f"{accepted} / {c['last']['score']:.2f}",
                 f["winner"], f"{r['final_eval']:.2f}", f"{r['last_eval']:.2f}",
                 f"{f['eval_time']:.1f}"]  # fmt: skip
        lines.append("| " + " | ".join(str(x) for x in cells) + " |")
    return "\n".join(lines)


def against(rows: list[dict], base: str) -> str:
    """Each setting minus ``base``, paired by seed (the same initial networks): the solved
    episode, the final and the last policy's scores, as mean [95% t interval] over n seeds."""
    by = {(r["setting"], r["seed"]): r for r in rows}
    lines = [f"paired by seed, minus {base}: mean [95% t interval] (n)"]
    for setting in sorted({r["setting"] for r in rows} - {base}):
        seeds = sorted(seed for s, seed in by if s == setting and (base, seed) in by)
        cells = []
        for key in ("solved_episode", "final_eval", "last_eval"):
            d = [
                by[setting, x][key] - by[base, x][key]
                for x in seeds
                if by[setting, x].get(key) is not None and by[base, x].get(key) is not None
            ]
            cells.append(f"{key} {paired_text(paired(d))}")
        lines.append(f"  {setting}: " + "; ".join(cells))
    return "\n".join(lines)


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
    parser.add_argument("--episode-seconds", nargs="*", default=[], metavar="SETTING=S",
                        help="a quiet learning episode of each setting (bench_update_budget.py), "
                             "for the estimated wall clock to solve")  # fmt: skip
    parser.add_argument(
        "--round-seconds", type=float, default=13.3, help="a quiet profiling round (bench_round.py)"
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
    print(table(rows, episode_s, args.round_seconds))
    print(deployed_against_last(rows))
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
