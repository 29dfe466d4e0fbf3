"""docs/benchmarks/first-30.md: what makes the first 30 episodes learn faster (issue 59), from
the trials' records (``benchmarks/studies/trials.py``: until solved, then on); the screens' are
:mod:`benchmarks.report.first_episodes`'."""

from __future__ import annotations

import statistics
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from benchmarks.report.first_episodes import first_at_30, median_and_each
from benchmarks.report.records import STUDY, same_host, trial_rows
from benchmarks.report.size_nstep import default_wall_clock as quiet_wall_clock
from benchmarks.report.size_nstep import quiet_runs
from benchmarks.report.wording import interval, seeds_list, span, verdict
from reacher_agent.metrics.jsonl import read_records
from reacher_agent.sweeps.study import host_name, paired

FIRST_30 = STUDY / "first-30"
PAIRS = STUDY / "first-30-pairs"  # both defaults until solved, side by side, a seed at a time
TD3 = STUDY / "first-30-td3"
GOAL_SPEED_2 = STUDY / "first-30-goal-speed-2"
OLD_GOAL_SPEED_2 = STUDY / "size-nstep-goal2"  # the previous default at goal_speed 2 (issue 48)
QUIET = STUDY / "first-30-quiet"  # the new default alone, a seed at a time (bench_train.py)

NEW = "8x1-b256-h128x128-n3-t0.02-e2"  # the default since 2026-12-25
OLD = "4x1-b256-h128x128-n3"  # the default before (configs/previous-default.yaml)


def trials(folders: Path | Sequence[Path], setting: str) -> dict[int, dict[str, Any]]:
    """A setting's finished trials by seed (the first folder that has a seed's), each with its
    training scores' first episode at 30 and score at episode 30, and its updates to solve
    (the records count them on: the solved episode's), from its metrics.jsonl."""
    out: dict[int, dict[str, Any]] = {}
    for folder in [folders] if isinstance(folders, Path) else folders:
        for row in trial_rows(folder):
            if row["setting"] != setting or row["seed"] in out:
                continue
            run = Path(folder) / f"{setting}_seed-{row['seed']}"
            episodes = read_records(run / "metrics.jsonl", "episode")
            scores = [r["score_mean"] for r in episodes]
            solved = row["solved_episode"]
            updates = None if solved is None else episodes[solved - 1]["updates"]
            out[row["seed"]] = {**row, "first_30": first_at_30(scores), "score_30": scores[29],
                                "updates": updates, "folder": run}  # fmt: skip
    return dict(sorted(out.items()))


def one_host(a: dict[int, dict[str, Any]], b: dict[int, dict[str, Any]]) -> list[int]:
    """The seeds whose trials in ``a`` and ``b`` ran on one kind of host: those that pair."""
    return [s for s in sorted(set(a) & set(b)) if same_host(a[s]["folder"], b[s]["folder"])]


def previous_default() -> dict[int, dict[str, Any]]:
    """The previous default's trials run beside the new one's (the same tree and host, the
    deployed model scored with the same ``reacher-eval --seed``)."""
    return trials([FIRST_30, PAIRS], OLD)


def trials_table(columns: Sequence[tuple[str, Path | Sequence[Path], str]]) -> str:
    """Each (label, folder, setting)'s trials: solved episode, first training episode at 30,
    the score at episode 30, updates to solve, the deployed model's reacher-eval."""
    lines = ["| run | seeds | solved episode | first training episode >= 30 | training score at "
             "episode 30 | updates to solve | deployed model (`reacher-eval --seed`) |",
             "|---|---|---|---|---|---|---|"]  # fmt: skip
    for label, folder, setting in columns:
        rows = list(trials(folder, setting).values())
        if not rows:
            lines.append(f"| {label} | (none finished yet) | | | | | |")
            continue

        def pick(key: str, rows: list[dict] = rows) -> list:
            return [r[key] for r in rows]

        evals = {r.get("eval_seed") for r in rows}
        seed_words = "" if evals == {None} else f" (--seed {', '.join(map(str, evals))})"
        lines.append(
            f"| {label} | {','.join(str(r['seed']) for r in rows)} | "
            f"{median_and_each(pick('solved_episode'), 0)} | "
            f"{median_and_each(pick('first_30'), 0)} | {median_and_each(pick('score_30'), 1)} | "
            f"{median_and_each(pick('updates'), 0)} | "
            f"{median_and_each(pick('final_eval'), 2)}{seed_words} |"
        )
    return "\n".join(lines)


