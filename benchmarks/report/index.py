"""docs/benchmarks/index.md: what the studies found, a row per question, each answer computed
from the studies' records by the pages' own modules."""

from __future__ import annotations

from benchmarks.report.first_30 import first_30_finding
from benchmarks.report.first_episodes import NEW_SCREENS, screen_minutes, screen_resolved
from benchmarks.report.profiling_runs import selection
from benchmarks.report.records import compared, study, trial_rows
from benchmarks.report.robustness import robustness_paired
from benchmarks.report.size_nstep import size_nstep_finding
from benchmarks.report.update_budget import UPDATE_BUDGET, deployed_against_last
from benchmarks.report.wording import both, interval, seeds_list, span, verdict
from reacher_agent.sweeps.study import paired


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
            + both(
                [("default", d3["worst_drop"]), ("`goal_speed` 2", g3["worst_drop"])],
                ("deeper", "shallower"),
            ),
            "profiling-runs.md",
        ),
        (
            "The old schedule: does it improve the final policy?",
            both([("default", d3["final_eval"]), ("`goal_speed` 2", g3["final_eval"])]),
            "profiling-runs.md",
        ),
        (
            "The old schedule: against vanilla plus its best snapshot?",
            both(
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
            "uniform - fixed " + both(rob),
            "robustness.md",
        ),
        (
            "Does pipelining change what is learned (5 paired seeds, SPR)?",
            both(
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
            "scope `actor_critic`) remove the dip after a round (`goal_speed` 2, the schedule of "
            "2026-12-18)?",
            f"After the {full_old['n']} rounds that kept `old` the next episode changed by "
            f"{-full_old['mean']:+.2f}; with `restore: parameters` by {-control_old['mean']:+.2f} "
            f"({control_old['n']} rounds); worst drop full - parameters "
            f"{interval(fc['worst_drop'])}, {verdict(fc['worst_drop'], 'deeper', 'shallower')}",
            "profiling-restore.md",
        ),
        (
            "Under the schedule of 2026-12-18 (`goal_speed` 2, 5 paired seeds), does profiling "
            "steady the curve, converge faster, deploy better?",
            f"Worst drop three_points - vanilla {interval(tv['worst_drop'])}, "
            f"{verdict(tv['worst_drop'], 'deeper', 'shallower')}; solved "
            f"{interval(tv['solved'])}, {verdict(tv['solved'], 'later', 'earlier')}; vanilla, "
            f"three_points and full restore drop at most {max(steady):.1f}, the control (scope "
            f"`actor_critic`, `restore: parameters`) collapses "
            f"({span(r['restore=parameters']['worst_drop'])}); final policy "
            + both(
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
        first_30_finding(),
        (
            "Do batch normalization, CrossQ, REDQ, D4PG or parameter noise make the first 40 "
            "episodes learn faster than the default since 2026-12-25 (issue 59, 3 seeds)?",
            f"{screen_resolved(NEW_SCREENS)} {screen_minutes(NEW_SCREENS)}",
            "first-30-levers.md",
        ),
    ]
    lines = ["| question | answer | where |", "|---|---|---|"]
    for question, answer, page in table:
        title = page.removesuffix(".md").replace("-", " ").capitalize()
        lines.append(f"| {question} | {answer} | [{title}]({page}) |")
    return "\n".join(lines)
