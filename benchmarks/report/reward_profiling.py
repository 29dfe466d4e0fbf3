"""docs/reward-profiling.md's summary of what profiling did on the stand-in: every difference,
verdict, range and share in its sentences computed from the studies' records (issue 26's two
settings under the schedule of then, issue 38's `goal_speed` 2 under that of 2026-12-18)."""

from __future__ import annotations

from benchmarks.report.profiling_runs import (
    MEASURES,
    against_snapshots,
    measured,
    selection,
    steadier,
)
from benchmarks.report.records import compared, study
from benchmarks.report.wording import interval, span, verdict

# (study, its name in the summary): three_points against vanilla in each
SETTINGS = (("issue26-default", "default, old schedule"),
            ("issue26-goal-speed-2", "`goal_speed` 2, old schedule"),
            ("restore", "`goal_speed` 2, schedule of 2026-12-18"))  # fmt: skip
THREE = "variant=three_points"


def _each(metric: str) -> str:
    """three_points minus vanilla in ``metric``, in each setting, with its verdict."""
    return "; ".join(f"{shown} {measured(compared(key, THREE, 'vanilla')[metric], metric)}"
                     for key, shown in SETTINGS)  # fmt: skip


def _resolved_others() -> str:
    """The curve's measures other than the worst drop whose difference is resolved."""
    found = []
    pairs = [(key, THREE, shown) for key, shown in SETTINGS]
    pairs.append(("restore", "restore=full", f"{SETTINGS[2][1]}, full restore"))
    for key, setting, shown in pairs:
        for metric in ("final", "episodes_below", "dip_after_round"):
            p = compared(key, setting, "vanilla")[metric]
            if p["mean"] is not None and verdict(p) != "not resolved":
                name = MEASURES.get(metric, ("the points lost after a round",))[0]
                found.append(f"{name} at {shown}, {interval(p)}")
    return "; ".join(found) or "none"


def summary() -> str:
    """The bullets of "What it does on the stand-in"."""
    drops = "; ".join(
        f"{shown}: " + ", ".join(f"{name} "
                                 f"{span(study(key)[label]['worst_drop'], 2)}"
                                 for label, name in labels)
        for key, shown, labels in (
            ("issue26-goal-speed-2", "old schedule",
             [("variant=vanilla", "vanilla"), (THREE, "three_points")]),
            ("restore", "schedule of 2026-12-18",
             [("variant=vanilla", "vanilla"), (THREE, "three_points"),
              ("restore=full", "`actor_critic` + `restore: full`")])))  # fmt: skip
    control = study("restore")["restore=parameters"]
    variability = ", ".join(f"{shown} {study(key)[THREE]['variability_reduction_pct']:+.0f}%"
                            for key, shown in SETTINGS)  # fmt: skip
    return "\n".join([
        "- **The training curve**: three_points minus vanilla, the worst drop: "
        f"{_each('worst_drop')}. Of the curve's other measures, resolved: {_resolved_others()}. "
        "The worst drops at `goal_speed` 2, by schedule (runs of different hosts and commits, "
        f"not paired): {drops}. "
        "Rewinding the critic without its targets and Adam moments (`scope: actor_critic` with "
        "`restore: parameters`) makes the episode after a round that keeps `old` lose "
        f"{control['dips']['old']['mean']:.2f} points on average (worst drops "
        f"{span(control['worst_drop'], 2)}); the configuration gives `actor_critic` "
        "`restore: full` unless told otherwise, and warns when told `parameters`.",
        f"- **The policy a run deploys**, profiling's final policy minus vanilla's: "
        f"{_each('final_eval')}. Against vanilla's best snapshot scored outside training: "
        f"{against_snapshots()}. DDPG's actor drifts from its best deterministic policy between "
        "rounds, and the rounds mostly replace the learner's `new` with a better `old` or `mix`; "
        "the rounds the tie rule decided are listed on the benchmark pages.",
        "- **The paper's claims, as these runs test them.** *Up to 1.5x faster convergence*: "
        f"the solved episode, three_points minus vanilla: {_each('solved')}. *Up to 1.75x less "
        "variance in return*: `summarize`'s variability reduction (1 - the across-seed variance "
        f"of the second half's training scores over vanilla's), with no interval: {variability}. "
        "*Stable, monotonic improvement*: of the policy the rounds keep, within the "
        "evaluation's noise, and that is the policy a run deploys.",
    ])  # fmt: skip


def which_to_use() -> str:
    """The two recommendations that rest on a study's verdicts."""
    every10 = "; ".join(
        f"{shown} {interval(c := selection(s, 10)['three_points_last - vanilla_selected'])}, "
        f"{verdict(c)}"
        for s, shown in (("default", "default"), ("goal-speed-2", "`goal_speed` 2")))  # fmt: skip
    rows = study("issue26-goal-speed-2")
    steady = steadier([("issue26-goal-speed-2", label, against)
                       for label in ("scope=actor_critic", "eval_episodes=25")
                       for against in ("vanilla", THREE)])  # fmt: skip
    return "\n".join([
        "- *Without changing training*: vanilla with `--set checkpoint.keep_models=true`, then "
        "`reacher-select RUN --every 10` (30 snapshots scored, about 5 times the rounds' "
        f"evaluation); profiling's final policy minus that choice: {every10}.",
        "- *Both*: profiling with `keep_models`, then `reacher-select`, chooses among the "
        "policies the rounds accepted and the others; not measured yet.",
        "- *A steadier training curve*: `scope: actor_critic` and `eval_episodes: 25` (5 times "
        f"the evaluation, {rows['eval_episodes=25']['overhead_pct']:.1f}% of training time "
        f"instead of {rows[THREE]['overhead_pct']:.1f}%), against three_points and vanilla "
        "at `goal_speed` 2, a worst drop or episodes below 30 resolved smaller: "
        + ("; ".join(steady) if steady else "none") + " (the benchmarks' tables).",
    ])  # fmt: skip
