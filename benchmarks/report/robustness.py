"""docs/benchmarks/robustness.md: robustness to the goal speed (issue 25)."""

from __future__ import annotations

import json
import statistics
from typing import Any

from benchmarks.report.records import STUDY
from benchmarks.report.wording import interval, seeds_list, span, verdict
from reacher_agent.sweeps.study import paired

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


def robustness_finding() -> str:
    """docs/environment-parameters.md's "Which to train with": each setting's final policy by
    goal speed, and the paired differences in words, from the records."""
    data = json.loads(ROBUSTNESS.read_text())
    trials, speeds = data["trials"], [f"{s:g}" for s in data["speeds"]]
    fixed, uniform, curriculum = ROBUSTNESS_SETTINGS
    n = len(_speed_means(trials, fixed, speeds[0]))

    def means(setting: str) -> str:
        return ", ".join(
            f"{statistics.mean(_speed_means(trials, setting, v).values()):.1f} at {v}"
            for v in speeds
        )

    def against(b: str, a: str) -> str:
        parts = []
        for v in speeds:
            p = robustness_paired(b, a, v)
            parts.append(f"at {v} {interval(p, 1)}, {verdict(p)}")
        return "; ".join(parts)

    low = list(_speed_means(trials, curriculum, speeds[0]).values())
    return (
        f"Trained at the default speed 1, the final policy scored {means(fixed)} (the mean of "
        f"{n} seeds). Trained with `goal_speed ~ uniform(0.5, 3)`: {means(uniform)}; against "
        f"the fixed speed, paired by seed: {against(uniform, fixed)}. A curriculum from 0.5 "
        f"to 3, against uniform: {against(curriculum, uniform)}; its seeds scored "
        f"{span(low)} at {speeds[0]}."
    )
