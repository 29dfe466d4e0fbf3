"""Starting a player and learning what it speaks: the build launched with the port in the flag of
each protocol it may speak, its first message read, its version checked, and the environment of
its protocol made over the port (:class:`~unity_env.trainer_side.api1.ReacherUnityEnvironment` for
communication API 1.x, :class:`~unity_env.trainer_side.api4.Api4Environment` for ML-Agents 0.4).
Whatever fails on the way, the port is closed and the player ended before the error is raised.
"""

from __future__ import annotations

import logging
import os
import re
import shutil
import subprocess
import tempfile
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from mlagents_envs import env_utils
from mlagents_envs.exception import (
    UnityCommunicatorStoppedException,
    UnityEnvironmentException,
    UnityTimeOutException,
)

from unity_env.errors import IncompatibleBuild, NoConnection, PortTaken, UnityBuildError
from unity_env.trainer_side.api1 import ReacherUnityEnvironment
from unity_env.trainer_side.api4 import Api4Environment
from unity_env.trainer_side.port import API1, API4, FirstMessage, PlayerPort, shown_address
from unity_env.wire import api4

CLOSE_WAIT = 5  # seconds a closed player gets to exit before it is killed
PROTOCOLS = ("auto", API1, API4)
SPOKEN = (
    "this trainer speaks API-4 (ML-Agents 0.4 players, such as the 2018 Udacity Reacher) and "
    "communication API 1.x (players built with ML-Agents Release 1 or later: the Unity package "
    "com.unity.ml-agents 1.0 to 4.x)"
)

Player = ReacherUnityEnvironment | Api4Environment


def check_build(file_name: str | os.PathLike) -> Path:
    """The build's path, or a clear error before anything is launched."""
    path = Path(file_name)
    if not path.exists():
        raise UnityBuildError(f"Unity build not found: {path} (pass the path of Reacher.x86_64)")
    if path.is_dir():
        raise UnityBuildError(f"{path} is a folder; pass the build's executable inside it")
    if not os.access(path, os.X_OK):
        raise UnityBuildError(f"{path} is not executable; make it so with: chmod +x {path}")
    data = path.with_name(f"{path.stem}_Data")
    if _is_program(path) and not data.is_dir():  # a Unity player; a script needs none
        raise UnityBuildError(
            f"{data.name}/ is not beside {path}: a Unity player reads its scene from there. "
            "Unzip the whole build and keep its files together (Reacher_Linux.zip holds "
            "Reacher.x86_64 and Reacher_Data/)"
        )
    return path


class PlayerFiles:
    """Where a player's files go: its log, ``Player-<worker_id>.log`` in ``log_folder``, and
    its working directory, ``Player-<worker_id>/`` there (a 0.4 player writes
    ``unity-environment.log`` in it), so that nothing lands in the folder the trainer was run
    from and two players of a run never share a file. Without a log folder: no log, and a
    temporary working directory, removed by :meth:`close`."""

    def __init__(self, log_folder: Path | None) -> None:
        self.log_folder = log_folder
        self._temporary: Path | None = None

    def working_dir(self, worker_id: int) -> Path:
        if self.log_folder is not None:
            return self.log_folder / f"Player-{worker_id}"
        if self._temporary is None:
            self._temporary = Path(tempfile.mkdtemp(prefix="reacher-player-"))
        return self._temporary

    def log_path(self, worker_id: int) -> Path | None:
        return None if self.log_folder is None else self.log_folder / f"Player-{worker_id}.log"

    def close(self) -> None:
        if self._temporary is not None:
            shutil.rmtree(self._temporary, ignore_errors=True)
            self._temporary = None


def _is_program(path: Path) -> bool:
    """Whether ``path`` is a compiled Linux program (an ELF file), as a Unity player is."""
    try:
        with path.open("rb") as file:
            return file.read(4) == b"\x7fELF"
    except OSError:
        return False


def compatible(first: FirstMessage) -> bool:
    """Whether this trainer speaks the version the player reports: "API-4" by ML-Agents 0.4's
    service, any 1.x by the current one (mlagents-envs 0.28's rule for major versions above 0;
    a minor version only adds optional capabilities)."""
    if first.protocol == API4:
        return first.version == api4.VERSION
    return re.fullmatch(r"1\.\d+\.\d+", first.version) is not None


def player_args(port: int, no_graphics: bool, log_path: Path | None) -> list[str]:
    """The build's command line: the port in the flag of each protocol it may speak (a Unity
    player ignores flags it does not know): ``--mlagents-port`` (API 1.x), ``--port`` (0.4).
    Both are passed whatever ``env.unity.protocol`` asks for, so that a player of the other
    protocol still connects and is named (rather than waiting on its default port)."""
    args = ["-nographics", "-batchmode"] if no_graphics else []
    args += ["--mlagents-port", str(port), "--port", str(port)]
    if log_path is not None:
        args += ["-logFile", str(log_path)]
    return args


