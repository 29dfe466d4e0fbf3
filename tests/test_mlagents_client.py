"""mlagents-envs 0.28.0 on a current protobuf (unity_env.wire.api1), and the two parts
of UnityEnvironment that unity_env.trainer_side.api1 replaces, checked against the pinned version's
own code."""

import importlib.util
import subprocess
import sys
from pathlib import Path

import mlagents_envs
import numpy as np
import pytest
from google.protobuf import descriptor_pb2
from google.protobuf.internal import api_implementation
from mlagents_envs.base_env import ActionTuple
from mlagents_envs.communicator_objects import command_pb2, observation_pb2
from mlagents_envs.communicator_objects.unity_message_pb2 import UnityMessageProto
from mlagents_envs.environment import UnityEnvironment
from mlagents_envs.side_channel.side_channel_manager import SideChannelManager

from unity_env.trainer_side.api1 import ReacherUnityEnvironment
from unity_env.wire import api1 as mlagents_protobuf
from unity_env.wire import encode

PB2 = Path(mlagents_envs.__file__).parent / "communicator_objects"


def test_the_protobuf_modules_are_rebuilt_on_the_compiled_backend():
    assert api_implementation.Type() == "upb"
    assert any(base.__module__ == "google._upb._message" for base in UnityMessageProto.__mro__)
    module = importlib.import_module("mlagents_envs.communicator_objects.unity_message_pb2")
    assert isinstance(module.__loader__, mlagents_protobuf._RebuildingLoader)
    # the module-level enum values the old files define
    assert (command_pb2.STEP, command_pb2.RESET, command_pb2.QUIT) == (0, 1, 2)
    assert (observation_pb2.NONE, observation_pb2.PNG) == (0, 1)


@pytest.mark.parametrize("path", sorted(PB2.glob("*_pb2.py")), ids=lambda p: p.stem)
def test_each_module_holds_the_descriptor_its_old_file_embeds(path):
    serialized = mlagents_protobuf.serialized_descriptor(path.read_text())
    assert serialized is not None
    module = importlib.import_module(f"mlagents_envs.communicator_objects.{path.stem}")
    rebuilt = descriptor_pb2.FileDescriptorProto()
    module.DESCRIPTOR.CopyToProto(rebuilt)
    assert rebuilt == descriptor_pb2.FileDescriptorProto.FromString(serialized)


def test_messages_have_the_wire_bytes_of_the_proto3_encoding():
    message = UnityMessageProto()
    message.header.status = 200
    obs = (
        message.unity_output.rl_output.agentInfos["Reacher?team=0"]
        .value.add(reward=0.25, id=3)
        .observations.add(shape=[2])
    )
    obs.float_data.data.extend([1.0, -2.0])
    data = message.SerializeToString()
    assert data.startswith(b"\x0a\x03\x08\xc8\x01")  # field 1 (header), 3 bytes: status 200
    assert UnityMessageProto.FromString(data) == message


def test_a_module_that_cannot_be_rebuilt_names_the_versions():
    loader = mlagents_protobuf._RebuildingLoader(b"\xff not a descriptor")
    spec = importlib.util.spec_from_loader("mlagents_envs.communicator_objects.broken_pb2", loader)
    module = importlib.util.module_from_spec(spec)
    with pytest.raises(
        ImportError, match=r"mlagents-envs 0\.28\.0, protobuf \d+\.\d+.*constraints"
    ):
        loader.exec_module(module)


def test_a_module_without_an_embedded_descriptor_is_left_to_the_normal_import():
    current = "DESCRIPTOR = _descriptor_pool.Default().AddSerializedFile(b'\\n\\x03x.p')\n"
    assert mlagents_protobuf.serialized_descriptor(current) is None
    old = "DESCRIPTOR = _descriptor.FileDescriptor(name='x', serialized_pb=_b('\\n\\x03x\\xff'))"
    assert mlagents_protobuf.serialized_descriptor(old) == b"\n\x03x\xff"


def fresh_interpreter(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd="/")


def test_a_plain_script_imports_mlagents_envs_without_importing_unity_env_first():
    # what a user's own script does; the .pth of mlagents-envs-hook/ makes it work
    result = fresh_interpreter(
        "from mlagents_envs.environment import UnityEnvironment\n"
        "from mlagents_envs.communicator_objects import unity_message_pb2 as m\n"
        "print(type(m.__loader__).__name__, 'unity_env' in __import__('sys').modules)"
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.split() == ["_RebuildingLoader", "True"]


def test_the_start_up_hook_imports_nothing_until_mlagents_envs_is_imported():
    result = fresh_interpreter(
        "import sys\n"
        "print(sorted(m for m in ('unity_env', 'google.protobuf', 'mlagents_envs') "
        "if m in sys.modules), [getattr(f, '__name__', '') for f in sys.meta_path][:1])"
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "[] ['_ImportUnityEnvFirst']"


# -- the action message: the same bytes as UnityEnvironment's own ------------------------------


def env_with_agents(n_agents, behavior="Reacher?team=0", side_channel=b""):
    env = ReacherUnityEnvironment.__new__(ReacherUnityEnvironment)  # no launch
    env._env_state = {behavior: (list(range(n_agents)), None)}
    env._side_channel_manager = SideChannelManager([])
    env._side_channel_manager.generate_side_channel_messages = lambda: bytearray(side_channel)
    return env


def mlagents_message(env, behavior, actions):
    """The message ``UnityEnvironment.step`` sends: its step input, wrapped by the communicator."""
    message = UnityMessageProto()
    message.header.status = 200
    inputs = UnityEnvironment._generate_step_input(env, {behavior: ActionTuple(continuous=actions)})
    message.unity_input.CopyFrom(inputs)
    return message.SerializeToString()


@pytest.mark.parametrize(
    "n_agents, side_channel",
    [(20, b""), (3, b""), (20, b"\x01" * 40), (1, b"")],
    ids=["20 agents", "3 agents", "with side-channel messages", "one agent"],
)
def test_the_action_message_is_byte_for_byte_mlagents_own(n_agents, side_channel):
    rng = np.random.default_rng(n_agents)
    actions = rng.uniform(-1, 1, (n_agents, 4)).astype(np.float32)
    env = env_with_agents(n_agents, side_channel=side_channel)
    theirs = mlagents_message(env, "Reacher?team=0", actions)
    assert encode.api1_step("Reacher?team=0", actions, side_channel) == theirs


def test_no_agents_no_actions_as_in_mlagents():
    env = env_with_agents(0)
    actions = np.zeros((0, 4), np.float32)
    assert encode.api1_step("Reacher?team=0", actions) == mlagents_message(
        env, "Reacher?team=0", actions
    )


def test_messages_of_one_shape_written_into_one_layout_stay_mlagents_own():
    # the second and later messages of a shape reuse its layout: only their floats differ
    rng = np.random.default_rng(5)
    for n_agents in (20, 19, 20, 20, 1, 20):
        actions = rng.uniform(-1, 1, (n_agents, 4))  # float64 in: written as float32
        env = env_with_agents(n_agents)
        theirs = mlagents_message(env, "Reacher?team=0", actions.astype(np.float32))
        assert encode.api1_step("Reacher?team=0", actions) == theirs
