"""docs/benchmarks/size-nstep.md: the networks' size and n-step targets (issue 48), and the
default's quiet wall clock that the README and the guides give."""

from __future__ import annotations

import statistics
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from benchmarks.report.records import STUDY, same_host, trial_rows
from benchmarks.report.trial_tables import trial_table
from benchmarks.report.wording import interval, seeds_list, verdict
from reacher_agent.metrics.jsonl import read_records
from reacher_agent.sweeps.study import host_name, paired

SIZE_NSTEP = STUDY / "size-nstep"


SIZE_NSTEP_QUIET = STUDY / "size-nstep-quiet"  # bench_train.py's runs, one at a time


TODAY = "4x1-b256-h400x300-n1"  # the default until 2026-12-22, the study weighed the rest against


def size_nstep_table(folder: Path = SIZE_NSTEP) -> str:
    """Each setting's trials so far (their wall clocks ran side by side: not shown here; the
    quiet ones are measured apart)."""
    rows = trial_rows(folder)
    if not rows:
        return "(no trial finished yet)"
    table = trial_table(rows, {}, 0.0)
    header, _, *body = table.splitlines()

    def drop(line: str) -> str:
        cells = line.split(" | ")
        del cells[3]  # the estimated wall clock: it needs a quiet learning episode per setting
        return " | ".join(cells)

    header = drop(header)
    return "\n".join([header, "|---" * (header.count(" | ") + 1) + "|", *map(drop, body)])


def one_host_seeds(setting: str, base: str, seeds: Sequence[int]) -> list[int]:
    """Those of ``seeds`` whose trials of ``setting`` and ``base`` in this study ran on one kind
    of host (:func:`~benchmarks.report.records.same_host`): the seeds that pair."""
    folder = lambda name, seed: SIZE_NSTEP / f"{name}_seed-{seed}"  # noqa: E731
    return [s for s in seeds if same_host(folder(setting, s), folder(base, s))]


AGAINST_METRICS = {  # a trial's key: its column, and the words for a difference above and below 0
    "solved_episode": ("solved episode", ("later", "earlier")),
    "first_deterministic_30": ("first deterministic >= 30", ("later", "earlier")),
    "final_eval": ("final policy", ("higher", "lower")),
    "last_eval": ("last policy", ("higher", "lower")),
    "worst_drop_after_solving": ("worst drop after solving", ("larger", "smaller")),
}


def size_nstep_against(
    base: str = TODAY,
    settings: Sequence[str] | None = None,
    metrics: Sequence[str] = ("solved_episode", "first_deterministic_30", "final_eval"),
) -> str:
    """Each setting (of ``settings``; every other one by default) minus ``base``, paired by
    seed where both ran on one kind of host (:func:`trial_host`), in ``metrics`` (keys of
    :data:`AGAINST_METRICS`); the seeds left out for another host are named."""
    rows = trial_rows(SIZE_NSTEP)
    if not any(r["setting"] == base for r in rows):
        return f"(no trial of {base} finished yet: nothing to pair with)"
    by = {(r["setting"], r["seed"]): r for r in rows}
    lines = [f"| setting | seeds paired with {base} | left out (another host) | "
             + " | ".join(AGAINST_METRICS[key][0] for key in metrics) + " |",
             "|---" * (len(metrics) + 3) + "|"]  # fmt: skip
    count = 0
    for setting in settings or sorted({r["setting"] for r in rows} - {base}):
        both = sorted(s for (name, s) in by if name == setting and (base, s) in by)
        seeds = one_host_seeds(setting, base, both)
        apart = ", ".join(str(s) for s in both if s not in seeds) or "-"
        if not seeds:
            lines.append(f"| {setting} | - | {apart} |" + " - |" * len(metrics))
            continue
        cells = []
        for key in metrics:
            p = paired([by[setting, s][key] - by[base, s][key] for s in seeds])
            words = AGAINST_METRICS[key][1]
            cells.append(interval(p) + ("" if p["ci_t"] is None else f", {verdict(p, *words)}"))
            count += p["ci_t"] is not None
        lines.append(f"| {setting} | {', '.join(map(str, seeds))} | {apart} | "
                     + " | ".join(cells) + " |")  # fmt: skip
    return (
        f"Paired by seed against {base} where both trials ran on one kind of host, mean [95% t "
        f"interval]; {count} intervals, uncorrected:\n\n" + "\n".join(lines)
    )


