"""A ``reacher-sweep`` file and its trials, validated as strictly as a run's configuration.

A sweep file names the grid::

    name: profiling-study            # results/<name>/<trial>/, one run folder per trial
    base: reacher.yaml               # optional, relative to the sweep file; default: defaults
    set:                             # applied to every trial
      train.stop_when_solved: false
    grid:                            # every combination is a trial
      profiling.variant: [vanilla, three_points]
      train.seed: [0, 1, 2, 3, 4]
    trial:                           # what each trial gets
      episodes: 300                  # the budget (train.episodes)
      cpus: 1                        # Ray resources per trial
      gpus: 0
      torch_threads: 1               # train.torch_threads (0: adapt to the load)
      max_retries: 2                 # a trial whose process or node dies is retried this often
      eval_episodes: 5               # then its final policy is scored deterministically

A trial's configuration is the ``base`` file (or the defaults) with the ``set`` keys, then its
grid point applied as ``--set`` overrides would be; each is validated when the file is read.
"""

from __future__ import annotations

import itertools
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any, NamedTuple

import yaml
from pydantic import Field, ValidationError, field_validator

from reacher_agent.config import (
    ConfigError,
    apply_overrides,
    build_config,
    format_errors,
    read_yaml,
)
from reacher_agent.config.strict import Strict


class TrialSettings(Strict):
    """What each trial gets: its budget and its Ray resources."""

    episodes: Annotated[int, Field(gt=0)] | None = None  # None: the configuration's
    cpus: Annotated[float, Field(gt=0)] = 1.0
    gpus: Annotated[float, Field(ge=0)] = 0.0
    torch_threads: Annotated[int, Field(ge=0)] = 1
    max_retries: Annotated[int, Field(ge=0)] = 2
    # episodes of the final policy, deterministic (reacher-eval), recorded in trial.json
    eval_episodes: Annotated[int, Field(ge=0)] = 5


class SweepSpec(Strict):
    """A sweep file, validated as strictly as a run's configuration."""

    name: str
    base: Path | None = None
    set: dict[str, Any] = Field(default_factory=dict)
    grid: dict[str, Annotated[list[Any], Field(min_length=1)]] = Field(min_length=1)
    trial: TrialSettings = Field(default_factory=TrialSettings)

    @field_validator("name")
    @classmethod
    def _folder_name(cls, value: str) -> str:
        if not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9_.-]*", value):
            raise ValueError("must be a folder name: letters, digits, '_', '.', '-'")
        return value

    @field_validator("set", "grid")
    @classmethod
    def _dotted_keys(cls, value: dict[str, Any]) -> dict[str, Any]:
        for key in value:
            if key.count(".") < 1 or not all(key.split(".")):
                raise ValueError(f"{key!r} is not a section.key of the run configuration")
        return value


class Trial(NamedTuple):
    name: str  # its run id: results/<sweep>/<name>/
    point: dict[str, Any]  # its grid values
    overrides: list[str]  # section.key=value, the sweep's set then its grid point


def _trial_name(point: Mapping[str, Any]) -> str:
    parts = [f"{key.rsplit('.', 1)[-1]}-{value}" for key, value in point.items()]
    return re.sub(r"[^A-Za-z0-9_.-]+", "", "_".join(parts))


def _override(key: str, value: Any) -> str:
    dumped = yaml.safe_dump(value, default_flow_style=True, width=float("inf"))
    dumped = dumped.strip().removesuffix("...").strip()  # one line, even for a curriculum
    return f"{key}={dumped}"


def load_sweep(path: Path) -> tuple[SweepSpec, list[Trial]]:
    """The sweep file and its trials, every trial's configuration validated; a
    :class:`ConfigError` names the key (and the trial) that is wrong."""
    path = Path(path)
    data = read_yaml(path)
    try:
        spec = SweepSpec.model_validate(data)
    except ValidationError as error:
        message = format_errors(error, SweepSpec, what=f"sweep file {path}")
        raise ConfigError(message) from None
    if spec.base is not None and not spec.base.is_absolute():
        spec = spec.model_copy(update={"base": (path.parent / spec.base).resolve()})
    base = read_yaml(spec.base) if spec.base is not None else {}
    common = [_override(k, v) for k, v in spec.set.items()]
    if spec.trial.episodes is not None:
        common.append(f"train.episodes={spec.trial.episodes}")
    common.append(f"train.torch_threads={spec.trial.torch_threads}")
    trials = []
    keys = list(spec.grid)
    for values in itertools.product(*(spec.grid[k] for k in keys)):
        point = dict(zip(keys, values, strict=True))
        trial = Trial(
            _trial_name(point), point, [*common, *(_override(*kv) for kv in point.items())]
        )
        try:
            build_config(apply_overrides(base, trial.overrides))
        except ConfigError as error:
            raise ConfigError(f"sweep file {path}, trial {trial.name}: {error}") from None
        trials.append(trial)
    names = [t.name for t in trials]
    if len(set(names)) != len(names):
        raise ConfigError(f"sweep file {path}: two trials would share a folder name ({names})")
    return spec, trials


def trial_budget(spec: SweepSpec, trial: Trial) -> int:
    base = read_yaml(spec.base) if spec.base is not None else {}
    return build_config(apply_overrides(base, trial.overrides)).train.episodes
