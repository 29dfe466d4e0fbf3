"""The tables and figures of the benchmark pages that come from committed records, computed
here so that a page cannot disagree with its records (issue 49). Each page holds Cog blocks
that call these functions; from the repository root,

    .venv/bin/cog -r -I benchmarks docs/benchmarks/*.md

writes them again, and ``tests/test_docs.py`` fails when a block differs from what the records
give today. Paths are relative to the repository root.

The wording is the records' too, where it depends on them: an interval that crosses 0 is "not
resolved" (:func:`verdict`), and a count says how many runs it counts.
"""

from __future__ import annotations

import functools
import json
import statistics
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import update_budget as ub

from reacher_agent.metrics.jsonl import read_records
from reacher_agent.sweeps.study import host_name, paired, summarize

STUDY = Path("benchmarks/study")


# -- wording ---------------------------------------------------------------------------------


def interval(p: dict[str, Any], digits: int = 2, with_p: bool = False) -> str:
    """``+1.23 [-0.50, +2.96]`` (and ``(p 0.134)``): a paired difference's mean and t interval;
    "0 on every seed" where every difference is 0 (no interval)."""
    if p["mean"] is None:
        return "-"
    if p["ci_t"] is None:
        return "0 on every seed" if p["mean"] == 0 else f"{p['mean']:+.{digits}f} (one pair)"
    low, high = p["ci_t"]
    text = f"{p['mean']:+.{digits}f} [{low:+.{digits}f}, {high:+.{digits}f}]"
    if with_p:
        text += " (<0.001)" if p["p_t"] < 0.001 else f" ({p['p_t']:.3f})"
    return text


def verdict(p: dict[str, Any], larger: str = "higher", smaller: str = "lower") -> str:
    """What an interval allows one to say: ``larger`` or ``smaller`` where it excludes 0, else
    "not resolved" (never "the same" or "as good": the interval holds both)."""
    if p["ci_t"] is None:
        return "not resolved"
    low, high = p["ci_t"]
    return larger if low > 0 else smaller if high < 0 else "not resolved"


def unresolved(ps: Sequence[dict[str, Any]]) -> bool:
    return all(verdict(p) == "not resolved" for p in ps)


def seeds_list(values: Sequence[Any], digits: int = 0) -> str:
    return ", ".join("-" if v is None else f"{v:.{digits}f}" for v in values)


# -- the sweeps' studies (reacher-sweep summarize) -------------------------------------------

# a study: its folders, the name on the page of each group (summarize's labels), and the groups
# besides vanilla that its comparisons are against
STUDIES: dict[str, tuple[tuple[str, ...], dict[str, str], tuple[str, ...]]] = {
    "restore": (
        ("restore-goal-speed-2", "restore-goal-speed-2-full", "restore-goal-speed-2-parameters"),
        {"variant=vanilla": "vanilla", "variant=three_points": "three_points",
         "restore=full": "full restore",
         "restore=parameters": "control (`actor_critic`, `restore: parameters`)"},
        ("variant=three_points", "restore=parameters"),
    ),
    "issue26-default": (
        ("profiling-default",),
        {"variant=vanilla": "default, vanilla", "variant=three_points": "default, three_points"},
        (),
    ),
    "issue26-goal-speed-2": (
        ("profiling-goal-speed-2", "profiling-goal-speed-2-actor-critic",
         "profiling-goal-speed-2-e25"),
        {"variant=vanilla": "goal_speed 2, vanilla",
         "variant=three_points": "goal_speed 2, three_points",
         "scope=actor_critic": "goal_speed 2, three_points, `scope: actor_critic`",
         "eval_episodes=25": "goal_speed 2, three_points, `eval_episodes: 25`"},
        ("variant=three_points",),
    ),
}  # fmt: skip


@functools.cache
def study(key: str) -> dict[str, dict[str, Any]]:
    folders, _, against = STUDIES[key]
    return summarize([STUDY / f for f in folders], against=list(against))


def name(key: str, label: str) -> str:
    return STUDIES[key][1][label]


def short(key: str, label: str) -> str:
    """The name without its parenthesis: "control" for "control (`actor_critic`, ...)"."""
    return name(key, label).split(" (")[0]


