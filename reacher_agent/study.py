"""The paper's table, and what a user of a long run cares about, from runs' ``metrics.jsonl``.

Per group of runs (one setting over seeds):

- final return: mean training score of the last 10 episodes, mean +- std over seeds;
- solved: the episode at which the trailing ``train.solved_window`` mean first reaches
  ``train.solved_score``; reached: the episode at which the trailing 10-episode mean does;
- rounds to 0.95 x best: profiling periods until the trailing 10-episode mean first reaches 95%
  of its best;
- variability reduction: 1 - (variance across seeds of the per-episode score over the second
  half of the budget) / (the same for the baseline), in percent; within-run std: the std of the
  episode score over the second half, mean over seeds;
- after the trailing 10-episode mean first reaches the solved score: its worst drop (from its
  best so far), and how many episodes scored below the solved score;
- the final policy's deterministic return (``reacher-eval`` of the last checkpoint, recorded by
  the sweep in ``trial.json``);
- the rounds: winners, how often ``old`` or ``mix`` replaced a worse ``new``, by how much;
- overhead: profiling evaluation time over training time.

Against the baseline (vanilla, same other settings, the same seeds): paired differences with a
95% bootstrap confidence interval and the paired t-test's interval and p-value, and the smallest
difference the seeds could have detected (two-sided 5%, power 80%, from the paired differences'
spread).
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

from reacher_agent.config import Config, build_config, read_yaml
from reacher_agent.metrics.jsonl import read_records
from reacher_agent.paths import RunPaths

SEED_KEY = "train.seed"
VARIANT_KEY = "profiling.variant"


@dataclass
class RunRecord:
    """One run's curve and what its rounds decided."""

    name: str
    scores: np.ndarray  # [episodes] mean over arms of each training episode's score
    train_time: float
    eval_time: float
    rounds: list[dict[str, Any]]
    config: Config
    point: dict[str, Any] = field(default_factory=dict)  # its grid values (a sweep's trial)
    final_eval: float | None = None  # the final policy's deterministic return

    @property
    def seed(self) -> int:
        return self.config.train.seed


def load_run(run_dir: Path, episodes: int | None = None) -> RunRecord:
    """A run folder's records, its first ``episodes`` episodes (all by default)."""
    run = RunPaths(Path(run_dir))
    info = json.loads(run.trial.read_text()) if run.trial.exists() else {}
    if episodes is None:
        # A finished trial's marker says how far it ran; a trial the sweep is extending to a
        # bigger budget keeps its marker (and its final_eval) until it finishes again, so its
        # curve is read to the marked length, the one the marker's figures belong to.
        episodes = info.get("episodes_done")
    records = read_records(run.metrics)
    eps = [r for r in records if r["event"] == "episode"]
    if episodes is not None:
        if len(eps) < episodes:
            raise ValueError(f"{run.root} has {len(eps)} episodes, fewer than {episodes}")
        eps = eps[:episodes]
    last = eps[-1]["episode"] if eps else 0
    rounds = [r for r in records if r["event"] == "profiling" and r["episode"] <= last]
    return RunRecord(
        name=run.run_id,
        scores=np.array([r["score_mean"] for r in eps]),
        train_time=float(sum(r["episode_time"] for r in eps)),
        eval_time=float(sum(r["eval_time"] for r in rounds)),
        rounds=rounds,
        config=build_config(read_yaml(run.config)),
        point=info.get("point", {}),
        final_eval=info.get("final_eval"),
    )


def trailing_mean(scores: np.ndarray, window: int = 10) -> np.ndarray:
    """Element i is the mean of episodes i+1 .. i+window (so episode i+window ends it)."""
    return np.convolve(scores, np.ones(window) / window, mode="valid")


def solved_episode(scores: np.ndarray, window: int = 100, target: float = 30.0) -> int | None:
    for e in range(window, len(scores) + 1):
        if scores[e - window : e].mean() >= target:
            return e
    return None


def first_reaching(scores: np.ndarray, target: float = 30.0, window: int = 10) -> int | None:
    """The episode at which the trailing ``window``-episode mean first reaches ``target``."""
    smooth = trailing_mean(scores, window)
    hits = np.flatnonzero(smooth >= target)
    return int(hits[0]) + window if hits.size else None


def rounds_to_95(scores: np.ndarray, every: int) -> float | None:
    if len(scores) < 10:
        return None
    smooth = trailing_mean(scores)
    first = int(np.argmax(smooth >= 0.95 * smooth.max())) + 10  # episode number
    return first / every


def after_reaching(scores: np.ndarray, target: float = 30.0, window: int = 10) -> dict:
    """Once the trailing mean first reaches ``target``: its worst drop from its best so far,
    and the episodes that scored below ``target`` (None, None if it never does)."""
    reached = first_reaching(scores, target, window)
    if reached is None:
        return {"worst_drop": None, "episodes_below": None}
    smooth = trailing_mean(scores, window)[reached - window :]
    drop = float((np.maximum.accumulate(smooth) - smooth).max())
    return {"worst_drop": drop, "episodes_below": int((scores[reached:] < target).sum())}


