"""docs/benchmarks/profiling-runs.md: profiling's whole runs (issue 26) and vanilla's best
snapshot (issue 17)."""

from __future__ import annotations

import json
from typing import Any

from benchmarks.report.records import STUDY, compared, short, study
from benchmarks.report.wording import interval, verdict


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


# each measure's name in words and what its difference is called each way
MEASURES = {"final": ("the final training score", "higher", "lower"),
            "worst_drop": ("the worst drop", "larger", "smaller"),
            "episodes_below": ("the episodes below 30", "more", "fewer"),
            "solved": ("the solved episode", "later", "earlier"),
            "final_eval": ("the final policy", "higher", "lower")}  # fmt: skip
SETTINGS = (("issue26-default", "default"), ("issue26-goal-speed-2", "`goal_speed` 2"))


def measured(p: dict[str, Any], metric: str) -> str:
    """``+0.98 [-0.08, +2.04], not resolved``: a paired difference in ``metric``, with the
    verdict in that measure's words."""
    return f"{interval(p)}, {verdict(p, *MEASURES[metric][1:])}"


def differences(key: str, setting: str, against: str, metrics: list[str]) -> str:
    """``the worst drop +0.98 [-0.08, +2.04], not resolved; ...``: ``setting`` minus
    ``against``, paired by seed, each measure with its verdict."""
    diffs = compared(key, setting, against)
    return "; ".join(f"{MEASURES[m][0]} {measured(diffs[m], m)}" for m in metrics)


def against_snapshots(everies: tuple[int, ...] = (50, 10)) -> str:
    """Profiling's last policy minus vanilla's best snapshot (a snapshot every ``every``
    episodes), in both settings, each with its verdict."""
    return "; ".join(
        f"{shown}, a snapshot every {every}: "
        f"{interval(c := selection(setting, every)['three_points_last - vanilla_selected'])}, "
        f"{verdict(c)}"
        for setting, shown in (("default", "default"), ("goal-speed-2", "`goal_speed` 2"))
        for every in everies)  # fmt: skip


def steadier(pairs: list[tuple[str, str, str]]) -> list[str]:
    """Which of (key, setting, against) has a worst drop or episodes below 30 resolved
    smaller or fewer: a steadier curve."""
    found = []
    for key, setting, against in pairs:
        diffs = compared(key, setting, against)
        for m in ("worst_drop", "episodes_below"):
            if verdict(diffs[m]) == "lower":
                found.append(f"{short(key, setting)} against {against}, {MEASURES[m][0]}")
    return found


def higher_seeds(key: str, setting: str, against: str) -> int:
    """On how many seeds ``setting``'s final policy scored above ``against``'s."""
    rows = study(key)
    mine, theirs = rows[setting], rows["variant=vanilla" if against == "vanilla" else against]
    pairs = dict(zip(theirs["seeds"], theirs["final_eval"], strict=True))
    return sum(v > pairs[s] for s, v in zip(mine["seeds"], mine["final_eval"], strict=True))


def seeds_findings() -> str:
    """ "What the 5 seeds show", the curve and the final policy: three_points minus vanilla
    in both settings, against vanilla's best snapshot, each figure from the records."""
    curve = "; ".join(f"{shown}: " + differences(key, "variant=three_points", "vanilla",
                                                 ["worst_drop", "episodes_below", "final"])
                      for key, shown in SETTINGS)  # fmt: skip
    steady = steadier([(k, "variant=three_points", "vanilla") for k, _ in SETTINGS])
    policy = []
    for key, shown in SETTINGS:
        n = higher_seeds(key, "variant=three_points", "vanilla")
        final = differences(key, "variant=three_points", "vanilla", ["final_eval"])
        policy.append(f"{shown}: {final} (higher on {n} of 5 seeds)")
    return "\n".join([
        f"- **The training curve**, three_points minus vanilla, paired by seed: {curve}. "
        "The curves are bit-identical up to the first round at episode 50 (the pairing check "
        "below). The paper's claim, a steadier training curve (a smaller worst drop or fewer "
        "episodes below 30), is "
        + (f"seen for {'; '.join(steady)}." if steady else "not reproduced here: neither is "
           "resolved smaller in either setting."),
        f"- **The final policy**, three_points minus vanilla: {'; '.join(policy)}. Against "
        f"vanilla's best snapshot scored outside training: {against_snapshots()}.",
    ])  # fmt: skip


def variants_findings() -> str:
    """The collapses and issue 26's two variants at ``goal_speed`` 2, from the records."""
    key = "issue26-goal-speed-2"
    rows = study(key)
    deepest = {}
    for label in ("variant=vanilla", "variant=three_points"):
        drops = dict(zip(rows[label]["seeds"], rows[label]["worst_drop"], strict=True))
        top = sorted(drops, key=drops.get, reverse=True)[:2]
        deepest[label] = ", ".join(f"seed {s} ({drops[s]:.2f})" for s in top)
    variants = []
    for label in ("scope=actor_critic", "eval_episodes=25"):
        variants.append(
            f"{short(key, label)}: minus three_points, "
            + differences(
                key,
                label,
                "variant=three_points",
                ["worst_drop", "episodes_below", "final", "final_eval"],
            )
            + "; minus vanilla, "
            + differences(key, label, "vanilla", ["worst_drop", "episodes_below", "final"])
        )
    steady = steadier([(key, label, against)
                       for label in ("scope=actor_critic", "eval_episodes=25")
                       for against in ("vanilla", "variant=three_points")])  # fmt: skip
    return "\n".join([
        f"- **The collapses.** At `goal_speed` 2 vanilla's two deepest worst drops were "
        f"{deepest['variant=vanilla']}, three_points' {deepest['variant=three_points']} (the "
        "table above); the records cannot say whether rewinding the actor under a critic that "
        "went on learning caused one.",
        "- **`actor_critic` and E = 25** (issue 26) test two explanations: the critic rewound "
        f"with the actor, and less noisy votes. {'. '.join(variants)}. A steadier curve than "
        "three_points' or vanilla's: "
        + ("; ".join(steady) if steady else "none resolved") + ".",
    ])  # fmt: skip


def rounds_finding() -> str:
    """How often the rounds replaced a worse ``new``, by setting."""
    parts = []
    for key, shown in SETTINGS:
        row = study(key)["variant=three_points"]
        parts.append(f"{row['replaced_worse_new']} of {sum(row['winners'].values())} ({shown})")
    return (
        "- **What the rounds decided.** A round replaced a `new` that scored below another "
        f"candidate in {' and '.join(parts)} rounds of three_points: between rounds DDPG's "
        "actor drifts from its best deterministic policy, and the rounds keep the best "
        "snapshot or a mix near it (each round's figures below)."
    )