def launch(file_name: str, args: list[str], cwd: Path) -> subprocess.Popen:
    """Start the build as ``mlagents_envs.env_utils.launch_executable`` does (its path
    resolution, a session of its own, its output discarded unless mlagents-envs logs at DEBUG),
    but in the working directory ``cwd``, which that function does not take: a player writes
    there (an ML-Agents 0.4 player its ``unity-environment.log``), and each player of a run has
    its own, never the folder the user ran the trainer from."""
    launch_string = env_utils.validate_environment_path(file_name)
    if launch_string is None:
        raise UnityEnvironmentException(
            f"Couldn't launch the {file_name} environment. Provided filename does not match "
            "any environments."
        )
    cwd.mkdir(parents=True, exist_ok=True)
    output = subprocess.DEVNULL if env_utils.logger.level > logging.DEBUG else None
    try:
        return subprocess.Popen([os.path.abspath(launch_string), *args], cwd=cwd,
                                start_new_session=True, stdout=output, stderr=output)  # fmt: skip
    except PermissionError as error:
        raise UnityEnvironmentException(
            f"Error when trying to launch environment - make sure permissions are set "
            f'correctly. For example "chmod -R 755 {launch_string}"'
        ) from error


def connect(
    name: str,
    port: PlayerPort,
    file_name: str | None,
    protocol: str,
    *,
    no_graphics: bool,
    log_path: Path | None,
    cwd: Path | None,
    connect_wait: float,
    timeout_wait: float,
    seed: int,
    time_scale: float,
    engine_settings: Mapping[str, int | None],
) -> tuple[Player, FirstMessage]:
    """Launch the build ``file_name`` (``None``: wait for the Editor) in the working directory
    ``cwd`` to connect to ``port``; the environment of the protocol it speaks, and its first
    message. ``name`` is how errors name the player."""
    process = None
    try:
        if file_name is not None:
            assert cwd is not None, "a build needs a working directory"
            if log_path is not None:
                log_path.parent.mkdir(parents=True, exist_ok=True)
            args = player_args(port.port, no_graphics, log_path)
            process = launch(file_name, args, cwd)
        first = port.first_message(connect_wait, _poller(process))
        check_version(name, first, protocol)
        if first.protocol == API4:
            env: Player = Api4Environment(port, first.message, process, timeout_wait, seed)
        else:
            env = ReacherUnityEnvironment(port, first.message, process, timeout_wait, seed,
                                          time_scale, engine_settings)  # fmt: skip
        return env, first
    except BaseException as error:
        connected = port.protocol is not None
        port.close()  # a player that connected is told to quit
        stop(process, grace=CLOSE_WAIT if connected else 0)
        if isinstance(error, UnityTimeOutException):
            raise NoConnection(_not_connected(name, port, file_name, connect_wait, log_path)
                               ) from None  # fmt: skip
        if isinstance(error, UnityEnvironmentException | UnityCommunicatorStoppedException):
            where = f"; its log: {log_path}" if log_path is not None else ""
            raise UnityBuildError(f"could not start {name}: {error}{where}") from None
        raise


def _not_connected(
    name: str, port: PlayerPort, file_name: str | None, waited: float, log_path: Path | None
) -> str:
    if file_name is None:
        return (
            f"the Unity Editor did not connect to {shown_address(port.bind, port.port)} within "
            f"{waited:g} s: open the Reacher scene, press Play, and run the command again "
            "(--timeout-wait gives it longer)"
        )
    where = f"; its log: {log_path}" if log_path else ""
    return f"{name} did not connect within {waited:g} s{where}"


def describe(name: str, first: FirstMessage, env: Player) -> dict[str, Any]:
    """What the run's records say of the player it spoke to (``name``)."""
    about: dict[str, Any] = {"player": name, "protocol": first.protocol, "version": first.version}
    if isinstance(env, Api4Environment):
        about["academy"] = env.academy_name
        about["reset_parameters"] = dict(env.reset_parameters)
        about["message"] = (
            f"{name} speaks ML-Agents 0.4 (API-4), academy {env.academy_name!r}; it runs at the "
            "time scale and quality of its own Training Configuration (0.4 takes no engine "
            "settings from the trainer: env.unity.time_scale is not sent)"
        )
    else:
        package = first.message.unity_output.rl_initialization_output.package_version
        about["package_version"] = package
        about["message"] = (
            f"{name} speaks communication API {first.version} (com.unity.ml-agents {package})"
        )
    return about


