"""Unity builds and the Unity Editor, behind the same batched interface
(:class:`unity_env.arms.ArmsEnv`) and PettingZoo interface as the stand-in: players of ML-Agents
Release 1 and later through ``mlagents_envs.UnityEnvironment`` (its low-level API), ML-Agents
0.4 players (the Udacity Reacher) through :mod:`unity_env.api4`, whichever the player speaks.

The build decides the arm count and sizes; arms are kept in the order of their agent ids. An arm
that ends and restarts in one message (a current build at max step) reports its terminal step;
its new episode's first observation starts the next :meth:`UnityReacher.reset`, with no RESET.
"""

from __future__ import annotations

import contextlib
import os
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from mlagents_envs.base_env import ActionTuple
from mlagents_envs.exception import (
    UnityCommunicatorStoppedException,
    UnityEnvironmentException,
    UnityTimeOutException,
)

from unity_env.arms import ArmStep, StepsAtOnce, check_actions
from unity_env.errors import (
    BadValues,
    BuildCrashed,
    BuildExited,
    EditorStopped,
    EnvironmentFault,
    NoAgents,
    SpecChanged,
    UnityBuildError,
    UnknownParameters,
)
from unity_env.spec import OBS_DIM, OBS_SCALE, EnvParams
from unity_env.trainer_side.launch import (
    CLOSE_WAIT,
    PROTOCOLS,
    Player,
    PlayerFiles,
    check_build,
    connect,
    describe,
    read_spec,
    started,
)
from unity_env.trainer_side.port import (
    ANSWER_WAIT,
    API4,
    BUILD_PORT,
    EDITOR_PORT,
    EDITOR_WAIT,
    LOOPBACK,
    PlayerPort,
    PortTaken,
    open_editor_port,
    open_port,
)

PORT_WAIT = 10  # seconds a restart waits for its port, taken meanwhile, before moving
MOVES = 20  # worker ids a restart tries after its own


