"""Crash recovery beside the environment, as ML-Agents' environment manager restarts its workers:
:class:`Restarts` does a piece of work on the environment (an episode, a profiling round) and,
when the environment crashes in it, restarts the environment within the run's budget
(:class:`RestartBudget`) and does the work again from its start."""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

from unity_env.arms import ArmsEnv
from unity_env.errors import EnvironmentCrashed, EnvironmentFault


class RestartBudget:
    """How often a crashed environment may be restarted over a run (``env.unity.max_restarts``,
    as ``mlagents-learn --max-lifetime-restarts``)."""

    def __init__(self, limit: int) -> None:
        self.limit = limit
        self.used = 0

    def spend(self, error: EnvironmentCrashed) -> int:
        """Take one restart for ``error``; the number taken so far. When none is left, raises
        :class:`EnvironmentCrashed` saying so."""
        if self.used >= self.limit:
            raise EnvironmentCrashed(
                f"the environment crashed again ({error}); it was restarted {self.used} times "
                f"already (env.unity.max_restarts). Resume with --resume once it is fixed."
            ) from None
        self.used += 1
        return self.used


T = TypeVar("T")


class Restarts:
    """Crash recovery beside the environment (as ML-Agents' environment manager restarts its
    workers): :meth:`run` does a piece of work on the environment (an episode, a profiling
    round) and, when the environment crashes in it, restarts the environment within the run's
    budget and does the work again from its start.

    Args:
        env: the environment (its ``restart()`` brings it back).
        limit: restarts allowed over the run (``env.unity.max_restarts``).
        note: what is said of each restart, for the run's records: ``note(message, **fields)``.
    """

    def __init__(self, env: ArmsEnv, limit: int, note: Callable[..., None]) -> None:
        self.env, self.budget, self.note = env, RestartBudget(limit), note

    def run(self, work: Callable[[], T], again: str) -> T:
        """``work()``, done again after each crash; ``again`` says so in the note ("playing
        episode 3 again"). What a restart cannot mend (the budget spent, a relaunch that
        fails) raises :class:`EnvironmentFault`."""
        while True:
            try:
                return work()
            except EnvironmentCrashed as error:
                self._restart(error, again)

    def _restart(self, error: EnvironmentCrashed, again: str) -> None:
        try:
            count = self.budget.spend(error)
            self.note(f"environment crashed ({error}); restarting it ({count}/"
                      f"{self.budget.limit}) and {again}", restarts=count)  # fmt: skip
            moved = self.env.restart()
        except EnvironmentFault:
            raise
        except Exception as failure:  # the budget is spent, or the relaunch failed
            raise EnvironmentFault(
                f"the environment could not be brought back: {failure}"
            ) from None
        if moved:
            self.note(moved)
