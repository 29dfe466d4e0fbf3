"""The environment's conditions, episode by episode: the values of the ``env.params`` that vary
(a sampler or a curriculum, :mod:`reacher_agent.config.env_params`), and the curricula's lessons.

Draws are pure functions of the run's seed and a position (a training episode, or a profiling
round), so a resumed run draws what an uninterrupted one would without saving a generator;
the lessons (which one, the smoothed score, the scores since the last lesson change) are state
that checkpoints carry. A profiling round draws one set of values for all its episodes, so that
every candidate of every voter meets the same conditions (common random numbers) and no
candidate wins for having drawn easier goals.

Lessons follow ``mlagents-learn``'s ``EnvironmentParameterManager``: after each training
episode every curriculum checks its lesson's ``completion_criteria`` against the episode scores
(the mean over the arms) since the last lesson change of any parameter, at most the longest
``min_lesson_length`` of them, and moves on to its next lesson when they are met; any lesson
change clears those scores, as ML-Agents clears its trainer's reward buffer.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping
from typing import Any

import numpy as np

from reacher_agent.config.env_params import (
    ConstantSampler,
    Curriculum,
    GaussianSampler,
    MultiRangeUniformSampler,
    UniformSampler,
)
from reacher_agent.run.folder import RunError
from reacher_agent.training.streams import Stream
from unity_env.spec import EnvParams


def draw(value: Any, rng: np.random.Generator) -> float:
    """One value of a number or a sampler."""
    if isinstance(value, float | int):
        return float(value)
    p = value.sampler_parameters
    if isinstance(value, UniformSampler):
        return float(rng.uniform(p.min_value, p.max_value))
    if isinstance(value, GaussianSampler):
        return float(rng.normal(p.mean, p.st_dev))
    if isinstance(value, MultiRangeUniformSampler):
        # an interval with the probability of its share of the total length (ML-Agents')
        lengths = np.array([high - low for low, high in p.intervals], dtype=float)
        weights = lengths / lengths.sum() if lengths.sum() > 0 else None
        low, high = p.intervals[int(rng.choice(len(p.intervals), p=weights))]
        return float(rng.uniform(low, high))
    if isinstance(value, ConstantSampler):
        return float(p.value)
    raise TypeError(f"not a number or a sampler: {value!r}")


class EnvConditions:
    """What the environment's varying parameters are for each episode and round.

    Args:
        varying: ``env.params``' samplers and curricula (``EnvConfig.varying_params``).
        seed: the run's seed.
        budget: the run's episodes (``measure: progress`` is episodes done over it).
        behavior: the environment's behavior (``Reacher?team=0``); a curriculum's
            ``completion_criteria.behavior`` must name it.
    """

    def __init__(self, varying: Mapping[str, Any], seed: int, budget: int, behavior: str) -> None:
        self.varying = dict(sorted(varying.items()))
        self.seed = seed
        self.budget = budget
        name = behavior.split("?", 1)[0]
        for key, spec in self.curricula().items():
            for lesson in spec.curriculum[:-1]:
                wanted = lesson.completion_criteria.behavior
                if wanted is not None and wanted.split("?", 1)[0] != name:
                    raise RunError(
                        f"env.params.{key}, lesson {lesson.name!r}: completion_criteria.behavior "
                        f"is {wanted!r}, but this environment's behavior is {name!r}"
                    )
        self.lessons = dict.fromkeys(self.curricula(), 0)
        self.smoothing = dict.fromkeys(self.curricula(), 0.0)
        longest = max((lesson.completion_criteria.min_lesson_length
                       for spec in self.curricula().values() for lesson in spec.curriculum[:-1]),
                      default=1)  # fmt: skip
        self.scores: deque[float] = deque(maxlen=max(1, longest))

    def curricula(self) -> dict[str, Curriculum]:
        return {k: v for k, v in self.varying.items() if isinstance(v, Curriculum)}

    def _values(self, rng: np.random.Generator) -> dict[str, float] | None:
        if not self.varying:
            return None
        values = {}
        for key, spec in self.varying.items():
            if isinstance(spec, Curriculum):
                spec = spec.curriculum[self.lessons[key]].value
            values[key] = draw(spec, rng)
        try:
            EnvParams().updated(values)
        except ValueError as error:
            raise RunError(f"env.params drew {values}: {error}; narrow the sampler") from None
        return values

    def episode(self, episode: int) -> dict[str, float] | None:
        """The values of training episode ``episode`` (None when nothing varies)."""
        return self._values(np.random.default_rng([self.seed, int(Stream.ENV_PARAMS), episode]))

    def round(self, round_: int) -> dict[str, float] | None:
        """The values of every episode of profiling round ``round_``."""
        return self._values(np.random.default_rng([self.seed, int(Stream.ROUND_PARAMS), round_]))

    def observe(self, episode: int, score: float) -> list[dict[str, Any]]:
        """After training episode ``episode`` scored ``score`` (mean over the arms): the
        lessons that end now, as ``lesson`` records (the new lesson is in force from the next
        episode on)."""
        if not self.lessons:
            return []
        self.scores.append(score)
        changes = []
        for key, spec in self.curricula().items():
            index = self.lessons[key]
            criteria = spec.curriculum[index].completion_criteria
            if index + 1 >= len(spec.curriculum) or criteria is None:
                continue
            done, self.smoothing[key] = self._complete(criteria, episode, self.smoothing[key])
            if done:
                self.lessons[key] = index + 1
                lesson = spec.curriculum[index + 1]
                changes.append({
                    "event": "lesson", "episode": episode, "parameter": key,
                    "lesson": index + 1, "name": lesson.name,
                    "message": f"env.params.{key}: lesson {index + 1} ({lesson.name!r}) from "
                               f"episode {episode + 1}, after {spec.curriculum[index].name!r}",
                })  # fmt: skip
        if changes:
            self.scores.clear()
        return changes

    def _complete(self, criteria, episode: int, smoothing: float) -> tuple[bool, float]:
        """ML-Agents' ``CompletionCriteriaSettings.need_increment``."""
        if len(self.scores) < criteria.min_lesson_length:
            return False, smoothing
        if criteria.measure == "progress":
            return episode / self.budget > criteria.threshold, smoothing
        measure = float(np.mean(self.scores))
        if criteria.signal_smoothing:
            measure = smoothing = 0.25 * smoothing + 0.75 * measure
        return measure > criteria.threshold, smoothing

    def lesson_numbers(self) -> dict[str, int]:
        return dict(self.lessons)

    def state_dict(self) -> dict[str, Any]:
        return {"lessons": dict(self.lessons), "smoothing": dict(self.smoothing),
                "scores": list(self.scores)}  # fmt: skip

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        for key in self.lessons:  # a curriculum the checkpoint does not know starts at 0
            self.lessons[key] = int(state.get("lessons", {}).get(key, 0))
            self.smoothing[key] = float(state.get("smoothing", {}).get(key, 0.0))
        self.scores.clear()
        self.scores.extend(float(s) for s in state.get("scores", []))
