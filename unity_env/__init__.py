"""Reacher environments: the MuJoCo stand-in and Unity builds (through mlagents-envs), with the
same interfaces.

``make_env`` returns a PettingZoo ``ParallelEnv``; its ``arms`` attribute is the batched array
interface (:class:`unity_env.arms.ArmsEnv`) that learners use in their hot loop.

    >>> env = make_env("standin", num_arms=20, goal_speed=2.0)
    >>> obs, infos = env.reset(seed=0)          # dict: agent name -> 33 floats
    >>> arrays = env.arms                       # or the same environment as arrays
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from unity_env.wire import api1 as mlagents_protobuf

if TYPE_CHECKING:
    from unity_env.parallel import ArmsParallelEnv

# mlagents-envs 0.28's protobuf modules on a current protobuf, for whoever imports them later
mlagents_protobuf.install()

# The package's faces, imported when first used: unity_env.spec (the build's parameters, which
# the configuration validates) must not load numpy, PettingZoo and Gymnasium for a --help.
_FACES = {
    "ArmsEnv": "unity_env.arms",
    "ArmStep": "unity_env.arms",
    "EnvironmentCrashed": "unity_env.arms",
    "ArmsParallelEnv": "unity_env.parallel",
    "EnvParams": "unity_env.spec",
}


def __getattr__(name: str) -> Any:
    if name in _FACES:
        return getattr(importlib.import_module(_FACES[name]), name)
    raise AttributeError(f"module 'unity_env' has no attribute {name!r}")


ENV_KINDS = ("standin", "unity")


def make_env(kind: str = "standin", **kwargs: Any) -> ArmsParallelEnv:
    """Build an environment.

    Args:
        kind: ``"standin"`` for the MuJoCo stand-in, ``"unity"`` for a Unity build.
        **kwargs: for the stand-in, ``num_arms``, ``max_angular_speed``, ``goal_height`` and
            the environment parameters (``goal_size``, ``goal_speed``, ``gravity``,
            ``deviation``, ``deviation_freq``); see :class:`unity_env.standin.StandinReacher`.
            For a build: ``file_name``, ``worker_id``, ``base_port``, ``no_graphics``,
            ``time_scale``, ``env_params``, ``timeout_wait``, ...; see
            :class:`unity_env.trainer_side.unity.UnityReacher`.
    """
    from unity_env.parallel import ArmsParallelEnv

    if kind == "standin":
        from unity_env.standin import StandinReacher

        return ArmsParallelEnv(StandinReacher(**kwargs), name="reacher_standin")
    if kind == "unity":
        from unity_env.trainer_side.unity import UnityReacher

        return ArmsParallelEnv(UnityReacher(**kwargs), name="reacher_unity")
    raise ValueError(f"unknown environment kind {kind!r}; choose one of {', '.join(ENV_KINDS)}")


__all__ = ["ArmStep", "ArmsEnv", "ArmsParallelEnv", "EnvParams", "EnvironmentCrashed", "make_env"]
