"""The messages of every decision, written as their bytes on the wire: a step's actions (the
trainer's side) and a step's agents (the stand-in build's), for both protocols; and the floats
of every agent read back from such a message's bytes (:func:`floats_after`).

Why by hand: these are the two messages of every decision, and protobuf's Python objects cost
a decision more than their bytes do: one message object per arm, a copy of its floats into it,
then the serialization (about 50 us for the actions of 20 arms, 85 us for their agents, against
5 to 15 us here). The bytes are protobuf's own encoding of the same messages, field by field
in number order, fields at their default omitted, as protobuf writes them: the tests compare
them, byte for byte, with ``SerializeToString`` of the messages built the usual way. Messages
read from the other side are parsed by protobuf (any valid encoding is accepted).
"""

from __future__ import annotations

import functools
from collections.abc import Sequence

import numpy as np

VARINT, FIXED64, DELIMITED, FIXED32 = 0, 1, 2, 5  # wire types
STATUS_200 = b"\x0a\x03\x08\xc8\x01"  # header {status: 200}, field 1 of every UnityMessage


@functools.lru_cache(maxsize=4096)  # the same few lengths and ids, every message
def varint(value: int) -> bytes:
    """A varint; a negative int32 as protobuf writes it (ten bytes, two's complement)."""
    value &= (1 << 64) - 1
    out = bytearray()
    while value > 0x7F:
        out.append((value & 0x7F) | 0x80)
        value >>= 7
    out.append(value)
    return bytes(out)


def tag(number: int, wire_type: int) -> bytes:
    return varint(number << 3 | wire_type)


def delimited(number: int, payload: bytes) -> bytes:
    """A length-delimited field: a submessage, a string, bytes or a packed repeated field."""
    return tag(number, DELIMITED) + varint(len(payload)) + payload


def packed_floats(number: int, values: np.ndarray) -> bytes:
    """A packed repeated float field (nothing where it is empty)."""
    data = np.ascontiguousarray(values, dtype="<f4").tobytes()
    return delimited(number, data) if data else b""


def _floats_of_rows(number: int, rows: np.ndarray) -> list[bytes]:
    """``packed_floats(number, row)`` of each row of a float32 array, in one conversion."""
    rows = np.ascontiguousarray(rows, dtype="<f4")
    data, width = rows.tobytes(), rows.shape[1] * 4
    if not width:
        return [b""] * len(rows)
    head = tag(number, DELIMITED) + varint(width)
    return [head + data[i * width : (i + 1) * width] for i in range(len(rows))]


def _map_entry(number: int, key: str, value: bytes) -> bytes:
    """One entry of a ``map<string, message>`` field."""
    return delimited(number, delimited(1, key.encode()) + delimited(2, value))


# -- the trainer's side: a step's actions ------------------------------------------------------


def api1_step(behavior: str, actions: np.ndarray, side_channel: bytes = b"") -> bytes:
    """A ``UnityMessageProto`` of communication API 1.x: status 200 and the STEP command with
    continuous ``actions`` ``[n_agents, n]`` for ``behavior``, as ``mlagents-envs`` 0.28 writes
    it (each agent's actions twice: ``vector_actions_deprecated`` and ``continuous_actions``),
    and the side channels' messages."""
    actions = np.ascontiguousarray(actions, dtype="<f4")
    if side_channel or not actions.size:
        return _api1_step(behavior, actions, side_channel)
    # Without side channel messages (every step but those that set parameters), a message
    # differs from the last of its shape in its floats only: they are written into it.
    key = (behavior, actions.shape)
    if key not in _STEP_LAYOUTS:
        _STEP_LAYOUTS[key] = _api1_step_layout(behavior, *actions.shape)
    message, first, second = _STEP_LAYOUTS[key]
    floats = actions.view(np.uint8).reshape(len(actions), -1)
    message[first] = floats
    message[second] = floats
    return message.tobytes()


def _api1_step(behavior: str, actions: np.ndarray, side_channel: bytes) -> bytes:
    # each row's packed floats as field 1, then again as field 6 (tag 0x32 for 0x0a)
    agents = b"".join(delimited(1, row + b"\x32" + row[1:]) for row in _floats_of_rows(1, actions))
    rl_input = _map_entry(1, behavior, agents) if len(actions) else b""
    # command STEP is 0, the default: omitted
    if side_channel:
        rl_input += delimited(5, side_channel)
    return STATUS_200 + delimited(3, delimited(1, rl_input))


_STEP_LAYOUTS: dict[tuple[str, tuple[int, ...]], tuple[np.ndarray, np.ndarray, np.ndarray]] = {}


