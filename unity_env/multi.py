"""Several environments as one: ``N`` builds (or stand-ins) of ``n`` arms each give the learner
``N x n`` arms, as ``mlagents-learn --num-envs N`` does.

Each build is a process of its own; :meth:`MultiArmsEnv.step` sends every build its actions and
waits for all of them at once (one thread each: a thread spends its time waiting on its build,
so the builds compute side by side). A build that crashes is restarted alone; the others wait.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np

from unity_env.arms import ArmsEnv, ArmStep, EnvironmentCrashed


def env_seed(seed: int | None, index: int) -> int | None:
    """The seed of environment ``index``: the run's seed for the first (so one environment
    is exactly the single-environment run), one derived from it for the others."""
    if seed is None or index == 0:
        return seed
    return int(np.random.SeedSequence([seed, index]).generate_state(1)[0])


class MultiArmsEnv:
    """``envs`` stepped together, their arms concatenated in order (env 0's arms first).

    Args:
        envs: environments with the same behavior and sizes.
        names: how each is named in messages (``build 1 (worker id 1)``).
    """

    def __init__(self, envs: Sequence[ArmsEnv], names: Sequence[str] | None = None) -> None:
        if not envs:
            raise ValueError("no environments")
        self.envs = list(envs)
        self.names = list(names or [f"environment {i}" for i in range(len(envs))])
        first = self.envs[0]
        for name, env in zip(self.names, self.envs, strict=True):
            same = (env.behavior_name, env.obs_dim, env.act_dim) == (
                first.behavior_name, first.obs_dim, first.act_dim)  # fmt: skip
            if not same:
                raise ValueError(
                    f"{name} has behavior {env.behavior_name!r} with {env.obs_dim} observations "
                    f"and {env.act_dim} actions; {self.names[0]} has {first.behavior_name!r}, "
                    f"{first.obs_dim} and {first.act_dim}: the builds must be the same"
                )
        self.behavior_name = first.behavior_name
        self.obs_dim, self.act_dim, self.obs_scale = first.obs_dim, first.act_dim, first.obs_scale
        self.agent_ids = tuple(
            f"{agent}?env={i}" for i, env in enumerate(self.envs) for agent in env.agent_ids
        )
        bounds = np.cumsum([0, *(env.num_arms for env in self.envs)])
        self._rows = [slice(int(a), int(b)) for a, b in itertools.pairwise(bounds)]
        self._pool = ThreadPoolExecutor(max_workers=len(self.envs), thread_name_prefix="env")
        self.crashed: set[int] = set()

    @property
    def num_arms(self) -> int:
        return len(self.agent_ids)

    def _each(self, call: Callable[[int, ArmsEnv], Any]) -> list[Any]:
        """``call`` on every environment at once; a crash marks its environment and is raised
        after all have answered, naming it."""
        futures = [self._pool.submit(call, i, env) for i, env in enumerate(self.envs)]
        results, crash = [], None
        for i, future in enumerate(futures):
            try:
                results.append(future.result())
            except EnvironmentCrashed as error:
                self.crashed.add(i)
                crash = crash or EnvironmentCrashed(f"{self.names[i]}: {error}")
                results.append(None)
        if crash is not None:
            raise crash
        return results

    def reset(
        self, seed: int | None = None, options: Mapping[str, Any] | None = None
    ) -> np.ndarray:
        obs = self._each(lambda i, env: env.reset(seed=env_seed(seed, i), options=options))
        return np.concatenate(obs)

    def step(self, actions: np.ndarray) -> ArmStep:
        actions = np.asarray(actions)
        steps = self._each(lambda i, env: env.step(actions[self._rows[i]]))
        return ArmStep(*(np.concatenate(parts) for parts in zip(*steps, strict=True)))

    def restart(self) -> str | None:
        """Restart the environments that crashed, alone; the others stay as they are (the
        next call is ``reset()``, for all)."""
        notes = []
        for i in sorted(self.crashed):
            note = self.envs[i].restart()
            if note:
                notes.append(f"{self.names[i]}: {note}")
        self.crashed.clear()
        return "; ".join(notes) or None

    def close(self) -> None:
        try:
            for env in self.envs:
                env.close()
        finally:
            self._pool.shutdown(wait=False)
