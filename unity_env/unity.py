"""Unity builds through ``mlagents_envs.UnityEnvironment`` (its low-level API), behind the same
batched interface (:class:`unity_env.arms.ArmsEnv`) and PettingZoo interface as the stand-in.

The build's behavior spec decides the arm count and the observation and action sizes. Arms are
kept in the order of their agent ids. An arm that ends and restarts in one message (Unity does
that at max step) reports its terminal step; its new episode's first observation is kept for
the next :meth:`UnityReacher.reset`, so no episode is wasted on an extra RESET.
"""

from __future__ import annotations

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
    UnityWorkerInUseException,
)
from mlagents_envs.side_channel.engine_configuration_channel import EngineConfigurationChannel
from mlagents_envs.side_channel.environment_parameters_channel import (
    EnvironmentParametersChannel,
)

from unity_env.arms import (
    ArmStep,
    EnvironmentCrashed,
    EnvironmentFault,
    UnityBuildError,
    check_actions,
)
from unity_env.mlagents_client import LOOPBACK, BadValues, ReacherUnityEnvironment
from unity_env.spec import OBS_DIM, OBS_SCALE, EnvParams

CLOSE_WAIT = 5  # seconds a closed build gets to exit before it is killed
PORT_WAIT = 10  # seconds a restart waits for its port, taken meanwhile, before moving
MOVES = 20  # worker ids a restart tries after its own


class PortTaken(UnityBuildError):
    """The port the trainer listens on for the build is held by another process."""


class BuildCrashed(UnityBuildError, EnvironmentCrashed):
    """The build died or stopped answering in the middle of a run (it can be restarted)."""


class NoAgents(EnvironmentCrashed):
    """The build stopped sending its arms' steps (a scene that reloaded, agents disabled): a
    restart may bring them back."""


class BuildExited(EnvironmentFault):
    """The build exited by itself with status 0 mid-episode: its window was closed, or it quit.
    That is someone's decision, not a crash, so the run does not launch it again; it saves and
    stops."""


class SpecChanged(EnvironmentFault):
    """The build the run relaunched is not the one it trained on (other sizes or behavior)."""


def check_build(file_name: str | os.PathLike) -> Path:
    """The build's path, or a clear error before anything is launched."""
    path = Path(file_name)
    if not path.exists():
        raise UnityBuildError(f"Unity build not found: {path} (pass the path of Reacher.x86_64)")
    if path.is_dir():
        raise UnityBuildError(f"{path} is a folder; pass the build's executable inside it")
    if not os.access(path, os.X_OK):
        raise UnityBuildError(f"{path} is not executable; make it so with: chmod +x {path}")
    return path


