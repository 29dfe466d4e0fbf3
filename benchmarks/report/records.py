"""The committed records the pages read (``benchmarks/study/``, paths from the repository root):
the studies' trials (``trial.json``, written by ``benchmarks/studies/trials.py``) and the sweep
studies (``reacher-sweep summarize`` of their folders)."""

from __future__ import annotations

import functools
import json
from pathlib import Path
from typing import Any

from reacher_agent.metrics.jsonl import read_records
from reacher_agent.sweeps.study import host_name, paths_key, summarize

STUDY = Path("benchmarks/study")


def trial_rows(folder: Path) -> list[dict[str, Any]]:
    """Every finished trial's ``trial.json`` in a study folder of update_budget.py's."""
    return [json.loads(p.read_text()) for p in sorted(Path(folder).glob("*/trial.json"))]


@functools.cache
def trial_host(folder: Path) -> tuple[Any, ...]:
    """What a trial's curve depends on of the machine it ran on (its first ``host`` record):
    the code paths, the thread count where that matters, and the CPU by family, model and
    stepping, so that two trials pair by seed only where they ran on one kind of host."""
    [host, *_] = read_records(Path(folder) / "metrics.jsonl", "host")
    return (*paths_key(host), host_name(host))


def same_host(a: Path, b: Path) -> bool:
    """Whether two trials' folders ran on one kind of host (:func:`trial_host`): they pair."""
    return trial_host(Path(a)) == trial_host(Path(b))


# a study: its folders, the name on the page of each group (summarize's labels), and the groups
# besides vanilla that its comparisons are against
STUDIES: dict[str, tuple[tuple[str, ...], dict[str, str], tuple[str, ...]]] = {
    "restore": (
        ("restore-goal-speed-2", "restore-goal-speed-2-full", "restore-goal-speed-2-parameters"),
        {"variant=vanilla": "vanilla", "variant=three_points": "three_points",
         "restore=full": "full restore",
         "restore=parameters": "control (`actor_critic`, `restore: parameters`)"},
        ("variant=three_points", "restore=parameters"),
    ),
    "issue26-default": (
        ("profiling-default",),
        {"variant=vanilla": "default, vanilla", "variant=three_points": "default, three_points"},
        (),
    ),
    "issue26-goal-speed-2": (
        ("profiling-goal-speed-2", "profiling-goal-speed-2-actor-critic",
         "profiling-goal-speed-2-e25"),
        {"variant=vanilla": "goal_speed 2, vanilla",
         "variant=three_points": "goal_speed 2, three_points",
         "scope=actor_critic": "goal_speed 2, three_points, `scope: actor_critic`",
         "eval_episodes=25": "goal_speed 2, three_points, `eval_episodes: 25`"},
        ("variant=three_points",),
    ),
}  # fmt: skip


@functools.cache
def study(key: str) -> dict[str, dict[str, Any]]:
    folders, _, against = STUDIES[key]
    return summarize([STUDY / f for f in folders], against=list(against))


def name(key: str, label: str) -> str:
    return STUDIES[key][1][label]


def short(key: str, label: str) -> str:
    """The name without its parenthesis: "control" for "control (`actor_critic`, ...)"."""
    return name(key, label).split(" (")[0]


def compared(key: str, setting: str, against: str) -> dict[str, dict[str, Any]]:
    """``setting`` minus ``against`` (a group label, or "vanilla"), paired by seed."""
    row = study(key)[setting]
    return row["vs_baseline"] if against == "vanilla" else row["vs_others"][against]


STUDIES["pipeline"] = (
    ("pipeline",),
    {"pipeline=False": "unpipelined", "pipeline=True": "pipelined"},
    ("pipeline=False",),
)
