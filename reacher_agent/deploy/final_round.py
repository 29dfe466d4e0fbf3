"""The run's last round, before it deploys: what ``Reacher.onnx`` is.

A run stops between profiling rounds (solved, its budget), and DDPG's deterministic policy
swings by several points within a few episodes, so the policy it ends with is a draw from that
spread. Before it writes ``Reacher.onnx`` the run holds one more round, in the paper's terms:
the policy it ends with (``last``) against the last one a profiling round accepted
(``accepted``); with profiling off, against the policies of its last checkpoints. Each is the
ML-Agents model it would deploy, scored through onnxruntime (as Unity runs it, and as
``reacher-eval`` and ``reacher-select`` score models) on the same episodes of all the arms:
seeds of the final round's own (:data:`FINAL_SEED`), the build's default values for the
environment parameters that vary. The higher mean return is deployed, a tie going to the older
policy (the paper's rule); ``selection.json`` records it as ``reacher-select`` does. The
deployed model's score is what ``reacher-eval MODEL --episodes E --seed FINAL_SEED`` prints.

A Unity build takes its seed once, at launch, so its episodes cannot be replayed for each
candidate: there the candidates play at once, each on its own group of the arms, the groups
handed on every episode (:func:`~reacher_agent.deploy.evaluation.evaluate_together`; as many
episodes as one after the other), so that every candidate meets the same episodes. A build
with fewer arms than candidates (the one-arm Reacher) cannot do that: its candidates play one
after the other, on different episodes, and the run's last line says so.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import torch

from reacher_agent.deploy.evaluation import can_play_together, evaluate, evaluate_together
from reacher_agent.deploy.onnx_model import OnnxPolicy
from reacher_agent.deploy.selection import Saved, Selection, deploy, select
from reacher_agent.run.folder import RunPaths, list_checkpoints
from unity_env.arms import ArmsEnv

FINAL_SEED = 424242  # the final round's environment seeds: FINAL_SEED + episode
ActorParams = dict[str, torch.Tensor]


class FinalResult(NamedTuple):
    """What the final round scored and deployed."""

    selection: Selection  # every candidate's model and mean score, the best
    names: dict[int, str]  # candidate (by its episode) -> last, accepted or checkpoint
    episodes: int  # of all the arms, per candidate
    seed: int
    decisions: int
    eval_time: float
    deployed: Path
    solved_score: float
    # how the candidates met the same episodes: seeds (the stand-in's), together (a build: at
    # once), none (a build with too few arms: they did not); alone (a build: one candidate)
    pairing: str = "seeds"

    def record(self, episode: int) -> dict[str, Any]:
        """The ``final`` event of ``metrics.jsonl``."""
        best = self.selection.best
        return {
            "event": "final",
            "episode": episode,
            "candidates": [
                {
                    "name": self.names[s.episode],
                    "episode": s.episode,
                    "score": score,
                    "model": str(s.model),
                }
                for s, score in self.selection.scored
            ],
            "winner": self.names[best.episode],
            "winner_episode": best.episode,
            "score": self.selection.best_score,
            "eval_episodes": self.episodes * len(self.selection.scored),
            "seed": self.seed,
            "pairing": self.pairing,
            "eval_time": self.eval_time,
            "deployed": str(self.deployed),
            "message": self.line(),
        }

    def line(self) -> str:
        """What the run says last: what it deployed and how it scored."""
        best, score = self.selection.best, self.selection.best_score
        others = "".join(
            f"; {WHAT[self.names[s.episode]]} (episode {s.episode}) scored {v:.2f}"
            for s, v in self.selection.scored
            if s != best
        )
        below = (
            f". That is below the solved score {self.solved_score:g}: train longer, or choose "
            "among more snapshots (checkpoint.keep_models, then reacher-select)"
            if score < self.solved_score
            else ""
        )
        return (
            f"{self.deployed.name}: {WHAT[self.names[best.episode]]} (episode {best.episode}), "
            f"{score:.2f} over {self.episodes} episodes of every arm{others}{PAIRING[self.pairing]}"
            f"{below}. {self._again()}"
        )

    def _again(self) -> str:
        command = f"reacher-eval {self.deployed} --episodes {self.episodes}"
        if self.pairing == "seeds":
            return f"{command} --seed {self.seed} scores it again"
        return f"{command} scores it again, on episodes of the build's own"


WHAT = {"last": "the policy the run ended with", "accepted": "the policy the last round accepted",
        "checkpoint": "the policy of an earlier checkpoint"}  # fmt: skip
PAIRING = {
    "seeds": "",
    "alone": "",
    "together": " (played at once, each on its own arms, swapped every episode: a build "
    "replays no episode)",
    "none": " (one after the other, on different episodes: a build replays none, and its "
    "arms are too few to play the candidates at once; the difference is partly the "
    "episodes')",
}


class FinalRound:
    """Chooses the model a run deploys.

    Args:
        env: the run's environment.
        paths: the run's folder.
        behavior_name: names the model (``Reacher.onnx``).
        export: writes an earlier policy (its actor's parameters) as a model at a path.
        accepted: the last profiling round's episode and the actor it accepted, or None
            (profiling off, or no round held yet).
        episodes: episodes of all the arms per candidate.
        options: the environment parameters to score on (None: leave them as they are).
        solved_score: below it, the run's last line says so.
        seeded: whether ``env`` replays an episode for a seed (the stand-in); a Unity build
            does not, and its candidates play at once.
    """

    def __init__(
        self,
        env: ArmsEnv,
        paths: RunPaths,
        behavior_name: str,
        export: Callable[[ActorParams, Path], Path],
        accepted: Callable[[], tuple[int, ActorParams] | None],
        episodes: int,
        options: Mapping[str, float] | None = None,
        solved_score: float = 30.0,
        seeded: bool = True,
    ) -> None:
        self.env = env
        self.paths = paths
        self.behavior_name = behavior_name
        self.export = export
        self.accepted = accepted
        self.episodes = episodes
        self.options = options
        self.solved_score = solved_score
        self.seeded = seeded

    def candidates(self, episode: int, last_checkpoint: Path) -> tuple[list[Saved], dict[int, str]]:
        """The policies to compare, oldest first: the last, and the accepted one (written as
        the model of its round's episode, as ``checkpoint.keep_models`` would keep it) or the
        earlier checkpoints'."""
        name = self.paths.model(self.behavior_name).name
        last = Saved(episode, last_checkpoint / name)
        accepted = self.accepted()
        if accepted is None:
            earlier = [
                Saved(int(c.name.rsplit("-", 1)[1]), c / name)
                for c in list_checkpoints(self.paths.checkpoints)
                if c != last_checkpoint and (c / name).exists()
            ]
            names = {s.episode: "checkpoint" for s in earlier}
            return [*earlier, last], {**names, episode: "last"}
        at, params = accepted
        if at >= episode:  # the run ended with the round: the last policy is the accepted one
            return [last], {episode: "last"}
        model = self.paths.kept_model(self.behavior_name, at)
        model.parent.mkdir(exist_ok=True)
        self.export(params, model)
        return [Saved(at, model), last], {at: "accepted", episode: "last"}

    def run(self, episode: int, last_checkpoint: Path) -> FinalResult:
        """Score the candidates, deploy the best as the run's model; what was done."""
        started = time.perf_counter()
        saved, names = self.candidates(episode, last_checkpoint)
        policies = [_Counting(OnnxPolicy(s.model, self.env.obs_dim, self.env.act_dim))
                    for s in saved]  # fmt: skip
        if self.seeded:
            pairing = "seeds"
        elif len(saved) == 1:
            pairing = "alone"
        else:
            pairing = "together" if can_play_together(self.env, len(saved)) else "none"

        def score(models: list[Path]) -> list[float]:
            if pairing == "together":
                together = evaluate_together(self.env, policies, self.episodes, self.options)
                return [float(r.mean()) for r in together]
            return [float(evaluate(self.env, p, self.episodes, FINAL_SEED, self.options).mean())
                    for p in policies]  # fmt: skip

        chosen = select(saved, score)
        # the environment's decisions: together, every candidate acted at each one
        counts = [p.decisions for p in policies]
        decisions = max(counts) if pairing == "together" else sum(counts)
        settings = {"episodes": self.episodes, "seed": FINAL_SEED, "every": None,
                    "final_round": True}  # fmt: skip
        deployed = deploy(self.paths, chosen, settings)
        return FinalResult(
            chosen, names, self.episodes, FINAL_SEED, decisions, time.perf_counter() - started,
            deployed, self.solved_score, pairing,
        )  # fmt: skip


class _Counting:
    """A policy that counts its decisions (the round's cost, in environment steps)."""

    def __init__(self, policy: OnnxPolicy) -> None:
        self.policy = policy
        self.decisions = 0

    def reset(self) -> None:
        self.policy.reset()

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        self.decisions += 1
        return self.policy(obs)