def started(about: dict[str, Any], env: Player, params: dict[str, float]) -> dict[str, Any]:
    """:func:`describe`'s record once the player has reset for its first episode: with the
    environment parameters its episodes play under, and how a 0.4 player was given them."""
    about = {**about, "env_params": params}
    if isinstance(env, Api4Environment) and env.resets > 1:
        about["message"] += (
            "; a 0.4 player applies none of the parameters of its start-up RESET, so a second "
            "one set them before the first episode"
        )
    return about


class BuildSpec(NamedTuple):
    """What a build is: its one behavior, the sizes of its arms' observations and actions, and
    its arms' agent ids in order."""

    behavior: str
    obs_dim: int
    act_dim: int
    ids: list[int]

    @property
    def text(self) -> str:
        return (f"behavior {self.behavior!r}, {len(self.ids)} arms, {self.obs_dim} observations "
                f"and {self.act_dim} actions each")  # fmt: skip


def read_spec(name: str, env: Player) -> BuildSpec:
    """The build's spec, read after its first reset (a behavior is known by its first agents),
    or a :class:`UnityBuildError` for what the Reacher learner cannot train on."""
    specs = dict(env.behavior_specs)
    if not specs:
        raise UnityBuildError(
            f"{name} has no agents (it sent no behavior): is the Reacher scene's agent enabled?"
        )
    if len(specs) != 1:
        raise UnityBuildError(
            f"the build has {len(specs)} behaviors ({', '.join(specs) or 'none'}); "
            "the Reacher has exactly one"
        )
    behavior, spec = next(iter(specs.items()))
    if spec.action_spec.continuous_size == 0 or spec.action_spec.discrete_size:
        raise UnityBuildError(
            f"behavior {behavior!r} has {spec.action_spec.continuous_size} continuous and "
            f"{spec.action_spec.discrete_size} discrete actions; the learner needs continuous "
            "actions only"
        )
    obs_dim = int(sum(np.prod(o.shape) for o in spec.observation_specs))
    decision, _ = env.get_steps(behavior)
    ids = sorted(int(i) for i in decision.agent_id)
    if not ids:
        raise UnityBuildError(
            f"{name} has no agents for its behavior {behavior!r}: is the Reacher scene's agent "
            "enabled?"
        )
    return BuildSpec(behavior, obs_dim, spec.action_spec.continuous_size, ids)


def check_version(name: str, first: FirstMessage, protocol: str) -> None:
    """An :class:`IncompatibleBuild` for a version this trainer does not speak, or for a
    protocol other than the one asked for."""
    if not compatible(first):
        raise IncompatibleBuild(
            f"{name} reports ML-Agents communication version {first.version!r}; {SPOKEN}. "
            "Build the scene with com.unity.ml-agents 1.0 or later (ML-Agents Release 1 or any "
            "later release), or train on the Udacity Reacher"
        )
    if protocol not in ("auto", first.protocol):
        spoken = (
            "ML-Agents 0.4 (API-4)"
            if first.protocol == API4
            else f"communication API {first.version}"
        )
        raise IncompatibleBuild(
            f"{name} speaks {spoken}, but env.unity.protocol is {protocol}: set it to auto "
            f"(the default) or {first.protocol}"
        )


def _poller(process: subprocess.Popen | None) -> Callable[[], None] | None:
    """A check, while waiting for the player's first message, that its process still runs."""
    if process is None:
        return None

    def poll() -> None:
        if process.poll() is not None:
            raise UnityEnvironmentException(
                f"it exited with code {process.returncode} before it connected"
            )

    return poll


def stop(process: subprocess.Popen | None, grace: float) -> None:
    """End a player the trainer launched: it gets ``grace`` seconds to quit (one that connected
    was told to), then is killed."""
    if process is None:
        return
    try:
        process.wait(timeout=grace)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait()


PORT_WAIT = 10  # seconds a restart waits for its port, taken meanwhile, before moving
MOVES = 20  # worker ids a restart tries after its own


def launch_on_a_free_port(
    launch: Callable[[int], None], base_port: int, worker_id: int
) -> tuple[int, str | None]:
    """``launch(worker_id)``; if another process took its port, wait up to :data:`PORT_WAIT`
    seconds for it, then move to the next free worker id (of :data:`MOVES`): the worker id
    launched, and a note that says it moved (None when it did not)."""
    deadline = time.monotonic() + PORT_WAIT
    while True:
        try:
            launch(worker_id)
            return worker_id, None
        except PortTaken:
            if time.monotonic() > deadline:
                break
            time.sleep(0.5)
    taken = base_port + worker_id
    for moved in range(worker_id + 1, worker_id + 1 + MOVES):
        try:
            launch(moved)
        except PortTaken:
            continue
        return moved, (
            f"port {taken} was taken by another process while the build was down; moved "
            f"to worker id {moved} (port {base_port + moved})"
        )
    raise PortTaken(
        f"ports {taken}-{base_port + worker_id + MOVES} are all taken; the build cannot "
        "be restarted (pass another --base-port and --resume)"
    )
