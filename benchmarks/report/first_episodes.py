"""docs/benchmarks/first-30.md's screens (issue 59): 40 episodes of a lever
(``benchmarks/studies/first_episodes.py``), against the default of then (``base``), from the
runs' records."""

from __future__ import annotations

import statistics
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml

from benchmarks.report.records import STUDY
from benchmarks.report.wording import interval, seeds_list, verdict
from reacher_agent.config import BEFORE_THE_KEY, REMOVED_KEYS, Config
from reacher_agent.metrics.jsonl import read_records
from reacher_agent.sweeps.study import paired

SCREENS = STUDY / "first-episodes"
NEW_SCREENS = STUDY / "first-episodes-new-default"  # the levers' patch against the new default
BASE = "base"  # the screens' name for the default of then (configs/previous-default.yaml)


def episode_scores(folder: Path) -> list[float]:
    """Each training episode's mean score over the arms, in order."""
    return [r["score_mean"] for r in read_records(Path(folder) / "metrics.jsonl", "episode")]


def first_at_30(scores: Sequence[float]) -> int | None:
    """The first training episode whose mean score over the arms reached 30."""
    return next((i + 1 for i, s in enumerate(scores) if s >= 30.0), None)


def first_episodes(folder: Path) -> dict[str, Any]:
    """What a screen reads of a run's records: the scores at episodes 10, 20, 30 and 40, the
    first episode scoring 30, the mean of the episodes run, the minutes they took."""
    episodes = read_records(Path(folder) / "metrics.jsonl", "episode")
    scores = [r["score_mean"] for r in episodes]
    return {
        "at": {n: round(scores[n - 1], 2) for n in (10, 20, 30, 40) if len(scores) >= n},
        "first_30": first_at_30(scores),
        "mean": round(sum(scores) / len(scores), 2),
        "episodes": len(scores),
        "minutes": round(episodes[-1]["wall_time"] / 60, 2)
        if "wall_time" in episodes[-1]
        else None,
    }


def _flat(config: dict[str, Any]) -> dict[str, Any]:
    return {f"{section}.{key}": value for section, values in config.items()
            if isinstance(values, dict) for key, value in values.items()}  # fmt: skip


# what a key held in runs whose config.yaml predates it (or, removed, what runs hold now); the
# levers' patch of the screens against the new default (levers.patch) added one key after the
# base ran, adam_beta1, off at Adam's own 0.9
CAME_WITH = {f"{s}.{k}": v for (s, k), v in {**BEFORE_THE_KEY, **REMOVED_KEYS}.items()}
CAME_WITH["ddpg.adam_beta1"] = 0.9


def lever_sets(folder: Path, base: Path) -> str:
    """What a screen's run set beside the previous default, from the two runs' config.yaml (a
    key the base's lacks counts as what it came with, else today's default)."""
    mine, theirs = (_flat(yaml.safe_load((f / "config.yaml").read_text())) for f in (folder, base))
    defaults = _flat(Config().to_dict())

    def base_value(key: str) -> Any:
        return theirs[key] if key in theirs else CAME_WITH.get(key, defaults.get(key))

    keys = sorted(k for k in mine if k != "train.seed" and mine[k] != base_value(k))
    return ", ".join(f"`{k.split('.', 1)[1]}` {mine[k]}" for k in keys) or "(the default then)"


def screens_of(folder: Path = SCREENS) -> dict[str, dict[int, Path]]:
    """Each lever's run folders by seed."""
    out: dict[str, dict[int, Path]] = {}
    for path in sorted(Path(folder).glob("*_seed-*")):
        lever, _, seed = path.name.rpartition("_seed-")
        out.setdefault(lever, {})[int(seed)] = path
    return out


def median_and_each(values: Sequence[float | None], digits: int) -> str:
    shown = [v for v in values if v is not None]
    if not shown:
        return "-"
    return f"{statistics.median(shown):.{digits}f} ({seeds_list(values, digits)})"


def screen_table(folder: Path = SCREENS, minutes: bool = False) -> str:
    """Every lever's first 40 episodes, best score at episode 30 first; the previous default
    (``base``) on top, and what each lever set beside it; with ``minutes``, the minutes the
    40 episodes took (two screens at a time, one thread each: a cost's size, not a timing)."""
    levers = screens_of(folder)
    if BASE not in levers:
        return "(no screen of the base yet)"
    base = levers[BASE]
    base_mean = {seed: first_episodes(path)["mean"] for seed, path in base.items()}
    rows = []
    for lever, runs in levers.items():
        seeds = sorted(runs)
        read = [first_episodes(runs[s]) for s in seeds]
        at = {n: [r["at"].get(n) for r in read] for n in (20, 30)}
        firsts = [r["first_30"] for r in read]
        means = [r["mean"] for r in read]
        against = "-"
        if lever != BASE and (common := [s for s in seeds if s in base_mean]):
            p = paired([means[seeds.index(s)] - base_mean[s] for s in common])
            against = interval(p, 1) + ("" if p["ci_t"] is None else f", {verdict(p)}")
        took = f" {median_and_each([r['minutes'] for r in read], 1)} |" if minutes else ""
        rows.append((lever == BASE, statistics.median(means), lever,
                     f"| {lever} | {lever_sets(runs[seeds[0]], base[min(base)])} | "
                     f"{','.join(map(str, seeds))} | {median_and_each(at[20], 1)} | "
                     f"{median_and_each(at[30], 1)} | {median_and_each(means, 1)} | "
                     f"{against} | {seeds_list(firsts)} |{took}"))  # fmt: skip
    rows.sort(key=lambda r: (not r[0], -r[1], r[2]))
    head = ("| lever | sets | seeds | score at episode 20 | score at episode 30 | mean of episodes "
            "1-40 | that mean minus the base's, paired | first episode >= 30 |"
            + (" minutes of the 40 episodes |" if minutes else ""))  # fmt: skip
    return "\n".join([head, "|---" * (9 if minutes else 8) + "|", *(r[3] for r in rows)])


