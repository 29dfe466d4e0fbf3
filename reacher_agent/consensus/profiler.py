"""Reward profiling (Lookback, Mixup, Three-Points) with consensus voting.

Each round: ``old`` is the parameter set accepted at the previous round (the initial one at the
first), ``new`` the learner's current one, ``mix = lambda * new + (1 - lambda) * old``. The
variant's candidates are run by the rollouts on the plan (:mod:`reacher_agent.consensus.plan`),
the voters decide (:mod:`reacher_agent.consensus.voting`), and the winner becomes the learner's
parameters and the next round's ``old``. ``vanilla`` has no candidates: it never holds a round.

The profiler is algorithm-agnostic: it is given a way to take a copy of the parameters (a
:class:`~reacher_agent.consensus.candidates.Snapshot`), a way to load them, and rollouts that
score candidates; it knows nothing of DDPG or TD3.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np

from reacher_agent.consensus.candidates import VARIANT_CANDIDATES, MixLambda, Snapshot
from reacher_agent.consensus.plan import EvaluationPlan, plan_round
from reacher_agent.consensus.voting import Vote, vote


class Scored(NamedTuple):
    """What rollouts return: candidate -> per voter -> its counted returns, and the cost."""

    returns: dict[str, list[list[float]]]
    episodes: int  # environment episodes run
    decisions: int  # environment decisions taken


# (candidates by name, the plan, the round number) -> their returns
Rollouts = Callable[[dict[str, Snapshot], EvaluationPlan, int], Scored]


class RoundResult(NamedTuple):
    round: int
    episode: int
    lam: float
    vote: Vote
    eval_episodes: int
    eval_decisions: int
    eval_time: float

    def record(self, variant: str, env_params: dict[str, float] | None = None) -> dict[str, Any]:
        """The round's ``profiling`` record (``env_params``: the varying parameters' values,
        the same for all the round's episodes)."""
        v = self.vote
        scores = {name: [round(x, 4) for x in means] for name, means in v.voter_means.items()}
        summary = ", ".join(
            f"{name} {v.overall_means[name]:.2f} ({v.ballots[name]} votes)" for name in v.ballots
        )
        return {
            "event": "profiling",
            "round": self.round,
            "episode": self.episode,
            "variant": variant,
            "lambda": self.lam,
            "scores": scores,
            "ballots": v.ballots,
            "winner": v.winner,
            "eval_episodes": self.eval_episodes,
            "eval_time": self.eval_time,
            **({"env_params": env_params} if env_params is not None else {}),
            "message": f"profiling round {self.round} at episode {self.episode}: {summary} "
            f"-> {v.winner} (lambda {self.lam:.3f}, {self.eval_episodes} eval episodes, "
            f"{self.eval_time:.1f}s)",
        }


class RewardProfiler:
    """Runs profiling rounds every ``every_episodes`` training episodes.

    Args:
        variant: ``vanilla`` (never evaluates), ``lookback``, ``mixup`` or ``three_points``.
        every_episodes: training episodes between rounds.
        num_arms: arms in the environment, split among the voters (with fewer arms than
            voters, the voters take turns: :func:`~reacher_agent.consensus.plan.plan_round`).
        voters: how many voters.
        eval_episodes: returns per voter and candidate (E).
        mix_lambda: the mixing weight, fixed or drawn per round.
        rng: draws lambda; saved in checkpoints.
        get_params: a copy of the parameters in scope.
        set_params: load parameters in scope into the learner.
        from_state_dict: a snapshot from what its ``state_dict()`` gave (a checkpoint's).
        rollouts: scores candidates on a plan (see :data:`Rollouts`).
        old_margin: how much better ``old`` must score to be kept (see
            :func:`~reacher_agent.consensus.voting.vote`); 0 keeps it on a tie.
    """

    def __init__(
        self,
        variant: str,
        every_episodes: int,
        num_arms: int,
        voters: int,
        eval_episodes: int,
        mix_lambda: MixLambda,
        rng: np.random.Generator,
        get_params: Callable[[], Snapshot],
        set_params: Callable[[Snapshot], None],
        from_state_dict: Callable[[dict[str, Any]], Snapshot],
        rollouts: Rollouts,
        old_margin: float = 0.0,
    ) -> None:
        if variant not in VARIANT_CANDIDATES:
            raise ValueError(f"unknown profiling variant {variant!r}")
        self.variant = variant
        self.candidates = VARIANT_CANDIDATES[variant]
        self.every_episodes = every_episodes
        self.mix_lambda = mix_lambda
        self.rng = rng
        self.get_params = get_params
        self.set_params = set_params
        self.from_state_dict = from_state_dict
        self.rollouts = rollouts
        self.old_margin = old_margin
        self.rounds = 0
        self.accepted: Snapshot | None = None
        self.plan: EvaluationPlan | None = None
        if self.candidates:  # vanilla holds no rounds and needs no voters
            self.plan = plan_round(num_arms, voters, len(self.candidates), eval_episodes)
            self.accepted = get_params().copy()

    def due(self, episode: int) -> bool:
        return self.plan is not None and episode > 0 and episode % self.every_episodes == 0

    def pending(self, episode: int) -> bool:
        """Whether a round due by ``episode`` was not held (it was interrupted)."""
        return self.plan is not None and self.rounds < episode // self.every_episodes

    def run_round(self, episode: int) -> RoundResult:
        """Compare the candidates, load the winner, remember it as the next ``old``."""
        assert self.plan is not None and self.accepted is not None
        started = time.perf_counter()
        number = self.rounds + 1
        old, new = self.accepted, self.get_params().copy()
        lam = self.mix_lambda.draw(self.rng)
        pool = {"old": old, "new": new}
        if "mix" in self.candidates:
            pool["mix"] = new.mixed(old, lam)
        candidates = {name: pool[name] for name in self.candidates}
        scored = self.rollouts(candidates, self.plan, number)  # if this fails, nothing changed
        decision = vote(scored.returns, self.old_margin)
        winner = candidates[decision.winner]
        self.set_params(winner)
        self.accepted = winner.copy()
        self.rounds = number
        return RoundResult(
            number,
            episode,
            lam,
            decision,
            scored.episodes,
            scored.decisions,
            time.perf_counter() - started,
        )

    def state_dict(self) -> dict[str, Any]:
        return {
            "rounds": self.rounds,
            "rng": self.rng.bit_generator.state,
            "accepted": None if self.accepted is None else self.accepted.state_dict(),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.rounds = int(state["rounds"])
        self.rng.bit_generator.state = state["rng"]
        accepted = state["accepted"]
        self.accepted = None if accepted is None else self.from_state_dict(accepted)
