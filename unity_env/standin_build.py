"""A stand-in Unity build: a program that the trainer launches as a build and that speaks the
ML-Agents wire protocol as a Unity player does, backed by the MuJoCo stand-in. With it, the whole
Unity path (launch, handshake, side channels, steps, close, crash) runs for real without a Unity
build.

    reacher-standin-build --install builds/standin       # lays down builds/standin/Reacher.x86_64
    reacher-train --unity-binary builds/standin/Reacher.x86_64

As a Unity player, it is the gRPC client: it connects to the trainer's port and calls
``Exchange`` with each of its messages, the answer being Python's next command. It speaks
communication API 1.5.0 (a current ML-Agents player, port from ``--mlagents-port``; see
``shared/reference/unity-reacher.md`` section 3), or with ``--protocol api4`` ML-Agents 0.4's
API-4 as the 2018 Udacity Reacher does (port from ``--port``, 5005 by default; brain
``ReacherBrain``, reset parameters ``goal_size`` and ``goal_speed``). Episodes end by max step;
like a current build, every arm then starts its next episode at once, its terminal and first
decision in one message; like a 0.4 build, each arm resets before it reports, so its ``done``
message carries the next episode's first observation (0.4's ``Agent.ResetIfDone`` runs before
``SendInfo``).

With ``--editor`` it plays the Unity Editor instead of a build: started by hand after the
trainer, on port 5004 unless told otherwise (an ML-Agents 0.4 Editor: 5005, as a 0.4 build);
Ctrl-C or SIGTERM is the Stop button (it tells the trainer with status 400, as the Editor's
Academy does, and exits).
"""

from __future__ import annotations

import argparse
import logging
import os
import shlex
import signal
import stat
import sys
import uuid
from collections.abc import Sequence
from pathlib import Path
from typing import ClassVar

import grpc
import numpy as np
from mlagents_envs.communicator_objects.command_pb2 import QUIT, RESET, STEP
from mlagents_envs.communicator_objects.observation_pb2 import NONE, ObservationProto
from mlagents_envs.communicator_objects.unity_message_pb2 import UnityMessageProto
from mlagents_envs.side_channel import IncomingMessage, SideChannel
from mlagents_envs.side_channel.side_channel_manager import SideChannelManager

from unity_env.spec import ACT_DIM, BEHAVIOR_NAME, MAX_DECISIONS, EnvParams
from unity_env.standin import StandinReacher

COMMUNICATION_VERSION = "1.5.0"

PACKAGE_VERSION = "2.0.1"  # the com.unity.ml-agents version a Reacher build of that API reports
ENGINE_CHANNEL = uuid.UUID("e951342c-4f7e-11ea-b238-784f4387d1f7")
PARAMETERS_CHANNEL = uuid.UUID("534c891e-810f-11ea-a9d0-822485860400")
ANALYTICS_CHANNEL = uuid.UUID("b664a4a9-d86f-5a5f-95cb-e8353a7e8356")

log = logging.getLogger("reacher-standin-build")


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


class StopPressed(Exception):
    """The Editor's Stop button (Ctrl-C or SIGTERM to ``--editor``)."""