CHOSEN = "4x1-b256-h128x128-n3"  # the study's finalist, the default 2026-12-22 to -25


def quiet_runs(setting: str = "*", where: Path | None = None) -> list[dict[str, Any]]:
    """The quiet runs of a setting (every setting's by default) in ``where`` (this study's by
    default), each with its records and its host, solved and final records."""
    runs = []
    for folder in sorted((where or SIZE_NSTEP_QUIET).glob(f"{setting}_seed-*")):
        records = read_records(folder / "metrics.jsonl")
        first = {}
        for r in records:
            first.setdefault(r["event"], r)
        name, seed = folder.name.rsplit("_seed-", 1)
        ends = {event: first[event] for event in ("host", "solved", "final")}
        runs.append({"name": folder.name, "setting": name, "seed": seed, "records": records,
                     **ends})  # fmt: skip
    return runs


def goal_speed_2_solved(setting: str = CHOSEN) -> list[int | None]:
    """The solved episodes of a setting's ``goal_speed`` 2 trials."""
    return [r["solved_episode"] for r in trial_rows(STUDY / "size-nstep-goal2")
            if r["setting"] == setting]  # fmt: skip


def chosen_against(chosen: str = CHOSEN, base: str = TODAY) -> tuple[list, list, dict, dict]:
    """The chosen setting's trials, those of its seeds that ``base`` ran too on one kind of host
    (:func:`trial_host`), and the paired differences on them: the deployed model's, the solved
    episode's."""
    rows = trial_rows(SIZE_NSTEP)
    mine = sorted((r for r in rows if r["setting"] == chosen), key=lambda r: r["seed"])
    theirs = {r["seed"]: r for r in rows if r["setting"] == base}
    pairing = one_host_seeds(chosen, base, [r["seed"] for r in mine if r["seed"] in theirs])
    shared = [r for r in mine if r["seed"] in pairing]
    p = paired([r["final_eval"] - theirs[r["seed"]]["final_eval"] for r in shared])
    q = paired([r["solved_episode"] - theirs[r["seed"]]["solved_episode"] for r in shared])
    return mine, shared, p, q