def settings_table(*keys: str) -> str:
    """Per setting of one or more studies: the final training scores, solved episodes, worst
    drops, episodes below 30 and the final policies, each seed's."""
    lines = ["| setting | final (last 10), ± over n | solved at | worst drop after reaching 30 "
             "| episodes < 30 after: raw; trailing mean | final policy (± over n) |",
             "|---|---|---|---|---|---|"]  # fmt: skip
    for key in keys:
        for label, row in study(key).items():
            below, trailing = row["episodes_below"], row["episodes_below_trailing"]
            raw = "0 on every seed" if not any(below) else seeds_list(below)
            finals = row["final_eval"]
            lines.append(
                f"| {name(key, label)} | {row['final_mean']:.2f} ± {row['final_std']:.2f} | "
                f"{seeds_list(row['solved'])} | {seeds_list(row['worst_drop'], 2)} | "
                f"{raw}; {seeds_list(trailing) if any(trailing) else 0} | "
                f"{seeds_list(finals, 2)} ({statistics.mean(finals):.2f} ± "
                f"{statistics.stdev(finals):.2f}) |"
            )
    return "\n".join(lines)


PAIRED_METRICS = {"final": "final (last 10)", "worst_drop": "worst drop",
                  "episodes_below": "episodes < 30, raw", "final_eval": "final policy",
                  "dip_after_round": "points lost after a round"}  # fmt: skip


def compared(key: str, setting: str, against: str) -> dict[str, dict[str, Any]]:
    """``setting`` minus ``against`` (a group label, or "vanilla"), paired by seed."""
    row = study(key)[setting]
    return row["vs_baseline"] if against == "vanilla" else row["vs_others"][against]


def paired_table(key: str, pairs: Sequence[tuple[str, str]], metrics: Sequence[str]) -> str:
    """The paired differences, mean [95% t interval] (p), of each (setting, against)."""
    lines = ["| comparison | " + " | ".join(PAIRED_METRICS[m] for m in metrics) + " |",
             "|---" * (len(metrics) + 1) + "|"]  # fmt: skip
    count = 0
    for setting, against in pairs:
        diffs = compared(key, setting, against)
        cells = []
        for metric in metrics:
            p = diffs[metric]
            cells.append("" if p["mean"] is None else interval(p, with_p=True))
            count += p["ci_t"] is not None
        base = "vanilla" if against == "vanilla" else short(key, against)
        lines.append(f"| {short(key, setting)} - {base} | " + " | ".join(cells) + " |")
    return (f"Paired differences, mean [95% t interval] (p), 5 seeds; **{count} intervals**, "
            "p values uncorrected for their number. Where every seed's difference is 0 the "
            'interval is undefined ("0 on every seed"):\n\n' + "\n".join(lines))  # fmt: skip


