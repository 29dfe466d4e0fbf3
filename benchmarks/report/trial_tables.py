"""The tables of the trials that ``benchmarks/studies/trials.py`` runs (a setting's seeds until
solved, then on): each setting's figures, a setting against another paired by seed, what the
final rounds deployed. Read from the trials' ``trial.json`` alone; the wall clock is estimated
from a quiet learning episode and round, recorded apart (``learning-episodes.json``)."""

from __future__ import annotations

import statistics

from reacher_agent.sweeps.study import paired


def estimated_minutes(solved: int | None, episode_s: float | None, round_s: float) -> float | None:
    """Wall clock to solve on a quiet machine: the solved episode times a learning episode
    (``bench_learning_episodes``' figure for the setting), plus the profiling rounds before it
    and the final round. The trials' own clocks ran side by side and paused, so they say
    nothing of it; their curves do not depend on the load."""
    if solved is None or episode_s is None:
        return None
    return (solved * episode_s + (solved // 50 + 1) * round_s) / 60


def trial_table(rows: list[dict], episode_s: dict[str, float], round_s: float) -> str:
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


def paired_text(p: dict) -> str:
    """``paired()``'s mean, its t interval where there is one, and n: ``+1.23 [-0.5, +3.0] (3)``."""
    if p["mean"] is None:
        return "-"
    interval = "" if p["ci_t"] is None else f" [{p['ci_t'][0]:+.2f}, {p['ci_t'][1]:+.2f}]"
    return f"{p['mean']:+.2f}{interval} ({p['n']})"


def deployed_minus_last(rows: list[dict]) -> str:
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
