"""The trainer's side of the ML-Agents protocol (communication API 1.x):
``mlagents_envs.UnityEnvironment`` 0.28.0 for everything but the steps: the handshake, side
channels, the specs, the resets and close are mlagents-envs' own code. Replaced:

1. **The communicator** (:class:`PortCommunicator`, on mlagents-envs' public ``Communicator``
   base class), over the trainer's :class:`~unity_env.trainer_side.port.PlayerPort` rather than
   ``RpcCommunicator`` (the port's docstring says why). The port is opened, the player launched
   and its first message read before this class is made
   (:class:`unity_env.trainer_side.unity.UnityReacher` does that, since the first message says
   which protocol the player speaks); mlagents-envs is given ``file_name=None`` and goes on from
   the handshake.
2. **A step, in two halves** (:meth:`ReacherUnityEnvironment.send_actions`, then
   :meth:`~ReacherUnityEnvironment.receive_step`): ``UnityEnvironment.step`` sends the actions
   and waits for the answer in one call; apart, the build steps while the trainer does other
   work (the learner's updates). The action message is written as its bytes
   (:mod:`unity_env.wire.encode`: ``UnityEnvironment``'s message, byte for byte) and the answer
   read into arrays (:mod:`unity_env.trainer_side.steps`: ``steps_from_proto``'s arrays), which
   were most of the trainer's time a decision.
3. **NaN and Inf** at a reset (``_update_state``, a private method): mlagents-envs raises a bare
   ``RuntimeError("The observations provided had NaN values.")``, naming no agent; when it
   does, the message is searched for the agent and value, and :class:`BadValues` names them
   (a step's arrays name them themselves).

They depend on mlagents-envs 0.28.0's internals, which is why that version is pinned exactly;
``tests/test_mlagents_client.py``, ``tests/test_wire.py`` and ``tests/test_unity.py`` check them
against it (the same bytes on the wire, the same arrays, the same observations as the direct
stand-in).
"""

from __future__ import annotations

import atexit
import math
import subprocess
from collections.abc import Mapping

import mlagents_envs
import numpy as np
from mlagents_envs.communicator import Communicator, PollCallback
from mlagents_envs.communicator_objects.unity_input_pb2 import UnityInputProto
from mlagents_envs.communicator_objects.unity_message_pb2 import UnityMessageProto
from mlagents_envs.communicator_objects.unity_output_pb2 import UnityOutputProto
from mlagents_envs.environment import UnityEnvironment
from mlagents_envs.exception import UnityCommunicatorStoppedException
from mlagents_envs.side_channel.engine_configuration_channel import EngineConfigurationChannel
from mlagents_envs.side_channel.environment_parameters_channel import (
    EnvironmentParametersChannel,
)

from unity_env.errors import BadValues
from unity_env.trainer_side.port import PlayerPort
from unity_env.trainer_side.steps import AgentInfos, api1_infos
from unity_env.wire import encode

PINNED = "0.28.0"
if mlagents_envs.__version__ != PINNED:
    raise ImportError(
        f"unity_env.trainer_side.api1 replaces internals of mlagents-envs {PINNED}, but "
        f"mlagents-envs {mlagents_envs.__version__} is installed; install {PINNED} "
        f"(constraints.txt)"
    )


