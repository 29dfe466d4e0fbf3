"""ML-Agents 0.4's messages on today's protobuf.

0.4's definitions (``api4_communicator_objects.txtpb`` beside this file, ML-Agents 0.4.0b's
``.proto`` files as a ``FileDescriptorSet``) share their package and names with mlagents-envs'
current ones (``communicator_objects.CommandProto``, ``AgentInfoProto``, ...) but not their
fields, so they are loaded into a descriptor pool of their own rather than protobuf's default
one. The classes are protobuf's compiled (upb) messages; the bytes on the wire are 0.4's.

    >>> message = UnityMessage()
    >>> message.unity_output.rl_initialization_output.version = "API-4"
"""

from __future__ import annotations

from pathlib import Path

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory, text_format

VERSION = "API-4"  # what a 0.4 player reports as its version
SERVICE = "communicator_objects.UnityToExternal"  # its one RPC: Exchange(UnityMessage)
STEP, RESET, QUIT = 0, 1, 2  # CommandProto
CONTINUOUS = 1  # SpaceTypeProto
EXTERNAL = 2  # BrainTypeProto: a brain whose decisions come from Python

_DEFINITIONS = Path(__file__).with_name("api4_communicator_objects.txtpb")


def _pool() -> descriptor_pool.DescriptorPool:
    files = text_format.Parse(_DEFINITIONS.read_text(), descriptor_pb2.FileDescriptorSet())
    by_name = {f.name: f for f in files.file}
    pool, added = descriptor_pool.DescriptorPool(), set()

    def add(name: str) -> None:  # a file's dependencies first
        if name not in added:
            for dependency in by_name[name].dependency:
                add(dependency)
            pool.Add(by_name[name])
            added.add(name)

    for name in by_name:
        add(name)
    return pool


_POOL = _pool()


def _message(name: str) -> type:
    return message_factory.GetMessageClass(
        _POOL.FindMessageTypeByName(f"communicator_objects.{name}")
    )


UnityMessage = _message("UnityMessage")
UnityInput = _message("UnityInput")
UnityOutput = _message("UnityOutput")
UnityRLInput = _message("UnityRLInput")
UnityRLOutput = _message("UnityRLOutput")
AgentInfoProto = _message("AgentInfoProto")
AgentActionProto = _message("AgentActionProto")
BrainParametersProto = _message("BrainParametersProto")

__all__ = [
    "CONTINUOUS", "EXTERNAL", "QUIT", "RESET", "SERVICE", "STEP", "VERSION",
    "AgentActionProto", "AgentInfoProto", "BrainParametersProto", "UnityInput",
    "UnityMessage", "UnityOutput", "UnityRLInput", "UnityRLOutput",
]  # fmt: skip
