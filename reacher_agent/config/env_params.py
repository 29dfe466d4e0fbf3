"""``env.params`` values in ``mlagents-learn``'s ``environment_parameters`` form: a number, a
sampler, or a curriculum of lessons. Validated as strictly as the rest of the configuration;
drawn by :mod:`reacher_agent.training.conditions`. This module knows no numpy, no torch, no
environment.

::

    env:
      params:
        goal_size: 5.0                                   # a number: fixed for the whole run
        goal_speed:                                      # a sampler: drawn for each episode
          sampler_type: uniform
          sampler_parameters: {min_value: 0.5, max_value: 3.0}
        deviation:                                       # a curriculum
          curriculum:
            - name: still
              completion_criteria: {measure: reward, behavior: Reacher, threshold: 30,
                                    min_lesson_length: 20, signal_smoothing: true}
              value: 0.0
            - name: moving
              value: {sampler_type: uniform, sampler_parameters: {min_value: 0, max_value: 1}}
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Annotated, Any, Literal

from pydantic import BaseModel, Discriminator, Field, Tag, model_validator

from reacher_agent.config.strict import Strict


class _UniformParameters(Strict):
    min_value: float = 0.0
    max_value: float = 1.0

    @model_validator(mode="after")
    def _ordered(self) -> _UniformParameters:
        if self.min_value > self.max_value:
            raise ValueError(f"min_value {self.min_value} is above max_value {self.max_value}")
        return self


class _GaussianParameters(Strict):
    mean: float = 1.0
    st_dev: Annotated[float, Field(ge=0)] = 1.0


class _MultiRangeParameters(Strict):
    intervals: Annotated[list[tuple[float, float]], Field(min_length=1)] = Field(
        default_factory=lambda: [(0.0, 1.0)]
    )

    @model_validator(mode="after")
    def _ordered(self) -> _MultiRangeParameters:
        for low, high in self.intervals:
            if low > high:
                raise ValueError(f"interval [{low}, {high}] has its minimum above its maximum")
        return self


class _ConstantParameters(Strict):
    value: float = 0.0


class UniformSampler(Strict):
    sampler_type: Literal["uniform"]
    sampler_parameters: _UniformParameters = Field(default_factory=_UniformParameters)


class GaussianSampler(Strict):
    sampler_type: Literal["gaussian"]
    sampler_parameters: _GaussianParameters = Field(default_factory=_GaussianParameters)


class MultiRangeUniformSampler(Strict):
    """Uniform over the union of the intervals (each weighted by its length, as ML-Agents)."""

    sampler_type: Literal["multirangeuniform"]
    sampler_parameters: _MultiRangeParameters = Field(default_factory=_MultiRangeParameters)


class ConstantSampler(Strict):
    sampler_type: Literal["constant"]
    sampler_parameters: _ConstantParameters = Field(default_factory=_ConstantParameters)


Sampler = Annotated[
    UniformSampler | GaussianSampler | MultiRangeUniformSampler | ConstantSampler,
    Field(discriminator="sampler_type"),
]


class CompletionCriteria(Strict):
    """When a lesson is done (``mlagents-learn``'s ``completion_criteria``).

    ``measure: reward``: the mean episode score (over the arms) of the lesson's last
    ``min_lesson_length`` episodes, smoothed as ML-Agents does with ``signal_smoothing``
    (0.25 x the previous smoothed value + 0.75 x the mean), above ``threshold``.
    ``measure: progress``: episodes done over the run's budget above ``threshold`` (0-1).
    No lesson ends before ``min_lesson_length`` episodes. Lessons change between episodes and
    every episode starts with a reset, so ``require_reset`` is accepted and changes nothing.
    """

    behavior: str | None = None  # the behavior whose rewards count; None: this run's
    measure: Literal["reward", "progress"] = "reward"
    min_lesson_length: Annotated[int, Field(ge=0)] = 0  # episodes (ML-Agents: agent episodes)
    signal_smoothing: bool = True
    threshold: float = 0.0
    require_reset: bool = False

    @model_validator(mode="after")
    def _progress_is_a_fraction(self) -> CompletionCriteria:
        if self.measure == "progress" and not 0.0 <= self.threshold <= 1.0:
            raise ValueError(f"a progress threshold is a fraction in [0, 1], got {self.threshold}")
        return self


def _value_form(value: Any) -> str:
    return "sampler" if isinstance(value, Mapping | BaseModel) else "number"


LessonValue = Annotated[
    Annotated[float, Tag("number")] | Annotated[Sampler, Tag("sampler")],
    Discriminator(_value_form),
]


class Lesson(Strict):
    name: str
    value: LessonValue
    completion_criteria: CompletionCriteria | None = None


class Curriculum(Strict):
    """Lessons in order; each but the last ends on its ``completion_criteria`` (the last one's,
    if given, is ignored, as ML-Agents does)."""

    curriculum: Annotated[list[Lesson], Field(min_length=1)]

    @model_validator(mode="after")
    def _lessons_end(self) -> Curriculum:
        for lesson in self.curriculum[:-1]:
            if lesson.completion_criteria is None:
                raise ValueError(
                    f"lesson {lesson.name!r} is not the last, so it needs completion_criteria"
                )
        return self


def _param_form(value: Any) -> str:
    if isinstance(value, Curriculum) or (isinstance(value, Mapping) and "curriculum" in value):
        return "curriculum"
    return _value_form(value)


ParamValue = Annotated[
    Annotated[float, Tag("number")]
    | Annotated[Sampler, Tag("sampler")]
    | Annotated[Curriculum, Tag("curriculum")],
    Discriminator(_param_form),
]
FORM_TAGS = {"number", "sampler", "curriculum", "uniform", "gaussian", "multirangeuniform",
             "constant"}  # fmt: skip
