"""Typed, validated configuration: YAML sections ``env`` (:mod:`.environment`), ``ddpg``,
``train``, ``checkpoint``, ``profiling``, ``rerun``.

Validation is pydantic's (strict: an unknown key, a wrong type or an out-of-range value is an
error); :class:`ConfigError` turns its report into lines that name the section and the key.
This module knows no torch and no environment.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import (
    BaseModel,
    Discriminator,
    Field,
    Tag,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)

from reacher_agent.config.env_params import FORM_TAGS
from reacher_agent.config.environment import EnvConfig
from reacher_agent.config.strict import (
    NonNegativeFloat,
    NonNegativeInt,
    PositiveFloat,
    PositiveInt,
    Section,
    UnitInterval,
)


class ConfigError(ValueError):
    """A configuration that cannot be used; the message names the section and the key."""


class DDPGConfig(Section):
    """The learner: DDPG, or TD3 with ``algorithm: td3``. Defaults are the paper's table but where
    a study chose otherwise (docs/benchmarks): batch 256 (the update budget), [128, 128] and
    3-step targets (size and n-step), the early updates and tau 0.02 (the first 30 episodes)."""

    algorithm: Literal["ddpg", "td3"] = "ddpg"  # DDPG, or TD3 (twin critics, smoothing, delays)
    # the actor's hidden layers
    actor_hidden: list[PositiveInt] = Field(default_factory=lambda: [128, 128], min_length=1)
    # the critics' hidden layers
    critic_hidden: list[PositiveInt] = Field(default_factory=lambda: [128, 128], min_length=1)
    actor_lr: PositiveFloat = 1e-3  # Adam's learning rate for the actor
    critic_lr: PositiveFloat = 1e-3  # Adam's learning rate for the critics
    gamma: UnitInterval = 0.99  # the discount
    # the target networks' soft-update rate (the paper's: 0.005; docs/benchmarks/first-30.md)
    tau: UnitInterval = 0.02
    reward_scale: PositiveFloat = 1.0  # the learner trains on reward * reward_scale
    batch_size: PositiveInt = 256  # transitions per gradient step
    buffer_size: PositiveInt = 1_000_000  # transitions the replay keeps (all arms')
    # Transitions in the replay before updates begin; until then whole episodes are played
    # with uniformly random actions (TD3's and CleanRL's warm-up). 20000: one 20-arm episode.
    learning_starts: NonNegativeInt = 20_000
    update_every: PositiveInt = 8  # decisions between update rounds
    gradient_steps: PositiveInt = 1  # gradient steps per update round
    # update rounds every early_update_every decisions while the last training episode scored
    # below early_score (null: update_every throughout; docs/benchmarks/first-30.md)
    early_update_every: PositiveInt | None = 2
    early_score: float = 30.0  # the training score (mean over the arms) that ends them
    # decisions each target looks ahead: r_t + ... + gamma^(n-1) r_t+n-1 + gamma^n Q'(s_t+n),
    # per arm, never across an episode's end (1: one-step targets, the papers')
    n_step: PositiveInt = 3
    ou_theta: NonNegativeFloat = 0.15  # Ornstein-Uhlenbeck noise: its pull back to 0
    # OU sigma is 0.2 in the first episode (the paper's table), then shrinks by ou_sigma_decay
    # each episode down to ou_sigma_min: training scores carry the noise (docs/training.md)
    ou_sigma: NonNegativeFloat = 0.2
    ou_sigma_decay: UnitInterval = 0.98  # sigma's factor per episode
    ou_sigma_min: NonNegativeFloat = 0.05  # sigma's floor
    # fixed: divide by the environment's typical observation magnitudes; running: running
    # mean and std of the observations seen; none: raw observations
    obs_normalization: Literal["fixed", "running", "none"] = "fixed"
    policy_delay: PositiveInt = 2  # TD3: actor and targets update every this many steps
    target_noise: NonNegativeFloat = 0.2  # TD3: target policy smoothing
    target_noise_clip: NonNegativeFloat = 0.5  # TD3: the smoothing noise's clip
    device: str = "auto"  # auto (CUDA when present), cpu, cuda, cuda:N

    @field_validator("device")
    @classmethod
    def _device(cls, value: str) -> str:
        if value in ("auto", "cpu", "cuda") or (value.startswith("cuda:") and value[5:].isdigit()):
            return value
        raise ValueError(f"must be auto, cpu, cuda or cuda:N, got {value!r}")


class TrainConfig(Section):
    """The run: how long, which seed, when it counts as solved."""

    episodes: PositiveInt = 300  # the episode budget
    seed: int = 0  # seeds every random stream of the run
    stop_when_solved: bool = True  # stop at the solved episode
    solved_score: float = 30.0  # trailing mean of the per-episode mean score over arms
    solved_window: PositiveInt = 100  # episodes in that trailing mean
    # the updates' threads (acting computes on one). 0: adapt to the load, one per core that
    # other processes leave free (at most torch's default), where that cannot change the curve,
    # else one; a number fixes it (so does OMP_NUM_THREADS), its curve then that count's.
    torch_threads: NonNegativeInt = 0
    # machine: each CPU's fastest code paths; the same seed gives the same curve on this
    # machine for any load. every_cpu: the same curve on every x86-64 CPU with AVX2, Intel or
    # AMD, slower and on one thread (reacher_agent.host.cpu_paths says which paths and why)
    reproducibility: Literal["machine", "every_cpu"] = "machine"
    # step the environment while the learner stores the decision before and makes its updates
    # (one update of policy lag; the same seed still gives the same curve). auto: off for one
    # stand-in; for a build or --num-envs above 1, measured: one learning episode each way,
    # the faster kept (its "pipeline" record says which)
    pipeline: bool | Literal["auto"] = "auto"
    # a run id (in the same results folder) or a run folder: the networks start from its last
    # checkpoint, as mlagents-learn --initialize-from; the rest of the run starts fresh
    initialize_from: str | None = None
    # what a run that finds its folder does, unless --resume says (the --config file's value
    # counts, as mlagents-learn's run configuration): false: refuse a folder with data (or
    # --force); true: continue (--resume); auto: continue if it can, else start (--resume auto)
    resume: bool | Literal["auto"] = False

    @field_validator("resume", "pipeline", mode="before")
    @classmethod
    def _true_false_or_auto(cls, value: Any) -> Any:
        if isinstance(value, bool) or value == "auto":
            return value
        raise ValueError("must be true, false or auto")

    @field_validator("reproducibility")
    @classmethod
    def _one_thread_for_every_cpu(cls, value: str, info: ValidationInfo) -> str:
        threads = info.data.get("torch_threads", 0)
        if value == "every_cpu" and threads > 1:
            raise ValueError(
                f"every_cpu computes on one thread (MKL's compatible branch repeats only at a "
                f"fixed thread count), but train.torch_threads is {threads}: set that to 0 or "
                "1, or use reproducibility machine"
            )
        return value


class CheckpointConfig(Section):
    """Checkpoints under ``results/<run-id>/checkpoints/``."""

    every_episodes: PositiveInt = 10  # episodes between checkpoints
    keep_last: PositiveInt = 3  # checkpoints kept (the oldest are removed)
    save_replay: bool = True  # needed for a resumed run to match an uninterrupted one
    # every checkpoint's Reacher.onnx also kept as Reacher/Reacher-episode-NNNNNN.onnx (about
    # 0.5 MB each), for reacher-select to deploy the best
    keep_models: bool = False


class BetaLambda(Section):
    """Lambda drawn from Beta(beta[0], beta[1]) each round, then clipped to ``clip``."""

    beta: tuple[PositiveFloat, PositiveFloat] = (2.0, 2.0)
    clip: tuple[Annotated[float, Field(ge=0, le=1)], Annotated[float, Field(ge=0, le=1)]] = (
        0.75,
        0.90,
    )

    @model_validator(mode="after")
    def _ordered(self) -> BetaLambda:
        if self.clip[0] > self.clip[1]:
            raise ValueError(f"clip must be [low, high] with low <= high, got {list(self.clip)}")
        return self


class ProfilingConfig(Section):
    """Reward profiling: which variant, how often, with how many rollouts and voters."""

    # the candidates a round compares (vanilla: none)
    variant: Literal["vanilla", "lookback", "mixup", "three_points"] = "three_points"
    every_episodes: PositiveInt = 50  # training episodes between rounds
    eval_episodes: PositiveInt = 5  # E: rollouts per voter and candidate
    voters: PositiveInt = 5  # voters, each with arms of its own; the majority picks
    # a number in [0, 1], or a Beta spec (the authors' script: Beta(2, 2) clipped to [0.75, 0.9])
    mix_lambda: Annotated[
        Annotated[Annotated[float, Field(ge=0, le=1)], Tag("number")]
        | Annotated[BetaLambda, Tag("beta spec")],
        Discriminator(lambda v: "beta spec" if isinstance(v, Mapping | BetaLambda) else "number"),
    ] = Field(default_factory=BetaLambda)
    # what a round compares and loads: the actor, or actor and critics
    scope: Literal["actor", "actor_critic"] = "actor"
    # what a round loads with the winner's parameters: only those (their targets and Adam
    # moments go on as they were), or full: each network in scope with its target and its
    # optimizer's moments as they were when the winner was taken (mix mixes those too).
    # Unset: parameters with scope actor, full with actor_critic (issue 38's study)
    restore: Literal["parameters", "full"] = "parameters"
    # how much better (mean return) old must score than every other candidate to be kept:
    # 0, the paper's rule, keeps old on a tie
    old_margin: NonNegativeFloat = 0.0
    # the run's last round, before it deploys Reacher.onnx: the policy it ends with against
    # the last one a round accepted (profiling off: the last checkpoints'), this many episodes
    # of every arm each (reacher_agent.deploy.final_round); 0: Reacher.onnx is the last policy
    final_episodes: NonNegativeInt = 2

    @model_validator(mode="before")
    @classmethod
    def _restore_follows_scope(cls, data: Any) -> Any:
        if isinstance(data, Mapping) and data.get("restore") is None:
            full = data.get("scope") == "actor_critic"
            return {**data, "restore": "full" if full else "parameters"}
        return data

    @property
    def warnings(self) -> list[str]:
        """What this section asks for that a study found costly (asked for explicitly: the
        defaults never are)."""
        if self.scope == "actor_critic" and self.restore == "parameters":
            return [
                "profiling.scope actor_critic with restore parameters: a round that keeps old "
                "loads the critics' old parameters beside targets and Adam moments that went "
                "on. In issue 38's study the episode after each such round scored 30-35 points "
                "lower (8 of 8 rounds, 5 seeds; 5-16 episodes to score 30 again). Leave "
                "restore unset (full with actor_critic) to rewind them together"
            ]
        return []


Port = Annotated[int, Field(ge=1, le=65535)]


class TensorBoardConfig(Section):
    """TensorBoard summaries in ``results/<run-id>/Reacher/``, as mlagents-learn writes them."""

    enabled: bool = True  # write the summaries


class RerunConfig(Section):
    """The Rerun dashboard: where the recording goes (every mode but off keeps the .rrd)."""

    # where the recording goes: save (the .rrd), spawn (a viewer), connect, serve (web), off
    mode: Literal["save", "spawn", "connect", "serve", "off"] = "save"
    url: str = "rerun+http://127.0.0.1:9876/proxy"  # connect: the viewer to stream to
    bind: str = "127.0.0.1"  # serve: the address to listen on (0.0.0.0 in a container)
    web_port: Port = 9090  # serve: the web viewer
    grpc_port: Port = 9876  # serve and spawn: the data the viewer reads
    frames_every: PositiveInt = 4  # decisions between 3D frames (one episode per round)
    keep_viewer: bool = False  # serve: leave the web viewer running (the run says how to stop it)
    recording_id: str | None = None  # None: a new id per run (kept in its checkpoints)

    @field_validator("mode", mode="before")
    @classmethod
    def _yaml_off(cls, value: Any) -> Any:
        return "off" if value is False else value  # YAML 1.1 reads a bare off as false


class Config(Section):
    env: EnvConfig = Field(default_factory=EnvConfig)
    ddpg: DDPGConfig = Field(default_factory=DDPGConfig)
    train: TrainConfig = Field(default_factory=TrainConfig)
    checkpoint: CheckpointConfig = Field(default_factory=CheckpointConfig)
    profiling: ProfilingConfig = Field(default_factory=ProfilingConfig)
    rerun: RerunConfig = Field(default_factory=RerunConfig)
    tensorboard: TensorBoardConfig = Field(default_factory=TensorBoardConfig)

    def to_dict(self) -> dict[str, Any]:
        return self.model_dump(mode="json")

    @property
    def warnings(self) -> list[str]:
        """What the configuration asks for that is known to cost (each run records them)."""
        return self.profiling.warnings

    @property
    def pipelined(self) -> bool | None:
        """``train.pipeline``, auto resolved: measured (None) where the environment steps apart
        from the learner anyway (a build, the Editor, ``env.num_envs`` above 1:
        :mod:`reacher_agent.training.pipeline`); off for one stand-in (docs/benchmarks)."""
        if self.train.pipeline == "auto":
            return None if self.env.kind == "unity" or self.env.num_envs > 1 else False
        return self.train.pipeline


# names of the forms a value can take (mix_lambda's, env.params'), not keys
_UNION_TAGS = {"number", "beta spec", *FORM_TAGS}


def format_errors(
    error: ValidationError, model: type[BaseModel] | None = None, what: str = "configuration"
) -> str:
    """pydantic's report as lines that name the section and the key (of ``model``'s sections,
    :class:`Config`'s by default)."""
    sections = ", ".join((model or Config).model_fields)
    lines = []
    for item in error.errors():
        loc = [str(part) for part in item["loc"] if part not in _UNION_TAGS]
        if not loc:  # a check across sections
            lines.append(item["msg"].removeprefix("Value error, "))
            continue
        section, key = (loc[0], ".".join(loc[1:])) if len(loc) > 1 else ("top level", loc[0])
        if item["type"] == "extra_forbidden":
            line = f"unknown key {key!r} in section {section!r}"
            if section == "top level":
                line = f"unknown section {key!r} (sections: {sections})"
        else:
            message = item["msg"].removeprefix("Value error, ")
            got = item.get("input")
            shown = "" if isinstance(got, Mapping) else f" (got {got!r})"
            where = key if section == "top level" else f"{section}.{key}"
            line = f"{where}: {message}{shown}"
        lines.append(line)
    return f"invalid {what}:\n  " + "\n  ".join(lines)


