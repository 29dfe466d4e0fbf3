"""The port a Unity player connects to: the trainer's gRPC server, which answers both protocols.

A Unity player (a build, or the Editor in Play mode) is the gRPC client: it connects to the
trainer's port and calls one unary RPC, ``Exchange``, with each of its messages; the answer is
the trainer's next command. Players of ML-Agents Release 1 and later (communication API 1.x)
call ``/communicator_objects.UnityToExternalProto/Exchange``; ML-Agents 0.4 players (version
"API-4", such as the Udacity Reacher) call ``/communicator_objects.UnityToExternal/Exchange``
with 0.4's messages. The port serves both, and the player's first message says which one it
speaks and which version it reports (:class:`FirstMessage`).

Written here rather than taken from mlagents-envs' ``RpcCommunicator``, which serves the current
protocol only, listens on every interface (``[::]``, with ``SO_REUSEPORT``, so any machine that
reaches the port could pose as the build), and pickles every message through a
``multiprocessing.Pipe``. This one listens on ``bind`` (loopback unless asked) and refuses a port
another process holds.

It is grpcio's C core driven from the trainer's own thread: the server and its completion queue
are grpcio's (``grpc._cython.cygrpc``, what ``grpc.server`` itself is built on), polled here in
:meth:`PlayerPort.receive` instead of by a server thread handing each call to the trainer
through queues. A decision then costs no thread switch, and the trainer can answer the player
(:meth:`~PlayerPort.send`) and do other work (the learner's updates) before it reads the next
message: the player steps meanwhile. Measured on a 2-core AMD EPYC (Zen 3), a round trip of a
3.5 KB message cost the trainer 0.16-0.21 ms of CPU this way, 0.43 ms through ``grpc.server``
and 0.35 ms through the ``h2`` library's HTTP/2 (docs/benchmarks, "Unity builds through the
protocol"). ``cygrpc`` is grpcio's internal API, so grpcio is pinned (``constraints.txt``) and
the tests exercise every path used here.
"""

from __future__ import annotations

import atexit
import socket
import sys
import time
from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

from grpc._cython import cygrpc
from mlagents_envs.communicator_objects.unity_message_pb2 import UnityMessageProto
from mlagents_envs.exception import (
    UnityCommunicatorStoppedException,
    UnityTimeOutException,
    UnityWorkerInUseException,
)

from unity_env.errors import PortTaken
from unity_env.wire import api4

LOOPBACK = "localhost"  # gRPC binds every loopback address it resolves to (127.0.0.1, ::1)
API1, API4 = "api1", "api4"  # communication API 1.x (ML-Agents Release 1 on), ML-Agents 0.4
BUILD_PORT, EDITOR_PORT = 5005, 5004  # mlagents-envs' defaults (and the Editor's Academy's)
ANSWER_WAIT = 60  # seconds a player gets to connect or answer (mlagents-envs' timeout_wait)
# A person, not a program, starts the Editor's side: switching to the Editor, waiting for its
# scripts to compile, opening the scene and pressing Play can take minutes, so the first
# connection gets ten; later answers get ANSWER_WAIT as a build's do.
EDITOR_WAIT = 600
SERVICES = {
    API1: ("communicator_objects.UnityToExternalProto", UnityMessageProto),
    API4: (api4.SERVICE, api4.UnityMessage),
}
CLOSED = 400  # the status the trainer answers with when it closes (as mlagents-envs does)


class FirstMessage(NamedTuple):
    """A player's first message: which protocol it came by, the version it reports (``1.5.0``,
    ``API-4``, ...) and the message itself (that protocol's ``UnityMessage``)."""

    protocol: str
    version: str
    message: Any


def address(host: str, port: int) -> str:
    if ":" in host and not host.startswith("["):
        host = f"[{host}]"  # an IPv6 literal
    return f"{host}:{port}"


def shown_address(bind: str, port: int) -> str:
    """How messages name where the trainer listens (``127.0.0.1:5004`` for loopback)."""
    return address("127.0.0.1" if bind == LOOPBACK else bind, port)


def open_port(
    number: int, bind: str = LOOPBACK, editor: bool = False, also: Sequence[int] = ()
) -> PlayerPort:
    """A :class:`PlayerPort` on ``number`` (and ``also``), or :class:`PortTaken` saying what
    to do."""
    try:
        return PlayerPort(number, bind, also)
    except UnityWorkerInUseException:
        hint = (
            "close the other run, or pass another --base-port (and point the Editor at it)"
            if editor
            else "pass another --base-port (or --worker-id) to use a free one"
        )
        raise PortTaken(
            f"port {number} is taken (another training run, or a Unity Editor?); {hint}"
        ) from None


