"""The tables of the sweep studies (``reacher-sweep summarize`` of their folders), which the
profiling pages and pipelining's show: each setting's figures, paired differences, what the
episodes after a round lose, what the rounds decided, how far the curves pair."""

from __future__ import annotations

import statistics
from collections.abc import Sequence
from pathlib import Path

from benchmarks.report.records import STUDIES, STUDY, compared, name, short, study
from benchmarks.report.wording import interval, seeds_list
from reacher_agent.metrics.jsonl import read_records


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
