"""Typed, validated configuration: YAML sections ``env``, ``ddpg``, ``train``, ``checkpoint``.

Validation is pydantic's (strict: an unknown key, a wrong type or an out-of-range value is an
error); :class:`ConfigError` turns its report into lines that name the section and the key.
This module knows no torch and no environment.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from unity_env.spec import EnvParams

PositiveInt = Annotated[int, Field(gt=0)]
NonNegativeInt = Annotated[int, Field(ge=0)]
PositiveFloat = Annotated[float, Field(gt=0)]
NonNegativeFloat = Annotated[float, Field(ge=0)]
UnitInterval = Annotated[float, Field(gt=0, le=1)]


class ConfigError(ValueError):
    """A configuration that cannot be used; the message names the section and the key."""


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=False, validate_assignment=True)


class EnvConfig(_Section):
    """Which environment to train on and how it is set up."""

    kind: Literal["standin"] = "standin"
    num_arms: PositiveInt = 20
    max_angular_speed: PositiveFloat = 7.0  # stand-in: Unity 2018 cap; 50 for current Unity
    goal_height: float = -1.0  # stand-in: -1 in the Udacity build, 0 in current ML-Agents
    params: dict[str, float] = Field(default_factory=lambda: EnvParams().as_dict())

    @field_validator("params", mode="before")
    @classmethod
    def _known_params(cls, value: Any) -> Any:
        if not isinstance(value, Mapping):
            return value  # pydantic reports the type
        # The build's parameter names and checks, with its defaults filled in.
        return EnvParams().updated(dict(value)).as_dict()


class DDPGConfig(_Section):
    """The learner: DDPG, or TD3 with ``algorithm: td3``. Defaults are the paper's table."""

    algorithm: Literal["ddpg", "td3"] = "ddpg"
    actor_hidden: list[PositiveInt] = Field(default_factory=lambda: [400, 300], min_length=1)
    critic_hidden: list[PositiveInt] = Field(default_factory=lambda: [400, 300], min_length=1)
    actor_lr: PositiveFloat = 1e-3
    critic_lr: PositiveFloat = 1e-3
    gamma: UnitInterval = 0.99
    tau: UnitInterval = 0.005
    batch_size: PositiveInt = 128
    buffer_size: PositiveInt = 1_000_000
    learning_starts: NonNegativeInt = 1000  # transitions in the replay before updates begin
    update_every: PositiveInt = 1  # decisions between update rounds
    gradient_steps: PositiveInt = 1  # gradient steps per update round
    ou_theta: NonNegativeFloat = 0.15
    ou_sigma: NonNegativeFloat = 0.2
    # fixed: divide by the environment's typical observation magnitudes; running: running
    # mean and std of the observations seen; none: raw observations
    obs_normalization: Literal["fixed", "running", "none"] = "fixed"
    policy_delay: PositiveInt = 2  # TD3: actor and targets update every this many steps
    target_noise: NonNegativeFloat = 0.2  # TD3: target policy smoothing
    target_noise_clip: NonNegativeFloat = 0.5
    device: str = "auto"  # auto (CUDA when present), cpu, cuda, cuda:N

    @field_validator("device")
    @classmethod
    def _device(cls, value: str) -> str:
        if value in ("auto", "cpu", "cuda") or (value.startswith("cuda:") and value[5:].isdigit()):
            return value
        raise ValueError(f"must be auto, cpu, cuda or cuda:N, got {value!r}")


class TrainConfig(_Section):
    """The run: how long, which seed, when it counts as solved."""

    episodes: PositiveInt = 300
    seed: int = 0
    stop_when_solved: bool = True
    solved_score: float = 30.0  # trailing mean of the per-episode mean score over arms
    solved_window: PositiveInt = 100
    torch_threads: NonNegativeInt = 0  # 0: torch's default (the number of cores)


class CheckpointConfig(_Section):
    """Checkpoints under ``results/<run-id>/checkpoints/``."""

    every_episodes: PositiveInt = 10
    keep_last: PositiveInt = 3
    save_replay: bool = True  # needed for a resumed run to match an uninterrupted one


class Config(_Section):
    env: EnvConfig = Field(default_factory=EnvConfig)
    ddpg: DDPGConfig = Field(default_factory=DDPGConfig)
    train: TrainConfig = Field(default_factory=TrainConfig)
    checkpoint: CheckpointConfig = Field(default_factory=CheckpointConfig)

    def to_dict(self) -> dict[str, Any]:
        return self.model_dump(mode="json")


def _format(error: ValidationError) -> str:
    lines = []
    for item in error.errors():
        loc = [str(part) for part in item["loc"]]
        section, key = (loc[0], ".".join(loc[1:])) if len(loc) > 1 else ("top level", loc[0])
        if item["type"] == "extra_forbidden":
            what = f"unknown key {key!r} in section {section!r}"
            if section == "top level":
                what = f"unknown section {key!r} (sections: {', '.join(Config.model_fields)})"
        else:
            message = item["msg"].removeprefix("Value error, ")
            got = item.get("input")
            shown = "" if isinstance(got, Mapping) else f" (got {got!r})"
            what = f"{section}.{key}: {message}{shown}"
        lines.append(what)
    return "invalid configuration:\n  " + "\n  ".join(lines)


def build_config(data: Mapping[str, Any] | None) -> Config:
    """A :class:`Config` from plain data, or a :class:`ConfigError` naming section and key."""
    try:
        return Config.model_validate(dict(data or {}))
    except ValidationError as error:
        raise ConfigError(_format(error)) from None


def read_yaml(path: Path) -> dict[str, Any]:
    try:
        text = Path(path).read_text()
    except OSError as error:
        raise ConfigError(f"cannot read config file {path}: {error.strerror}") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as error:
        raise ConfigError(f"config file {path} is not valid YAML: {error}") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(f"config file {path} must hold a mapping of sections")
    return data


def apply_overrides(data: Mapping[str, Any], overrides: Sequence[str]) -> dict[str, Any]:
    """Apply ``section.key=value`` strings; values are read as YAML (``1e-3``, ``[1]``)."""
    merged: dict[str, Any] = {k: dict(v) if isinstance(v, Mapping) else v for k, v in data.items()}
    for item in overrides:
        path, sep, raw = item.partition("=")
        parts = path.strip().split(".")
        if not sep or len(parts) < 2 or not all(parts):
            raise ConfigError(f"--set expects section.key=value, got {item!r}")
        try:
            value = yaml.safe_load(raw)
        except yaml.YAMLError:
            value = raw
        target = merged.setdefault(parts[0], {})
        if not isinstance(target, dict):
            raise ConfigError(f"--set {item!r}: section {parts[0]!r} is not a mapping")
        for part in parts[1:-1]:
            target = target.setdefault(part, {})
            if not isinstance(target, dict):
                raise ConfigError(f"--set {item!r}: {part!r} is not a mapping")
        target[parts[-1]] = value
    return merged


def load_config(path: Path | None = None, overrides: Sequence[str] = ()) -> Config:
    """The file at ``path`` with ``--set`` overrides applied. Without a file, the defaults
    (``configs/reacher.yaml`` writes the same values out, for users to copy and edit)."""
    data = read_yaml(path) if path is not None else {}
    return build_config(apply_overrides(data, overrides))


def write_config(config: Config, path: Path) -> None:
    Path(path).write_text(yaml.safe_dump(config.to_dict(), sort_keys=False))