def editor_instructions(bind: str, port: int, wait: float, also: Sequence[int] = ()) -> str:
    """What a run waiting for the Unity Editor prints at once (``also``: the ports it listens
    on besides ``port``, for an ML-Agents 0.4 Editor)."""
    minutes = f"{wait / 60:g} minutes" if wait >= 120 else f"{wait:g} s"
    where = shown_address(bind, port)
    if also:
        where += "".join(f" (and {p} for an ML-Agents 0.4 Editor)" for p in also)
    return (
        f"Listening on {where} for the Unity Editor: press Play in the Unity Editor to start "
        f"training (waiting up to {minutes}; --timeout-wait sets it). A Play pressed before "
        "this line does not connect (the Editor tries once): press Stop, then Play"
    )


def tell_user(message: str) -> None:
    """A line for the person at the terminal, at once (what the Editor waits for)."""
    print(message, file=sys.stderr, flush=True)


def open_editor_port(
    base_port: int | None = None,
    bind: str = LOOPBACK,
    timeout_wait: float | None = None,
    protocol: str = "auto",
) -> PlayerPort:
    """The Unity Editor's port, opened and announced: a command opens it first thing, before
    it loads the learner, so that Play can be pressed at once. Unless ``base_port`` says, that
    is 5004, where an Editor of ML-Agents Release 1 and later connects, and 5005 too, where an
    ML-Agents 0.4 Editor does (its one port, a build's), if that is free (``protocol`` api1 or
    api4: the one of that protocol's Editor only)."""
    if base_port is not None:
        number, also = base_port, []
    elif protocol == API4:
        number, also = BUILD_PORT, []
    elif protocol == API1:
        number, also = EDITOR_PORT, []
    else:
        number, also = EDITOR_PORT, [BUILD_PORT] if is_free(BUILD_PORT, bind) else []
    port = open_port(number, bind, editor=True, also=also)
    wait = EDITOR_WAIT if timeout_wait is None else timeout_wait
    tell_user(editor_instructions(bind, number, wait, also))
    return port


def is_free(number: int, bind: str = LOOPBACK) -> bool:
    """Whether no process holds port ``number`` on ``bind``."""
    try:
        _check_free(number, bind)
    except UnityWorkerInUseException:
        return False
    return True


def _check_free(number: int, bind: str) -> None:
    host = "127.0.0.1" if bind == LOOPBACK else bind.strip("[]")
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as s:
        # as RpcCommunicator: a port in TIME_WAIT after an earlier run is free
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind((host, number))
        except OSError:
            raise UnityWorkerInUseException(number) from None