class UnityReacher(StepsAtOnce):
    """A Unity Reacher build, or the Unity Editor in Play mode, as an :class:`ArmsEnv`.

    It speaks either protocol a Reacher player may (``protocol``: ``auto``, the player's first
    message decides; ``api1``, communication API 1.x, ML-Agents Release 1 and later, through
    mlagents-envs; ``api4``, ML-Agents 0.4, the 2018 Udacity Reacher, :mod:`unity_env.api4`).

    Args:
        file_name: the build's executable; ``None`` waits for the Unity Editor to press Play.
        worker_id: offset to ``base_port`` (several builds at once; 0 for the Editor).
        base_port: the port the trainer listens on is ``base_port + worker_id``; ``None``:
            5005 for a build, for the Editor 5004 and 5005 (where Editors of ML-Agents Release
            1 and later, and of 0.4, connect).
        no_graphics: run headless (``-nographics -batchmode``).
        time_scale: Unity's time scale (EngineConfigurationChannel; API-4 takes none).
        env_params: the build's environment parameters, sent before the first episode.
        timeout_wait: seconds to wait for the player to connect or answer; ``None``: 60, and
            :data:`EDITOR_WAIT` for the Editor to connect.
        seed: the build's random seed (Unity seeds once, at launch).
        log_folder: where the build's log (``Player-<worker_id>.log``) goes.
        quality_level, width, height: engine settings, for builds with graphics.
        bind: the address the trainer listens on: loopback by default; any other lets every
            machine that reaches the port connect as the build.
        port: the Editor's port, opened (and announced) already, for the first connection.
    """

    def __init__(
        self,
        file_name: str | os.PathLike | None,
        worker_id: int = 0,
        base_port: int | None = None,
        no_graphics: bool = True,
        time_scale: float = 20.0,
        env_params: Mapping[str, float] | None = None,
        timeout_wait: float | None = None,
        seed: int = 0,
        log_folder: str | os.PathLike | None = None,
        quality_level: int | None = None,
        width: int | None = None,
        height: int | None = None,
        bind: str = LOOPBACK,
        protocol: str = "auto",
        port: PlayerPort | None = None,
    ) -> None:
        if protocol not in PROTOCOLS:
            raise ValueError(f"protocol must be one of {', '.join(PROTOCOLS)}, got {protocol!r}")
        self.file_name = None if file_name is None else str(check_build(file_name))
        self.editor = self.file_name is None
        if self.editor and worker_id:
            raise UnityBuildError(
                f"worker id {worker_id}: the Unity Editor connects to its one port only "
                "(worker id 0); pass a build to train on several"
            )
        self.worker_id = worker_id
        self.base_port = base_port if base_port is not None else (
            EDITOR_PORT if self.editor else BUILD_PORT)  # fmt: skip
        # the Editor on no port of the user's: 5004, and 5005 for an ML-Agents 0.4 Editor
        self._editor_default_ports = self.editor and base_port is None
        self.no_graphics = no_graphics
        self.time_scale = time_scale
        self.params = EnvParams().updated(dict(env_params or {}))
        self._params_to_send = dict(env_params or {})
        self.timeout_wait = ANSWER_WAIT if timeout_wait is None else timeout_wait
        self.connect_wait = (
            EDITOR_WAIT if self.editor and timeout_wait is None else self.timeout_wait
        )
        self.seed = seed
        self.log_folder = None if log_folder is None else Path(log_folder).resolve()
        self.engine_settings = {"quality_level": quality_level, "width": width, "height": height}
        self.bind = bind
        self.protocol = protocol
        self.launches = 0
        self.about: dict[str, Any] = {}
        self._decision = 0  # decisions into the episode, for messages
        self._env: Player | None = None
        self._files = PlayerFiles(self.log_folder)
        self._launch(port)

    # -- ArmsEnv ---------------------------------------------------------------------------

    @property
    def num_arms(self) -> int:
        return len(self.agent_ids)

    @property
    def name(self) -> str:
        """The build, as messages name it."""
        if self.editor:
            return f"the Unity Editor (port {self.base_port})"
        return f"the build {self.file_name} (worker id {self.worker_id})"

    @property
    def working_dir(self) -> Path | None:
        """Where the build runs (``None``: the Editor, which runs where it was opened)."""
        return None if self.editor else self._files.working_dir(self.worker_id)

    @property
    def log_path(self) -> Path | None:
        """The build's log (``None``: the Editor, which keeps its own, Editor.log)."""
        return None if self.editor else self._files.log_path(self.worker_id)

    def reset(
        self, seed: int | None = None, options: Mapping[str, Any] | None = None
    ) -> np.ndarray:
        """Start an episode. The build was seeded at launch, so ``seed`` is not used; ``options``
        sets environment parameters, which the build reads as the episode begins."""
        if options:
            known = {k: v for k, v in options.items() if k in EnvParams.names()}
            self.params = self.params.updated(known)
            self._params_to_send.update(known)
            self._next_obs = None  # the already begun episode did not see them: RESET
        if self._next_obs is None or self._params_to_send:
            self._send_params()
            self._call(self._env.reset)
            self._next_obs = self._decision_obs(require_all=True)
        obs, self._next_obs = self._next_obs, None
        self._done = np.zeros(self.num_arms, dtype=bool)
        self._decision = 0
        return obs

    def step(self, actions: np.ndarray) -> ArmStep:
        if self._done.all():
            raise RuntimeError("the episode is over (or never started): call reset() first")
        actions = check_actions(actions, self.agent_ids, self.act_dim)
        decision, _ = self._env.get_steps(self.behavior_name)
        rows = self._rows(decision.agent_id)
        self._env.set_actions(
            self.behavior_name, ActionTuple(continuous=actions[rows].astype(np.float32))
        )
        self._decision += 1
        self._call(self._env.step)
        decision, terminal = self._env.get_steps(self.behavior_name)

        n = self.num_arms
        obs = np.zeros((n, self.obs_dim), dtype=np.float32)
        reward = np.zeros(n, dtype=np.float32)
        terminated = np.zeros(n, dtype=bool)
        truncated = np.zeros(n, dtype=bool)
        seen = np.zeros(n, dtype=bool)
        if len(decision):
            d_rows = self._rows(decision.agent_id)
            obs[d_rows] = self._flat(decision.obs)
            reward[d_rows] = decision.reward
            seen[d_rows] = True
        if len(terminal):  # terminal data wins over a restart in the same message
            t_rows = self._rows(terminal.agent_id)
            obs[t_rows] = self._flat(terminal.obs)
            reward[t_rows] = terminal.reward
            truncated[t_rows] = terminal.interrupted
            terminated[t_rows] = ~terminal.interrupted
            seen[t_rows] = True
        if not seen.all():
            missing = [self.agent_ids[i] for i in np.flatnonzero(~seen)]
            what = "no agents" if len(missing) == n else f"no step for agent {missing[0]!r}"
            raise NoAgents(
                f"{self.name} sent {what} (behavior {self.behavior_name!r}) at decision "
                f"{self._decision} of its episode"
            )
        ended = terminated | truncated
        if ended.any():
            if not ended.all():
                raise EnvironmentFault(
                    f"{self.name}: its arms ended their episodes at different steps (decision "
                    f"{self._decision}); this adapter expects the Reacher's episodes, which all "
                    "arms start and end together: train on a build of the Reacher scene"
                )
            self._done[:] = True
            # Unity restarted them at once: their next episode's first observations
            self._next_obs = self._decision_obs(require_all=False)
        return ArmStep(obs, reward, terminated, truncated)

    def close(self) -> None:
        if self._env is not None:
            try:
                # a few seconds to exit (a stopped run has Docker's 10 s in all), then killed
                self._env.shut_down(min(CLOSE_WAIT, self.timeout_wait))
            except UnityEnvironmentException:
                pass
            self._env = None
        self._files.close()

    def restart(self) -> str | None:
        """Close whatever is left of the build and launch it again (after a crash). If another
        process took the port meanwhile, wait up to :data:`PORT_WAIT` seconds for it, then move
        to the next free worker id; the returned note says so (None when nothing moved). The
        Editor is never relaunched: that raises :class:`EditorStopped`."""
        if self.editor:
            raise EditorStopped(f"{self.name} cannot be started again by the trainer; "
                                f"{self._play_again}")  # fmt: skip
        if self._env is not None:
            with contextlib.suppress(Exception):  # what is left of it
                self._env.shut_down(0)
        self._env = None
        self._params_to_send = self.params.as_dict()
        deadline = time.monotonic() + PORT_WAIT
        while True:
            try:
                self._launch()
                return None
            except PortTaken:
                if time.monotonic() > deadline:
                    break
                time.sleep(0.5)
        taken = self.base_port + self.worker_id
        for worker_id in range(self.worker_id + 1, self.worker_id + 1 + MOVES):
            self.worker_id = worker_id
            try:
                self._launch()
            except PortTaken:
                continue
            return (
                f"port {taken} was taken by another process while the build was down; moved "
                f"to worker id {worker_id} (port {self.base_port + worker_id})"
            )
        raise PortTaken(
            f"ports {taken}-{self.base_port + self.worker_id} are all taken; the build cannot "
            "be restarted (pass another --base-port and --resume)"
        )

    # -- internals -------------------------------------------------------------------------

    def _launch(self, port: PlayerPort | None = None) -> None:
        """Open the port (or take the Editor's, opened already), start the build, and go on
        in the protocol its first message speaks."""
        number = self.base_port + self.worker_id
        if port is None and self.editor:  # says where, and to press Play
            asked = None if self._editor_default_ports else number
            port = open_editor_port(asked, self.bind, self.connect_wait, self.protocol)
        elif port is None:
            port = open_port(number, self.bind)
        self._env, first = connect(
            self.name, port, self.file_name, self.protocol,
            no_graphics=self.no_graphics, log_path=self.log_path, cwd=self.working_dir,
            connect_wait=self.connect_wait, timeout_wait=self.timeout_wait,
            seed=self.seed + self.launches, time_scale=self.time_scale,
            engine_settings=self.engine_settings,
        )  # fmt: skip
        self.launches += 1
        if self._editor_default_ports and first.protocol == API4:
            self.base_port = BUILD_PORT  # a 0.4 Editor connects to 5005
        self.about = describe(self.name, first, self._env)
        try:
            self._send_params()
            self._call(self._env.reset)
            self._read_spec()
            self._next_obs = self._decision_obs(require_all=True)
        except BaseException:  # a build it cannot train on: never left running
            self.close()
            raise
        self.about = started(self.about, self._env, self.params.as_dict())
        self._done = np.ones(self.num_arms, dtype=bool)

    @property
    def _play_again(self) -> str:
        return "press Play in the Unity Editor again, then run the same command with --resume"

    def _read_spec(self) -> None:
        spec = read_spec(self.name, self._env)
        if self.launches > 1 and spec.text != self._spec:  # a relaunch: the same build?
            raise SpecChanged(
                f"{self.name} came back as another build: {spec.text}, where the run trained "
                f"on {self._spec}. Put the build the run trained on back at that path (or train "
                "a new run on this one)"
            )
        self._spec = spec.text
        self.behavior_name, self.obs_dim, self.act_dim = spec.behavior, spec.obs_dim, spec.act_dim
        stack, rest = divmod(self.obs_dim, OBS_DIM)
        self.obs_scale = np.tile(OBS_SCALE, stack) if rest == 0 else np.ones(self.obs_dim)
        self._row_of = {agent_id: row for row, agent_id in enumerate(spec.ids)}
        self.agent_ids = tuple(f"{self.behavior_name}?agent_id={i}" for i in spec.ids)

    def _rows(self, agent_ids: np.ndarray) -> np.ndarray:
        try:
            return np.array([self._row_of[int(i)] for i in agent_ids], dtype=np.int64)
        except KeyError as error:
            raise UnityBuildError(f"the build sent an unknown agent id {error.args[0]}") from None

    def _flat(self, obs_list: list[np.ndarray]) -> np.ndarray:
        return np.concatenate([o.reshape(len(o), -1) for o in obs_list], axis=1)

    def _decision_obs(self, require_all: bool) -> np.ndarray | None:
        decision, _ = self._env.get_steps(self.behavior_name)
        if len(decision) != self.num_arms:
            if require_all:
                raise UnityBuildError(
                    f"expected a decision from all {self.num_arms} arms, got {len(decision)}"
                )
            return None
        obs = np.zeros((self.num_arms, self.obs_dim), dtype=np.float32)
        obs[self._rows(decision.agent_id)] = self._flat(decision.obs)
        return obs

    def _send_params(self) -> None:
        try:
            self._env.set_parameters(self._params_to_send)
        except UnknownParameters as unknown:
            raise UnityBuildError(f"{self.name} {unknown}") from None
        self._params_to_send = {}

    def _call(self, fn) -> None:
        """Call into the build; a dead or silent build becomes :class:`BuildCrashed`, one
        that exited by itself :class:`BuildExited`, NaN or Inf in what it sent
        :class:`BadValues`."""
        where = f" (its log: {self.log_path})" if self.log_path else ""
        at = f"at decision {self._decision} of its episode"
        try:
            fn()
        except BadValues as error:
            if self.editor:
                raise EditorStopped(f"{self.name} sent {error} {at}; {self._play_again}"
                                    ) from None  # fmt: skip
            raise BadValues(f"{self.name} sent {error} {at}{where}") from None
        except (UnityCommunicatorStoppedException, UnityEnvironmentException,
                UnityTimeOutException) as error:  # fmt: skip
            if self.editor:
                raise EditorStopped(
                    f"{self.name} stopped playing {at} (Stop was pressed, or the Editor closed "
                    f"or stopped answering: {error}); {self._play_again}"
                ) from None
            process = self._env.process
            if process is not None and process.poll() == 0:
                raise BuildExited(
                    f"{self.name} exited by itself (status 0) {at}: its window was closed, or "
                    f"it quit{where}"
                ) from None
            raise BuildCrashed(f"{self.name} stopped answering: {error}{where}") from None
