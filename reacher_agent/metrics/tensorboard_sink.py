"""TensorBoard summaries, as ``mlagents-learn`` writes them: event files in
``results/<run-id>/<Behavior>/`` (``Reacher/``), which ``tensorboard --logdir results`` shows
beside a user's ML-Agents runs.

The step axis is ``mlagents-learn``'s: experience steps summed over the agents (here
``transitions``: decisions x arms, evaluation's included). Where a figure means what an
ML-Agents summary means it has that summary's name; the rest have names of their own:

================================  =====================================================
``Environment/Cumulative Reward`` an episode's score, the mean over the arms
``Environment/Episode Length``    its decisions (1000: the build truncates there)
``Losses/Value Loss``             the critic's loss (its mean over the episode's updates)
``Losses/Policy Loss``            the actor's loss
``Policy/Extrinsic Value Estimate`` the critic's mean Q
``Environment/Trailing Reward``   the solved test's trailing mean (``train.solved_window``)
``Environment/Arm Reward``        a histogram of the arms' scores
``Profiling/Score/<candidate>``   a round's mean deterministic score of old, new and mix
``Profiling/Winner/<candidate>``  1 for the candidate the round kept, 0 for the others
``Profiling/Lambda``              the round's mixing weight
``Environment/Lesson Number/<p>`` a curriculum's lesson (ML-Agents' name)
``Environment Parameters/<p>``    the episode's value of a parameter that varies
``Time/Episode``, ``Time/<part>`` seconds of the episode: the environment, acting, learning
================================  =====================================================

Events (solved, checkpoints, notes, stops) go in as text. The writer is tensorboardX's
``FileWriter`` (a maintained writer that needs no TensorFlow), fed with its summary builders;
only the tags are put back as given, since tensorboardX turns the spaces of mlagents-learn's
names into underscores. It flushes at every checkpoint, so a run killed after one loses nothing
before it; a resumed run opens its file with a purge at its checkpoint's step (what tensorboardX's
``purge_step`` writes), so that TensorBoard hides what the killed run logged after the
checkpoint and the resumed run logs again.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

TIME_PARTS = {"env": "Environment", "act": "Act", "learn": "Learn"}
TEXT_EVENTS = ("solved", "checkpoint", "interrupted", "note", "host", "lesson", "final")


class TensorBoardSink:
    """Writes the run's records as TensorBoard summaries under ``folder``.

    Args:
        folder: ``results/<run-id>/<Behavior>/``.
        num_arms: the arms an episode's ``transitions`` count.
        purge_step: for a resumed run, the first step it will log again (its checkpoint's
            transitions + 1): TensorBoard hides the events at and after it from before.
    """

    def __init__(self, folder: Path, num_arms: int, purge_step: int | None = None) -> None:
        from tensorboardX import FileWriter  # loads only when the sink is used
        from tensorboardX.proto.event_pb2 import Event, SessionLog

        Path(folder).mkdir(parents=True, exist_ok=True)
        self.writer = FileWriter(str(folder), flush_secs=30)
        if purge_step is not None:
            self.writer.add_event(Event(step=purge_step, file_version="brain.Event:2"))
            start = SessionLog(status=SessionLog.START)
            self.writer.add_event(Event(step=purge_step, session_log=start))
        self.num_arms = num_arms
        self.step = 0 if purge_step is None else purge_step - 1  # the last step logged

    def _add(self, summary: Any, tag: str) -> None:
        for value in summary.value:
            value.tag = tag  # as given: tensorboardX's builders turn spaces into underscores
        self.writer.add_summary(summary, self.step)

    def _scalar(self, tag: str, value: float) -> None:
        from tensorboardX.summary import scalar

        self._add(scalar(tag, float(value)), tag)

    def write(self, record: Mapping[str, Any]) -> None:
        event = record.get("event")
        if event == "episode":
            self._episode(record)
        elif event == "profiling":
            self._profiling(record)
        elif event == "final":
            for c in record["candidates"]:
                self._scalar(f"Profiling/Final/{c['name']}", c["score"])
        if event in TEXT_EVENTS:
            from tensorboardX.summary import text

            self._add(text("Events", f"{event}: {record.get('message', '')}"), "Events")
            if event in ("checkpoint", "interrupted"):
                self.writer.flush()

    def _episode(self, r: Mapping[str, Any]) -> None:
        from tensorboardX.summary import histogram

        self.step = int(r.get("transitions", r["env_steps"] * self.num_arms))
        self._scalar("Environment/Cumulative Reward", r["score_mean"])
        self._scalar("Environment/Episode Length", r["decisions"])
        self._scalar("Environment/Trailing Reward", r["score_trailing_mean"])
        tag = "Environment/Arm Reward"
        self._add(histogram(tag, np.asarray(r["scores"], dtype=float), "auto"), tag)
        losses = r.get("losses") or {}
        for key, tag in (("critic_loss", "Losses/Value Loss"), ("actor_loss", "Losses/Policy Loss"),
                         ("q", "Policy/Extrinsic Value Estimate")):  # fmt: skip
            if losses.get(key) is not None:
                self._scalar(tag, losses[key])
        for key, value in r.get("env_params", {}).items():  # the parameters that vary
            self._scalar(f"Environment Parameters/{key}", value)
        for key, lesson in r.get("lessons", {}).items():
            self._scalar(f"Environment/Lesson Number/{key}", lesson)
        self._scalar("Time/Episode", r["episode_time"])
        for part, name in TIME_PARTS.items():
            if part in r.get("time", {}):
                self._scalar(f"Time/{name}", r["time"][part])

    def _profiling(self, r: Mapping[str, Any]) -> None:
        for candidate, per_voter in r["scores"].items():
            self._scalar(f"Profiling/Score/{candidate}", float(np.mean(per_voter)))
            self._scalar(f"Profiling/Winner/{candidate}", float(candidate == r["winner"]))
        if r.get("lambda") is not None:  # lookback mixes nothing
            self._scalar("Profiling/Lambda", r["lambda"])

    def close(self) -> None:
        self.writer.close()
