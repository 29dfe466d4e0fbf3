"""What one run's curve shows: its trailing mean, when it is solved, what follows once it
reaches the solved score, and what each profiling round did to it (the study's figures,
:mod:`reacher_agent.sweeps.study`, are these over a group of runs)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np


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
    the episodes whose own (raw) score was below ``target``, and the episodes at which the
    trailing mean was (all None if it never reaches it)."""
    reached = first_reaching(scores, target, window)
    if reached is None:
        return {"worst_drop": None, "episodes_below": None, "episodes_below_trailing": None}
    smooth = trailing_mean(scores, window)[reached - window :]  # the means ending at each
    drop = float((np.maximum.accumulate(smooth) - smooth).max())
    return {"worst_drop": drop, "episodes_below": int((scores[reached:] < target).sum()),
            "episodes_below_trailing": int((smooth < target).sum())}  # fmt: skip


def equal_prefix(scores: np.ndarray, other: np.ndarray) -> int:
    """How many leading episodes two runs scored exactly alike: the check that two settings run
    on the same seed are paired (the same initial networks and curve until the first episode
    their difference touches, e.g. the first profiling round)."""
    n = min(len(scores), len(other))
    differ = np.flatnonzero(np.asarray(scores[:n]) != np.asarray(other[:n]))
    return int(differ[0]) if differ.size else n


def round_dips(
    scores: np.ndarray, rounds: Sequence[Mapping[str, Any]], every: int, before: int = 5
) -> list[tuple[str, float]]:
    """After each round (its episode e, its winner): the mean score of the ``before`` episodes
    up to e minus the score of episode e + 1, the first trained with what the round chose
    (points lost; negative: gained); vanilla is read at the rounds' schedule (``none``).
    Rounds with no episode after them, or fewer than ``before`` before, are left out."""
    recoveries = round_recoveries(scores, rounds, every, before, after=1)
    return [(winner, losses[0]) for winner, losses in recoveries]


def round_recoveries(
    scores: np.ndarray,
    rounds: Sequence[Mapping[str, Any]],
    every: int,
    before: int = 5,
    after: int = 5,
) -> list[tuple[str, list[float]]]:
    """After each round with ``after`` episodes after it: its winner and the points lost in each
    of those episodes against the mean of the ``before`` up to it (how long a dip lasts). A run
    without rounds (vanilla) is read at the rounds' schedule, every ``every`` episodes, as
    winner ``none``: what the curve does there anyway."""
    at = [(r["episode"], r["winner"]) for r in rounds] or [
        (e, "none") for e in range(every, len(scores), every)
    ]
    return [(winner, [float(v) for v in scores[e - before : e].mean() - scores[e : e + after]])
            for e, winner in at if before <= e and e + after <= len(scores)]  # fmt: skip


def recoveries_by_winner(
    recoveries: Sequence[tuple[str, Sequence[float]]],
) -> dict[str, dict[str, Any]]:
    """:func:`round_recoveries` of one or more runs, by winner: how many rounds, and the mean
    loss at each episode after them."""
    out: dict[str, dict[str, Any]] = {}
    for winner in sorted({w for w, _ in recoveries}):
        losses = [r for w, r in recoveries if w == winner]
        out[winner] = {"n": len(losses), "mean": [float(v) for v in np.mean(losses, axis=0)]}
    return out


def dips_by_winner(dips: Sequence[tuple[str, float]]) -> dict[str, dict[str, float]]:
    """:func:`round_dips` of one or more runs, by winner: how many, their mean and largest."""
    out: dict[str, dict[str, float]] = {}
    for winner in sorted({w for w, _ in dips}):
        values = [d for w, d in dips if w == winner]
        out[winner] = {"n": len(values), "mean": float(np.mean(values)),
                       "max": float(np.max(values))}  # fmt: skip
    return out