def build_config(data: Mapping[str, Any] | None) -> Config:
    """A :class:`Config` from plain data, or a :class:`ConfigError` naming section and key."""
    try:
        return Config.model_validate(dict(data or {}))
    except ValidationError as error:
        raise ConfigError(format_errors(error)) from None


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


# Values a run's saved config.yaml lacks because it was written before the key existed, and
# the value those runs computed with: a resumed run keeps its arithmetic, and the commands that
# read a run see what it ran, though the default changed since (n_step came with 1 and is 3
# since 2026-12-22; early_update_every came off and is 2 since 2026-12-25).
BEFORE_THE_KEY = {("ddpg", "n_step"): 1, ("ddpg", "early_update_every"): None}
# Keys a study added and removed, with the one value a saved config.yaml may hold for them:
# what every run computes with now (layer_norm lost in the first-30 study, 2026-12-25).
REMOVED_KEYS = {("ddpg", "layer_norm"): False}


def saved_config(data: Mapping[str, Any]) -> dict[str, Any]:
    """A run's saved configuration as that run computed it: keys that came after it was written
    take the value runs had before them, not today's default; keys removed since are dropped
    where they held the value runs compute with now, else a :class:`ConfigError` says why."""
    out = {section: dict(values) if isinstance(values, Mapping) else values
           for section, values in data.items()}  # fmt: skip
    for (section, key), value in BEFORE_THE_KEY.items():
        if isinstance(out.get(section, {}), dict):
            out.setdefault(section, {}).setdefault(key, value)
    for (section, key), value in REMOVED_KEYS.items():
        values = out.get(section) if isinstance(out.get(section), dict) else {}
        if (saved := values.pop(key, value)) != value:
            raise ConfigError(
                f"{section}.{key} is {saved!r} in this run's config.yaml: the key was removed "
                f"(only {value!r} is computed now), so this version cannot resume or read that "
                "run; use the version that wrote it"
            )
    return out


def read_run_config(path: Path) -> dict[str, Any]:
    """A run's ``config.yaml`` (what every command that reads a run's configuration reads), as
    that run computed: :func:`saved_config` of the file."""
    return saved_config(read_yaml(path))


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