def candidate_means(record: Mapping[str, Any]) -> dict[str, float]:
    """A profiling round's score of each candidate: its mean over the voters."""
    return {name: float(np.mean(v)) for name, v in record["scores"].items()}


def round_decisions(rounds: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """Winners, and the rounds where ``old`` or ``mix`` replaced a worse ``new`` (with the
    margin: the winner's mean over the voters minus ``new``'s)."""
    winners: dict[str, int] = {}
    margins: list[float] = []
    ties_to_old = 0
    for r in rounds:
        winners[r["winner"]] = winners.get(r["winner"], 0) + 1
        means = candidate_means(r)
        if "new" in means and r["winner"] != "new":
            if means[r["winner"]] > means["new"]:
                margins.append(means[r["winner"]] - means["new"])
            elif r["winner"] == "old":
                ties_to_old += 1  # old kept by the tie rule, new no worse
    return {
        "winners": winners,
        "replaced_worse_new": len(margins),
        "margin_mean": float(np.mean(margins)) if margins else None,
        "margin_max": float(np.max(margins)) if margins else None,
        "ties_to_old": ties_to_old,
    }


def paired(differences: Sequence[float], seed: int = 0) -> dict[str, Any]:
    """Mean of paired differences, its 95% bootstrap confidence interval, the paired t-test's
    95% interval and p-value, and the smallest mean difference ``len(differences)`` pairs
    detect (two-sided 5%, power 80%).

    Both intervals, because with a handful of seeds the percentile bootstrap is too narrow (it
    cannot reach beyond the extreme differences; with 2 pairs it is their range), while the t
    interval assumes roughly normal differences."""
    d = np.asarray([x for x in differences if x is not None], dtype=float)
    n = len(d)
    out: dict[str, Any] = {"n": n, "mean": float(d.mean()) if n else None, "ci": None,
                           "ci_t": None, "p_t": None, "mde": None}  # fmt: skip
    if n >= 2 and d.std() > 0:
        boot = stats.bootstrap((d,), np.mean, confidence_level=0.95, n_resamples=10_000,
                               method="percentile", random_state=seed)  # fmt: skip
        out["ci"] = (float(boot.confidence_interval.low), float(boot.confidence_interval.high))
        test = stats.ttest_1samp(d, 0.0)
        low, high = test.confidence_interval(0.95)
        out["ci_t"], out["p_t"] = (float(low), float(high)), float(test.pvalue)
        t = stats.t.ppf(0.975, n - 1) + stats.t.ppf(0.80, n - 1)
        out["mde"] = float(t * d.std(ddof=1) / np.sqrt(n))
    return out


def summarize_groups(
    groups: Mapping[str, Sequence[RunRecord]],
    baseline: str | None = None,
    against: Sequence[str] = (),
) -> dict[str, dict[str, Any]]:
    """One row per group of runs (see the module docstring); comparisons are against the
    group named ``baseline`` (``vs_baseline``) and each group named in ``against``
    (``vs_others``), paired by seed."""
    table: dict[str, dict[str, Any]] = {}
    base = groups.get(baseline) if baseline else None
    episodes = min(len(r.scores) for rs in groups.values() for r in rs)
    half = episodes // 2
    base_var = np.var([r.scores[:episodes] for r in base], axis=0)[half:].mean() if base else None
    for label, runs in groups.items():
        curves = np.array([r.scores[:episodes] for r in runs])
        t = runs[0].config.train
        every = runs[0].config.profiling.every_episodes
        finals = [float(r.scores[-10:].mean()) for r in runs]
        afters = [after_reaching(r.scores, t.solved_score) for r in runs]
        decisions = round_decisions([round_ for r in runs for round_ in r.rounds])
        var = np.var(curves, axis=0)[half:].mean()
        row: dict[str, Any] = {
            "runs": [r.name for r in runs],
            "seeds": [r.seed for r in runs],
            "episodes": episodes,
            "final_mean": float(np.mean(finals)),
            "final_std": float(np.std(finals)),
            "finals": finals,
            "solved": [solved_episode(r.scores, t.solved_window, t.solved_score) for r in runs],
            "reached": [first_reaching(r.scores, t.solved_score) for r in runs],
            "rounds_to_95": [_round(rounds_to_95(r.scores, every)) for r in runs],
            "variability_reduction_pct": (float(100 * (1 - var / base_var)) if base_var else None),
            "within_run_std": float(np.mean([r.scores[half:].std() for r in runs])),
            "worst_drop": [a["worst_drop"] for a in afters],
            "episodes_below": [a["episodes_below"] for a in afters],
            "final_eval": [r.final_eval for r in runs],
            "round_winners": [[f"{x['episode']}:{x['winner']}" for x in r.rounds] for r in runs],
            "round_scores": [[_round_scores(x) for x in r.rounds] for r in runs],
            "overhead_pct": float(100 * np.mean([r.eval_time / r.train_time for r in runs])),
            **decisions,
            "curves": curves,
        }
        if base is not None and label != baseline:
            row["vs_baseline"] = compare(runs, base)
        row["vs_others"] = {other: compare(runs, groups[other]) for other in against
                            if other != label}  # fmt: skip
        table[label] = row
    return table


def _round_scores(record: Mapping[str, Any]) -> dict[str, Any]:
    """A round's episode, winner, and each candidate's mean over the voters."""
    return {"episode": record["episode"], "winner": record["winner"],
            "means": candidate_means(record)}  # fmt: skip


def _round(value: float | None) -> float | None:
    return None if value is None else round(value, 2)


def compare(runs: Sequence[RunRecord], base: Sequence[RunRecord]) -> dict[str, dict[str, Any]]:
    """Paired differences (run minus baseline, the same seed) of the final return, the worst
    drop after reaching the solved score and the episodes below it, and the final policy's
    return."""
    by_seed = {r.seed: r for r in base}
    pairs = [(r, by_seed[r.seed]) for r in runs if r.seed in by_seed]

    def final(r: RunRecord) -> float:
        return float(r.scores[-10:].mean())

    def drop(r: RunRecord) -> float | None:
        return after_reaching(r.scores, r.config.train.solved_score)["worst_drop"]

    def below(r: RunRecord) -> float | None:
        return after_reaching(r.scores, r.config.train.solved_score)["episodes_below"]

    def difference(metric, a: RunRecord, b: RunRecord) -> float | None:
        x, y = metric(a), metric(b)
        return None if x is None or y is None else x - y

    metrics = {"final": final, "worst_drop": drop, "episodes_below": below,
               "final_eval": lambda r: r.final_eval}  # fmt: skip
    return {name: paired([difference(m, a, b) for a, b in pairs]) for name, m in metrics.items()}


def group_label(point: Mapping[str, Any]) -> str:
    parts = [f"{k.rsplit('.', 1)[-1]}={v}" for k, v in point.items() if k != SEED_KEY]
    return ", ".join(parts) or "all"


def _run_folders(results: Path) -> list[Path]:
    return [
        d
        for d in sorted(Path(results).iterdir())
        if RunPaths(d).metrics.exists() and RunPaths(d).config.exists()
    ]


def finished_runs(results: Path) -> list[Path]:
    """The run folders to summarize: in a sweep's folder (its trials write ``trial.json`` when
    they finish) only the finished trials, since a running one would cut every curve to its
    length; in a folder of plain runs, every run."""
    folders = _run_folders(results)
    if any(RunPaths(d).trial.exists() for d in folders):
        return [d for d in folders if RunPaths(d).trial.exists()]
    return folders


def unfinished_trials(results: Path) -> list[str]:
    """The trials of a sweep's folder that :func:`finished_runs` leaves out."""
    finished = set(finished_runs(results))
    return [d.name for d in _run_folders(results) if d not in finished]


def summarize(
    results: Path | Sequence[Path], episodes: int | None = None, against: Sequence[str] = ()
) -> dict[str, dict[str, Any]]:
    """The table of a sweep's results folder, or of several (a study's settings run as sweeps
    of their own): the trials grouped by every grid value but the seed; the baseline is the
    vanilla group with the same other values; ``against`` names more groups to compare with."""
    folders = [Path(results)] if isinstance(results, str | Path) else [Path(r) for r in results]
    runs = [load_run(d, episodes) for folder in folders for d in finished_runs(folder)]
    if not runs:
        raise ValueError(f"{', '.join(map(str, folders))} holds no runs")
    groups: dict[str, list[RunRecord]] = {}
    for run in runs:
        group = groups.setdefault(group_label(run.point), [])
        if any(r.seed == run.seed for r in group):
            raise ValueError(f"two runs of {group_label(run.point)} have seed {run.seed}: "
                             "summarize folders of different settings")  # fmt: skip
        group.append(run)
    unknown = [label for label in against if label not in groups]
    if unknown:
        raise ValueError(f"no group {unknown[0]!r} to compare with; the groups: {list(groups)}")
    baseline = next(
        (label for label, rs in groups.items() if rs[0].point.get(VARIANT_KEY) == "vanilla"), None
    )
    if baseline is not None:  # the baseline's row first
        groups = {baseline: groups[baseline], **groups}
    return summarize_groups(groups, baseline, against)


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
        lines.append(
            f"    rounds: winners {row['winners']}, old or mix replaced a worse new "
            f"{row['replaced_worse_new']} times (margin mean "
            f"{_fmt([row['margin_mean']], 2)[1:-1]}, max {_fmt([row['margin_max']], 2)[1:-1]}), "
            f"ties kept old {row['ties_to_old']}; overhead {row['overhead_pct']:.2f}%"
        )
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


def plot(table: Mapping[str, Mapping[str, Any]], path: Path, title: str, target: float = 30.0):
    """Mean +- std over seeds of each group's curve, every seed's curve faint beneath."""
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
        mean, std = curves.mean(0), curves.std(0)
        ax.plot(x, mean, color=color, label=label, linewidth=1.8)
        ax.fill_between(x, mean - std, mean + std, color=color, alpha=0.15)
    ax.axhline(target, color="grey", linestyle="--", linewidth=0.8)
    ax.set_xlabel("training episode")
    ax.set_ylabel("episode score (mean over arms)")
    ax.set_title(title)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
