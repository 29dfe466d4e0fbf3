"""The trainer's side of the ML-Agents protocol: ``mlagents_envs.UnityEnvironment`` 0.28.0 with
two of its parts replaced. Everything else (launch, handshake, side channels, the step and
spec conversions, close) is mlagents-envs' own code.

1. **The communicator** (:class:`LoopbackCommunicator`, on mlagents-envs' public
   ``Communicator`` base class). ``RpcCommunicator`` listens on every interface
   (``add_insecure_port("[::]:" + port)``, with ``SO_REUSEPORT``), so any machine that reaches
   the port could pose as the build; and it hands every message between the gRPC thread and
   the caller through a ``multiprocessing.Pipe``, which pickles it: each message is parsed or
   serialized three times. This one listens on ``bind`` (loopback unless asked), refuses a
   port that another process holds, and hands messages over through in-process queues.
2. **The action message** (``_generate_step_input``, a private method): the same message, built
   from the actions as Python lists instead of one numpy row at a time (a quarter of the
   client's time per decision otherwise).
3. **NaN and Inf** (``_update_state``, a private method): mlagents-envs raises a bare
   ``RuntimeError("The observations provided had NaN values.")``, naming no agent; when it
   does, the message is searched for the agent and value, and :class:`BadValues` names them.

Both depend on mlagents-envs 0.28.0's internals, which is why that version is pinned exactly;
``tests/test_unity.py`` checks them against it (the same bytes on the wire, the same
observations as the direct stand-in).
"""

from __future__ import annotations

import atexit
import math
import queue
import socket
import time
from concurrent.futures import ThreadPoolExecutor

import grpc
import mlagents_envs
import numpy as np
from mlagents_envs.communicator import Communicator, PollCallback
from mlagents_envs.communicator_objects.command_pb2 import STEP
from mlagents_envs.communicator_objects.unity_input_pb2 import UnityInputProto
from mlagents_envs.communicator_objects.unity_message_pb2 import UnityMessageProto
from mlagents_envs.communicator_objects.unity_output_pb2 import UnityOutputProto
from mlagents_envs.communicator_objects.unity_rl_input_pb2 import UnityRLInputProto
from mlagents_envs.communicator_objects.unity_to_external_pb2_grpc import (
    UnityToExternalProtoServicer,
    add_UnityToExternalProtoServicer_to_server,
)
from mlagents_envs.environment import UnityEnvironment
from mlagents_envs.exception import UnityTimeOutException, UnityWorkerInUseException

from unity_env.arms import EnvironmentCrashed

PINNED = "0.28.0"
if mlagents_envs.__version__ != PINNED:
    raise ImportError(
        f"unity_env.mlagents_client replaces internals of mlagents-envs {PINNED}, but "
        f"mlagents-envs {mlagents_envs.__version__} is installed; install {PINNED} "
        f"(constraints.txt)"
    )

LOOPBACK = "localhost"  # gRPC binds every loopback address it resolves to (127.0.0.1, ::1)
_CLOSED = 400  # the status Python answers with when it closes (as RpcCommunicator does)


def _address(host: str, port: int) -> str:
    if ":" in host and not host.startswith("["):
        host = f"[{host}]"  # an IPv6 literal
    return f"{host}:{port}"


class _Servicer(UnityToExternalProtoServicer):
    """The build's ``Exchange`` calls: its message goes to the trainer, the trainer's answer
    comes back. Runs on gRPC's thread; the trainer waits on the other queue."""

    def __init__(self) -> None:
        self.from_build: queue.Queue[UnityMessageProto] = queue.Queue()
        self.to_build: queue.Queue[UnityMessageProto] = queue.Queue()
        self.closed = False

    def Exchange(self, request: UnityMessageProto, context: grpc.ServicerContext):
        self.from_build.put(request)
        while True:
            try:
                return self.to_build.get(timeout=1.0)
            except queue.Empty:
                if self.closed or not context.is_active():
                    answer = UnityMessageProto()
                    answer.header.status = _CLOSED
                    return answer


