"""Unity builds and the Unity Editor, behind the same batched interface
(:class:`unity_env.arms.ArmsEnv`) and PettingZoo interface as the stand-in: players of ML-Agents
Release 1 and later through ``mlagents_envs.UnityEnvironment`` (:mod:`.api1`), ML-Agents 0.4
players (the Udacity Reacher) through :mod:`.api4`, whichever the player speaks.

The build decides the arm count and sizes; arms are kept in the order of their agent ids. An arm
that ends and restarts in one message (a current build at max step) reports its terminal step;
its new episode's first observation starts the next :meth:`UnityReacher.reset`, with no RESET.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
from mlagents_envs.exception import (
    UnityCommunicatorStoppedException,
    UnityEnvironmentException,
    UnityTimeOutException,
)

from unity_env.arms import ArmStep, check_actions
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
    launch_on_a_free_port,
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
    open_editor_port,
    open_port,
)
from unity_env.trainer_side.steps import AgentInfos, arm_step, deciding_only

PLAY_AGAIN = "press Play in the Unity Editor again, then run the same command with --resume"


class UnityReacher:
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
        self.step_async(actions)
        return self.step_wait()

    def step_async(self, actions: np.ndarray) -> None:
        """Send the decision's actions ``[n_arms, act_dim]``: the build steps from now on, while
        the caller goes on; :meth:`step_wait` reads its answer."""
        if self._done.all():
            raise RuntimeError("the episode is over (or never started): call reset() first")
        actions = check_actions(actions, self.agent_ids, self.act_dim)
        last = self._last  # the agents the build listed last: the actions go by their order
        rows = self._rows(last.ids)
        per_info = actions[rows].astype(np.float32)
        if self.about.get("protocol") == API4:
            per_info[last.done] = 0.0  # 0.4 takes an action for every agent listed
        else:
            per_info = per_info[~last.done]  # API 1.x: one for each deciding agent
        self._decision += 1
        self._call(lambda: self._env.send_actions(self.behavior_name, per_info))

    def step_wait(self) -> ArmStep:
        """The step :meth:`step_async` began."""
        infos = self._last = self._call(
            lambda: self._env.receive_step(self.behavior_name, self.obs_dim)
        )
        rows = self._rows(infos.ids)
        step, seen = arm_step(infos, rows, self.num_arms, self.obs_dim)
        n = self.num_arms
        if not seen.all():
            missing = [self.agent_ids[i] for i in np.flatnonzero(~seen)]
            what = "no agents" if len(missing) == n else f"no step for agent {missing[0]!r}"
            raise NoAgents(
                f"{self.name} sent {what} (behavior {self.behavior_name!r}) at decision "
                f"{self._decision} of its episode"
            )
        ended = step.terminated | step.truncated
        if ended.any():
            if not ended.all():
                raise EnvironmentFault(
                    f"{self.name}: its arms ended their episodes at different steps (decision "
                    f"{self._decision}); this adapter expects the Reacher's episodes, which all "
                    "arms start and end together: train on a build of the Reacher scene"
                )
            self._done[:] = True
            # Unity restarted them at once: their next episode's first observations
            deciding = ~infos.done
            if deciding.sum() == n and len(np.unique(rows[deciding])) == n:
                self._next_obs = np.zeros((n, self.obs_dim), dtype=np.float32)
                self._next_obs[rows[deciding]] = infos.obs[deciding]
                self._last = deciding_only(infos)
        return step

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
        process took the port meanwhile, wait for it a while, then move to the next free
        worker id (:func:`~unity_env.trainer_side.launch.launch_on_a_free_port`); the returned
        note says so (None when nothing moved). The Editor is never relaunched: that raises
        :class:`EditorStopped`."""
        if self.editor:
            raise EditorStopped(f"{self.name} cannot be started again by the trainer; "
                                f"{PLAY_AGAIN}")  # fmt: skip
        if self._env is not None:
            with contextlib.suppress(Exception):  # what is left of it
                self._env.shut_down(0)
        self._env = None
        self._params_to_send = self.params.as_dict()

        def launch_at(worker_id: int) -> None:
            self.worker_id = worker_id
            self._launch()

        self.worker_id, note = launch_on_a_free_port(launch_at, self.base_port, self.worker_id)
        return note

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
        self._ids = np.array(spec.ids, dtype=np.int64)  # sorted: an arm's row is its index
        self._rows_of: tuple[np.ndarray | None, np.ndarray] = (None, self._ids)
        self.agent_ids = tuple(f"{self.behavior_name}?agent_id={i}" for i in spec.ids)

    def _rows(self, agent_ids: np.ndarray) -> np.ndarray:
        """The arm row of each agent id (the ids are kept sorted: one search for all); the
        same ids as the last call's (its array, as a step's two halves ask) are not searched."""
        if agent_ids is self._rows_of[0]:
            return self._rows_of[1]
        rows = np.searchsorted(self._ids, agent_ids)
        known = (rows < len(self._ids)) & (self._ids[np.minimum(rows, len(self._ids) - 1)]
                                           == agent_ids)  # fmt: skip
        if not known.all():
            unknown = int(np.asarray(agent_ids)[np.flatnonzero(~known)[0]])
            raise UnityBuildError(f"the build sent an unknown agent id {unknown}")
        self._rows_of = (agent_ids, rows)
        return rows

    def _decision_obs(self, require_all: bool) -> np.ndarray | None:
        """After a reset: every arm's first observation (None if not all arms decide), and
        the agents the build listed (what the next actions go by)."""
        decision, _ = self._env.get_steps(self.behavior_name)
        if len(decision) != self.num_arms:
            if require_all:
                raise UnityBuildError(
                    f"expected a decision from all {self.num_arms} arms, got {len(decision)}"
                )
            return None
        flat = np.concatenate([o.reshape(len(o), -1) for o in decision.obs], axis=1)
        no = np.zeros(len(decision), bool)
        self._last = AgentInfos(np.asarray(decision.agent_id, np.int64), flat,
                                np.asarray(decision.reward, np.float32), no, no)  # fmt: skip
        obs = np.zeros((self.num_arms, self.obs_dim), dtype=np.float32)
        obs[self._rows(self._last.ids)] = flat
        return obs

    def _send_params(self) -> None:
        try:
            self._env.set_parameters(self._params_to_send)
        except UnknownParameters as unknown:
            raise UnityBuildError(f"{self.name} {unknown}") from None
        self._params_to_send = {}

    def _where(self) -> tuple[str, str]:
        """When the build failed, and where its log is, for messages."""
        return (f"at decision {self._decision} of its episode",
                f" (its log: {self.log_path})" if self.log_path else "")  # fmt: skip

    def _call(self, fn: Callable[[], Any]) -> Any:
        """Call into the build; a dead or silent build becomes :class:`BuildCrashed`, one
        that exited by itself :class:`BuildExited`, NaN or Inf in what it sent
        :class:`BadValues`."""
        try:
            return fn()
        except BadValues as error:
            at, where = self._where()
            if self.editor:
                raise EditorStopped(f"{self.name} sent {error} {at}; {PLAY_AGAIN}"
                                    ) from None  # fmt: skip
            raise BadValues(f"{self.name} sent {error} {at}{where}") from None
        except (UnityCommunicatorStoppedException, UnityEnvironmentException,
                UnityTimeOutException) as error:  # fmt: skip
            at, where = self._where()
            if self.editor:
                raise EditorStopped(
                    f"{self.name} stopped playing {at} (Stop was pressed, or the Editor closed "
                    f"or stopped answering: {error}); {PLAY_AGAIN}"
                ) from None
            process = self._env.process
            if process is not None and process.poll() == 0:
                raise BuildExited(
                    f"{self.name} exited by itself (status 0) {at}: its window was closed, or "
                    f"it quit{where}"
                ) from None
            raise BuildCrashed(f"{self.name} stopped answering: {error}{where}") from None
