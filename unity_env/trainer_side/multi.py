"""Several environments as one: ``N`` builds (or stand-ins) of ``n`` arms each give the learner
``N x n`` arms, as ``mlagents-learn --num-envs N`` does.

Each environment runs in a process of its own (:class:`InSubprocess`, as ``mlagents-learn``'s
``SubprocessEnvManager`` does): its build's messages are handled there, beside the learner and
the other builds, not under the learner's interpreter lock. :meth:`MultiArmsEnv.step` sends
every environment its actions, then collects every answer, so the builds step at once. A build
that crashes is restarted alone; the others wait.
"""

from __future__ import annotations

import itertools
import multiprocessing
import signal
from collections.abc import Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from multiprocessing.connection import Connection
from typing import Any, Protocol

import numpy as np

from unity_env.arms import ArmsEnv, ArmStep
from unity_env.errors import EnvironmentCrashed, EnvironmentFault, UnityBuildError


def env_seed(seed: int | None, index: int) -> int | None:
    """The seed of environment ``index``: the run's seed for the first (so one environment
    is exactly the single-environment run), one derived from it for the others."""
    if seed is None or index == 0:
        return seed
    return int(np.random.SeedSequence([seed, index]).generate_state(1)[0])


class Worker(Protocol):
    """An environment driven in two halves, so that many can work at once."""

    behavior_name: str
    agent_ids: tuple[str, ...]
    obs_dim: int
    act_dim: int
    obs_scale: np.ndarray

    def send(self, method: str, *args: Any) -> None: ...
    def receive(self) -> Any: ...
    def close(self) -> None: ...


class InProcess:
    """A :class:`Worker` over an environment of this process (tests, simple setups): the call
    runs when its answer is asked for."""

    def __init__(self, env: ArmsEnv) -> None:
        self.env = env
        self.about = dict(getattr(env, "about", {}))
        self.behavior_name, self.agent_ids = env.behavior_name, env.agent_ids
        self.obs_dim, self.act_dim, self.obs_scale = env.obs_dim, env.act_dim, env.obs_scale
        self._pending: tuple[str, tuple] | None = None

    def send(self, method: str, *args: Any) -> None:
        self._pending = (method, args)

    def receive(self) -> Any:
        method, args = self._pending
        self._pending = None
        return getattr(self.env, method)(*args)

    def close(self) -> None:
        self.env.close()


