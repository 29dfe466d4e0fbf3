"""docs/benchmarks/profiling-runs.md: profiling's whole runs (issue 26) and vanilla's best
snapshot (issue 17)."""

from __future__ import annotations

import json
from typing import Any

from benchmarks.report.records import STUDY
from benchmarks.report.wording import interval


def selection(setting: str, every: int) -> dict[str, Any]:
    """checkpoint_selection.py's record: profiling's last policy against vanilla's best
    snapshot (``setting``: default or goal-speed-2; a snapshot every ``every`` episodes)."""
    path = STUDY / f"profiling-{setting}.selection-every{every}.json"
    return json.loads(path.read_text())["comparisons"]


def selection_table() -> str:
    lines = ["| setting, selection | three_points last - vanilla selected | vanilla selected - "
             "vanilla last |", "|---|---|---|"]  # fmt: skip
    for setting, shown in (("default", "default"), ("goal-speed-2", "goal_speed 2")):
        for every in (50, 10):
            c = selection(setting, every)
            lines.append(f"| {shown}, every {every} ({300 // every} snapshots) | "
                         f"{interval(c['three_points_last - vanilla_selected'], with_p=True)} | "
                         f"{interval(c['vanilla_selected - vanilla_last'])} |")  # fmt: skip
    return "\n".join(lines) + "\n\n(8 intervals, uncorrected.)"
