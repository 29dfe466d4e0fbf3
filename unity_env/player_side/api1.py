"""The stand-in as a current ML-Agents player (communication API 1.5.0, as builds of ML-Agents
Release 1 and later speak it; ``shared/reference/unity-reacher.md`` section 3), port from
``--mlagents-port``: the handshake's academy and capabilities, the engine and
environment-parameter side channels (unknown channels are ignored, as a build ignores them),
a vector sensor of 33 floats per arm. Episodes end by max step: every arm then starts its next
episode at once, its terminal step and its first decision in one message, as a Unity build's
agents do."""

from __future__ import annotations

import uuid
from typing import ClassVar

import numpy as np
from mlagents_envs.communicator_objects.command_pb2 import QUIT, RESET, STEP
from mlagents_envs.communicator_objects.unity_message_pb2 import UnityMessageProto
from mlagents_envs.communicator_objects.unity_rl_initialization_output_pb2 import (
    UnityRLInitializationOutputProto,
)
from mlagents_envs.side_channel import IncomingMessage, SideChannel
from mlagents_envs.side_channel.side_channel_manager import SideChannelManager

from unity_env.player_side.loop import PlayerLoop, log
from unity_env.spec import ACT_DIM, BEHAVIOR_NAME, EnvParams
from unity_env.wire import encode

COMMUNICATION_VERSION = "1.5.0"

PACKAGE_VERSION = "2.0.1"  # the com.unity.ml-agents version a Reacher build of that API reports
ENGINE_CHANNEL = uuid.UUID("e951342c-4f7e-11ea-b238-784f4387d1f7")
PARAMETERS_CHANNEL = uuid.UUID("534c891e-810f-11ea-a9d0-822485860400")
ANALYTICS_CHANNEL = uuid.UUID("b664a4a9-d86f-5a5f-95cb-e8353a7e8356")


class EngineConfigurationReceiver(SideChannel):
    """The build's end of EngineConfigurationChannel: records what Python asked for. (A
    headless stand-in has nothing to render and never waits for wall-clock time.)"""

    NAMES: ClassVar[dict[int, str]] = {
        0: "resolution", 1: "quality_level", 2: "time_scale", 3: "target_frame_rate",
        4: "capture_frame_rate",
    }  # fmt: skip

    def __init__(self) -> None:
        super().__init__(ENGINE_CHANNEL)
        self.settings: dict[str, object] = {}

    def on_message_received(self, msg: IncomingMessage) -> None:
        kind = msg.read_int32()
        name = self.NAMES.get(kind, f"unknown({kind})")
        if kind == 0:
            value: object = (msg.read_int32(), msg.read_int32())
        elif kind == 2:
            value = msg.read_float32()
        else:
            value = msg.read_int32()
        self.settings[name] = value
        log.info("engine configuration: %s = %s", name, value)


class EnvironmentParametersReceiver(SideChannel):
    """The build's end of EnvironmentParametersChannel. Floats are stored and read at the start
    of each episode, as ``EnvironmentParameters.GetWithDefault`` does; keys the Reacher does not
    use are ignored, as the build ignores them. Samplers are not supported (logged)."""

    def __init__(self) -> None:
        super().__init__(PARAMETERS_CHANNEL)
        self.values: dict[str, float] = {}

    def on_message_received(self, msg: IncomingMessage) -> None:
        key = msg.read_string()
        kind = msg.read_int32()
        if kind != 0:
            log.warning("environment parameter %r: samplers are not supported, ignored", key)
            return
        value = msg.read_float32()
        if key in EnvParams.names():
            self.values[key] = value
            log.info("environment parameter %s = %s", key, value)
        else:
            log.info("environment parameter %s is not used by the Reacher, ignored", key)


class AnalyticsReceiver(SideChannel):
    """Python's training-analytics messages: nothing to do with them."""

    def __init__(self) -> None:
        super().__init__(ANALYTICS_CHANNEL)

    def on_message_received(self, msg: IncomingMessage) -> None:
        pass