def _serve(connection: Connection, kind: str, kwargs: dict[str, Any]) -> None:
    """The worker process: build the environment, then answer calls until told to close (or
    until the learner's process is gone)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the learner's to handle
    from unity_env import make_env

    try:
        env = make_env(kind, **kwargs).arms
        about = dict(getattr(env, "about", {}))  # what the run's records say of a build
        connection.send(("ok", (env.behavior_name, env.agent_ids, env.obs_dim, env.act_dim,
                                np.asarray(env.obs_scale), about)))  # fmt: skip
    except Exception as error:
        connection.send(("error", error))
        return
    try:
        while True:
            try:
                method, args = connection.recv()
            except EOFError:  # the learner died
                return
            if method == "close":
                return
            try:
                connection.send(("ok", getattr(env, method)(*args)))
            except Exception as error:
                connection.send(("error", error))
    finally:
        env.close()


class InSubprocess:
    """A :class:`Worker` whose environment (``make_env(kind, **kwargs)``) lives in a process of
    its own, started fresh (``spawn``: no threads or gRPC state inherited from the learner)."""

    def __init__(self, kind: str, kwargs: dict[str, Any], name: str = "environment") -> None:
        self.name = name
        context = multiprocessing.get_context("spawn")
        self._connection, child = context.Pipe()
        self._process = context.Process(
            target=_serve, args=(child, kind, kwargs), name=name, daemon=True
        )
        self._process.start()
        child.close()
        try:
            info = self.receive()
        except BaseException:
            self._process.join(timeout=10)
            raise
        (self.behavior_name, self.agent_ids, self.obs_dim, self.act_dim, self.obs_scale,
         self.about) = info  # fmt: skip

    def send(self, method: str, *args: Any) -> None:
        try:
            self._connection.send((method, args))
        except (BrokenPipeError, OSError):
            raise EnvironmentCrashed(f"{self.name}: its process is gone") from None

    def receive(self) -> Any:
        try:
            kind, value = self._connection.recv()
        except (EOFError, OSError):
            raise EnvironmentCrashed(
                f"{self.name}: its process ended (exit code {self._process.exitcode})"
            ) from None
        if kind == "error":
            raise value
        return value

    def close(self) -> None:
        if self._process.is_alive():
            try:
                self._connection.send(("close", ()))
            except (BrokenPipeError, OSError):
                pass
            self._process.join(timeout=15)
        if self._process.is_alive():
            self._process.kill()
            self._process.join()
        self._connection.close()


class MultiArmsEnv:
    """Workers stepped together, their arms concatenated in order (worker 0's arms first).

    Args:
        workers: environments with the same behavior and sizes (:class:`InSubprocess`,
            :class:`InProcess`).
        names: how each is named in messages (``build 1 of 2 (worker id 0)``).
    """

    def __init__(self, workers: Sequence[Worker], names: Sequence[str] | None = None) -> None:
        if not workers:
            raise ValueError("no environments")
        self.workers = list(workers)
        self.names = list(names or [f"environment {i}" for i in range(len(workers))])
        first = self.workers[0]
        for name, w in zip(self.names, self.workers, strict=True):
            same = (w.behavior_name, w.obs_dim, w.act_dim) == (
                first.behavior_name, first.obs_dim, first.act_dim)  # fmt: skip
            if not same:
                raise ValueError(
                    f"{name} has behavior {w.behavior_name!r} with {w.obs_dim} observations "
                    f"and {w.act_dim} actions; {self.names[0]} has {first.behavior_name!r}, "
                    f"{first.obs_dim} and {first.act_dim}: the builds must be the same"
                )
        self.behavior_name = first.behavior_name
        self.obs_dim, self.act_dim, self.obs_scale = first.obs_dim, first.act_dim, first.obs_scale
        self.about = dict(getattr(first, "about", {}))  # what the first says (all are alike)
        self.agent_ids = (  # one environment keeps its own names
            first.agent_ids if len(self.workers) == 1 else tuple(
                f"{agent}?env={i}" for i, w in enumerate(self.workers) for agent in w.agent_ids)
        )  # fmt: skip
        bounds = np.cumsum([0, *(len(w.agent_ids) for w in self.workers)])
        self._rows = [slice(int(a), int(b)) for a, b in itertools.pairwise(bounds)]
        self.crashed: set[int] = set()
        self._stepping: list[bool] | None = None  # sent by step_async, not yet collected

    @property
    def num_arms(self) -> int:
        return len(self.agent_ids)

    def _all(self, method: str, args_of) -> list[Any]:
        """``method`` on every environment at once: every call sent, then every answer
        collected. A crash marks its environment; it is raised after all have answered,
        naming the environment."""
        return self._receive_all(self._send_all(method, args_of))

    def _send_all(self, method: str, args_of) -> list[bool]:
        """Send ``method`` to every environment; which of them took it."""
        sent = []
        for i, w in enumerate(self.workers):
            try:
                w.send(method, *args_of(i))
                sent.append(True)
            except EnvironmentCrashed:
                self.crashed.add(i)
                sent.append(False)
        return sent

    def _receive_all(self, sent: list[bool]) -> list[Any]:
        results: list[Any] = []
        crash: Exception | None = None
        for i, w in enumerate(self.workers):
            try:
                if not sent[i]:
                    raise EnvironmentCrashed("its process is gone")
                results.append(w.receive())
            except EnvironmentCrashed as error:
                self.crashed.add(i)
                crash = crash or type(error)(f"{self.names[i]}: {error}")
                results.append(None)
            except EnvironmentFault as error:  # a stop: every answer is still collected first
                named = f"{self.names[i]}: {error}" if len(self.workers) > 1 else str(error)
                crash = crash or type(error)(named)
                results.append(None)
        if crash is not None:
            raise crash
        return results

    def reset(
        self, seed: int | None = None, options: Mapping[str, Any] | None = None
    ) -> np.ndarray:
        return np.concatenate(self._all("reset", lambda i: (env_seed(seed, i), options)))

    def step(self, actions: np.ndarray) -> ArmStep:
        self.step_async(actions)
        return self.step_wait()

    def step_async(self, actions: np.ndarray) -> None:
        """Send every environment its actions and return at once (as Gymnasium's vector
        environments do): the caller computes while they step; :meth:`step_wait` collects."""
        if self._stepping is not None:
            raise RuntimeError("step_async() again before step_wait()")
        actions = np.asarray(actions)
        self._stepping = self._send_all("step", lambda i: (actions[self._rows[i]],))

    def step_wait(self) -> ArmStep:
        """The step :meth:`step_async` started (a crash is raised here)."""
        if self._stepping is None:
            raise RuntimeError("step_wait() without step_async()")
        sent, self._stepping = self._stepping, None
        steps = self._receive_all(sent)
        return ArmStep(*(np.concatenate(parts) for parts in zip(*steps, strict=True)))

    def restart(self) -> str | None:
        """Restart the environments that crashed, alone; the others stay as they are (the
        next call is ``reset()``, for all)."""
        notes = []
        for i in sorted(self.crashed):
            self.workers[i].send("restart")
            note = self.workers[i].receive()
            if note:
                notes.append(f"{self.names[i]}: {note}")
        self.crashed.clear()
        return "; ".join(notes) or None

    def close(self) -> None:
        for w in self.workers:
            w.close()


def start(specs: Sequence[tuple[str, dict[str, Any]]], names: Sequence[str]) -> MultiArmsEnv:
    """Environments ``make_env(kind, **kwargs)`` for each of ``specs``, each in a process of its
    own (:class:`InSubprocess`), started side by side (a Unity build takes seconds to start),
    as one :class:`MultiArmsEnv`; ``names`` name them in messages. If one cannot start, the
    others are closed and its :class:`~unity_env.errors.UnityBuildError` raised, naming it."""
    with ThreadPoolExecutor(max_workers=len(specs)) as pool:
        futures = [pool.submit(InSubprocess, kind, kwargs, name)
                   for (kind, kwargs), name in zip(specs, names, strict=True)]  # fmt: skip
    workers, failure = [], None
    for name, future in zip(names, futures, strict=True):
        try:
            workers.append(future.result())
        except UnityBuildError as error:
            failure = failure or type(error)(f"{name}: {error}")
    if failure is not None:
        for worker in workers:
            worker.close()
        raise failure
    return MultiArmsEnv(workers, names)
