"""The trainer's port (unity_env.trainer_side.port): both protocols answered on one port, the first
message naming the protocol and version, a player that goes away heard of at once, loopback
only, and a port left open never keeping the process from exiting."""

import socket
import subprocess
import sys
import time

import grpc
import pytest
from mlagents_envs.communicator_objects.unity_message_pb2 import UnityMessageProto
from mlagents_envs.exception import (
    UnityCommunicatorStoppedException,
    UnityTimeOutException,
    UnityWorkerInUseException,
)
from ports import free_port

from unity_env.trainer_side.port import (
    API1,
    API4,
    PlayerPort,
    PortTaken,
    editor_instructions,
    open_editor_port,
    open_port,
)
from unity_env.wire import api4


def caller(port, protocol):
    """A player's end: the Exchange of ``protocol`` on localhost:port, and its message class."""
    channel = grpc.insecure_channel(f"localhost:{port}")
    if protocol == API4:
        method, message = f"/{api4.SERVICE}/Exchange", api4.UnityMessage
    else:
        method, message = "/communicator_objects.UnityToExternalProto/Exchange", UnityMessageProto
    call = channel.unary_unary(method, request_serializer=message.SerializeToString,
                               response_deserializer=message.FromString)  # fmt: skip
    return channel, call, message


@pytest.mark.parametrize(
    "protocol, version",
    [(API1, "1.5.0"), (API4, "API-4"), (API1, "0.15.0"), (API4, "API-5")],
)
def test_the_first_message_names_the_protocol_it_came_by_and_the_version_it_reports(
    protocol, version
):
    port = PlayerPort(free_port())
    channel, call, message_class = caller(port.port, protocol)
    try:
        hello = message_class()
        hello.header.status = 200
        init = hello.unity_output.rl_initialization_output
        if protocol == API4:
            init.version = version
        else:
            init.communication_version = version
        answer = call.future(hello)
        first = port.first_message(timeout=10)
        assert (first.protocol, first.version) == (protocol, version)
        assert port.protocol == protocol and isinstance(first.message, message_class)
        reply = message_class()
        reply.header.status = 200
        port.send(reply)
        assert answer.result(timeout=10).header.status == 200
    finally:
        port.close()
        channel.close()


def test_a_player_that_goes_away_is_heard_of_at_once():
    port = PlayerPort(free_port())
    channel, call, message_class = caller(port.port, API1)
    try:
        pending = call.future(message_class())
        port.first_message(timeout=10)
        port.send(message_class())
        pending.result(timeout=10)
        pending = call.future(message_class())  # the player waits for the next command...
        port.receive(timeout=10)
        pending.cancel()  # ... and goes away (a killed player's connection closes)
        started = time.monotonic()
        with pytest.raises(UnityCommunicatorStoppedException, match="closed its connection"):
            port.receive(timeout=30)
        assert time.monotonic() - started < 10
    finally:
        port.close()
        channel.close()


def test_a_silent_player_times_out_and_a_closed_port_answers_400():
    port = PlayerPort(free_port())
    with pytest.raises(UnityTimeOutException, match="sent nothing for 0.5 s"):
        port.receive(timeout=0.5)
    channel, call, message_class = caller(port.port, API4)
    try:
        pending = call.future(message_class())
        port.first_message(timeout=10)
        port.close()
        assert pending.result(timeout=10).header.status == 400  # the player quits on it
    finally:
        channel.close()


def test_a_second_trainer_cannot_share_the_port():
    number = free_port()
    first = PlayerPort(number)
    try:
        # RpcCommunicator sets SO_REUSEPORT, under which a second server could bind it too
        with pytest.raises(UnityWorkerInUseException):
            PlayerPort(number)
        with pytest.raises(PortTaken, match=f"port {number} is taken.*--base-port"):
            open_port(number)
    finally:
        first.close()
    PlayerPort(number).close()  # free again once closed


def test_the_editor_port_is_announced_with_where_and_how_long(capsys):
    number = free_port()
    port = open_editor_port(number, timeout_wait=None)
    try:
        line = capsys.readouterr().err.strip()
        assert line == editor_instructions("localhost", number, 600)
        assert f"Listening on 127.0.0.1:{number}" in line and "press Play" in line
        assert "waiting up to 10 minutes" in line
        socket.create_connection(("127.0.0.1", number), timeout=5).close()  # listening now
    finally:
        port.close()
    assert "waiting up to 30 s" in editor_instructions("localhost", number, 30)


def test_a_port_left_open_does_not_keep_the_process_from_exiting():
    # an error that skips every close: the player's waiting call must not hold the exit
    code = f"""
import grpc, sys
from mlagents_envs.communicator_objects.unity_message_pb2 import UnityMessageProto as M
from unity_env.trainer_side.port import PlayerPort
port = PlayerPort({free_port()})
call = grpc.insecure_channel(f"localhost:{{port.port}}").unary_unary(
    "/communicator_objects.UnityToExternalProto/Exchange",
    request_serializer=M.SerializeToString, response_deserializer=M.FromString)
pending = call.future(M())
port.first_message(timeout=10)
raise SystemExit(3)
"""
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, timeout=60)
    assert result.returncode == 3, result.stderr.decode()