def _api1_step_layout(behavior: str, n: int, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The message of ``n`` agents' zero actions, and where each agent's two copies of its
    ``k`` floats' bytes are (``[n, 4k]`` indices each): the agents come last, all one size."""
    message = _api1_step(behavior, np.zeros((n, k), np.float32), b"")
    head = tag(1, DELIMITED) + varint(4 * k)  # each copy's packed field
    agent = len(delimited(1, 2 * head + bytes(8 * k)))
    starts = len(message) - n * agent + np.arange(n) * agent + agent - 2 * (len(head) + 4 * k)
    first = starts[:, None] + len(head) + np.arange(4 * k)
    return np.frombuffer(message, np.uint8).copy(), first, first + len(head) + 4 * k


def api4_step(brain: str, actions: np.ndarray, is_training: bool = True) -> bytes:
    """A ``UnityMessage`` of ML-Agents 0.4: status 200, and an ``rl_input`` with one
    ``AgentActionProto`` (``vector_actions``) per agent of ``brain``, ``is_training`` and the
    STEP command (0: omitted)."""
    agents = b"".join(delimited(1, row) for row in _floats_of_rows(1, actions))
    rl_input = _map_entry(1, brain, agents) if len(actions) else b""
    if is_training:
        rl_input += b"\x18\x01"  # is_training (3): true
    return STATUS_200 + delimited(3, delimited(1, rl_input))


# -- the player's side: a step's agents ---------------------------------------------------------

_DONE = b"\x40\x01\x48\x01"  # done (8) and max_step_reached (9): true
_REWARD = b"\x3d"  # reward (7), fixed32


def _infos(
    groups: Sequence[tuple[np.ndarray, np.ndarray, bool]],
    ids: Sequence[int],
    before: bytes,
    after: bytes,
    floats_first: bool,
) -> bytes:
    """The ``AgentInfoProto`` s (field 1 of their list) of every agent of each group: its
    observation's floats as a packed field 1 (0.4: ``stacked_vector_observation``, first) or
    inside ``before`` and ``after`` (API 1.x: an ``ObservationProto``, field 13, last); reward,
    done, max_step_reached and id, the defaults omitted."""
    id_fields = [b"\x50" + varint(agent_id) if agent_id else b"" for agent_id in ids]
    out = []
    for obs, reward, done in groups:
        rewards = np.ascontiguousarray(reward, dtype="<f4")
        zero = rewards.view(np.uint32) == 0
        reward_bytes = rewards.tobytes()
        done_part = _DONE if done else b""
        rows = _floats_of_rows(1, obs)
        for arm, id_field in enumerate(id_fields):  # an agent each (a scene may have none)
            row = rows[arm]
            scalars = b"" if zero[arm] else _REWARD + reward_bytes[4 * arm : 4 * arm + 4]
            scalars += done_part + id_field
            body = row + scalars if floats_first else scalars + before + row + after
            out.append(b"\x0a" + varint(len(body)) + body)
    return b"".join(out)


def api1_agents(
    behavior: str,
    groups: Sequence[tuple[np.ndarray, np.ndarray, bool]],
    ids: Sequence[int],
    sensor_name: str,
    brain: bytes = b"",
) -> bytes:
    """A ``UnityMessageProto`` of communication API 1.x with one ``AgentInfoProto`` per agent
    for each ``(obs [n, d], reward [n], done)`` group: a vector sensor ``sensor_name`` of ``d``
    floats each (``float_data``, ``dimension_properties`` [NONE]), ``done`` and
    ``max_step_reached`` together (the Reacher ends by max step only); ``brain``: an encoded
    ``rl_initialization_output`` (the first message with agents says what they are)."""
    width = groups[0][0].shape[1] if groups else 0
    floats = 4 * width
    float_data = tag(1, DELIMITED) + varint(floats)  # FloatData.data, packed
    head = delimited(1, varint(width)) + tag(4, DELIMITED) + varint(len(float_data) + floats)
    tail = delimited(6, b"\x01") + delimited(8, sensor_name.encode())
    observation = tag(13, DELIMITED) + varint(len(head) + len(float_data) + floats + len(tail))
    # _floats_of_rows gives each row as its packed field 1, FloatData's own: inside float_data
    infos = _infos(groups, ids, observation + head, tail, floats_first=False)
    output = _map_entry(2, behavior, infos)
    unity_output = delimited(1, output) + (delimited(2, brain) if brain else b"")
    return STATUS_200 + delimited(2, unity_output)


def api4_agents(
    brain: str, groups: Sequence[tuple[np.ndarray, np.ndarray, bool]], ids: Sequence[int]
) -> bytes:
    """A ``UnityMessage`` of ML-Agents 0.4 with one ``AgentInfoProto`` per agent for each
    ``(obs [n, d], reward [n], done)`` group: ``stacked_vector_observation`` (field 1),
    ``reward``, ``done`` and ``max_step_reached`` together, ``id``."""
    output = _map_entry(2, brain, _infos(groups, ids, b"", b"", floats_first=True))
    return STATUS_200 + delimited(2, delimited(1, output))


# -- reading: the floats of every agent, from a message's bytes ----------------------------------


def floats_after(data: bytes, head: bytes, n: int, width: int) -> np.ndarray | None:
    """The ``[n, width]`` floats that follow each of ``n`` occurrences of ``head`` (a packed
    float field's tag and length) in a message's bytes; ``None`` unless there are exactly
    ``n``: then the caller reads each agent's field from the parsed message.

    Why: reading the floats out of protobuf's objects, field by field, was most of a step's
    conversion (73 us for the observations of 20 arms, against 10 here; 30 us for their
    actions). It is exact: every agent's field is in the
    bytes with this head, so ``n`` occurrences are those ``n`` fields, in the message's order;
    a head that also appears inside some floats makes more, and the slow way is taken.
    """
    starts = []
    at = data.find(head)
    while at >= 0:
        starts.append(at + len(head))
        at = data.find(head, at + 1)
    if len(starts) != n:
        return None
    size = 4 * width
    floats = np.frombuffer(b"".join([data[at : at + size] for at in starts]), "<f4")
    return floats.reshape(n, width).copy()  # writable, as protobuf's would be
