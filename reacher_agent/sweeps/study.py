"""The paper's table, and what a user of a long run cares about, from runs' ``metrics.jsonl``.

Per group of runs (one setting over seeds):

- final return: mean training score of the last 10 episodes, mean +- sample std (n - 1)
  over seeds;
- solved: the episode at which the trailing ``train.solved_window`` mean first reaches
  ``train.solved_score``; reached: the episode at which the trailing 10-episode mean does;
- rounds to 0.95 x best: profiling periods until the trailing 10-episode mean first reaches 95%
  of its best;
- variability reduction: 1 - (variance across seeds of the per-episode score over the second
  half of the budget) / (the same for the baseline), in percent; within-run std: the std of the
  episode score over the second half, mean over seeds;
- after the trailing 10-episode mean first reaches the solved score: its worst drop (from its
  best so far), and how many episodes scored below the solved score (raw scores) and at how
  many the trailing mean was below it;
- the dip after a round, by its winner: the first episode after it against the 5 before;
  and each of the 5 episodes after it (rounds with 5 after them), how long a dip lasts;
- the final policy's deterministic return (``reacher-eval`` of the last checkpoint, recorded by
  the sweep in ``trial.json``);
- the rounds: winners, how often ``old`` or ``mix`` replaced a worse ``new``, by how much;
- overhead: profiling evaluation time over training time.

Against the baseline (vanilla, same other settings, the same seeds): paired differences with a
95% bootstrap confidence interval and the paired t-test's interval and p-value, and the smallest
difference the seeds could have detected (two-sided 5%, power 80%, from the paired differences'
spread).
The pairing itself is checked: per seed, how many leading episodes the two runs scored exactly
alike (settings that differ only in their profiling rounds are equal until the first round).

The table as text, Markdown and a plot: :mod:`reacher_agent.sweeps.report`.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

from reacher_agent.config import Config, build_config, read_run_config
from reacher_agent.metrics.jsonl import read_records
from reacher_agent.run.folder import RunPaths
from reacher_agent.sweeps.curves import (
    after_reaching,
    dips_by_winner,
    equal_prefix,
    first_reaching,
    recoveries_by_winner,
    round_dips,
    round_recoveries,
    rounds_to_95,
    solved_episode,
)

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
    # the code paths of each start (paths_key of its host records; none before
    # runs recorded them)
    paths: frozenset[tuple[Any, ...]] = frozenset()
    hosts: frozenset[str] = frozenset()  # host_name of each start's host record

    @property
    def seed(self) -> int:
        return self.config.train.seed


def sample_std(values: Any) -> float:
    """The sample standard deviation (n - 1 in the denominator: 3 to 5 seeds' spread, not
    understated by the population formula's 1.1-1.2x); 0 for a single value."""
    values = np.asarray(values, dtype=float)
    return float(values.std(ddof=1)) if values.size > 1 else 0.0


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
        config=build_config(read_run_config(run.config)),
        point=info.get("point", {}),
        final_eval=info.get("final_eval"),
        paths=frozenset(paths_key(r) for r in records if r["event"] == "host"),
        hosts=frozenset(host_name(r) for r in records if r["event"] == "host"),
    )


def host_name(host: Mapping[str, Any]) -> str:
    """The CPU a ``host`` record names, with its family, model and stepping where recorded
    (records before 2026-12-21 name the model alone: "AMD EPYC" is a Zen 2, 3 or 5)."""
    name = host.get("cpu_model") or "unknown CPU"
    if host.get("cpu_family") is None:
        return f"{name} (family not recorded)"
    return (f"{name} (family {host['cpu_family']} model {host.get('cpu_model_number')} "
            f"stepping {host.get('cpu_stepping')})")  # fmt: skip


def paths_key(host: dict[str, Any]) -> tuple[Any, ...]:
    """What two runs' ``host`` records must share for their curves to differ only by what the
    runs were asked to do: under ``every_cpu`` the paths; under ``machine`` the paths and the
    CPU, and where products do not repeat for any thread count, the count."""
    key = (host.get("reproducibility", "machine"), host.get("mkl_branch"),
           host.get("torch_cpu_capability"))  # fmt: skip
    if key[0] == "every_cpu":
        return key
    threads = (
        None if host.get("products_repeat_for_any_thread_count") else host.get("torch_threads")
    )
    return (*key, host.get("cpu_model"), threads)


def candidate_means(record: Mapping[str, Any]) -> dict[str, float]:
    """A profiling round's score of each candidate: its mean over the voters."""
    return {name: float(np.mean(v)) for name, v in record["scores"].items()}