class UnityReacher:
    """A Unity Reacher build, as an :class:`ArmsEnv`.

    Args:
        file_name: the build's executable; ``None`` waits for a Unity Editor to press Play.
        worker_id: offset to ``base_port`` (several builds at once).
        base_port: the port the trainer listens on is ``base_port + worker_id``.
        no_graphics: run headless (``-nographics -batchmode``).
        time_scale: Unity's time scale (EngineConfigurationChannel).
        env_params: the build's environment parameters, sent before the first episode.
        timeout_wait: seconds to wait for the build to connect or answer.
        seed: the build's random seed (Unity seeds once, at launch).
        log_folder: where the build's log (``Player-<worker_id>.log``) goes.
        quality_level, width, height: engine settings, for builds with graphics.
        bind: the address the trainer listens on for the build: loopback by default. Any
            other address lets every machine that reaches the port connect as the build.
    """

    def __init__(
        self,
        file_name: str | os.PathLike | None,
        worker_id: int = 0,
        base_port: int = 5005,
        no_graphics: bool = True,
        time_scale: float = 20.0,
        env_params: Mapping[str, float] | None = None,
        timeout_wait: int = 60,
        seed: int = 0,
        log_folder: str | os.PathLike | None = None,
        quality_level: int | None = None,
        width: int | None = None,
        height: int | None = None,
        bind: str = LOOPBACK,
    ) -> None:
        self.file_name = None if file_name is None else str(check_build(file_name))
        self.worker_id = worker_id
        self.base_port = base_port
        self.no_graphics = no_graphics
        self.time_scale = time_scale
        self.params = EnvParams().updated(dict(env_params or {}))
        self._params_to_send = dict(env_params or {})
        self.timeout_wait = timeout_wait
        self.seed = seed
        self.log_folder = None if log_folder is None else Path(log_folder).resolve()
        self.engine_settings = {"quality_level": quality_level, "width": width, "height": height}
        self.bind = bind
        self.launches = 0
        self._decision = 0  # decisions into the episode, for messages
        self._env: ReacherUnityEnvironment | None = None
        self._launch()

    # -- ArmsEnv ---------------------------------------------------------------------------

    @property
    def num_arms(self) -> int:
        return len(self.agent_ids)

    @property
    def name(self) -> str:
        """The build, as messages name it."""
        return f"the build {self.file_name or '(Unity Editor)'} (worker id {self.worker_id})"

    @property
    def log_path(self) -> Path | None:
        if self.log_folder is None:
            return None
        return self.log_folder / f"Player-{self.worker_id}.log"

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
                # mlagents-envs waits timeout_wait (60 s) for the build to exit; a stopped run
                # has Docker's 10 s grace in all, so the build gets a few seconds, then is killed
                self._env._close(timeout=min(CLOSE_WAIT, self.timeout_wait))
            except UnityEnvironmentException:
                pass
            self._env = None

    def restart(self) -> str | None:
        """Close whatever is left of the build and launch it again (after a crash). If another
        process took the port meanwhile, wait up to :data:`PORT_WAIT` seconds for it, then move
        to the next free worker id; the returned note says so (None when nothing moved)."""
        if self._env is not None:
            try:
                self._env._close(0)
            except Exception:
                pass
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

    def _launch(self) -> None:
        port = self.base_port + self.worker_id
        hint = "pass another --base-port (or --worker-id) to use a free one"
        self.engine = EngineConfigurationChannel()
        self.parameters = EnvironmentParametersChannel()
        self.engine.set_configuration_parameters(
            time_scale=self.time_scale, **{k: v for k, v in self.engine_settings.items() if v}
        )
        if self.log_folder is not None:
            self.log_folder.mkdir(parents=True, exist_ok=True)
        try:
            self._env = ReacherUnityEnvironment(
                bind=self.bind,
                file_name=self.file_name,
                worker_id=self.worker_id,
                base_port=self.base_port,
                seed=self.seed + self.launches,
                no_graphics=self.no_graphics,
                timeout_wait=self.timeout_wait,
                side_channels=[self.engine, self.parameters],
                log_folder=None if self.log_folder is None else str(self.log_folder),
            )
        except UnityWorkerInUseException:
            raise PortTaken(
                f"port {port} is taken (another training run, or a Unity Editor?); {hint}"
            ) from None
        except UnityTimeOutException:
            where = f"; its log: {self.log_path}" if self.log_path else ""
            raise UnityBuildError(
                f"the build {self.file_name or '(Unity Editor)'} did not connect within "
                f"{self.timeout_wait} s{where}"
            ) from None
        except UnityEnvironmentException as error:
            raise UnityBuildError(f"could not start the build {self.file_name}: {error}") from None
        self.launches += 1
        self._send_params()
        self._call(self._env.reset)
        self._read_spec()
        self._next_obs = self._decision_obs(require_all=True)
        self._done = np.ones(self.num_arms, dtype=bool)

    def _read_spec(self) -> None:
        specs = dict(self._env.behavior_specs)
        if not specs:  # a behavior is known by its first agents
            raise UnityBuildError(
                f"{self.name} has no agents (it sent no behavior): is the Reacher scene's "
                "agent enabled?"
            )
        if len(specs) != 1:
            raise UnityBuildError(
                f"the build has {len(specs)} behaviors ({', '.join(specs) or 'none'}); "
                "the Reacher has exactly one"
            )
        self.behavior_name, spec = next(iter(specs.items()))
        if spec.action_spec.continuous_size == 0 or spec.action_spec.discrete_size:
            raise UnityBuildError(
                f"behavior {self.behavior_name!r} has {spec.action_spec.continuous_size} "
                f"continuous and {spec.action_spec.discrete_size} discrete actions; "
                "the learner needs continuous actions only"
            )
        self.act_dim = spec.action_spec.continuous_size
        self.obs_dim = int(sum(np.prod(o.shape) for o in spec.observation_specs))
        stack, rest = divmod(self.obs_dim, OBS_DIM)
        self.obs_scale = np.tile(OBS_SCALE, stack) if rest == 0 else np.ones(self.obs_dim)
        decision, _ = self._env.get_steps(self.behavior_name)
        ids = sorted(int(i) for i in decision.agent_id)
        if not ids:
            raise UnityBuildError(
                f"{self.name} has no agents for its behavior {self.behavior_name!r}: is the "
                "Reacher scene's agent enabled?"
            )
        spec_now = self._spec_text(len(ids))
        if self.launches > 1 and spec_now != self._spec:  # a relaunch: the same build?
            raise SpecChanged(
                f"{self.name} came back as another build: {spec_now}, where the run trained on "
                f"{self._spec}. Put the build the run trained on back at that path (or train a "
                "new run on this one)"
            )
        self._spec = spec_now
        self._agent_ids = ids
        self._row_of = {agent_id: row for row, agent_id in enumerate(ids)}
        self.agent_ids = tuple(f"{self.behavior_name}?agent_id={i}" for i in ids)

    def _spec_text(self, arms: int) -> str:
        return (f"behavior {self.behavior_name!r}, {arms} arms, {self.obs_dim} observations "
                f"and {self.act_dim} actions each")  # fmt: skip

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
        for key, value in self._params_to_send.items():
            self.parameters.set_float_parameter(key, float(value))
        self._params_to_send = {}

    def _call(self, fn) -> None:
        """Call into the build; a dead or silent build becomes :class:`BuildCrashed`, one
        that exited by itself :class:`BuildExited`, NaN or Inf in what it sent
        :class:`BadValues`."""
        where = f" (its log: {self.log_path})" if self.log_path else ""
        try:
            fn()
        except BadValues as error:
            raise BadValues(f"{self.name} sent {error} at decision {self._decision} of its "
                            f"episode{where}") from None  # fmt: skip
        except (UnityCommunicatorStoppedException, UnityEnvironmentException,
                UnityTimeOutException) as error:  # fmt: skip
            process = getattr(self._env, "_process", None)
            if process is not None and process.poll() == 0:
                raise BuildExited(
                    f"{self.name} exited by itself (status 0) at decision {self._decision} "
                    f"of its episode: its window was closed, or it quit{where}"
                ) from None
            raise BuildCrashed(f"{self.name} stopped answering: {error}{where}") from None
