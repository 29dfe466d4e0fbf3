"""A player's message of one decision as arrays, a row per agent info in the message's order,
read from the parsed message without mlagents-envs' ``steps_from_proto`` or 0.4's per-agent
lists: what both clients give :class:`~unity_env.trainer_side.unity.UnityReacher` each step.

Why not ``steps_from_proto``: it builds ``DecisionSteps`` and ``TerminalSteps`` for any sensor
kind, with a Python object per observation and agent (172 us for 20 arms, a quarter of the
trainer's time a decision through the protocol); a Reacher's agents have vector sensors only,
whose floats come here as one array. The arrays are the same as ``steps_from_proto``'s (tested),
and NaN or Inf raise :class:`~unity_env.errors.BadValues` naming the agent and the element, as
the clients did.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

import numpy as np

from unity_env.arms import ArmStep
from unity_env.errors import BadValues
from unity_env.wire.encode import floats_after, varint


class AgentInfos(NamedTuple):
    """One message's agent infos of one behavior, a row each in the message's order."""

    ids: np.ndarray  # [n] int64: the agents' ids (0.4: numbered in the order first seen)
    obs: np.ndarray  # [n, obs_dim] float32: every observation's floats, concatenated
    reward: np.ndarray  # [n] float32
    done: np.ndarray  # [n] bool: the agent's episode ended in this message
    interrupted: np.ndarray  # [n] bool: ... by max step (a truncation)

    @classmethod
    def empty(cls, obs_dim: int) -> AgentInfos:
        return cls(np.zeros(0, np.int64), np.zeros((0, obs_dim), np.float32),
                   np.zeros(0, np.float32), np.zeros(0, bool), np.zeros(0, bool))  # fmt: skip


def api1_infos(
    infos: Sequence[Any], obs_dim: int, name: str, data: bytes | None = None
) -> AgentInfos:
    """The arrays of ``AgentInfoProto`` s of communication API 1.x with vector observations
    (``float_data``); ``name`` is the behavior, for messages; ``data``, the message's bytes
    (where the observations are read from at once when they can be:
    :func:`~unity_env.wire.encode.floats_after`)."""
    if not infos:
        return AgentInfos.empty(obs_dim)
    width = 4 * obs_dim  # ObservationProto.float_data (4), whose FloatData.data (1) is packed
    packed = b"\x0a" + varint(width)
    obs = None if data is None else floats_after(data, b"\x22" + varint(len(packed) + width)
                                               + packed, len(infos), obs_dim)  # fmt: skip
    if obs is None:
        parts = []
        for info in infos:
            for observation in info.observations:
                field = observation.float_data.SerializeToString()  # field 1, packed
                parts.append(field[_payload_start(field) :])
        obs = np.frombuffer(b"".join(parts), dtype="<f4").reshape(len(infos), obs_dim)
    ids, reward, done, interrupted = _scalars(infos)
    return _checked(AgentInfos(ids, obs, reward, done, interrupted),
                    lambda row: f"agent {name}?agent_id={infos[row].id}")  # fmt: skip


def api4_infos(
    infos: Sequence[Any], obs_dim: int, ids: np.ndarray, name: str, data: bytes | None = None
) -> AgentInfos:
    """The arrays of ML-Agents 0.4 ``AgentInfoProto`` s (``stacked_vector_observation``);
    ``ids`` are their agents' numbers (0.4's instance ids change from launch to launch);
    ``data``, the message's bytes (as :func:`api1_infos`)."""
    if not infos:
        return AgentInfos.empty(obs_dim)
    head = b"\x0a" + varint(4 * obs_dim)  # stacked_vector_observation (1), packed
    obs = None if data is None else floats_after(data, head, len(infos), obs_dim)
    if obs is None:
        obs = np.array([info.stacked_vector_observation for info in infos], dtype=np.float32)
    _, reward, done, interrupted = _scalars(infos)
    return _checked(AgentInfos(ids, obs.reshape(len(infos), obs_dim), reward, done, interrupted),
                    lambda row: f"agent {name}?agent_id={ids[row]}")  # fmt: skip


def _scalars(infos: Sequence[Any]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Every info's id, reward, done and max_step_reached, each as an array (one pass)."""
    rows = np.array([(info.id, info.reward, info.done, info.max_step_reached) for info in infos],
                    dtype=_SCALARS)  # fmt: skip
    return tuple(np.ascontiguousarray(rows[name]) for name in _SCALARS.names)  # type: ignore


_SCALARS = np.dtype([("id", "<i8"), ("reward", "<f4"), ("done", "?"), ("interrupted", "?")])


def _payload_start(data: bytes) -> int:
    """Where a packed field's payload begins: after its one-byte tag and its length varint."""
    start = 1
    while data[start] & 0x80:
        start += 1
    return start + 1


def _checked(infos: AgentInfos, where: Callable[[int], str]) -> AgentInfos:
    """``infos``, or :class:`BadValues` naming the first agent with NaN or Inf in its reward
    or an observation (``where(row)`` names the agent of a row)."""
    if np.isfinite(infos.reward).all() and np.isfinite(infos.obs).all():
        return infos
    for row in range(len(infos.ids)):
        reward = float(infos.reward[row])
        if not np.isfinite(reward):
            raise BadValues(f"{reward} in the reward of {where(row)}")
        bad = np.flatnonzero(~np.isfinite(infos.obs[row]))
        if bad.size:
            raise BadValues(f"{float(infos.obs[row][bad[0]])} in observation {bad[0]} of "
                            f"{where(row)}")  # fmt: skip
    raise AssertionError("unreachable")


def arm_step(
    infos: AgentInfos, rows: np.ndarray, n_arms: int, obs_dim: int
) -> tuple[ArmStep, np.ndarray]:
    """The step of ``n_arms`` arms from a message's ``infos`` (``rows``: each info's arm row),
    and which arms the message had a step for. An arm's terminal step wins
    over its restart in the same message; a done agent interrupted by max step is truncated."""
    terminated = np.zeros(n_arms, dtype=bool)
    truncated = np.zeros(n_arms, dtype=bool)
    if len(rows) == n_arms and not infos.done.any() and (rows == _arange(n_arms)).all():
        # every arm decides, in row order (a step but the episode's last): as they came
        return ArmStep(infos.obs, infos.reward, terminated, truncated), np.ones(n_arms, bool)
    obs = np.zeros((n_arms, obs_dim), dtype=np.float32)
    reward = np.zeros(n_arms, dtype=np.float32)
    seen = np.zeros(n_arms, dtype=bool)
    for part in (~infos.done, infos.done):
        r = rows[part]
        obs[r], reward[r], seen[r] = infos.obs[part], infos.reward[part], True
    ended = rows[infos.done]
    truncated[ended] = infos.interrupted[infos.done]
    terminated[ended] = ~infos.interrupted[infos.done]
    return ArmStep(obs, reward, terminated, truncated), seen


@functools.lru_cache(maxsize=8)
def _arange(n: int) -> np.ndarray:
    return np.arange(n)


def deciding_only(infos: AgentInfos) -> AgentInfos:
    """The rows of the agents that decide (not done): a restarted arm's next episode."""
    keep = ~infos.done
    return AgentInfos(*(field[keep] for field in infos))
