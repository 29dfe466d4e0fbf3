"""docs/benchmarks/profiling-restore.md: profiling that rewinds all it replaces (issue 38)."""

from __future__ import annotations

import statistics
from pathlib import Path
from typing import Any

from benchmarks.report.records import STUDIES, STUDY, study
from benchmarks.report.wording import interval, seeds_list, span, unresolved, verdict
from reacher_agent.metrics.jsonl import read_records

RESTORE = [STUDY / f for f in STUDIES["restore"][0]]


RESTORE_PAIRS = [("variant=three_points", "vanilla"), ("restore=full", "vanilla"),
                 ("restore=full", "variant=three_points"), ("restore=parameters", "vanilla"),
                 ("restore=full", "restore=parameters")]  # fmt: skip


def restore_study() -> dict[str, dict[str, Any]]:
    return study("restore")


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
        f"({control_mix[1]['max']:.2f} at most). Its worst drops {span(control['worst_drop'])}, "
        f"raw episodes below 30 after reaching it {span(control['episodes_below'], 0)}: full - "
        f"control {interval(fc['worst_drop'])} and {interval(fc['episodes_below'])}. Its final "
        f"policies: full - control {interval(fc['final_eval'])}, {verdict(fc['final_eval'])}; "
        f"control - vanilla {interval(cv['final_eval'])}, {verdict(cv['final_eval'])}.",
        f"**The training curve.** The control collapsed (above); the three others did not: "
        f"worst drops {span(steady)}. Between those three, the final training scores "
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
        f"{span(row['worst_drop'])}."
    )