class StandinPlayer:
    """The player loop of a current ML-Agents player (communication API 1.x): handshake, then
    one ``Exchange`` per step until Python closes.

    Args:
        port: the trainer's port.
        num_arms: arms in the scene.
        version: the communication version it reports (another one tests the trainer's answer).
    """

    METHOD = "/communicator_objects.UnityToExternalProto/Exchange"
    Message = UnityMessageProto
    DECISIONS = MAX_DECISIONS  # an episode's

    def __init__(self, port: int, num_arms: int, version: str | None = None) -> None:
        self.port = port
        self.version = version or COMMUNICATION_VERSION
        self.env = StandinReacher(num_arms, max_decisions=self.DECISIONS)
        self.engine = EngineConfigurationReceiver()
        self.parameters = EnvironmentParametersReceiver()
        self.channels = SideChannelManager([self.engine, self.parameters, AnalyticsReceiver()])
        self.ids = list(range(num_arms))
        self.obs = np.zeros((num_arms, self.env.obs_dim), dtype=np.float32)
        self.seed: int | None = None
        self.sent_brain = False
        # what every arm's observation carries besides its floats (a vector sensor)
        self.observation_header = ObservationProto(
            shape=[self.env.obs_dim],
            compression_type=NONE,
            dimension_properties=[1],  # DimensionProperty.NONE
            observation_type=0,  # ObservationType.DEFAULT
            name=f"VectorSensor_size{self.env.obs_dim}",
        )

    def run(self, connect_timeout: float = 30.0) -> int:
        channel = grpc.insecure_channel(f"localhost:{self.port}")
        try:
            grpc.channel_ready_future(channel).result(timeout=connect_timeout)
        except grpc.FutureTimeoutError:
            log.error("no trainer listening on localhost:%d", self.port)
            return 1
        log.info("connected to localhost:%d", self.port)
        exchange = channel.unary_unary(
            self.METHOD,
            request_serializer=self.Message.SerializeToString,
            response_deserializer=self.Message.FromString,
        )
        try:
            reply = exchange(self._initialization_message())
            self._initialized(reply.unity_input)
            message = self.Message()
            message.header.status = 200  # the second, empty message of the handshake
            while True:
                try:
                    reply = exchange(message)
                except grpc.RpcError as error:
                    log.info("trainer went away (%s); exiting", error.code())
                    return 0
                if reply.header.status != 200:
                    log.info("trainer closed the connection (status %d)", reply.header.status)
                    return 0
                message = self._answer(reply.unity_input)
                if message is None:
                    return 0
        except StopPressed:
            log.info("Stop pressed: telling the trainer (status 400)")
            goodbye = self.Message()
            goodbye.header.status = 400  # what the Editor's Academy sends as Play mode ends
            try:
                exchange(goodbye, timeout=5.0)
            except grpc.RpcError:
                pass
            return 0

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

    def _agents_message(self, *groups: tuple[np.ndarray, np.ndarray, bool]) -> UnityMessageProto:
        """A message with one AgentInfoProto per arm for each ``(obs, reward, done)`` group."""
        message = UnityMessageProto()
        message.header.status = 200
        output = message.unity_output
        infos = output.rl_output.agentInfos[BEHAVIOR_NAME].value
        for obs, reward, done in groups:
            rows, rewards = obs.tolist(), reward.tolist()  # one conversion, not one per arm
            for arm, agent_id in enumerate(self.ids):
                info = infos.add(reward=rewards[arm], done=done, max_step_reached=done, id=agent_id)
                observation = info.observations.add()
                observation.CopyFrom(self.observation_header)
                observation.float_data.data.extend(rows[arm])
        if not self.sent_brain:  # the first message with agents says what they are
            brain = output.rl_initialization_output.brain_parameters.add()
            brain.brain_name = BEHAVIOR_NAME
            brain.is_training = True
            brain.action_spec.num_continuous_actions = ACT_DIM
            self.sent_brain = True
        return message

    # -- the simulation --------------------------------------------------------------------

    def _reset(self) -> tuple[np.ndarray, np.ndarray, bool]:
        """OnEpisodeBegin for every arm: the environment parameters are read now."""
        seed, self.seed = self.seed, None  # the trainer's seed seeds the first episode only
        self.obs = self.env.reset(seed=seed, options=self._parameter_values())
        return self.obs, np.zeros(len(self.ids), dtype=np.float32), False

    def _parameter_values(self) -> dict[str, float]:
        return dict(self.parameters.values)

    def _step(self, rl_input) -> list[tuple[np.ndarray, np.ndarray, bool]]:
        actions = np.zeros((len(self.ids), ACT_DIM), dtype=np.float32)
        received = [list(a.continuous_actions) for a in rl_input.agent_actions[BEHAVIOR_NAME].value]
        if received:  # in the order of the infos sent
            actions[: len(received)] = np.array(received, dtype=np.float32)
        step = self.env.step(actions)
        self.obs = step.obs
        if not step.truncated.any():
            return [(step.obs, step.reward, False)]
        # Max step: each arm's terminal step, and (as Unity restarts the agents at once) the
        # first decision of its next episode, in the same message.
        return [(step.obs, step.reward, True), self._reset()]


