"""The decision messages written as bytes (unity_env.wire.encode) are protobuf's own encoding of
the same messages, byte for byte, for both protocols and both directions; and a message read
into arrays (unity_env.trainer_side.steps) gives mlagents-envs' arrays and its errors."""

import numpy as np
import pytest
from mlagents_envs.communicator_objects.observation_pb2 import NONE, ObservationProto
from mlagents_envs.communicator_objects.unity_message_pb2 import UnityMessageProto
from mlagents_envs.rpc_utils import steps_from_proto

from unity_env.errors import BadValues
from unity_env.trainer_side.steps import api1_infos, api4_infos
from unity_env.wire import api4, encode

BEHAVIOR, BRAIN, SENSOR = "Reacher?team=0", "ReacherBrain", "VectorSensor_size33"
RNG = np.random.default_rng(0)


def groups(n=20, done_too=True):
    obs = RNG.standard_normal((n, 33)).astype(np.float32)
    reward = np.where(RNG.random(n) < 0.5, 0.04, 0.0).astype(np.float32)
    first = (obs, reward, True)
    restart = (obs * 2, np.zeros(n, np.float32), False)
    return [first, restart] if done_too else [restart]


def api1_message(parts, ids, brain=True):
    """What the stand-in build wrote before: protobuf's objects, one info per agent."""
    header = ObservationProto(shape=[33], compression_type=NONE, dimension_properties=[1],
                              observation_type=0, name=SENSOR)  # fmt: skip
    message = UnityMessageProto()
    message.header.status = 200
    infos = message.unity_output.rl_output.agentInfos[BEHAVIOR].value
    for obs, reward, done in parts:
        for arm, agent_id in enumerate(ids):
            info = infos.add(reward=float(reward[arm]), done=done, max_step_reached=done,
                             id=agent_id)  # fmt: skip
            observation = info.observations.add()
            observation.CopyFrom(header)
            observation.float_data.data.extend(obs[arm].tolist())
    if brain:
        spec = message.unity_output.rl_initialization_output.brain_parameters.add()
        spec.brain_name, spec.is_training = BEHAVIOR, True
        spec.action_spec.num_continuous_actions = 4
    return message


@pytest.mark.parametrize(
    "n, done_too, brain", [(20, True, True), (20, False, False), (1, False, True)]
)
def test_the_agents_of_api_1_are_protobufs_bytes(n, done_too, brain):
    parts, ids = groups(n, done_too), list(range(n))
    message = api1_message(parts, ids, brain)
    init = message.unity_output.rl_initialization_output.SerializeToString() if brain else b""
    assert encode.api1_agents(BEHAVIOR, parts, ids, SENSOR, init) == message.SerializeToString()


def test_the_agents_of_api_4_are_protobufs_bytes_negative_ids_included():
    parts, ids = groups(), [-(1000 + 86 * arm) for arm in range(20)]
    message = api4.UnityMessage()
    message.header.status = 200
    infos = message.unity_output.rl_output.agentInfos[BRAIN].value
    for obs, reward, done in parts:
        for arm, agent_id in enumerate(ids):
            infos.add(stacked_vector_observation=obs[arm].tolist(), reward=float(reward[arm]),
                      done=done, max_step_reached=done, id=agent_id)  # fmt: skip
    assert encode.api4_agents(BRAIN, parts, ids) == message.SerializeToString()


@pytest.mark.parametrize("is_training", [True, False])
def test_the_actions_of_api_4_are_protobufs_bytes(is_training):
    actions = RNG.uniform(-1, 1, (20, 4)).astype(np.float32)
    message = api4.UnityMessage()
    message.header.status = 200
    rl_input = message.unity_input.rl_input
    rl_input.is_training = is_training
    for row in actions.tolist():
        rl_input.agent_actions[BRAIN].value.add(vector_actions=row)
    assert encode.api4_step(BRAIN, actions, is_training) == message.SerializeToString()


def test_varints_as_protobuf_writes_them():
    assert encode.varint(0) == b"\x00" and encode.varint(300) == b"\xac\x02"
    assert encode.varint(-1) == b"\xff" * 9 + b"\x01"  # an int32 -1: ten bytes


# -- reading a message into arrays ------------------------------------------------------------