class LoopbackCommunicator(Communicator):
    """The gRPC server the build connects to, on ``bind`` only.

    Args:
        worker_id, base_port: the port is ``base_port + worker_id``.
        timeout_wait: seconds to wait for the build's next message.
        bind: the address to listen on; loopback (``localhost``) unless the build runs on
            another host.
    """

    def __init__(
        self, worker_id: int, base_port: int, timeout_wait: int, bind: str = LOOPBACK
    ) -> None:
        super().__init__(worker_id, base_port)
        self.worker_id = worker_id
        self.port = base_port + worker_id
        self.timeout_wait = timeout_wait
        self.bind = bind
        self.servicer = _Servicer()
        self._check_port()
        # No SO_REUSEPORT (RpcCommunicator sets it): a second process must not share the port.
        self.server = grpc.server(
            ThreadPoolExecutor(max_workers=2), options=(("grpc.so_reuseport", 0),)
        )
        add_UnityToExternalProtoServicer_to_server(self.servicer, self.server)
        try:
            bound = self.server.add_insecure_port(_address(bind, self.port))
        except RuntimeError:
            bound = 0
        if not bound:
            raise UnityWorkerInUseException(worker_id)
        self.server.start()
        self.is_open = True

    def _check_port(self) -> None:
        host = "127.0.0.1" if self.bind == LOOPBACK else self.bind.strip("[]")
        family = socket.AF_INET6 if ":" in host else socket.AF_INET
        with socket.socket(family, socket.SOCK_STREAM) as s:
            # as RpcCommunicator: a port in TIME_WAIT after an earlier run is free
            s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            try:
                s.bind((host, self.port))
            except OSError:
                raise UnityWorkerInUseException(self.worker_id) from None

    def _receive(self, poll_callback: PollCallback | None) -> UnityMessageProto:
        """The build's next message; ``poll_callback`` (is the build alive?) runs meanwhile."""
        deadline = time.monotonic() + self.timeout_wait
        interval = min(self.timeout_wait / 10, 1.0)
        while True:
            try:
                return self.servicer.from_build.get(timeout=interval)
            except queue.Empty:
                pass
            if poll_callback is not None:
                poll_callback()  # raises if the build has exited
            if time.monotonic() > deadline:
                raise UnityTimeOutException(
                    f"the build sent nothing for {self.timeout_wait} s on port {self.port}"
                )

    def initialize(
        self, inputs: UnityInputProto, poll_callback: PollCallback | None = None
    ) -> UnityOutputProto:
        academy = self._receive(poll_callback).unity_output
        message = UnityMessageProto()
        message.header.status = 200
        message.unity_input.CopyFrom(inputs)
        self.servicer.to_build.put(message)
        self._receive(poll_callback)  # the handshake's second, empty message
        return academy

    def exchange(
        self, inputs: UnityInputProto, poll_callback: PollCallback | None = None
    ) -> UnityOutputProto | None:
        message = UnityMessageProto()
        message.header.status = 200
        message.unity_input.CopyFrom(inputs)
        self.servicer.to_build.put(message)
        output = self._receive(poll_callback)
        if output.header.status != 200:
            return None
        return output.unity_output

    def close(self) -> None:
        if self.is_open:
            goodbye = UnityMessageProto()
            goodbye.header.status = _CLOSED
            self.servicer.to_build.put(goodbye)
            self.servicer.closed = True
            # the build gets a second to read the goodbye; then the port is free again
            self.server.stop(grace=1.0).wait(timeout=5.0)
            self.is_open = False


class BadValues(EnvironmentCrashed):
    """The build sent NaN or Inf in an observation or a reward. In Unity that is most often one
    arm's physics blowing up (PhysX under large torques), which a fresh launch does not repeat,
    and no such value reached the learner: the build is restarted and the episode played
    again, as after a crash; if it comes back every time, the run stops (max_restarts)."""


def find_bad_values(output) -> str:
    """The first agent, observation element or reward that is NaN or Inf (or too large for
    mlagents-envs' check, which takes a mean) in a ``UnityRLOutputProto``."""
    largest = (0.0, "")
    for behavior, infos in output.agentInfos.items():
        for info in infos.value:
            where = f"agent {behavior}?agent_id={info.id}"
            if not math.isfinite(info.reward):
                return f"{info.reward} in the reward of {where}"
            for o, observation in enumerate(info.observations):
                values = np.asarray(observation.float_data.data, dtype=np.float64)
                bad = np.flatnonzero(~np.isfinite(values))
                if bad.size:
                    index = f"{o}:{bad[0]}" if len(info.observations) > 1 else f"{bad[0]}"
                    return f"{values[bad[0]]} in observation {index} of {where}"
                if values.size and np.abs(values).max() > largest[0]:
                    largest = (float(np.abs(values).max()), where)
    return f"an observation too large to average ({largest[0]:.3g}, {largest[1]})"


class ReacherUnityEnvironment(UnityEnvironment):
    """``UnityEnvironment`` with :class:`LoopbackCommunicator` and the faster action message.

    Args:
        bind: the address the trainer listens on (loopback unless the build runs elsewhere).
        **kwargs: ``UnityEnvironment``'s.
    """

    def __init__(self, *, bind: str = LOOPBACK, **kwargs) -> None:
        self._bind = bind  # read by _get_communicator, which the base __init__ calls
        try:
            super().__init__(**kwargs)
        except BaseException:
            # The base registered _close with atexit before anything could fail, and closed
            # what it had opened; left registered, it fails at exit when the port was taken.
            atexit.unregister(self._close)
            raise

    def _get_communicator(self, worker_id: int, base_port: int, timeout_wait: int):
        return LoopbackCommunicator(worker_id, base_port, timeout_wait, bind=self._bind)

    def _update_state(self, output) -> None:
        try:
            super()._update_state(output)
        except RuntimeError as error:  # mlagents-envs' NaN and Inf checks (rpc_utils)
            if "NaN" not in str(error) and "Infinite" not in str(error):
                raise
            raise BadValues(find_bad_values(output)) from None

    def _generate_step_input(self, vector_action) -> UnityInputProto:
        # The same message as UnityEnvironment._generate_step_input (tested byte for byte).
        rl_in = UnityRLInputProto()
        for behavior, action in vector_action.items():
            n_agents = len(self._env_state[behavior][0])
            if n_agents == 0:
                continue
            continuous = action.continuous.tolist() if action.continuous is not None else None
            discrete = action.discrete.tolist() if action.discrete is not None else None
            agents = rl_in.agent_actions[behavior].value
            for i in range(n_agents):
                agent = agents.add()
                if continuous is not None:
                    agent.vector_actions_deprecated.extend(continuous[i])
                    agent.continuous_actions.extend(continuous[i])
                if discrete is not None:
                    agent.vector_actions_deprecated.extend(discrete[i])
                    agent.discrete_actions.extend(discrete[i])
            rl_in.command = STEP
        rl_in.side_channel = bytes(self._side_channel_manager.generate_side_channel_messages())
        return self._wrap_unity_input(rl_in)