def round_decisions(rounds: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """Winners; the rounds where ``old`` or ``mix`` replaced a worse ``new`` (with the margin:
    the winner's mean over the voters minus ``new``'s); and the rounds the tie rule decided
    (two or more candidates with the most ballots), with how many of them went to ``old``."""
    winners: dict[str, int] = {}
    margins: list[float] = []
    ties, ties_to_old = 0, 0
    for r in rounds:
        winners[r["winner"]] = winners.get(r["winner"], 0) + 1
        means = candidate_means(r)
        if "new" in means and r["winner"] != "new" and means[r["winner"]] > means["new"]:
            margins.append(means[r["winner"]] - means["new"])
        most = sorted(r["ballots"].values(), reverse=True)
        if len(most) > 1 and most[0] == most[1]:
            ties += 1
            ties_to_old += r["winner"] == "old"
    return {
        "winners": winners,
        "replaced_worse_new": len(margins),
        "margin_mean": float(np.mean(margins)) if margins else None,
        "margin_max": float(np.max(margins)) if margins else None,
        "ties": ties,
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


def different_paths(runs: Sequence[RunRecord], base: Sequence[RunRecord]) -> list[int]:
    """The seeds whose runs here and in ``base`` computed on different code paths (their
    ``host`` records), so that their difference includes the CPUs'
    (``reacher_agent.host.cpu_paths``; ``train.reproducibility: every_cpu`` pairs runs
    across machines). Runs that recorded no
    paths are not counted."""
    by_seed = {r.seed: r for r in base}
    return sorted(r.seed for r in runs if r.seed in by_seed and r.paths and by_seed[r.seed].paths
                  and r.paths != by_seed[r.seed].paths)  # fmt: skip


def equal_prefixes(runs: Sequence[RunRecord], base: Sequence[RunRecord]) -> dict[int, int]:
    """Per seed, the leading episodes a run here scored exactly as ``base``'s of its seed
    (:func:`~reacher_agent.sweeps.curves.equal_prefix`): the pairing, checked."""
    by_seed = {r.seed: r for r in base}
    return {r.seed: equal_prefix(r.scores, by_seed[r.seed].scores) for r in runs
            if r.seed in by_seed}  # fmt: skip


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
            "final_std": sample_std(finals),
            "finals": finals,
            "solved": [solved_episode(r.scores, t.solved_window, t.solved_score) for r in runs],
            "reached": [first_reaching(r.scores, t.solved_score) for r in runs],
            "rounds_to_95": [_round(rounds_to_95(r.scores, every)) for r in runs],
            "variability_reduction_pct": (float(100 * (1 - var / base_var)) if base_var else None),
            "within_run_std": float(np.mean([sample_std(r.scores[half:]) for r in runs])),
            "worst_drop": [a["worst_drop"] for a in afters],
            "episodes_below": [a["episodes_below"] for a in afters],
            "episodes_below_trailing": [a["episodes_below_trailing"] for a in afters],
            "dips": dips_by_winner(
                [d for r in runs for d in round_dips(r.scores, r.rounds, every)]
            ),
            "recoveries": recoveries_by_winner(
                [d for r in runs for d in round_recoveries(r.scores, r.rounds, every)]
            ),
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
        compared = {**({"baseline": base} if "vs_baseline" in row else {}),
                    **{other: groups[other] for other in row["vs_others"]}}  # fmt: skip
        row["different_paths"] = {other: seeds for other, rs in compared.items()
                                  if (seeds := different_paths(runs, rs))}  # fmt: skip
        row["equal_prefix"] = {other: equal_prefixes(runs, rs) for other, rs in compared.items()}
        row["resumed_on_other_paths"] = [r.seed for r in runs if len(r.paths) > 1]
        row["hosts"] = sorted(set().union(*(r.hosts for r in runs)))
        table[label] = row
    return table


def _round_scores(record: Mapping[str, Any]) -> dict[str, Any]:
    """A round's episode, winner, and each candidate's mean over the voters."""
    return {"episode": record["episode"], "winner": record["winner"],
            "means": candidate_means(record)}  # fmt: skip


def _round(value: float | None) -> float | None:
    return None if value is None else round(value, 2)


def compare(runs: Sequence[RunRecord], base: Sequence[RunRecord]) -> dict[str, dict[str, Any]]:
    """Paired differences (run minus baseline, the same seed) of the final return, the episode
    at which the run was solved, the worst drop after reaching the solved score and the
    episodes below it (raw scores, and the trailing mean), the mean dip after a round
    (:func:`round_dips`), and the final policy's return."""
    by_seed = {r.seed: r for r in base}
    pairs = [(r, by_seed[r.seed]) for r in runs if r.seed in by_seed]

    def final(r: RunRecord) -> float:
        return float(r.scores[-10:].mean())

    def solved(r: RunRecord) -> float | None:
        t = r.config.train
        return solved_episode(r.scores, t.solved_window, t.solved_score)

    # once per run: three of the metrics read it
    afters = {id(r): after_reaching(r.scores, r.config.train.solved_score) for r in (*runs, *base)}

    def drop(r: RunRecord) -> float | None:
        return afters[id(r)]["worst_drop"]

    def below(r: RunRecord) -> float | None:
        return afters[id(r)]["episodes_below"]

    def below_trailing(r: RunRecord) -> float | None:
        return afters[id(r)]["episodes_below_trailing"]

    def dip(r: RunRecord) -> float | None:
        dips = round_dips(r.scores, r.rounds, r.config.profiling.every_episodes)
        return float(np.mean([d for _, d in dips])) if dips else None

    def difference(metric, a: RunRecord, b: RunRecord) -> float | None:
        x, y = metric(a), metric(b)
        return None if x is None or y is None else x - y

    metrics = {"final": final, "solved": solved, "worst_drop": drop, "episodes_below": below,
               "episodes_below_trailing": below_trailing, "dip_after_round": dip,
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
