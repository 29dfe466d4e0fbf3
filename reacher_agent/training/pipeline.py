"""Whether each training episode is pipelined (:func:`reacher_agent.training.episode.run_episode`'s
schedules): what ``train.pipeline`` says, or, for ``auto`` where the environment steps apart
from the learner (a build, the Editor, ``env.num_envs`` above 1), measured on the machine the
run is on: the first learning episode unpipelined, the next one pipelined, and whichever took
less time a decision is kept for the rest of the run (and its resumes: a checkpoint holds it).

Why a measurement and not a rule: pipelining pays when the environment's step and the updates
can run at once, which depends on the cores, what else runs on them, and how long a step and an
update take here; on 2 cores with a build it may win or lose (docs/benchmarks/pipelining.md).
Each schedule gives one curve per seed; which one a run got is in its ``pipeline`` record.
"""

from __future__ import annotations

from typing import Any


class PipelineChoice:
    """``setting``: ``True`` or ``False`` (always or never pipelined), or ``None`` (measure)."""

    def __init__(self, setting: bool | None) -> None:
        self.chosen = setting
        self.seconds: dict[bool, float] = {}  # seconds a decision, by pipelined, as measured

    def episode(self, learning: bool) -> bool:
        """Whether the next training episode is pipelined (``learning``: its updates have
        begun; before, there is nothing to overlap and nothing to measure)."""
        if self.chosen is not None:
            return self.chosen
        return learning and False in self.seconds

    def measured(
        self, pipelined: bool, learning: bool, seconds: float, decisions: int
    ) -> dict[str, Any] | None:
        """A training episode took ``seconds`` for ``decisions``; the ``pipeline`` record once
        the choice is made (None before, and after)."""
        if self.chosen is not None or not learning or not decisions:
            return None
        self.seconds[pipelined] = seconds / decisions
        if len(self.seconds) < 2:
            return None
        off, on = self.seconds[False], self.seconds[True]
        self.chosen = on < off
        return {
            "event": "pipeline",
            "pipelined": self.chosen,
            "ms_per_decision": {"unpipelined": 1e3 * off, "pipelined": 1e3 * on},
            "message": (
                f"train.pipeline auto: {'pipelined' if self.chosen else 'not pipelined'} from "
                f"now on (a learning episode took {1e3 * on:.2f} ms a decision pipelined, "
                f"{1e3 * off:.2f} unpipelined); set train.pipeline to "
                f"{str(self.chosen).lower()} for this curve on another machine"
            ),
        }

    def state_dict(self) -> dict[str, Any]:
        return {"chosen": self.chosen, "seconds": {str(k): v for k, v in self.seconds.items()}}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        if self.chosen is None:  # a setting of true or false wins over what a run measured
            self.chosen = state.get("chosen")
            self.seconds = {k == "True": float(v) for k, v in state.get("seconds", {}).items()}