def size_nstep_floors(chosen: str = CHOSEN, base: str = TODAY) -> str:
    """The issue's floors, each checked on the committed records of the chosen setting: its
    median solved episode, every seed's deployed model, its deployed model against the previous
    default's on their shared seeds (the 95% lower bound above -1.0), ``goal_speed`` 2."""
    mine, shared, p, q = chosen_against(chosen, base)
    solved = [r["solved_episode"] for r in mine]
    finals = [r["final_eval"] for r in mine]
    low = p["ci_t"][0] if p["ci_t"] else None
    quiet = [run["solved"]["wall_time"] / 60 for run in quiet_runs(chosen)]
    quiet_median = statistics.median(quiet) if quiet else float("nan")
    quiet_text = (f"{quiet_median:.2f} min over {len(quiet)} seeds (at most {max(quiet):.2f})"
                  if quiet else "no quiet run yet")  # fmt: skip
    goal2_solved = goal_speed_2_solved(chosen)

    def mark(enough: bool, ok: bool) -> str:
        return "(still to run)" if not enough else "holds" if ok else "**not met**"

    lines = [
        "| floor | the records | |",
        "|---|---|---|",
        f"| median solved episode <= 110 over 5 seeds | {statistics.median(solved):g} over "
        f"{len(solved)} seeds ({seeds_list(solved)}) | "
        f"{mark(len(solved) >= 5, statistics.median(solved) <= 110)} |",
        f"| median wall clock to solve <= 4 min over 5 seeds, quiet | {quiet_text} | "
        f"{mark(len(quiet) >= 5, quiet_median <= 4)} |",
        f"| every seed's deployed model >= 37 | {seeds_list(finals, 2)} | "
        f"{mark(len(finals) >= 5, min(finals) >= 37)} |",
        f"| deployed model - {base}'s, paired, 95% lower bound > -1.0 | {interval(p)} over "
        f"seeds {', '.join(str(r['seed']) for r in shared)} | "
        f"{mark(len(shared) >= 5, low is not None and low > -1.0)} |",
        f"| (solved episode - {base}'s, paired) | {interval(q)}, {verdict(q, 'later', 'earlier')} "
        "| |",
        f"| `goal_speed` 2: every one of 3 seeds solves by episode 150 | "
        f"{seeds_list(goal2_solved) if goal2_solved else 'no trial yet'} | "
        f"{mark(len(goal2_solved) >= 3, all(e is not None and e <= 150 for e in goal2_solved))} |",
    ]
    return "\n".join(lines)


def default_wall_clock(chosen: str = CHOSEN, where: Path | None = None) -> str:
    """A setting's quiet wall clock to solve (the default's of 2026-12-22 by default), as the
    README and the guides give the default's."""
    runs = [(run["solved"]["wall_time"] / 60, run["solved"]["episode"], host_name(run["host"]))
            for run in quiet_runs(chosen, where)]  # fmt: skip
    minutes, episodes, hosts = zip(*runs, strict=True)
    return (
        f"a median of {statistics.median(minutes):.1f} minutes over {len(runs)} seeds (at most "
        f"{max(minutes):.1f}; solved at episodes {min(episodes)}-{max(episodes)}), measured "
        f"alone on 2 cores of {' and '.join(sorted(set(hosts)))}"
    )


def size_nstep_finding() -> tuple[str, str, str]:
    """The index's row of the size and n-step study."""
    _, shared, p, q = chosen_against()
    goal2 = goal_speed_2_solved()
    return (
        "The networks' size and n-step targets (issue 48)",
        f"{CHOSEN} (the default from 2026-12-22 to -25) against {TODAY} on seeds "
        f"{', '.join(str(r['seed']) for r in shared)}: solved {interval(q)}, "
        f"{verdict(q, 'later', 'earlier')}; deployed model {interval(p)}, {verdict(p)}; at "
        f"`goal_speed` 2 it solved at {seeds_list(goal2)} ({len(goal2)} seeds)",
        "size-nstep.md",
    )


