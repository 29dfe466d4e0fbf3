"""The ``env`` section: which environment a run trains on (the stand-in, a Unity build or the
Unity Editor) and its parameters."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Annotated, Any, Literal

from pydantic import BaseModel, Field, field_validator, model_validator

from reacher_agent.config.env_params import ParamValue
from reacher_agent.config.strict import NonNegativeInt, PositiveFloat, PositiveInt, Section
from unity_env.spec import EnvParams


class UnityConfig(Section):
    """A Unity build or the Unity Editor (``env.kind: unity``)."""

    binary: str | None = None  # the build's executable; none: wait for the Unity Editor
    worker_id: NonNegativeInt = 0  # offset to base_port: several builds at once
    # listens on base_port + worker_id; none: 5005 for a build, 5004 for the Editor (the port
    # the Editor's Academy connects to), as mlagents-envs chooses
    base_port: Annotated[int, Field(ge=1024, le=65535)] | None = None
    # the player's protocol: auto (its first message decides), api1 (communication API 1.x:
    # ML-Agents Release 1 and later) or api4 (ML-Agents 0.4: the 2018 Udacity Reacher)
    protocol: Literal["auto", "api1", "api4"] = "auto"
    # the address the trainer listens on for the build: loopback. Another address (0.0.0.0, a
    # LAN address) is for a build on another host, and lets anyone who reaches the port pose
    # as the build: feed the run observations and rewards, or keep the real build out.
    bind: str = "localhost"
    time_scale: PositiveFloat = 20.0  # Unity's time scale (EngineConfigurationChannel)
    no_graphics: bool = True  # -nographics -batchmode
    # seconds for the build to connect or answer; none: 60, and 600 for the Editor to connect
    # (a person opens the scene and presses Play)
    timeout_wait: PositiveInt | None = None
    max_restarts: NonNegativeInt = 3  # a build that dies is restarted this often per run
    quality_level: NonNegativeInt | None = None  # engine settings for builds with graphics
    width: PositiveInt | None = None  # engine settings: the window's width
    height: PositiveInt | None = None  # engine settings: the window's height


class EnvConfig(Section):
    """Which environment to train on and how it is set up."""

    # standin: the MuJoCo stand-in; unity: a build or the Editor
    kind: Literal["standin", "unity"] = "standin"
    # environments stepped together for one learner (mlagents-learn --num-envs): builds at
    # worker ids worker_id .. worker_id + num_envs - 1, or stand-ins; num_envs x arms arms
    num_envs: PositiveInt = 1
    num_arms: PositiveInt = 20  # stand-in: arms in the scene (a build reports its own)
    max_angular_speed: PositiveFloat = 7.0  # stand-in: Unity 2018 cap; 50 for current Unity
    goal_height: float = -1.0  # stand-in: -1 in the Udacity build, 0 in current ML-Agents
    # the build's environment parameters: a number each, or a sampler or a curriculum in
    # mlagents-learn's form (reacher_agent.config.env_params), drawn for each episode
    params: dict[str, ParamValue] = Field(default_factory=lambda: EnvParams().as_dict())
    unity: UnityConfig = Field(default_factory=UnityConfig)

    @field_validator("params", mode="before")
    @classmethod
    def _known_params(cls, value: Any) -> Any:
        if not isinstance(value, Mapping):
            return value  # pydantic reports the type
        # The build's parameter names and checks, with its defaults filled in; the values
        # that vary are checked by their own models.
        EnvParams().updated(dict.fromkeys(value, 1.0))  # an unknown name is an error
        numbers = {k: v for k, v in value.items() if not isinstance(v, Mapping | BaseModel)}
        checked = EnvParams().updated(numbers).as_dict()  # defaults filled, numbers checked
        return {**checked, **{k: v for k, v in value.items() if k not in numbers}}

    @model_validator(mode="after")
    def _editor_is_one_player(self) -> EnvConfig:
        u = self.unity
        if self.kind == "unity" and u.binary is None:
            if self.num_envs > 1:
                raise ValueError(
                    "with no env.unity.binary the run trains in the Unity Editor, which is one "
                    f"player on one port, so env.num_envs must be 1 (it is {self.num_envs}): "
                    "pass a build (--unity-binary) to step several"
                )
            if u.worker_id:
                raise ValueError(
                    "with no env.unity.binary the run trains in the Unity Editor, which "
                    f"connects to one port (worker id 0), so env.unity.worker_id must be 0 (it "
                    f"is {u.worker_id}): leave it at 0, or set --base-port"
                )
        return self

    @property
    def fixed_params(self) -> dict[str, float]:
        """A number for every parameter: its value, or for one that varies the build's
        default (what an environment starts with before an episode sets it)."""
        defaults = EnvParams().as_dict()
        return {k: v if isinstance(v, float) else defaults[k] for k, v in self.params.items()}

    @property
    def varying_params(self) -> dict[str, Any]:
        """The parameters drawn for each episode: a sampler or a curriculum each."""
        return {k: v for k, v in self.params.items() if not isinstance(v, float)}