def install(directory: Path, protocol: str = "api1", num_arms: int = 20) -> Path:
    """Lay down an executable ``Reacher.x86_64`` in ``directory`` that starts this build,
    speaking ``protocol`` (``api4``: as the 2018 Udacity build, an ML-Agents 0.4 player), with
    ``num_arms`` arms (the Udacity builds: 20, or 1)."""
    directory.mkdir(parents=True, exist_ok=True)
    target = directory / "Reacher.x86_64"
    speaks = " --protocol api4" if protocol == "api4" else ""
    if num_arms != 20:
        speaks += f" --num-arms {num_arms}"
    target.write_text(
        "#!/bin/sh\n"
        "# The reacher-agent stand-in build: launch it as a Unity Reacher build.\n"
        f'exec {shlex.quote(sys.executable)} -m unity_env.standin_build{speaks} "$@"\n'
    )
    target.chmod(target.stat().st_mode | stat.S_IXUSR | stat.S_IXGRP | stat.S_IXOTH)
    return target


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        prog="reacher-standin-build",
        description="A stand-in Unity Reacher build (MuJoCo physics, the ML-Agents protocol).",
    )
    parser.add_argument("--mlagents-port", type=int, help="the trainer's port (Unity's flag)")
    parser.add_argument("--port", type=int, help="the trainer's port (ML-Agents 0.4's flag)")
    parser.add_argument(
        "--protocol",
        choices=["api1", "api4"],
        default="api1",
        help="speak communication API 1.5.0 (a current player, the default) or ML-Agents "
        "0.4's API-4 (the Udacity Reacher)",
    )
    parser.add_argument(
        "--report-version",
        metavar="VERSION",
        help="the version to report (1.5.0 or API-4 by default): how the trainer answers a "
        "player of another ML-Agents",
    )
    parser.add_argument(
        "--editor",
        action="store_true",
        help="play the Unity Editor: started by hand after the trainer (port 5004 unless "
        "given); Ctrl-C or SIGTERM presses Stop",
    )
    parser.add_argument("-logFile", "-logfile", dest="log_file", help="where to write the log")
    parser.add_argument("-nographics", action="store_true", help="accepted; always headless")
    parser.add_argument("-batchmode", action="store_true", help="accepted; always batch")
    parser.add_argument("--num-arms", type=int, default=20, help="arms in the scene (20)")
    parser.add_argument(
        "--install",
        type=Path,
        metavar="DIR",
        help="write DIR/Reacher.x86_64, an executable that starts this build (with --protocol "
        "api4, as an ML-Agents 0.4 player)",
    )
    # A Unity player ignores command-line arguments it does not know; so does this one.
    args, unknown = parser.parse_known_args(argv)
    args.unknown = unknown
    return args


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(argv)
    if args.install is not None:
        print(install(args.install, args.protocol, args.num_arms))
        return 0
    port = args.port if args.protocol == "api4" else args.mlagents_port
    if port is None and args.protocol == "api4":
        port = 5005  # a 0.4 player's default, the Editor's too (CommunicatorParameters.port)
    elif port is None and args.editor:
        port = 5004  # the Editor's training port (ML-Agents' Academy.k_EditorTrainingPort)
    elif port is None:
        print("error: --mlagents-port is required (UnityEnvironment passes it)", file=sys.stderr)
        return 2
    handlers: list[logging.Handler] = [logging.StreamHandler(sys.stderr)]
    if args.log_file:
        Path(args.log_file).parent.mkdir(parents=True, exist_ok=True)
        handlers = [logging.FileHandler(args.log_file)]
    logging.basicConfig(level=logging.INFO, handlers=handlers,
                        format="%(asctime)s %(name)s: %(message)s")  # fmt: skip
    log.info("reacher stand-in build, pid %d, args %s", os.getpid(), sys.argv[1:])
    if args.unknown:
        log.info("ignored arguments: %s", args.unknown)
    if args.editor:
        for stop in (signal.SIGINT, signal.SIGTERM):
            signal.signal(stop, _press_stop)
    if args.protocol == "api4":
        from unity_env.api4.player import Api4Player as player
    else:
        player = StandinPlayer
    return player(port, args.num_arms, args.report_version).run()


def _press_stop(signum, frame) -> None:
    raise StopPressed()


def entry() -> None:
    sys.exit(main())


if __name__ == "__main__":
    # run as the imported module, whose classes unity_env.api4.player builds on (as __main__
    # they would be a second copy, and its StopPressed another class)
    from unity_env import standin_build

    standin_build.entry()