class Api1Player(PlayerLoop):
    """A current ML-Agents player (communication API 1.x) on the stand-in: its side channels,
    its messages, its steps; the module's docstring says what it does as a build does."""

    METHOD = "/communicator_objects.UnityToExternalProto/Exchange"
    Message = UnityMessageProto

    def __init__(self, port: int, num_arms: int, version: str | None = None) -> None:
        super().__init__(port, num_arms, version or COMMUNICATION_VERSION)
        self.engine = EngineConfigurationReceiver()
        self.parameters = EnvironmentParametersReceiver()
        self.channels = SideChannelManager([self.engine, self.parameters, AnalyticsReceiver()])
        self.sent_brain = False
        # every arm's observation: a vector sensor (shape [33], no compression, dimension
        # property NONE, observation type DEFAULT), named as Unity names it
        self.sensor_name = f"VectorSensor_size{self.env.obs_dim}"

    def _initialized(self, unity_input) -> None:
        self.seed = int(unity_input.rl_initialization_input.seed)
        log.info(
            "trainer: communication version %s, package %s, seed %d",
            unity_input.rl_initialization_input.communication_version,
            unity_input.rl_initialization_input.package_version,
            self.seed,
        )

    def _answer(self, unity_input) -> UnityMessageProto | None:
        """The message that answers the trainer's command (None: it said quit)."""
        rl_input = unity_input.rl_input
        self.channels.process_side_channel_message(rl_input.side_channel)
        if rl_input.command == QUIT:
            return None
        if rl_input.command == RESET:
            return self._agents_message(self._reset())
        if rl_input.command == STEP:
            return self._agents_message(*self._step(rl_input))
        log.error("unknown command %d", rl_input.command)
        return None

    # -- messages ------------------------------------------------------------------------

    def _initialization_message(self) -> UnityMessageProto:
        message = UnityMessageProto()
        message.header.status = 200
        init = message.unity_output.rl_initialization_output
        init.name = "AcademySingleton"
        init.communication_version = self.version
        init.package_version = PACKAGE_VERSION
        caps = init.capabilities
        caps.baseRLCapabilities = True
        caps.concatenatedPngObservations = True
        caps.compressedChannelMapping = True
        caps.hybridActions = True
        caps.trainingAnalytics = True
        caps.variableLengthObservation = True
        caps.multiAgentGroups = True
        return message

    def _agents_message(self, *groups: tuple[np.ndarray, np.ndarray, bool]) -> bytes:
        """A message with one AgentInfoProto per arm for each ``(obs, reward, done)`` group,
        as its bytes (:mod:`unity_env.wire.encode`: protobuf's encoding, without its objects);
        the first message with agents also says what they are."""
        brain = b""
        if not self.sent_brain:
            init = UnityRLInitializationOutputProto()
            spec = init.brain_parameters.add(brain_name=BEHAVIOR_NAME, is_training=True)
            spec.action_spec.num_continuous_actions = ACT_DIM
            brain, self.sent_brain = init.SerializeToString(), True
        return encode.api1_agents(BEHAVIOR_NAME, groups, self.ids, self.sensor_name, brain)

    # -- the simulation --------------------------------------------------------------------

    def _parameter_values(self) -> dict[str, float]:
        return dict(self.parameters.values)

    def _step(self, rl_input) -> list[tuple[np.ndarray, np.ndarray, bool]]:
        actions = np.zeros((len(self.ids), ACT_DIM), dtype=np.float32)
        received = rl_input.agent_actions[BEHAVIOR_NAME].value
        if received:  # in the order of the infos sent; continuous_actions, field 6, packed
            at_once = encode.floats_after(self.received, b"\x32" + encode.varint(4 * ACT_DIM),
                                          len(received), ACT_DIM)  # fmt: skip
            actions[: len(received)] = (
                np.array([list(a.continuous_actions) for a in received], dtype=np.float32)
                if at_once is None else at_once
            )  # fmt: skip
        step = self.env.step(actions)
        self.obs = step.obs
        if not step.truncated.any():
            return [(step.obs, step.reward, False)]
        # Max step: each arm's terminal step, and (as Unity restarts the agents at once) the
        # first decision of its next episode, in the same message.
        return [(step.obs, step.reward, True), self._reset()]