def after_rounds_table(key: str) -> str:
    """The points each of the 5 training episodes after a round lose against the mean of the 5
    before it, by the candidate the round kept (vanilla: at the same episodes)."""
    lines = ["| setting | kept | rounds | +1 | +2 | +3 | +4 | +5 | largest loss at +1 |",
             "|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for label, row in study(key).items():
        for kept in ("none", "old", "mix", "new"):
            if kept not in row["recoveries"]:
                continue
            r, d = row["recoveries"][kept], row["dips"][kept]
            shown = "(no round)" if kept == "none" else f"`{kept}`"
            steps = " | ".join(f"{x:+.2f}" for x in r["mean"])
            lines.append(f"| {short(key, label)} | {shown} | {r['n']} | {steps} | {d['max']:.2f} |")
    return "\n".join(lines)


def tie_rounds(folders: Sequence[Path], pattern: str) -> list[str]:
    """The rounds the tie rule decided among a study's trials whose folder names hold
    ``pattern``: ``seed S episode E (2-2 between old and mix, means ...: old)``."""
    found = []
    for folder in folders:
        for trial in sorted(folder.glob(f"*{pattern}*/metrics.jsonl")):
            seed = trial.parent.name.rsplit("seed-", 1)[-1]
            for r in read_records(trial, "profiling"):
                most = max(r["ballots"].values())
                tied = [c for c, b in r["ballots"].items() if b == most]
                if len(tied) > 1:
                    means = ", ".join(f"{c} {statistics.mean(r['scores'][c]):.2f}" for c in tied)
                    votes = "-".join(str(most) for _ in tied)
                    found.append(
                        f"seed {seed} episode {r['episode']} ({votes} between "
                        f"{' and '.join(tied)}, means {means}: {r['winner']})"
                    )
    return found


def rounds_text(key: str) -> str:
    """What the rounds of each profiled setting of a study decided."""
    folders = [STUDY / f for f in STUDIES[key][0]]
    parts = []
    for label, row in study(key).items():
        if not row["winners"]:
            continue  # vanilla: no rounds
        w = row["winners"]
        ties = tie_rounds(folders, label.split("=", 1)[1])
        parts.append(
            f"{short(key, label)}: {sum(w.values())} rounds (winners `new` "
            f"{w.get('new', 0)}, `mix` {w.get('mix', 0)}, `old` {w.get('old', 0)}; a worse "
            f"`new` replaced {row['replaced_worse_new']} times, by {row['margin_mean']:.2f} on "
            f"average, {row['margin_max']:.2f} at most; decided by the tie rule "
            f"{len(ties)}{': ' + '; '.join(ties) if ties else ''}; cost "
            f"{row['overhead_pct']:.2f}% of training time)"
        )
    return "**The rounds**: " + "; ".join(parts) + "."


# -- issue 38: profiling that rewinds all it replaces ----------------------------------------

RESTORE = [STUDY / f for f in STUDIES["restore"][0]]
RESTORE_PAIRS = [("variant=three_points", "vanilla"), ("restore=full", "vanilla"),
                 ("restore=full", "variant=three_points"), ("restore=parameters", "vanilla"),
                 ("restore=full", "restore=parameters")]  # fmt: skip


def restore_study() -> dict[str, dict[str, Any]]:
    return study("restore")


def _range(values: Sequence[float], digits: int = 1) -> str:
    shown = [v for v in values if v is not None]
    return f"{min(shown):.{digits}f}-{max(shown):.{digits}f}"


def deployed_other(folder: Path, variant: str) -> list[int]:
    """The seeds whose final round (the ``final`` record) deployed another model than the last
    policy, among a study folder's trials of one variant (or restore setting)."""
    seeds = []
    for trial in sorted(folder.glob(f"*{variant}*/metrics.jsonl")):
        final = read_records(trial, "final")
        if final and final[-1]["winner"] != "last":
            seeds.append(int(trial.parent.name.rsplit("seed-", 1)[-1]))
    return seeds


def restore_findings() -> str:
    """The page's findings, each figure computed here."""
    t = restore_study()
    vanilla, three, full, control = t.values()
    fv, fc, tv = full["vs_baseline"], full["vs_others"]["restore=parameters"], three["vs_baseline"]
    cv, ft = control["vs_baseline"], full["vs_others"]["variant=three_points"]
    full_old, control_old = full["dips"]["old"], control["dips"]["old"]
    control_mix = control["recoveries"]["mix"], control["dips"]["mix"]
    steady = [d for row in (vanilla, three, full) for d in row["worst_drop"]]
    finals = [tv["final"], fv["final"], ft["final"]]
    drops = [tv["worst_drop"], fv["worst_drop"], ft["worst_drop"]]
    trials = [
        ("vanilla", RESTORE[0], "vanilla"),
        ("three_points", RESTORE[0], "three_points"),
        ("full restore", RESTORE[1], "full"),
        ("control", RESTORE[2], "parameters"),
    ]
    others = {name: seeds for name, folder, pattern in trials
              if (seeds := deployed_other(folder, pattern))}  # fmt: skip
    bullets = [
        f"**After a round that rewinds everything.** After the {full_old['n']} rounds that kept "
        f"`old` under the full restore, the next episode changed by {-full_old['mean']:+.2f} on "
        f"average (the largest loss {full_old['max']:+.2f}: "
        f"{'every one gained' if full_old['max'] < 0 else 'not every one gained'}); over all "
        f"rounds, full - vanilla {interval(fv['dip_after_round'])} points lost after a round "
        f"({verdict(fv['dip_after_round'], 'more lost', 'less lost')}).",
        f"**The control.** With `restore: parameters` (the targets and Adam moments go on) the "
        f"episode after its {control_old['n']} `old` rounds lost {control_old['mean']:.2f} on "
        f"average ({control_old['max']:.2f} at most) and was still "
        f"{control['recoveries']['old']['mean'][-1]:.2f} down five episodes later; its `mix` "
        f"rounds, whose critic is mixed, lost {control_mix[0]['mean'][0]:.2f} "
        f"({control_mix[1]['max']:.2f} at most). Its worst drops {_range(control['worst_drop'])}, "
        f"raw episodes below 30 after reaching it {_range(control['episodes_below'], 0)}: full - "
        f"control {interval(fc['worst_drop'])} and {interval(fc['episodes_below'])}. Its final "
        f"policies: full - control {interval(fc['final_eval'])}, {verdict(fc['final_eval'])}; "
        f"control - vanilla {interval(cv['final_eval'])}, {verdict(cv['final_eval'])}.",
        f"**The training curve.** The control collapsed (above); the three others did not: "
        f"worst drops {_range(steady)}. Between those three, the final training scores "
        f"(three_points - vanilla {interval(tv['final'])}, full - vanilla "
        f"{interval(fv['final'])}, full - three_points {interval(ft['final'])}) are "
        f"{'not resolved' if unresolved(finals) else 'mixed'}, "
        f"and the worst drops {'too' if unresolved(drops) else 'not all'} "
        f"({', '.join(interval(p) for p in drops)}). The paper's faster convergence is not "
        f"seen: solved, "
        f"three_points - vanilla {interval(tv['solved'])} episodes, "
        f"{verdict(tv['solved'], 'later', 'earlier')}; rounds to 0.95 of the best, median "
        f"{statistics.median(three['rounds_to_95']):.2f} (three_points) against "
        f"{statistics.median(vanilla['rounds_to_95']):.2f} (vanilla). Nor less variance: "
        f"`summarize`'s variability reduction (1 - the across-seed variance of the second "
        f"half's scores over vanilla's) is {three['variability_reduction_pct']:.0f}% "
        f"(three_points) and {full['variability_reduction_pct']:.0f}% (full), of scores whose "
        f"within-run standard deviations are {vanilla['within_run_std']:.2f}, "
        f"{three['within_run_std']:.2f} and {full['within_run_std']:.2f}.",
        f"**The final policy.** three_points - vanilla {interval(tv['final_eval'])}, "
        f"{verdict(tv['final_eval'])}; full - vanilla {interval(fv['final_eval'])}, "
        f"{verdict(fv['final_eval'])}; full - three_points {interval(ft['final_eval'])}, "
        f"{verdict(ft['final_eval'])}. The final policy is the sweep's `final_eval`, "
        f"`reacher-eval` of the run's last checkpoint, not always the `Reacher.onnx` it "
        f"deployed: the final round deployed an earlier checkpoint in "
        + ("; ".join(f"{k} seeds {', '.join(map(str, v))}" for k, v in others.items()) or "none")
        + ".",
    ]
    return "\n".join(f"- {b}" for b in bullets)


def goal_speed_2() -> str:
    """The default at ``goal_speed`` 2 (issue 38's three_points trials): each seed's solved
    episode and final policy."""
    row = restore_study()["variant=three_points"]
    return (
        f"  solved at {seeds_list(row['solved'])} (seeds {seeds_list(row['seeds'])}), final "
        f"policies {seeds_list(row['final_eval'], 2)}, worst drops after reaching 30 "
        f"{_range(row['worst_drop'])}."
    )


# -- issue 36: the update budget; issue 40: the model a run deploys ---------------------------

UPDATE_BUDGET = STUDY / "update-budget"
# a quiet learning episode of each setting at two threads (bench_update_budget.py, Skylake,
# 2026-12-18: the page's table of learning episodes), for the estimated wall clock
EPISODE_SECONDS = {"1x1": 12.07, "2x1": 8.08, "4x1": 4.44, "8x1": 3.81, "20x10": 7.37,
                   "20x5": 4.12, "4x1-b256": 5.37, "8x1-b256": 3.93}  # fmt: skip


def trial_rows(folder: Path) -> list[dict[str, Any]]:
    """Every finished trial's ``trial.json`` in a study folder of update_budget.py's."""
    return [json.loads(p.read_text()) for p in sorted(Path(folder).glob("*/trial.json"))]


def update_budget_table() -> str:
    return ub.table(trial_rows(UPDATE_BUDGET), EPISODE_SECONDS, 13.3)


def update_budget_against(base: str = "1x1") -> str:
    """Each schedule minus ``base``, paired by seed: the solved episode, the final policy's and
    the last policy's scores."""
    rows = trial_rows(UPDATE_BUDGET)
    by = {(r["setting"], r["seed"]): r for r in rows}
    lines = [f"| setting | seeds paired with {base} | solved episode | final policy | "
             "last policy |", "|---|---|---|---|---|"]  # fmt: skip
    count = 0
    for setting in sorted({r["setting"] for r in rows} - {base}):
        seeds = sorted(s for (name, s) in by if name == setting and (base, s) in by)
        cells = []
        for key, words in (("solved_episode", ("later", "earlier")),
                           ("final_eval", ("higher", "lower")),
                           ("last_eval", ("higher", "lower"))):  # fmt: skip
            p = paired([by[setting, s][key] - by[base, s][key] for s in seeds])
            cells.append(interval(p) + ("" if p["ci_t"] is None else f", {verdict(p, *words)}"))
            count += p["ci_t"] is not None
        lines.append(f"| {setting} | {', '.join(map(str, seeds))} | " + " | ".join(cells) + " |")
    return (
        f"Paired by seed against {base}, mean [95% t interval]; {count} intervals, "
        "uncorrected; a setting with one seed has none:\n\n" + "\n".join(lines)
    )


def final_round_table(setting: str = "4x1-b256") -> str:
    return ub.final_rounds(trial_rows(UPDATE_BUDGET), setting)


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


# -- issue 25: robustness to the goal speed; issue 17: vanilla's best snapshot ----------------

ROBUSTNESS = STUDY / "robustness.json"
ROBUSTNESS_SETTINGS = ("robustness-fixed", "robustness-uniform", "robustness-curriculum")


def _speed_means(trials: dict[str, Any], setting: str, speed: str) -> dict[str, float]:
    return {k.split("/")[1]: t[speed]["mean"] for k, t in trials.items()
            if k.startswith(setting + "/")}  # fmt: skip


def robustness_paired(b: str, a: str, speed: str) -> dict[str, Any]:
    """``b`` minus ``a`` (robustness settings) at one goal speed, paired by seed."""
    trials = json.loads(ROBUSTNESS.read_text())["trials"]
    of_a, of_b = _speed_means(trials, a, speed), _speed_means(trials, b, speed)
    return paired([of_b[s] - of_a[s] for s in sorted(of_a.keys() & of_b.keys())])


def robustness_table() -> str:
    """Each setting's final policy at each goal speed (mean ± sample std over seeds), and the
    paired differences uniform - fixed and curriculum - uniform."""
    data = json.loads(ROBUSTNESS.read_text())
    trials, speeds = data["trials"], [f"{s:g}" for s in data["speeds"]]
    lines = ["| goal speed | fixed | uniform | curriculum | uniform - fixed | "
             "curriculum - uniform |", "|---|---|---|---|---|---|"]  # fmt: skip
    count = 0
    for speed in speeds:
        cells = []
        for setting in ROBUSTNESS_SETTINGS:
            means = list(_speed_means(trials, setting, speed).values())
            cells.append(f"{statistics.mean(means):.2f} ± {statistics.stdev(means):.2f}")
        for b, a in ((ROBUSTNESS_SETTINGS[1], ROBUSTNESS_SETTINGS[0]),
                     (ROBUSTNESS_SETTINGS[2], ROBUSTNESS_SETTINGS[1])):  # fmt: skip
            cells.append(interval(robustness_paired(b, a, speed)))
            count += 1
        lines.append(f"| {speed} | " + " | ".join(cells) + " |")
    n = len(_speed_means(trials, ROBUSTNESS_SETTINGS[0], speeds[0]))
    return "\n".join(lines) + f"\n\n(n = {n} seeds each; {count} intervals here, uncorrected.)"


def selection(setting: str, every: int) -> dict[str, Any]:
    """checkpoint_selection.py's record: profiling's last policy against vanilla's best
    snapshot (``setting``: default or goal-speed-2; a snapshot every ``every`` episodes)."""
    path = STUDY / f"profiling-{setting}.selection-every{every}.json"
    return json.loads(path.read_text())["comparisons"]


def selection_table() -> str:
    lines = ["| setting, selection | three_points last - vanilla selected | vanilla selected - "
             "vanilla last |", "|---|---|---|"]  # fmt: skip
    for setting, shown in (("default", "default"), ("goal-speed-2", "goal_speed 2")):
        for every in (50, 10):
            c = selection(setting, every)
            lines.append(f"| {shown}, every {every} ({300 // every} snapshots) | "
                         f"{interval(c['three_points_last - vanilla_selected'], with_p=True)} | "
                         f"{interval(c['vanilla_selected - vanilla_last'])} |")  # fmt: skip
    return "\n".join(lines) + "\n\n(8 intervals, uncorrected.)"


def robustness_solved() -> str:
    """The episode each robustness trial was solved at (the trailing mean over its lessons)."""
    from reacher_agent.sweeps.curves import solved_episode
    from reacher_agent.sweeps.study import finished_runs, load_run

    parts = []
    for setting in ROBUSTNESS_SETTINGS:
        runs = [load_run(d) for d in finished_runs(STUDY / setting)]
        train = [(r.scores, r.config.train) for r in sorted(runs, key=lambda r: r.seed)]
        solved = [solved_episode(scores, t.solved_window, t.solved_score) for scores, t in train]
        parts.append(f"{seeds_list(solved)} ({setting.split('-')[1]})")
    return (
        "- Training time: solved at "
        + ", ".join(parts)
        + "; the curriculum's trailing mean spans its lessons."
    )


# -- the benchmarks' index: what the studies found --------------------------------------------


def _both(
    parts: Sequence[tuple[str, dict[str, Any]]], words: tuple[str, str] = ("higher", "lower")
) -> str:
    """``label: +1.00 [+0.10, +1.90], higher; ...`` for several paired differences."""
    return "; ".join(f"{label} {interval(p)}, {verdict(p, *words)}" for label, p in parts)


def findings_table() -> str:
    """One row per question the studies asked, each answer computed from their records."""
    d26, g26, r = study("issue26-default"), study("issue26-goal-speed-2"), study("restore")
    d3, g3 = d26["variant=three_points"]["vs_baseline"], g26["variant=three_points"]["vs_baseline"]
    steadier = [compared("issue26-goal-speed-2", setting, against)["worst_drop"]
                for setting in ("scope=actor_critic", "eval_episodes=25")
                for against in ("vanilla", "variant=three_points")]  # fmt: skip
    sel = {(s, e): selection(s, e)["three_points_last - vanilla_selected"]
           for s in ("default", "goal-speed-2") for e in (50, 10)}  # fmt: skip
    rob = [(f"at {s}", robustness_paired("robustness-uniform", "robustness-fixed", s))
           for s in ("0.25", "0.5", "1", "2", "3", "4")]  # fmt: skip
    tv, fv = r["variant=three_points"]["vs_baseline"], r["restore=full"]["vs_baseline"]
    fc = r["restore=full"]["vs_others"]["restore=parameters"]
    full_old, control_old = r["restore=full"]["dips"]["old"], r["restore=parameters"]["dips"]["old"]
    steady = [x for k in ("variant=vanilla", "variant=three_points", "restore=full")
              for x in r[k]["worst_drop"]]  # fmt: skip
    rows = trial_rows(UPDATE_BUDGET)
    b256 = sorted(x["solved_episode"] for x in rows if x["setting"] == "4x1-b256")
    one = sorted(x["solved_episode"] for x in rows if x["setting"] == "1x1")
    by = {(x["setting"], x["seed"]): x for x in rows}
    seeds = sorted(s for (k, s) in by if k == "4x1-b256" and ("1x1", s) in by)
    solved_p = paired(
        [by["4x1-b256", s]["solved_episode"] - by["1x1", s]["solved_episode"] for s in seeds]
    )
    final_p = paired([by["4x1-b256", s]["final_eval"] - by["1x1", s]["final_eval"] for s in seeds])
    g2 = r["variant=three_points"]["solved"]
    table = [
        (
            "The old schedule (issue 26; 1 update of 128 per decision, 300 episodes, 5 paired "
            "seeds): does three_points steady the training curve?",
            "Worst drop, three_points - vanilla: "
            + _both(
                [("default", d3["worst_drop"]), ("`goal_speed` 2", g3["worst_drop"])],
                ("deeper", "shallower"),
            ),
            "profiling-runs.md",
        ),
        (
            "The old schedule: does it improve the final policy?",
            _both([("default", d3["final_eval"]), ("`goal_speed` 2", g3["final_eval"])]),
            "profiling-runs.md",
        ),
        (
            "The old schedule: against vanilla plus its best snapshot?",
            _both(
                [
                    ("every 50 episodes, default", sel["default", 50]),
                    ("`goal_speed` 2", sel["goal-speed-2", 50]),
                    ("every 10, default", sel["default", 10]),
                    ("`goal_speed` 2", sel["goal-speed-2", 10]),
                ]
            ),
            "profiling-runs.md",
        ),
        (
            "The old schedule: do `scope: actor_critic` or E = 25 steady the curve "
            "(`goal_speed` 2)?",
            f"Worst drop against vanilla and three_points: "
            f"{sum(verdict(p) == 'not resolved' for p in steadier)} of {len(steadier)} "
            "intervals not resolved",
            "profiling-runs.md",
        ),
        (
            "Sampled goal speeds against a fixed one (3 seeds)?",
            "uniform - fixed " + _both(rob),
            "robustness.md",
        ),
        (
            "Does pipelining change what is learned (5 paired seeds, SPR)?",
            _both(
                [
                    (k, compared("pipeline", "pipeline=True", "pipeline=False")[m])
                    for k, m in (("solved", "solved"), ("final policy", "final_eval"))
                ]
            ),
            "pipelining.md",
        ),
        (
            "Does the final round deploy a better model than the last policy?",
            f"Default, {deployed_against_last('4x1-b256')}. All: {deployed_against_last()}",
            "final-round.md",
        ),
        (
            "Does rewinding the targets and Adam moments with the parameters (`restore: full`, "
            "scope `actor_critic`) remove the dip after a round (`goal_speed` 2, today's "
            "schedule)?",
            f"After the {full_old['n']} rounds that kept `old` the next episode changed by "
            f"{-full_old['mean']:+.2f}; with `restore: parameters` by {-control_old['mean']:+.2f} "
            f"({control_old['n']} rounds); worst drop full - parameters "
            f"{interval(fc['worst_drop'])}, {verdict(fc['worst_drop'], 'deeper', 'shallower')}",
            "profiling-restore.md",
        ),
        (
            "Under today's schedule (`goal_speed` 2, 5 paired seeds), does profiling steady the "
            "curve, converge faster, deploy better?",
            f"Worst drop three_points - vanilla {interval(tv['worst_drop'])}, "
            f"{verdict(tv['worst_drop'], 'deeper', 'shallower')}; solved "
            f"{interval(tv['solved'])}, {verdict(tv['solved'], 'later', 'earlier')}; vanilla, "
            f"three_points and full restore drop at most {max(steady):.1f}, the control (scope "
            f"`actor_critic`, `restore: parameters`) collapses "
            f"({_range(r['restore=parameters']['worst_drop'])}); final policy "
            + _both(
                [("three_points - vanilla", tv["final_eval"]), ("full - vanilla", fv["final_eval"])]
            ),
            "profiling-restore.md",
        ),
        (
            "The update budget (issue 36)",
            f"4x1-b256 (the default's schedule since 2026-12-18) against 1x1 on seeds "
            f"{', '.join(map(str, seeds))}: solved {interval(solved_p)}, "
            f"{verdict(solved_p, 'later', 'earlier')} ({b256[0]}-{b256[-1]} against "
            f"{one[0]}-{one[-1]}), final policy {interval(final_p)}, {verdict(final_p)}; at "
            f"`goal_speed` 2 the default solved at {seeds_list(g2)} ({len(g2)} seeds)",
            "update-budget.md",
        ),
        size_nstep_finding(),
    ]
    lines = ["| question | answer | where |", "|---|---|---|"]
    for question, answer, page in table:
        title = page.removesuffix(".md").replace("-", " ").capitalize()
        lines.append(f"| {question} | {answer} | [{title}]({page}) |")
    return "\n".join(lines)


# -- issue 48: the networks' size and n-step targets ------------------------------------------

SIZE_NSTEP = STUDY / "size-nstep"
SIZE_NSTEP_QUIET = STUDY / "size-nstep-quiet"  # bench_train.py's runs, one at a time
TODAY = "4x1-b256-h400x300-n1"  # the default until 2026-12-22, the study weighed the rest against


def size_nstep_table(folder: Path = SIZE_NSTEP) -> str:
    """Each setting's trials so far (their wall clocks ran side by side: not shown here; the
    quiet ones are measured apart)."""
    rows = trial_rows(folder)
    if not rows:
        return "(no trial finished yet)"
    table = ub.table(rows, {}, 13.3)
    header, _, *body = table.splitlines()

    def drop(line: str) -> str:
        cells = line.split(" | ")
        del cells[3]  # the estimated wall clock: it needs a quiet learning episode per setting
        return " | ".join(cells)

    header = drop(header)
    return "\n".join([header, "|---" * (header.count(" | ") + 1) + "|", *map(drop, body)])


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
    seed where both ran, in ``metrics`` (keys of :data:`AGAINST_METRICS`)."""
    rows = trial_rows(SIZE_NSTEP)
    if not any(r["setting"] == base for r in rows):
        return f"(no trial of {base} finished yet: nothing to pair with)"
    by = {(r["setting"], r["seed"]): r for r in rows}
    lines = [f"| setting | seeds paired with {base} | "
             + " | ".join(AGAINST_METRICS[key][0] for key in metrics) + " |",
             "|---" * (len(metrics) + 2) + "|"]  # fmt: skip
    count = 0
    for setting in settings or sorted({r["setting"] for r in rows} - {base}):
        seeds = sorted(s for (name, s) in by if name == setting and (base, s) in by)
        if not seeds:
            continue
        cells = []
        for key in metrics:
            p = paired([by[setting, s][key] - by[base, s][key] for s in seeds])
            words = AGAINST_METRICS[key][1]
            cells.append(interval(p) + ("" if p["ci_t"] is None else f", {verdict(p, *words)}"))
            count += p["ci_t"] is not None
        lines.append(f"| {setting} | {', '.join(map(str, seeds))} | " + " | ".join(cells) + " |")
    return (
        f"Paired by seed against {base}, mean [95% t interval]; {count} intervals, "
        "uncorrected:\n\n" + "\n".join(lines)
    )


CHOSEN = "4x1-b256-h128x128-n3"  # the study's finalist, the default since 2026-12-22


def quiet_runs(setting: str = "*") -> list[dict[str, Any]]:
    """The quiet runs of a setting (every setting's by default), each with its records and its
    host, solved and final records."""
    runs = []
    for folder in sorted(SIZE_NSTEP_QUIET.glob(f"{setting}_seed-*")):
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
    """The chosen setting's trials, those of its seeds that ``base`` ran too, and the paired
    differences on them: the deployed model's, the solved episode's."""
    rows = trial_rows(SIZE_NSTEP)
    mine = sorted((r for r in rows if r["setting"] == chosen), key=lambda r: r["seed"])
    theirs = {r["seed"]: r for r in rows if r["setting"] == base}
    shared = [r for r in mine if r["seed"] in theirs]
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


def default_wall_clock(chosen: str = CHOSEN) -> str:
    """The default's quiet wall clock to solve, as the README and the guides give it."""
    runs = [(run["solved"]["wall_time"] / 60, run["solved"]["episode"], host_name(run["host"]))
            for run in quiet_runs(chosen)]  # fmt: skip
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
        f"{CHOSEN} (the default since 2026-12-22) against {TODAY} on seeds "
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

    def span(values: Sequence[float], scale: float = 1.0) -> str:
        return f"{scale * min(values):.1f}-{scale * max(values):.1f}" if values else "-"

    costs = [
        f"{setting}: a profiling round took {span(round_times[setting])} s "
        f"({len(round_times[setting])} rounds), the final round {span(final_times[setting])} s; "
        f"together {span(shares[setting], 100)}% of a run until solved"
        for setting in by_setting
    ]
    return "\n".join(lines) + "\n\n" + "\n".join(medians) + "\n\n" + "\n".join(costs)


# -- issue 21: what pipelining learns ----------------------------------------------------------

STUDIES["pipeline"] = (
    ("pipeline",),
    {"pipeline=False": "unpipelined", "pipeline=True": "pipelined"},
    ("pipeline=False",),
)


def pipeline_table() -> str:
    """Each seed's solved episode and final policy, pipelined or not, and the paired
    differences (with the smallest difference these seeds could detect)."""
    t = study("pipeline")
    lines = ["| | solved at | final policy | final training score (last 10) |",
             "|---|---|---|---|"]  # fmt: skip
    for label in ("pipeline=False", "pipeline=True"):
        row = t[label]
        lines.append(f"| {name('pipeline', label)} | {seeds_list(row['solved'])} | "
                     f"{seeds_list(row['final_eval'], 2)} | {row['final_mean']:.2f} ± "
                     f"{row['final_std']:.2f} (n = {len(row['seeds'])}) |")  # fmt: skip
    d = compared("pipeline", "pipeline=True", "pipeline=False")
    lines.append(
        "| pipelined - unpipelined | "
        + " | ".join(interval(d[k]) for k in ("solved", "final_eval", "final"))
        + " |"
    )
    detectable = f"{d['solved']['mde']:.1f} episodes or {d['final_eval']['mde']:.1f} points"
    verdicts = {verdict(d[k]) for k in ("solved", "final_eval", "final")}
    return ("\n".join(lines) + f"\n\n3 intervals, uncorrected: "
            f"{'none resolved' if verdicts == {'not resolved'} else 'see the table'}; these "
            f"seeds could not have detected less than about {detectable}.")  # fmt: skip


def pairing_check(key: str) -> str:
    """How far each setting's curves equal those it is compared with, seed by seed: what makes
    them a pair (runs of other hosts or commits pair only as far as their curves agree)."""
    parts = []
    for label, row in study(key).items():
        if label == "variant=vanilla":
            continue
        for against, prefix in row["equal_prefix"].items():
            if not prefix:
                continue
            other = "vanilla" if against == "baseline" else short(key, against)
            low, high = min(prefix.values()), max(prefix.values())
            span = f"{low}" if low == high else f"{low}-{high}"
            parts.append(f"{short(key, label)} and {other}, the first {span} episodes")
    return (
        "Pairing checked from the records (the curves of a seed equal, bit for bit, for): "
        + "; ".join(parts)
        + "."
    )
