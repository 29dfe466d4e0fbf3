"""The study's table (:mod:`reacher_agent.sweeps.study`) as ``reacher-sweep summarize`` prints
it: a few lines per group, Markdown rows per run and per round, and the curves' plot."""

from __future__ import annotations

import textwrap
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np


def _fmt(values: Sequence[Any], digits: int = 1) -> str:
    return "[" + ", ".join("-" if v is None else f"{v:.{digits}f}" if isinstance(v, float)
                           else str(v) for v in values) + "]"  # fmt: skip


def format_table(table: Mapping[str, Mapping[str, Any]]) -> str:
    """The table as text, a few lines per group."""
    lines = []
    for label, row in table.items():
        lines.append(
            f"{label} ({len(row['runs'])} seeds, {row['episodes']} episodes): final "
            f"{row['final_mean']:.2f} +- {row['final_std']:.2f}  solved {row['solved']}  "
            f"reached 30 at {row['reached']}  rounds to 0.95 best {row['rounds_to_95']}"
        )
        reduction = row["variability_reduction_pct"]
        lines.append(
            f"    variability reduction {'-' if reduction is None else f'{reduction:.1f}%'}  "
            f"within-run std {row['within_run_std']:.2f}  worst drop after reaching 30 "
            f"{_fmt(row['worst_drop'], 2)}  episodes below 30 after {row['episodes_below']}  "
            f"final policy {_fmt(row['final_eval'], 2)}"
        )
        dips = ", ".join(f"{w} {d['mean']:.2f} (max {d['max']:.1f}, {d['n']})"
                         for w, d in row["dips"].items())  # fmt: skip
        lines.append(
            f"    episodes below 30 after, of the trailing mean {row['episodes_below_trailing']};"
            f"  after a round, the next episode against the 5 before: {dips or '-'}"
        )
        recoveries = "; ".join(f"{w} {_fmt(d['mean'], 2)} ({d['n']})"
                               for w, d in row["recoveries"].items())  # fmt: skip
        lines.append(
            f"    after a round, each of the 5 episodes against the 5 before: {recoveries or '-'}"
        )
        lines.append(
            f"    rounds: winners {row['winners']}, old or mix replaced a worse new "
            f"{row['replaced_worse_new']} times (margin mean "
            f"{_fmt([row['margin_mean']], 2)[1:-1]}, max {_fmt([row['margin_max']], 2)[1:-1]}), "
            f"decided by the tie rule {row['ties']} ({row['ties_to_old']} to old); overhead "
            f"{row['overhead_pct']:.2f}%"
        )
        lines.append(f"    hosts: {'; '.join(row.get('hosts') or ['none recorded'])}")
        for against, seeds in row.get("different_paths", {}).items():
            lines.append(f"    note: vs {against}, the runs of seeds {seeds} computed on different "
                         "code paths (CPU, MKL branch or torch kernels): their differences "
                         "include the CPUs'")  # fmt: skip
        for against, prefix in row.get("equal_prefix", {}).items():
            equal = _fmt(list(prefix.values()))
            lines.append(f"    paired: vs {against}, the curves are equal for the first {equal} "
                         f"episodes (seeds {list(prefix)})")  # fmt: skip
        if row.get("resumed_on_other_paths"):
            lines.append(f"    note: the runs of seeds {row['resumed_on_other_paths']} were "
                         "resumed on other code paths than they started on")  # fmt: skip
        comparisons = {"baseline": row.get("vs_baseline", {}), **row["vs_others"]}
        for against, metrics in comparisons.items():
            for metric, p in metrics.items():
                if p["mean"] is None:
                    continue
                lines.append(f"    vs {against}, {metric}: {_fmt_paired(p)}")
    return "\n".join(lines)


def _fmt_paired(p: Mapping[str, Any]) -> str:
    ci = "-" if p["ci"] is None else f"[{p['ci'][0]:+.2f}, {p['ci'][1]:+.2f}]"
    ci_t = "-" if p["ci_t"] is None else f"[{p['ci_t'][0]:+.2f}, {p['ci_t'][1]:+.2f}]"
    p_t = "-" if p["p_t"] is None else f"{p['p_t']:.3f}"
    mde = "-" if p["mde"] is None else f"{p['mde']:.2f}"
    return (f"{p['mean']:+.2f} over {p['n']} paired seeds, 95% CI bootstrap {ci}, t {ci_t} "
            f"(p {p_t}), smallest detectable {mde}")  # fmt: skip


def format_seeds(table: Mapping[str, Mapping[str, Any]]) -> str:
    """One row per run (a Markdown table): its seed and the figures the group rows summarize."""
    lines = [
        "| setting | seed | final (last 10) | solved at | trailing-10 >= 30 at | worst drop after "
        "| episodes < 30 after | final policy | rounds: winners |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for label, row in table.items():
        for i in range(len(row["runs"])):
            drop, final_eval = row["worst_drop"][i], row["final_eval"][i]
            lines.append(
                f"| {label} | {row['seeds'][i]} | {row['finals'][i]:.2f} | "
                f"{row['solved'][i] or '-'} | {row['reached'][i] or '-'} | "
                f"{'-' if drop is None else f'{drop:.2f}'} | "
                f"{'-' if row['episodes_below'][i] is None else row['episodes_below'][i]} | "
                f"{'-' if final_eval is None else f'{final_eval:.2f}'} | "
                f"{' '.join(row['round_winners'][i]) or '-'} |"
            )
    return "\n".join(lines)


def format_rounds(table: Mapping[str, Mapping[str, Any]]) -> str:
    """One row per profiling round (a Markdown table): each candidate's mean deterministic
    score over the voters, the winner in bold."""
    lines = ["| setting | seed | episode | old | new | mix | winner |", "|---" * 7 + "|"]
    for label, row in table.items():
        for seed, rounds in zip(row["seeds"], row["round_scores"], strict=True):
            for r in rounds:
                cells = []
                for name in ("old", "new", "mix"):
                    value = r["means"].get(name)
                    text = "-" if value is None else f"{value:.2f}"
                    cells.append(f"**{text}**" if name == r["winner"] else text)
                lines.append(f"| {label} | {seed} | {r['episode']} | {' | '.join(cells)} | "
                             f"{r['winner']} |")  # fmt: skip
    return "\n".join(lines)


def plot_title(title: str, width: int = 72) -> str:
    """The title in lines that fit the plot's width (8 inches at matplotlib's default font):
    the default one names every sweep folder, and three of them ran off both edges."""
    return "\n".join(textwrap.wrap(title, width, break_on_hyphens=False, break_long_words=False))


def plot(table: Mapping[str, Mapping[str, Any]], path: Path, title: str, target: float = 30.0):
    """Mean +- sample std over seeds of each group's curve, every seed's curve faint beneath."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4.5))
    for i, (label, row) in enumerate(table.items()):
        color = f"C{i}"
        curves = row["curves"]
        x = np.arange(1, curves.shape[1] + 1)
        for curve in curves:
            ax.plot(x, curve, color=color, alpha=0.18, linewidth=0.7)
        mean = curves.mean(0)
        std = curves.std(0, ddof=1) if len(curves) > 1 else np.zeros_like(mean)
        ax.plot(x, mean, color=color, label=label, linewidth=1.8)
        ax.fill_between(x, mean - std, mean + std, color=color, alpha=0.15)
    ax.axhline(target, color="grey", linestyle="--", linewidth=0.8)
    ax.set_xlabel("training episode")
    ax.set_ylabel("episode score (mean over arms)")
    ax.set_title(plot_title(title))
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