class PortCommunicator(Communicator):
    """mlagents-envs' communicator over a :class:`PlayerPort` whose player has connected.

    Args:
        port: the trainer's port.
        first: the player's first message (the academy's initialization output).
        timeout_wait: seconds to wait for each of the player's messages.
    """

    def __init__(self, port: PlayerPort, first: UnityMessageProto, timeout_wait: float) -> None:
        super().__init__(0, port.port)
        self.player_port, self.first, self.timeout_wait = port, first, timeout_wait

    def initialize(
        self, inputs: UnityInputProto, poll_callback: PollCallback | None = None
    ) -> UnityOutputProto:
        message = UnityMessageProto()
        message.header.status = 200
        message.unity_input.CopyFrom(inputs)
        self.player_port.send(message)
        self.player_port.receive(self.timeout_wait, poll_callback)  # the second, empty message
        return self.first.unity_output

    def exchange(
        self, inputs: UnityInputProto, poll_callback: PollCallback | None = None
    ) -> UnityOutputProto | None:
        message = UnityMessageProto()
        message.header.status = 200
        message.unity_input.CopyFrom(inputs)
        self.player_port.send(message)
        output = self.player_port.receive(self.timeout_wait, poll_callback)
        if output.header.status != 200:
            return None  # the player quit (the Editor's Stop button sends 400)
        return output.unity_output

    def close(self) -> None:
        self.player_port.close()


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
    """``UnityEnvironment`` over a connected :class:`PlayerPort`, with the faster action message,
    its engine settings and environment parameters on their side channels.

    Args:
        port: the trainer's port; ``first`` is the player's first message on it.
        process: the player's process, if the trainer launched it (``None``: the Editor).
        timeout_wait: seconds to wait for each of the player's messages.
        seed: the player's random seed.
        time_scale, engine_settings: sent on EngineConfigurationChannel.
    """

    def __init__(
        self,
        port: PlayerPort,
        first: UnityMessageProto,
        process: subprocess.Popen | None,
        timeout_wait: float,
        seed: int,
        time_scale: float,
        engine_settings: Mapping[str, int | None],
    ) -> None:
        self._communicator_parts = (port, first, timeout_wait)  # for _get_communicator
        self.engine = EngineConfigurationChannel()
        self.parameters = EnvironmentParametersChannel()
        self.engine.set_configuration_parameters(
            time_scale=time_scale, **{k: v for k, v in engine_settings.items() if v}
        )
        try:
            super().__init__(
                file_name=None,  # launched already: mlagents-envs goes on from the handshake
                base_port=port.port,
                seed=seed,
                timeout_wait=int(timeout_wait),
                side_channels=[self.engine, self.parameters],
            )
        except BaseException:
            # The base registered _close with atexit before anything could fail; left
            # registered, it would close a port that is not its own any more at exit.
            atexit.unregister(self._close)
            raise
        self._process = process

    def _get_communicator(self, worker_id: int, base_port: int, timeout_wait: int):
        return PortCommunicator(*self._communicator_parts)

    @property
    def process(self) -> subprocess.Popen | None:
        return self._process

    def set_parameters(self, values: Mapping[str, float]) -> None:
        """Environment parameters, read by the build as its next episode begins."""
        for key, value in values.items():
            self.parameters.set_float_parameter(key, float(value))

    def shut_down(self, timeout: float) -> None:
        """Close the port (the player is told, and quits), then wait up to ``timeout`` seconds
        for the player's process before killing it."""
        self._close(timeout=timeout)

    # -- a step in two halves, each decision's messages as their bytes (wire/encode.py) ------

    def send_actions(self, behavior: str, actions: np.ndarray) -> None:
        """STEP, with continuous ``actions`` ``[n, k]`` for the ``n`` deciding agents of
        ``behavior`` in the last message's order (its ``DecisionSteps``), and the side
        channels' messages; :meth:`receive_step` reads the answer. Its bytes are those of
        ``UnityEnvironment.step``'s message (tested)."""
        side_channel = bytes(self._side_channel_manager.generate_side_channel_messages())
        port = self._communicator.player_port
        port.send_bytes(encode.api1_step(behavior, actions, side_channel))

    def receive_step(self, behavior: str, obs_dim: int) -> AgentInfos:
        """The player's answer to :meth:`send_actions`: ``behavior``'s agent infos as arrays
        (its side channels processed, as ``UnityEnvironment.step`` does)."""
        communicator = self._communicator
        data = communicator.player_port.receive_bytes(communicator.timeout_wait,
                                                      self._poll_process)  # fmt: skip
        message = UnityMessageProto.FromString(data)
        if message.header.status != 200:
            raise UnityCommunicatorStoppedException("Communicator has exited.")
        output = message.unity_output
        self._update_behavior_specs(output)
        rl_output = output.rl_output
        infos = rl_output.agentInfos[behavior].value if behavior in rl_output.agentInfos else []
        arrays = api1_infos(infos, obs_dim, behavior, data)
        self._side_channel_manager.process_side_channel_message(rl_output.side_channel)
        return arrays

    def _update_state(self, output) -> None:
        try:
            super()._update_state(output)
        except RuntimeError as error:  # mlagents-envs' NaN and Inf checks (rpc_utils)
            if "NaN" not in str(error) and "Infinite" not in str(error):
                raise
            raise BadValues(find_bad_values(output)) from None
