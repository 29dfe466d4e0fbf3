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
``multiprocessing.Pipe``. This one listens on ``bind`` (loopback unless asked), refuses a port
another process holds, and hands messages over through in-process queues.
"""

from __future__ import annotations

import queue
import socket
import sys
import threading
import time
import weakref
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any, NamedTuple

import grpc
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


class _Exchange:
    """One service's ``Exchange``: the player's message goes to the trainer, the trainer's
    answer comes back. Runs on a gRPC thread; the trainer waits on the other queue."""

    def __init__(self, port: PlayerPort, protocol: str) -> None:
        self.port, self.protocol = port, protocol
        self.message_class = SERVICES[protocol][1]

    def __call__(self, request: Any, context: grpc.ServicerContext) -> Any:
        port = self.port
        port.from_player.put((self.protocol, request))
        while True:
            try:
                return port.to_player.get(timeout=0.5)
            except queue.Empty:
                pass
            # the trainer closed, or the player went away (the trainer hears of it at once)
            gone = not context.is_active()
            if port.closed or gone:
                if gone and not port.closed:
                    port.from_player.put((self.protocol, None))
                goodbye = self.message_class()
                goodbye.header.status = CLOSED
                return goodbye


_OPEN: weakref.WeakSet[PlayerPort] = weakref.WeakSet()
_HOOKED = threading.Event()  # whether _close_open_ports is registered


def _close_open_ports() -> None:
    for port in list(_OPEN):
        port.close()


def _close_at_exit(port: PlayerPort) -> None:
    """Close ``port`` when the interpreter exits, if nothing closed it before (an error that
    skipped a close): the player's waiting call holds a thread of the gRPC server, and the
    interpreter joins that thread before it runs ``atexit``'s handlers (mlagents-envs registers
    its close there: too late, the process would never end). ``threading._register_atexit``
    is the hook that runs first; ``concurrent.futures`` uses it for the same reason."""
    if not _HOOKED.is_set():
        threading._register_atexit(_close_open_ports)
        _HOOKED.set()
    _OPEN.add(port)


class PlayerPort:
    """The trainer's end of a player's connection, on ``bind:port``.

    Args:
        port: the port to listen on.
        bind: the address to listen on; loopback (``localhost``) unless the player runs on
            another host.
        also: more ports to listen on, for the same one player (the Unity Editor: 5004 for
            ML-Agents Release 1 and later, 5005 for 0.4).

    Raises ``UnityWorkerInUseException`` when another process holds one of the ports.
    """

    def __init__(self, port: int, bind: str = LOOPBACK, also: Sequence[int] = ()) -> None:
        self.port, self.bind, self.also = port, bind, list(also)
        self.protocol: str | None = None  # set by the first message
        self.from_player: queue.Queue[tuple[str, Any]] = queue.Queue()
        self.to_player: queue.Queue[Any] = queue.Queue()
        self.closed = False
        self._check_free()
        # No SO_REUSEPORT (RpcCommunicator sets it): a second process must not share the port.
        self.server = grpc.server(
            ThreadPoolExecutor(max_workers=2), options=(("grpc.so_reuseport", 0),)
        )
        for protocol, (service, message) in SERVICES.items():
            handler = grpc.unary_unary_rpc_method_handler(
                _Exchange(self, protocol),
                request_deserializer=message.FromString,
                response_serializer=message.SerializeToString,
            )
            self.server.add_generic_rpc_handlers(
                [grpc.method_handlers_generic_handler(service, {"Exchange": handler})]
            )
        for number in (port, *self.also):
            try:
                bound = self.server.add_insecure_port(address(bind, number))
            except RuntimeError:
                bound = 0
            if not bound:
                raise UnityWorkerInUseException(number)
        self.server.start()
        _close_at_exit(self)

    def _check_free(self) -> None:
        for number in (self.port, *self.also):
            _check_free(number, self.bind)

    def receive(self, timeout: float, poll: Callable[[], None] | None = None) -> Any:
        """The player's next message. ``poll`` (is the player's process alive? it raises if
        not) runs meanwhile. A player that sends nothing for ``timeout`` seconds raises
        ``UnityTimeOutException``; one that closed its connection,
        ``UnityCommunicatorStoppedException``."""
        deadline = time.monotonic() + timeout
        interval = min(timeout / 10, 0.5)
        while True:
            try:
                protocol, message = self.from_player.get(timeout=interval)
                break
            except queue.Empty:
                pass
            if poll is not None:
                poll()
            if time.monotonic() > deadline:
                raise UnityTimeOutException(
                    f"the player sent nothing for {timeout:g} s on port {self.port}"
                )
        if message is None:
            raise UnityCommunicatorStoppedException(
                f"the player closed its connection to port {self.port}"
            )
        self.protocol = self.protocol or protocol
        return message

    def first_message(self, timeout: float, poll: Callable[[], None] | None = None) -> FirstMessage:
        """Wait for a player to connect; its first message, with its protocol and version."""
        message = self.receive(timeout, poll)
        init = message.unity_output.rl_initialization_output
        if self.protocol == API4:
            return FirstMessage(API4, init.version, message)
        return FirstMessage(API1, init.communication_version, message)

    def send(self, message: Any) -> None:
        """The answer to the player's waiting call (a ``UnityMessage`` of its protocol)."""
        self.to_player.put(message)

    def close(self) -> None:
        """Answer the player's waiting call with status 400 (the player quits, as it does for
        mlagents-envs), then stop listening: the port is free when this returns."""
        if not self.closed:
            if self.protocol is not None:
                goodbye = SERVICES[self.protocol][1]()
                goodbye.header.status = CLOSED
                self.to_player.put(goodbye)
            self.closed = True
            _OPEN.discard(self)
            # the player gets a second to read the goodbye
            self.server.stop(grace=1.0).wait(timeout=5.0)