def size_nstep_quiet() -> str:
    """The quiet wall clocks: one ``reacher-train`` at a time, nothing else running
    (``bench_train.py``), the thread count as the default chooses it; and whether each run's
    curve is its study trial's, bit for bit (the trials ran on one thread, some on another host)."""
    lines = ["| setting | seed | host | torch threads | solved episode | wall clock to solve | "
             "final round | same curve as the trial |", "|---" * 8 + "|"]  # fmt: skip
    by_setting: dict[str, list[tuple[int, float]]] = {}
    round_times: dict[str, list[float]] = {}
    final_times: dict[str, list[float]] = {}
    shares: dict[str, list[float]] = {}
    for run in quiet_runs():
        setting, seed, records = run["setting"], run["seed"], run["records"]
        host, solved, final = run["host"], run["solved"], run["final"]
        by_setting.setdefault(setting, []).append((solved["episode"], solved["wall_time"] / 60))
        rounds = [r["eval_time"] for r in records if r["event"] == "profiling"]
        round_times.setdefault(setting, []).extend(rounds)
        final_times.setdefault(setting, []).append(final["eval_time"])
        shares.setdefault(setting, []).append(
            (sum(rounds) + final["eval_time"]) / (solved["wall_time"] + final["eval_time"])
        )
        scores = [r["scores"] for r in records if r["event"] == "episode"]
        trial = SIZE_NSTEP / run["name"] / "metrics.jsonl"
        if trial.exists():
            theirs = [r["scores"] for r in read_records(trial) if r["event"] == "episode"]
            same = "yes" if theirs[: len(scores)] == scores else "no"
        else:
            same = "(no trial)"
        threads = sorted({r["torch_threads"] for r in records if r["event"] == "episode"})
        lines.append(
            f"| {setting} | {seed} | {host_name(host)} | {host['torch_threads']} "
            f"({', '.join(map(str, threads))}) | {solved['episode']} | "
            f"{solved['wall_time'] / 60:.2f} min | {final['eval_time']:.1f} s, deployed "
            f"{final['winner']} ({final['score']:.2f}) | {same} |"
        )
    medians = [
        f"{setting}: over {len(runs)} seeds, the median solved episode "
        f"{statistics.median(e for e, _ in runs):g}, the median wall clock to solve "
        f"{statistics.median(m for _, m in runs):.2f} min (at most {max(m for _, m in runs):.2f})"
        for setting, runs in by_setting.items()
    ]

    def spread(values: Sequence[float], scale: float = 1.0) -> str:
        return f"{scale * min(values):.1f}-{scale * max(values):.1f}" if values else "-"

    costs = [
        f"{setting}: a profiling round took {spread(round_times[setting])} s "
        f"({len(round_times[setting])} rounds), the final round {spread(final_times[setting])} s; "
        f"together {spread(shares[setting], 100)}% of a run until solved"
        for setting in by_setting
    ]
    return "\n".join(lines) + "\n\n" + "\n".join(medians) + "\n\n" + "\n".join(costs)


def td3_against_ddpg(setting: str = CHOSEN) -> str:
    """TD3 minus DDPG under ``setting``, paired by seed: the solved episode, the deployed model."""
    td3 = {r["seed"]: r for r in trial_rows(STUDY / "size-nstep-td3") if r["setting"] == setting}
    ddpg = {r["seed"]: r for r in trial_rows(SIZE_NSTEP) if r["setting"] == setting}
    seeds = sorted(set(td3) & set(ddpg))
    solved = paired([td3[s]["solved_episode"] - ddpg[s]["solved_episode"] for s in seeds])
    final = paired([td3[s]["final_eval"] - ddpg[s]["final_eval"] for s in seeds])
    return (
        f"TD3 minus DDPG, paired by seed ({', '.join(map(str, seeds))}): solved "
        f"{interval(solved)}, {verdict(solved, 'later', 'earlier')}; deployed model "
        f"{interval(final)}, {verdict(final)}."
    )


def against_in_words(
    base: str, setting: str, metrics: Sequence[str] = tuple(AGAINST_METRICS)
) -> str:
    """``setting`` minus ``base`` in words, paired as :func:`size_nstep_against` pairs: each
    measure's verdict on the seeds both ran on one kind of host."""
    by = {(r["setting"], r["seed"]): r for r in trial_rows(SIZE_NSTEP)}
    seeds = one_host_seeds(setting, base, [s for (name, s) in sorted(by)
                                           if name == setting and (base, s) in by])  # fmt: skip
    if not seeds:
        return f"{setting} against {base}: no seed ran both on one kind of host, so no pair."
    words = []
    for key in metrics:
        p = paired([by[setting, s][key] - by[base, s][key] for s in seeds])
        words.append(f"{AGAINST_METRICS[key][0]} {verdict(p, *AGAINST_METRICS[key][1])}")
    return (f"{setting} against {base}, on the {len(seeds)} seeds paired "
            f"({', '.join(map(str, seeds))}): {'; '.join(words)}.")  # fmt: skip