def wall_clock_pairs() -> dict[int, tuple[float, float]]:
    """(new, old) seconds to solve by seed, from trials of both that ran side by side (two at
    once, a seed at a time): the first-30 trials with ``side_by_side`` 2 and the pairs' folder."""
    out = {}
    for folder in (FIRST_30, PAIRS):
        rows = [r for r in trial_rows(folder) if r.get("side_by_side") == 2]
        by = {(r["setting"], r["seed"]): r["wall_time_to_solve"] for r in rows}
        for seed in sorted({s for _, s in by}):
            if (NEW, seed) in by and (OLD, seed) in by:
                out[seed] = (by[NEW, seed], by[OLD, seed])
    return dict(sorted(out.items()))


def wall_clock_table() -> str:
    pairs = wall_clock_pairs()
    if not pairs:
        return "(no pair finished yet)"
    lines = [
        "| seed | new default (min) | previous default (min) | new / previous |",
        "|---|---|---|---|",
    ]
    for seed, (new, old) in pairs.items():
        lines.append(f"| {seed} | {new / 60:.1f} | {old / 60:.1f} | {new / old:.2f} |")
    p = paired([(new - old) / 60 for new, old in pairs.values()])
    ratio = statistics.median(new / old for new, old in pairs.values())
    lines.append("")
    lines.append(f"New minus previous, paired by seed: {interval(p, 1)} min "
                 f"({verdict(p, 'slower', 'faster')}; {len(pairs)} seeds), the median ratio "
                 f"{ratio:.2f}.")  # fmt: skip
    return "\n".join(lines)


def goal_speed_2_table() -> str:
    """The new default at goal_speed 2 against the previous default's trials there (issue 48's),
    by seed."""
    new = trials(GOAL_SPEED_2, NEW)
    old = trials(OLD_GOAL_SPEED_2, OLD)
    lines = [
        "| seed | solved, new default | solved, previous default | deployed model, new |",
        "|---|---|---|---|",
    ]
    for seed in sorted(set(new) | set(old)):
        n, o = new.get(seed), old.get(seed)
        show = lambda r, k, f: "-" if r is None or r[k] is None else format(r[k], f)  # noqa: E731
        lines.append(
            f"| {seed} | {show(n, 'solved_episode', 'd')} | "
            f"{show(o, 'solved_episode', 'd')} | {show(n, 'final_eval', '.2f')} |"
        )
    return "\n".join(lines)


def floors_table() -> str:
    """The issue's floors against the records: met only on 5 seeds and within each bound."""
    new = trials(FIRST_30, NEW)
    five = len(new) >= 5
    solved = [r["solved_episode"] for r in new.values()]
    met = lambda ok: "met" if ok and five else "not met" if five else "open"  # noqa: E731
    rows = []
    if new:
        known = [s for s in solved if s is not None]
        rows += [
            ("median solved episode at most 103",
             f"{statistics.median(known):.0f}" if known else "-",
             met(len(known) == len(solved) and statistics.median(known) <= 103)),
            ("no seed solved after episode 106", seeds_list(solved),
             met(all(s is not None and s <= 106 for s in solved))),
            ("every seed's training score at 30 by episode 30",
             seeds_list([r["first_30"] for r in new.values()]),
             met(all(r["first_30"] is not None and r["first_30"] <= 30 for r in new.values()))),
            ("every deployed model 37 or more (`reacher-eval --seed 7`)",
             seeds_list([r["final_eval"] for r in new.values()], 2),
             met(all(r["final_eval"] >= 37 and r.get("eval_seed") == 7 for r in new.values()))),
        ]  # fmt: skip
    pairs = wall_clock_pairs()
    if pairs:
        ratios = [new_s / old_s for new_s, old_s in pairs.values()]
        rows.append(("wall clock to solve at most the previous default's, paired by seed",
                     f"{seeds_list(ratios, 2)} (new / previous)",
                     "met" if len(pairs) >= 5 and max(ratios) <= 1 else
                     "not met" if len(pairs) >= 5 else "open"))  # fmt: skip
    fast, slow = trials(GOAL_SPEED_2, NEW), trials(OLD_GOAL_SPEED_2, OLD)
    if fast:
        both = sorted(set(fast) & set(slow))
        ok = all(fast[s]["solved_episode"] is not None and
                 fast[s]["solved_episode"] <= slow[s]["solved_episode"] for s in both)  # fmt: skip
        rows.append(
            (
                "`goal_speed` 2 no later than the previous default, by seed",
                f"{seeds_list([fast[s]['solved_episode'] for s in both])} against "
                f"{seeds_list([slow[s]['solved_episode'] for s in both])}",
                "met" if ok and len(both) >= 3 else "not met" if len(both) >= 3 else "open",
            )
        )
    return "\n".join(["| floor | measured | |", "|---|---|---|",
                      *(f"| {a} | {b} | {c} |" for a, b, c in rows)])  # fmt: skip


