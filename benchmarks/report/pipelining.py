"""docs/benchmarks/pipelining.md: what pipelining learns (issue 21)."""

from __future__ import annotations

from benchmarks.report.records import compared, name, study
from benchmarks.report.wording import interval, seeds_list, verdict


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


def pipelining_in_words() -> str:
    """What pipelining did to what was learned, pipelined minus unpipelined, paired by seed:
    the solved episode and the final policy, each with its interval and verdict."""
    d = compared("pipeline", "pipeline=True", "pipeline=False")
    seeds = len(study("pipeline")["pipeline=False"]["seeds"])
    return (
        f"Pipelined minus unpipelined, paired by seed ({seeds} seeds): solved episode "
        f"{interval(d['solved'])}, {verdict(d['solved'], 'later', 'earlier')}; final policy "
        f"{interval(d['final_eval'])}, {verdict(d['final_eval'])}."
    )