def against_base(folder: Path = SCREENS) -> dict[str, tuple[dict[str, Any], list[dict[str, Any]]]]:
    """Each lever run on 2 or more of the base's seeds, by name: its mean of the first 40
    episodes minus the base's, paired by seed, and what :func:`first_episodes` read of its runs
    on those seeds."""
    levers = screens_of(folder)
    base = {seed: first_episodes(path)["mean"] for seed, path in levers.get(BASE, {}).items()}
    out = {}
    for lever, runs in sorted(levers.items()):
        common = [s for s in sorted(runs) if s in base]
        if lever == BASE or len(common) < 2:
            continue
        read = [first_episodes(runs[s]) for s in common]
        out[lever] = (
            paired([r["mean"] - base[s] for r, s in zip(read, common, strict=True)]),
            read,
        )
    return out


def median_minutes(runs: dict[int, Path]) -> float:
    """The median over a lever's seeds of the minutes its episodes took."""
    return statistics.median(first_episodes(path)["minutes"] for path in runs.values())


def screen_resolved(folder: Path = SCREENS) -> str:
    """Which levers' mean of the first 40 episodes differs from the base's, paired by seed,
    by an interval that excludes 0 (the rest: not resolved)."""
    found = {"higher": [], "lower": []}
    compared = against_base(folder)
    for lever, (p, _) in compared.items():
        if (word := verdict(p)) != "not resolved":
            found[word].append(f"{lever} {interval(p, 1)}")
    say = lambda xs: "; ".join(xs) if xs else "none"  # noqa: E731
    return (
        f"Of {len(compared)} levers on 2 or more seeds, the mean of the first 40 episodes was "
        f"resolved higher than the base's for {say(found['higher'])}, and lower for "
        f"{say(found['lower'])}; the rest are not resolved."
    )


def screen_pair(a: str, b: str, folder: Path = SCREENS) -> str:
    """Lever ``a``'s mean of the first 40 episodes minus ``b``'s, paired by seed."""
    levers = screens_of(folder)
    seeds = sorted(set(levers[a]) & set(levers[b]))
    p = paired([first_episodes(levers[a][s])["mean"] - first_episodes(levers[b][s])["mean"]
                for s in seeds])  # fmt: skip
    return (f"{a} minus {b}, the mean of the first 40 episodes, paired by seed "
            f"({', '.join(map(str, seeds))}): {interval(p, 1)}, {verdict(p)}.")  # fmt: skip


def same_as_trials(screens: Path, trials: Path, setting: str) -> str:
    """The seeds on which the screens' ``base`` played, episode by episode, the arms' scores of
    ``setting``'s trials (their first episodes): where it did, that base is that setting, bit
    for bit on one host."""
    base = screens_of(screens).get(BASE, {})
    same, differ = [], []
    for seed, folder in sorted(base.items()):
        mine = [r["scores"] for r in read_records(folder / "metrics.jsonl", "episode")]
        trial = trials / f"{setting}_seed-{seed}" / "metrics.jsonl"
        if not trial.exists():
            continue
        theirs = [r["scores"] for r in read_records(trial, "episode")][: len(mine)]
        (same if mine == theirs else differ).append(str(seed))
    return (f"The base's episodes are those of the trials of {setting}, every arm's score "
            f"equal, on seeds {', '.join(same) or 'none'}"
            + (f"; not on {', '.join(differ)}" if differ else "") + ".")  # fmt: skip


def screen_minutes(folder: Path = SCREENS) -> str:
    """Each lever's median minutes for its episodes over the base's (screens run two at a time
    on one thread each: the size of a lever's cost, not a timing)."""
    median = {lever: median_minutes(runs) for lever, runs in screens_of(folder).items()}
    ratios = sorted((median[lever] / median[BASE], lever) for lever in median if lever != BASE)
    return ("The minutes of a lever's 40 episodes over the base's, medians over its seeds: "
            + ", ".join(f"{lever} {ratio:.2f}x" for ratio, lever in ratios) + ".")  # fmt: skip


def screen_outcome(folder: Path = SCREENS) -> str:
    """Which levers a screen sends on: a mean of the first 40 episodes resolved above the
    base's, at no more minutes than the base's (medians over the seeds)."""
    base_minutes = median_minutes(screens_of(folder)[BASE])
    higher, cheap = [], []
    for lever, (p, read) in against_base(folder).items():
        if verdict(p) == "higher":
            higher.append(lever)
        if statistics.median(r["minutes"] for r in read) <= base_minutes:
            cheap.append(lever)
    both = [lever for lever in higher if lever in cheap]
    say = lambda xs: ", ".join(xs) or "none"  # noqa: E731
    return (f"Resolved above the base: {say(higher)}; at no more minutes than the base: "
            f"{say(cheap)}; both, so on to trials: {say(both)}.")  # fmt: skip