def against_previous(metrics: Sequence[tuple[str, str, tuple[str, str], int]] = (
        ("solved_episode", "solved episode", ("later", "earlier"), 1),
        ("first_30", "first training episode >= 30", ("later", "earlier"), 1),
        ("score_30", "training score at episode 30", ("higher", "lower"), 2),
        ("updates", "updates to solve", ("more", "fewer"), 0),
        ("final_eval", "deployed model", ("higher", "lower"), 2))) -> str:  # fmt: skip
    """The new default minus the previous one (its trials beside the new one's), paired by
    seed."""
    new, old = trials(FIRST_30, NEW), previous_default()
    seeds = one_host(new, old)
    if not seeds:
        return "(no seed of the new default finished yet)"
    lines = [
        f"New default minus the previous one, paired by seed ({', '.join(map(str, seeds))}): "
        "mean [95% t interval]",
        "",
        "| measure | difference | |",
        "|---|---|---|",
    ]
    for key, label, words, digits in metrics:
        p = paired([new[s][key] - old[s][key] for s in seeds])
        lines.append(f"| {label} | {interval(p, digits)} | {verdict(p, *words)} |")
    return "\n".join(lines)


def first_30_finding() -> tuple[str, str, str]:
    """The index's row of the first-30 study."""
    new, old = trials(FIRST_30, NEW), previous_default()
    seeds = one_host(new, old)
    solved = paired([new[s]["solved_episode"] - old[s]["solved_episode"] for s in seeds])
    first = paired([new[s]["first_30"] - old[s]["first_30"] for s in seeds])
    final = paired([new[s]["final_eval"] - old[s]["final_eval"] for s in seeds])
    return (
        "The first 30 episodes (issue 59)",
        f"{NEW} (the default since 2026-12-25) against {OLD} on seeds "
        f"{', '.join(map(str, seeds))}: solved {interval(solved, 1)}, "
        f"{verdict(solved, 'later', 'earlier')} "
        f"({seeds_list([new[s]['solved_episode'] for s in seeds])} against "
        f"{seeds_list([old[s]['solved_episode'] for s in seeds])}); first training episode at "
        f"30 {interval(first, 1)}, {verdict(first, 'later', 'earlier')}; deployed model "
        f"{interval(final)}, {verdict(final)}",
        "first-30.md",
    )


def default_wall_clock() -> str:
    """The default's quiet wall clock to solve, as the README and the guides give it."""
    return quiet_wall_clock(NEW, QUIET)


def quiet_table() -> str:
    """The default's runs until solved, each alone (adaptive threads): the solved episode and the
    minutes, by seed, and what profiling cost them."""
    runs = quiet_runs(NEW, QUIET)
    if not runs:
        return "(no quiet run yet)"
    lines = ["| seed | solved episode | wall clock to solve (min) | host |", "|---|---|---|---|"]
    for run in runs:
        minutes = run["solved"]["wall_time"] / 60
        lines.append(f"| {run['seed']} | {run['solved']['episode']} | {minutes:.2f} | "
                     f"{host_name(run['host'])} |")  # fmt: skip
    return "\n".join([*lines, "", f"Beside them, {quiet_profiling(runs)}."])


def quiet_profiling(runs: list[dict[str, Any]] | None = None) -> str:
    """What profiling costs the default's runs measured alone (``runs``, :func:`quiet_runs`'
    if the caller has not read them): its rounds until solved and its final round, against the
    whole (episodes' wall clock to solve, the rounds, the final)."""
    runs = quiet_runs(NEW, QUIET) if runs is None else runs
    if not runs:
        return "(no quiet run yet)"
    rounds, finals, shares = [], [], []
    for run in runs:
        solved = run["solved"]["episode"]
        mine = [r["eval_time"] for r in run["records"]
                if r["event"] == "profiling" and r["episode"] <= solved]  # fmt: skip
        final = run["final"]["eval_time"]
        rounds += mine
        finals.append(final)
        spent = sum(mine) + final
        shares.append(100 * spent / (run["solved"]["wall_time"] + spent))
    return (
        f"its profiling rounds until solved took {span(rounds)} s each and the final round "
        f"{span(finals)} s: {span(shares)}% of a run (median {statistics.median(shares):.1f}%, "
        f"{len(runs)} seeds)"
    )
