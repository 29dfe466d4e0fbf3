"""docs/benchmarks/update-budget.md and final-round.md: the update budget's trials (issue 36) and
the model a run deploys (issue 40)."""

from __future__ import annotations

import json
from typing import Any

from benchmarks.report.records import STUDY, trial_rows
from benchmarks.report.trial_tables import final_rounds, trial_table
from benchmarks.report.wording import interval, span, verdict
from reacher_agent.sweeps.study import paired

UPDATE_BUDGET = STUDY / "update-budget"


def quiet_figures() -> tuple[dict[str, float], float]:
    """A quiet learning episode of each schedule and a quiet round, as recorded apart
    (``learning-episodes.json``): what the estimated wall clock multiplies by."""
    data = json.loads((UPDATE_BUDGET / "learning-episodes.json").read_text())
    return data["learning_episode_s"], data["round_s"]


def update_budget_table() -> str:
    return trial_table(trial_rows(UPDATE_BUDGET), *quiet_figures())


# the measures a schedule is paired on, and the words for a difference above and below 0
AGAINST = {"solved_episode": ("later", "earlier"), "final_eval": ("higher", "lower"),
           "last_eval": ("higher", "lower")}  # fmt: skip


def paired_against(base: str = "1x1") -> dict[str, tuple[list[int], dict[str, dict[str, Any]]]]:
    """Each schedule's seeds paired with ``base`` and its difference from it in each measure of
    :data:`AGAINST`, paired by seed."""
    rows = trial_rows(UPDATE_BUDGET)
    by = {(r["setting"], r["seed"]): r for r in rows}
    out = {}
    for setting in sorted({r["setting"] for r in rows} - {base}):
        seeds = sorted(s for (name, s) in by if name == setting and (base, s) in by)
        out[setting] = (seeds, {key: paired([by[setting, s][key] - by[base, s][key]
                                             for s in seeds]) for key in AGAINST})  # fmt: skip
    return out


def update_budget_against(base: str = "1x1") -> str:
    """Each schedule minus ``base``, paired by seed: the solved episode, the final policy's and
    the last policy's scores."""
    lines = [f"| setting | seeds paired with {base} | solved episode | final policy | "
             "last policy |", "|---|---|---|---|---|"]  # fmt: skip
    count = 0
    for setting, (seeds, ps) in paired_against(base).items():
        cells = []
        for key, words in AGAINST.items():
            p = ps[key]
            cells.append(interval(p) + ("" if p["ci_t"] is None else f", {verdict(p, *words)}"))
            count += p["ci_t"] is not None
        lines.append(f"| {setting} | {', '.join(map(str, seeds))} | " + " | ".join(cells) + " |")
    return (
        f"Paired by seed against {base}, mean [95% t interval]; {count} intervals, "
        "uncorrected; a setting with one seed has none:\n\n" + "\n".join(lines)
    )


def final_round_table(setting: str = "4x1-b256") -> str:
    return final_rounds(trial_rows(UPDATE_BUDGET), setting)


def deployed_against_last(setting: str | None = None) -> str:
    """The deployed model's ``reacher-eval`` score minus the last policy's, over the trials of
    one setting (or all), and in how many the final round deployed another policy."""
    rows = [r for r in trial_rows(UPDATE_BUDGET) if setting in (None, r["setting"])]
    rows = [r for r in rows if r.get("last_eval") is not None]
    p = paired([r["final_eval"] - r["last_eval"] for r in rows])
    other = sum(1 for r in rows if r["final_round"] and r["final_round"]["winner"] != "last")
    settings = len({r["setting"] for r in rows})
    deployed = [r["final_eval"] for r in rows]
    low_last = [f"{r['last_eval']:.2f}" for r in rows if r["last_eval"] < 30]
    reached = sum(x >= 30 for x in deployed)
    return (
        f"{len(rows)} trials of {settings} schedule{'s' if settings > 1 else ''}: the final round "
        f"deployed another policy than the last in {other}; deployed - last {interval(p)} "
        f"({verdict(p)}); {'every' if reached == len(rows) else reached} deployed model scored "
        f"30 or more ({min(deployed):.2f}-{max(deployed):.2f}), "
        + (
            f"{len(low_last)} of the last policies did not ({', '.join(low_last)})"
            if low_last
            else "so did every last policy"
        )
    )


def profiling_share() -> str:
    """Profiling's share of each trial (its rounds' evaluation time against its training time,
    both on one contended thread), 1x1 and the other schedules, from trial.json."""
    rows = trial_rows(UPDATE_BUDGET)
    share = lambda rs: [100 * r["profiling_time"] / r["train_time"] for r in rs]  # noqa: E731
    one = share(r for r in rows if r["setting"] == "1x1")
    rest = share(r for r in rows if r["setting"] != "1x1")
    return f"{span(one, 2)}% at 1x1, {span(rest, 2)}% at the others"


def against_in_words(base: str = "1x1") -> str:
    """update_budget_against's verdicts in words: which schedules solve later or earlier than
    ``base`` (paired by seed), which are not resolved, which ran one seed; the final policies."""
    groups: dict[str, dict[str, list[str]]] = {"solved_episode": {}, "final_eval": {}}
    for setting, (_, ps) in paired_against(base).items():
        for key, out in groups.items():
            p = ps[key]
            word = "one seed" if p["ci_t"] is None else verdict(p, *AGAINST[key])
            out.setdefault(word, []).append(setting)

    def say(key: str) -> str:
        order = (*AGAINST[key], "not resolved", "one seed")
        return "; ".join(f"{w}: {', '.join(groups[key][w])}" for w in order if w in groups[key])

    return (
        f"Against {base}, paired by seed, the solved episode: {say('solved_episode')}. "
        f"The final policy: {say('final_eval')}."
    )
