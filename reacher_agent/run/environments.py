"""The run's environment and device from its configuration: the stand-in or a Unity build, one
or ``env.num_envs`` of them, in this process or beside it (pipelined)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch

from reacher_agent.config import Config
from reacher_agent.run.folder import RunError
from unity_env import make_env
from unity_env.arms import ArmsEnv
from unity_env.trainer_side import multi


def resolve_device(name: str) -> torch.device:
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    device = torch.device(name)
    if device.type == "cuda" and not torch.cuda.is_available():
        raise RunError(f"device {name!r} asked for, but CUDA is not available; use --device cpu")
    return device


def make_arms_env(
    config: Config, log_folder: Path | None = None, pipelined: bool = False, port: Any = None
) -> ArmsEnv:
    """The environment of ``config``: one, or ``env.num_envs`` stepped together, each in a
    process of its own (builds at worker ids ``worker_id`` on); a Unity build writes its log
    into ``log_folder``. One build (or the Unity Editor) is the client of a player that runs
    apart already, and steps beside the learner from this process; one stand-in runs in a
    process of its own when ``pipelined``, so that it steps beside the learner. The Editor
    uses ``port`` if the command opened it already
    (:class:`unity_env.trainer_side.port.PlayerPort`)."""
    e = config.env
    editor = e.kind == "unity" and e.unity.binary is None
    if editor or (e.num_envs == 1 and (e.kind == "unity" or not pipelined)):
        kind, kwargs = env_spec(config, 0, log_folder)
        return make_env(kind, **kwargs, **({"port": port} if editor else {})).arms
    kind = "build" if e.kind == "unity" else "stand-in"
    names = [
        (f"{kind} {k + 1} of {e.num_envs}" if e.num_envs > 1 else f"the {kind}")
        + (f" (worker id {e.unity.worker_id + k})" if e.kind == "unity" else "")
        for k in range(e.num_envs)
    ]
    specs = [env_spec(config, k, log_folder) for k in range(e.num_envs)]
    return multi.start(specs, names)


def env_spec(config: Config, index: int, log_folder: Path | None) -> tuple[str, dict]:
    """``make_env``'s arguments for environment ``index`` of ``config``."""
    env = config.env
    if env.kind == "unity":
        u = env.unity
        return "unity", dict(
            file_name=u.binary,
            worker_id=u.worker_id + index,
            base_port=u.base_port,
            bind=u.bind,
            protocol=u.protocol,
            no_graphics=u.no_graphics,
            time_scale=u.time_scale,
            env_params=env.fixed_params,
            timeout_wait=u.timeout_wait,
            seed=config.train.seed + index,
            log_folder=log_folder,
            quality_level=u.quality_level,
            width=u.width,
            height=u.height,
        )
    return env.kind, dict(
        num_arms=env.num_arms,
        max_angular_speed=env.max_angular_speed,
        goal_height=env.goal_height,
        **env.fixed_params,
    )