def spec():
    from mlagents_envs.base_env import (
        ActionSpec,
        BehaviorSpec,
        DimensionProperty,
        ObservationSpec,
        ObservationType,
    )

    observation = ObservationSpec((33,), (DimensionProperty.NONE,), ObservationType.DEFAULT, SENSOR)
    return BehaviorSpec([observation], ActionSpec(4, ()))


def test_api_1_arrays_are_steps_from_protos():
    ids = [7, 3, 11, 0, 5]
    message = api1_message(groups(5), ids, brain=False)
    infos = message.unity_output.rl_output.agentInfos[BEHAVIOR].value
    arrays = api1_infos(infos, 33, BEHAVIOR)
    decision, terminal = steps_from_proto(infos, spec())
    deciding, done = ~arrays.done, arrays.done
    np.testing.assert_array_equal(arrays.ids[deciding], decision.agent_id)
    np.testing.assert_array_equal(arrays.obs[deciding], decision.obs[0])
    np.testing.assert_array_equal(arrays.reward[deciding], decision.reward)
    np.testing.assert_array_equal(arrays.ids[done], terminal.agent_id)
    np.testing.assert_array_equal(arrays.obs[done], terminal.obs[0])
    np.testing.assert_array_equal(arrays.reward[done], terminal.reward)
    np.testing.assert_array_equal(arrays.interrupted[done], terminal.interrupted)


def test_api_4_arrays_keep_the_message_order_and_the_numbers_given():
    parts = groups(3, done_too=False)
    message = api4.UnityMessage.FromString(encode.api4_agents(BRAIN, parts, [-5, -9, -2]))
    infos = message.unity_output.rl_output.agentInfos[BRAIN].value
    arrays = api4_infos(infos, 33, np.array([0, 1, 2]), BRAIN)
    np.testing.assert_array_equal(arrays.obs, parts[0][0])
    assert arrays.ids.tolist() == [0, 1, 2] and not arrays.done.any()


@pytest.mark.parametrize("where, message", [
    ("reward", "inf in the reward of agent Reacher?team=0?agent_id=3"),
    ("observation", "nan in observation 5 of agent Reacher?team=0?agent_id=3"),
])  # fmt: skip
def test_nan_or_inf_names_the_agent_and_the_element(where, message):
    obs, reward, _ = groups(4, done_too=False)[0]
    if where == "reward":
        reward[3] = np.inf
    else:
        obs[3, 5] = np.nan
    built = api1_message([(obs, reward, False)], [0, 1, 2, 3], brain=False)
    infos = built.unity_output.rl_output.agentInfos[BEHAVIOR].value
    with pytest.raises(BadValues, match=message.replace("?", r"\?")):
        api1_infos(infos, 33, BEHAVIOR)


def test_observations_read_from_the_bytes_are_those_of_the_parsed_message():
    parts, ids = groups(20), list(range(20))
    data = api1_message(parts, ids, brain=False).SerializeToString()
    infos = UnityMessageProto.FromString(data).unity_output.rl_output.agentInfos[BEHAVIOR].value
    fast, slow = api1_infos(infos, 33, BEHAVIOR, data), api1_infos(infos, 33, BEHAVIOR)
    for a, b in zip(fast, slow, strict=True):
        np.testing.assert_array_equal(a, b)
    data4 = encode.api4_agents(BRAIN, parts, ids)
    infos4 = api4.UnityMessage.FromString(data4).unity_output.rl_output.agentInfos[BRAIN].value
    arrays = api4_infos(infos4, 33, np.arange(40), BRAIN, data4)
    np.testing.assert_array_equal(arrays.obs, np.concatenate([parts[0][0], parts[1][0]]))


def test_a_field_head_inside_the_floats_is_not_taken_for_a_field():
    # the bytes of an observation's field head, 0a 84 01, made to appear inside some floats
    obs, reward, _ = groups(3, done_too=False)[0]
    head = np.frombuffer(b"\x0a\x84\x01\x00" * 2, "<f4")
    obs[1, 4:6] = head
    data4 = encode.api4_agents(BRAIN, [(obs, reward, False)], [0, 1, 2])
    assert data4.count(b"\x0a\x84\x01") > 3
    infos4 = api4.UnityMessage.FromString(data4).unity_output.rl_output.agentInfos[BRAIN].value
    np.testing.assert_array_equal(api4_infos(infos4, 33, np.arange(3), BRAIN, data4).obs, obs)