class PlayerPort:
    """The trainer's end of a player's connection, on ``bind:port``.

    Args:
        port: the port to listen on.
        bind: the address to listen on; loopback (``localhost``) unless the player runs on
            another host.
        also: more ports to listen on, for the same one player (the Unity Editor: 5004 for
            ML-Agents Release 1 and later, 5005 for 0.4).

    Raises ``UnityWorkerInUseException`` when another process holds one of the ports. Every
    call is the caller's: nothing runs on a thread of its own.
    """

    def __init__(self, port: int, bind: str = LOOPBACK, also: Sequence[int] = ()) -> None:
        self.port, self.bind, self.also = port, bind, list(also)
        self.protocol: str | None = None  # set by the first message
        self.closed = False
        self._call: Any = None  # the player's call that waits for the trainer's answer
        self._gone = False  # the player closed its connection while the trainer held its call
        self._messages: list[tuple[str, Any, Any]] = []  # calls read, not yet received
        self._check_free()
        self._queue = cygrpc.CompletionQueue()
        # No SO_REUSEPORT (RpcCommunicator sets it): a second process must not share the port.
        self._server = cygrpc.Server((("grpc.so_reuseport", 0),), False)
        self._server.register_completion_queue(self._queue)
        for number in (port, *self.also):
            try:
                bound = self._server.add_http2_port(address(bind, number).encode())
            except RuntimeError:
                bound = 0
            if not bound:
                self._server.destroy()
                raise UnityWorkerInUseException(number)
        self._server.start()
        self._server.request_call(self._queue, self._queue, _CALL)
        _OPEN.add(self)

    def _check_free(self) -> None:
        for number in (self.port, *self.also):
            _check_free(number, self.bind)

    # -- the player's messages -------------------------------------------------------------

    def receive_bytes(self, timeout: float, poll: Callable[[], None] | None = None) -> bytes:
        """The player's next message, as its bytes on the wire. ``poll`` (is the player's
        process alive? it raises if not) runs meanwhile. A player that sends nothing for
        ``timeout`` seconds raises ``UnityTimeOutException``; one that closed its connection,
        ``UnityCommunicatorStoppedException``."""
        deadline = time.monotonic() + timeout
        interval = min(timeout / 10, 0.5)
        while not self._messages:
            if self._gone:
                self._gone = False
                raise UnityCommunicatorStoppedException(
                    f"the player closed its connection to port {self.port}"
                )
            event = self._queue.poll(time.time() + min(interval, deadline - time.monotonic()))
            if event.completion_type == cygrpc.CompletionType.queue_timeout:
                if poll is not None:
                    poll()
                if time.monotonic() > deadline:
                    raise UnityTimeOutException(
                        f"the player sent nothing for {timeout:g} s on port {self.port}"
                    )
                continue
            self._handle(event)
        protocol, call, data = self._messages.pop(0)
        self.protocol = self.protocol or protocol
        self._call = call
        return data

    def receive(self, timeout: float, poll: Callable[[], None] | None = None) -> Any:
        """The player's next message (a ``UnityMessage`` of its protocol); see
        :meth:`receive_bytes`."""
        data = self.receive_bytes(timeout, poll)
        return SERVICES[self.protocol][1].FromString(data)

    def first_message(self, timeout: float, poll: Callable[[], None] | None = None) -> FirstMessage:
        """Wait for a player to connect; its first message, with its protocol and version."""
        message = self.receive(timeout, poll)
        init = message.unity_output.rl_initialization_output
        if self.protocol == API4:
            return FirstMessage(API4, init.version, message)
        return FirstMessage(API1, init.communication_version, message)

    def send_bytes(self, data: bytes) -> None:
        """The answer (a message's bytes) to the player's waiting call. It returns at once:
        the player reads it and steps while the trainer goes on."""
        call, self._call = self._call, None
        if call is None:
            if self._gone:
                return  # the player went away: the next receive says so
            raise RuntimeError("no call of the player's waits for an answer")
        try:
            call.start_server_batch((
                cygrpc.SendInitialMetadataOperation(None, _NO_FLAGS),
                cygrpc.SendMessageOperation(data, _NO_FLAGS),
                cygrpc.SendStatusFromServerOperation(None, cygrpc.StatusCode.ok, b"", _NO_FLAGS),
            ), _SENT)  # fmt: skip
        except cygrpc.InternalError:  # its call ended meanwhile: the player went away
            self._gone = True

    def send(self, message: Any) -> None:
        """The answer (a ``UnityMessage`` of the player's protocol) to its waiting call."""
        self.send_bytes(message.SerializeToString())

    def _handle(self, event: Any) -> None:
        """One completion of the queue: a new call (read its message), a message read, the
        end of a call (the player may have gone), an answer sent."""
        tag = event.tag
        if tag == _CALL:
            call = event.call
            self._server.request_call(self._queue, self._queue, _CALL)  # the next one
            method = event.call_details.method.decode()
            protocol = _PROTOCOLS.get(method)
            if protocol is None:  # not a Reacher player's Exchange
                call.start_server_batch((
                    cygrpc.SendInitialMetadataOperation(None, _NO_FLAGS),
                    cygrpc.SendStatusFromServerOperation(
                        None, cygrpc.StatusCode.unimplemented, f"no method {method}".encode(),
                        _NO_FLAGS),
                ), _SENT)  # fmt: skip
                return
            call.start_server_batch((cygrpc.ReceiveCloseOnServerOperation(_NO_FLAGS),),
                                    _Closed(call))  # fmt: skip
            call.start_server_batch((cygrpc.ReceiveMessageOperation(_NO_FLAGS),),
                                    _Read(protocol, call))  # fmt: skip
        elif isinstance(tag, _Read):
            data = event.batch_operations[0].message()
            if data is not None:
                self._messages.append((tag.protocol, tag.call, data))
        elif isinstance(tag, _Closed):
            if event.batch_operations[0].cancelled() and tag.call is self._call:
                self._call, self._gone = None, True

    def close(self) -> None:
        """Answer the player's waiting call with status 400 (the player quits, as it does for
        mlagents-envs), then stop listening: the port is free when this returns."""
        if self.closed:
            return
        self.closed = True
        _OPEN.discard(self)
        if self.protocol is not None and self._call is not None:
            goodbye = SERVICES[self.protocol][1]()
            goodbye.header.status = CLOSED
            self.send(goodbye)
        self._server.shutdown(self._queue, _SHUTDOWN)
        deadline = time.monotonic() + 1.0  # the player gets a second to read the goodbye
        while True:
            event = self._queue.poll(time.time() + 0.1)
            if event.tag == _SHUTDOWN:
                break
            if time.monotonic() > deadline:
                self._server.cancel_all_calls()
        self._server.destroy()
        self._queue.shutdown()
        while self._queue.poll(time.time() + 1).completion_type != (
            cygrpc.CompletionType.queue_shutdown
        ):
            pass


_CALL, _SENT, _SHUTDOWN = "call", "sent", "shutdown"  # completion-queue tags
_NO_FLAGS = 0
_PROTOCOLS = {f"/{service}/Exchange": protocol for protocol, (service, _) in SERVICES.items()}


class _Read(NamedTuple):
    """The tag of a call's message being read."""

    protocol: str
    call: Any


class _Closed(NamedTuple):
    """The tag of a call's end (cancelled: the player went away)."""

    call: Any


# Every open port, held until it is closed: one that an error left open is closed at exit (its
# player told to quit) before the interpreter tears down grpcio's objects, whose server would
# otherwise wait for a shutdown that never comes.
_OPEN: set[PlayerPort] = set()


@atexit.register
def _close_open_ports() -> None:
    for port in list(_OPEN):
        port.close()
