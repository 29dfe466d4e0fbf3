"""The training run as a component: episodes, profiling rounds and checkpoints on schedule, the
solved test, the reports, and carrying on after a crashed environment.

Its collaborators are built elsewhere (:mod:`reacher_agent.run.wiring` wires them) and
passed in; it imports their types for its annotations only, so it runs without loading them
(the import contracts in ``pyproject.toml``). Its state is the composition of theirs, as a
torch module's is::

    trainer = Trainer(env, learner, policy, learning, profiler, sinks, journal, checkpoints,
                      TrainSettings.from_config(config))
    trainer.load_state_dict(state)   # a resumed run: what state_dict() gave at a checkpoint
    summary = trainer.run()          # until train.episodes (or solved); Ctrl-C saves and stops
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from reacher_agent.config import Config
from reacher_agent.consensus import RewardProfiler, RoundResult
from reacher_agent.metrics import MetricsSink
from reacher_agent.metrics.jsonl import JsonlSink
from reacher_agent.training.episode import EpisodeResult, StoreAndLearn, run_episode
from reacher_agent.training.pipeline import PipelineChoice
from reacher_agent.training.streams import episode_seed
from unity_env.arms import ArmsEnv
from unity_env.errors import EnvironmentFault
from unity_env.trainer_side.restarts import Restarts

if TYPE_CHECKING:  # the makers, for the annotations only
    from reacher_agent.ddpg import ExplorationPolicy, Learner
    from reacher_agent.deploy.final_round import FinalResult, FinalRound
    from reacher_agent.run.checkpoint import CheckpointWriter
    from reacher_agent.training.conditions import EnvConditions


class TrainSettings(NamedTuple):
    """What the trainer needs of the configuration."""

    episodes: int  # the budget
    seed: int
    stop_when_solved: bool
    solved_score: float  # trailing mean of the per-episode mean score over arms ...
    solved_window: int  # ... over this many episodes
    checkpoint_every: int  # episodes
    max_restarts: int  # a crashed environment is restarted this often per run
    frames_every: int | None  # decisions between drawn frames (None: no frames)
    draw_every: int  # the first episode and every this many after it are drawn
    pipeline: bool | None = False  # the environment steps while the learner learns (None: measure)

    @classmethod
    def from_config(cls, config: Config) -> TrainSettings:
        t = config.train
        return cls(
            episodes=t.episodes,
            seed=t.seed,
            stop_when_solved=t.stop_when_solved,
            solved_score=t.solved_score,
            solved_window=t.solved_window,
            checkpoint_every=config.checkpoint.every_episodes,
            max_restarts=config.env.unity.max_restarts,
            frames_every=None if config.rerun.mode == "off" else config.rerun.frames_every,
            draw_every=config.profiling.every_episodes,
            pipeline=config.pipelined,
        )


@dataclass
class Progress:
    """The trainer's own counters (a checkpoint carries them over)."""

    episode: int = 0  # completed training episodes
    decisions: int = 0  # environment decisions, evaluation's included
    wall_time: float = 0.0
    solved_episode: int | None = None
    score_means: list[float] = field(default_factory=list)  # per episode, mean over arms


class TrainSummary(NamedTuple):
    episodes: int
    solved_episode: int | None
    interrupted: bool
    last_checkpoint: Path | None
    final: FinalResult | None = None  # the final round, if it was held


class Trainer:
    """Trains until the budget (or solved), with reward profiling and checkpoints.

    Args:
        env: the environment (``restart()`` brings it back after a crash).
        learner: the learner; its state goes into checkpoints.
        policy: acts in training episodes; owns its warm-up and noise schedule.
        learning: stores transitions and learns on schedule.
        profiler: holds the profiling rounds when due.
        sinks: where every record goes (metrics.jsonl, the console, Rerun).
        journal: the metrics.jsonl sink among them (checkpoints record its line count).
        checkpoints: writes a checkpoint of the state.
        settings: the run's budget, seed, solved test and schedules.
        recording_id: the Rerun recording's id, kept in checkpoints for resumed runs.
        conditions: the values of the environment parameters that vary by episode, and the
            curricula's lessons (None: all are fixed).
        final: the last round, held when the run ends (not when it is stopped), which chooses
            and deploys its model (None: the run deploys nothing itself).
        torch_threads: the thread count the updates run on now, for the records (None: not
            recorded).
    """

    def __init__(
        self,
        env: ArmsEnv,
        learner: Learner,
        policy: ExplorationPolicy,
        learning: StoreAndLearn,
        profiler: RewardProfiler,
        sinks: MetricsSink,
        journal: JsonlSink,
        checkpoints: CheckpointWriter,
        settings: TrainSettings,
        recording_id: str | None = None,
        conditions: EnvConditions | None = None,
        final: FinalRound | None = None,
        torch_threads: Callable[[], int] | None = None,
    ) -> None:
        self.env = env
        self.learner = learner
        self.policy = policy
        self.learning = learning
        self.profiler = profiler
        self.sinks = sinks
        self.journal = journal
        self.checkpoints = checkpoints
        self.settings = settings
        self.recording_id = recording_id
        self.conditions = conditions
        self.final = final
        self.torch_threads = torch_threads
        self.restarts = Restarts(env, settings.max_restarts, self._note)
        self.pipeline = PipelineChoice(settings.pipeline)
        self.progress = Progress()
        self.last_checkpoint: Path | None = None
        self._last_checkpoint_episode: int | None = None

    # -- the run -------------------------------------------------------------------------

    def run(self) -> TrainSummary:
        s = self.settings
        interrupted, final = False, None
        try:
            if self.profiler.pending(self.progress.episode):  # a round interrupted last time
                self.profiling_round()
            while self.progress.episode < s.episodes:
                if s.stop_when_solved and self.progress.solved_episode is not None:
                    break
                self.train_episode()
                if self.profiler.due(self.progress.episode):
                    self.profiling_round()
                if self.progress.episode % s.checkpoint_every == 0:
                    self.checkpoint()
            self.checkpoint()
            if self.final is not None:
                final = self.final_round()
        except KeyboardInterrupt as stop:
            interrupted = True
            # A new checkpoint holds the interrupted episode's transitions too; that episode is
            # not counted, and a resumed run starts the next one.
            by = str(stop) or "Ctrl-C"  # a stop signal's name (reacher_agent.host.stopping)
            self.checkpoint("interrupted", f"interrupted ({by}): saved {{path}}; continue with "
                            "--resume")  # fmt: skip
        except EnvironmentFault as fault:  # what a restart cannot mend: the same save, then stop
            self.checkpoint("interrupted", "stopped, as the environment failed: saved {path}; "
                            "continue with --resume once it is fixed")  # fmt: skip
            raise EnvironmentFault(
                f"{fault}. The run saved {self.last_checkpoint} ({self.progress.episode} "
                "episodes done); continue it with the same command and --resume"
            ) from None
        p = self.progress
        return TrainSummary(p.episode, p.solved_episode, interrupted, self.last_checkpoint, final)

    def train_episode(self) -> EpisodeResult:
        """Play (and learn from) the next training episode; report it."""
        episode = self.progress.episode + 1
        params = self.conditions.episode(episode) if self.conditions is not None else None
        learning = not self.learning.warming_up
        pipelined = self.pipeline.episode(learning)

        def play() -> tuple[EpisodeResult, float]:
            started = time.perf_counter()
            self.policy.start_episode(episode, self.learning.warming_up)
            result = run_episode(
                self.env,
                self.policy,
                episode_seed(self.settings.seed, episode),
                self.learning,
                on_step=self._frames(episode, params),
                options=params,
                pipelined=pipelined,
            )
            return result, started

        result, started = self.restarts.run(play, again=f"playing episode {episode} again")
        episode_time = time.perf_counter() - started
        self.progress.episode = episode
        self.progress.decisions += result.decisions
        self.progress.wall_time += episode_time
        trailing = self._report_episode(result, episode_time, params)
        if choice := self.pipeline.measured(pipelined, learning, episode_time, result.decisions):
            self.sinks.write(choice)
        self.learning.episode_scored(float(result.scores.mean()))
        self._check_solved(trailing)
        if self.conditions is not None:
            for lesson in self.conditions.observe(episode, float(result.scores.mean())):
                self.sinks.write(lesson)
        return result

    def profiling_round(self) -> RoundResult:
        """Hold the profiling round due after this episode; report it."""
        result = self.restarts.run(lambda: self.profiler.run_round(self.progress.episode),
                                   again="running the profiling round again")  # fmt: skip
        self.progress.wall_time += result.eval_time
        self.progress.decisions += result.eval_decisions
        self._report_round(result)
        return result

    def final_round(self) -> FinalResult:
        """Hold the run's last round, which deploys its model; report it."""
        final, checkpoint = self.final, self.last_checkpoint
        assert final is not None and checkpoint is not None
        result = self.restarts.run(lambda: final.run(self.progress.episode, checkpoint),
                                   again="holding the final round again")  # fmt: skip
        self.progress.wall_time += result.eval_time
        self.progress.decisions += result.decisions
        self.sinks.write(result.record(self.progress.episode))
        return result

    def checkpoint(self, event: str = "checkpoint", message: str = "checkpoint {path}") -> None:
        """Save the state (unless this episode's checkpoint is already written: it is exact),
        and record it."""
        current = self._last_checkpoint_episode == self.progress.episode
        if current and event == "checkpoint":
            return
        if not current:
            self.last_checkpoint = self.checkpoints.save(self.progress.episode, self.state_dict())
            self._last_checkpoint_episode = self.progress.episode
        self.sinks.write(
            {
                "event": event,
                "episode": self.progress.episode,
                "path": str(self.last_checkpoint),
                "message": message.format(path=self.last_checkpoint),
            }
        )

    # -- state ---------------------------------------------------------------------------

    def state_dict(self) -> dict[str, Any]:
        """The run's state: the trainer's counters and every component's state dict."""
        return {
            "trainer": {
                **asdict(self.progress),
                "metrics_lines": self.journal.lines,
                "recording_id": self.recording_id,
                "behavior_name": self.env.behavior_name,  # names the exported model
            },
            "learner": self.learner.state_dict(),
            "policy": self.policy.state_dict(),
            "learning": self.learning.state_dict(),
            "profiler": self.profiler.state_dict(),
            "pipeline": self.pipeline.state_dict(),
            **({"conditions": self.conditions.state_dict()} if self.conditions is not None else {}),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Continue from what :meth:`state_dict` gave (metrics.jsonl must hold the
        ``trainer.metrics_lines`` lines the state was saved with)."""
        self.learner.load_state_dict(state["learner"])
        self.policy.load_state_dict(state["policy"])
        self.profiler.load_state_dict(state["profiler"])
        self.learning.load_state_dict(state["learning"])
        self.pipeline.load_state_dict(state.get("pipeline", {}))  # checkpoints before auto's
        if self.conditions is not None:  # a checkpoint of a run with fixed parameters has none
            self.conditions.load_state_dict(state.get("conditions", {}))
        own = state["trainer"]
        self.progress = Progress(
            episode=int(own["episode"]),
            decisions=int(own["decisions"]),
            wall_time=float(own["wall_time"]),
            solved_episode=own["solved_episode"],
            score_means=[float(s) for s in own["score_means"]],
        )
        self.recording_id = own.get("recording_id") or self.recording_id
        self._last_checkpoint_episode = None

    # -- reports -------------------------------------------------------------------------

    def _report_episode(
        self, result: EpisodeResult, episode_time: float, params: dict[str, float] | None = None
    ) -> float:
        """Record the episode; returns the trailing mean of the episode scores."""
        p = self.progress
        score_mean = float(result.scores.mean())
        p.score_means.append(score_mean)
        trailing = float(np.mean(p.score_means[-self.settings.solved_window :]))
        self.sinks.write(
            {
                "event": "episode",
                "episode": p.episode,
                "scores": [round(float(s), 4) for s in result.scores],
                "score_mean": score_mean,
                # the mean of score_mean over the last train.solved_window episodes
                "score_trailing_mean": trailing,
                "env_steps": p.decisions,
                "transitions": p.decisions * self.env.num_arms,
                "wall_time": p.wall_time,
                "episode_time": episode_time,
                "decisions": result.decisions,
                "time": {
                    "env": result.env_time,
                    "act": result.act_time,
                    "learn": result.learn_time,
                },
                "updates": self.learner.updates,
                "losses": result.losses,
                "torch_threads": self.torch_threads() if self.torch_threads else None,
                # the values of the parameters that vary, and the curricula's lessons
                **({"env_params": params} if params is not None else {}),
                **({"lessons": lessons} if (lessons := self._lesson_numbers) else {}),
            }
        )
        return trailing

    @property
    def _lesson_numbers(self) -> dict[str, int]:
        return self.conditions.lesson_numbers() if self.conditions is not None else {}

    def _check_solved(self, trailing: float) -> None:
        """Solved: the trailing mean over a full window reaches ``solved_score``."""
        p, s = self.progress, self.settings
        if p.solved_episode is not None or len(p.score_means) < s.solved_window:
            return
        if trailing >= s.solved_score:
            p.solved_episode = p.episode
            self.sinks.write(
                {
                    "event": "solved",
                    "episode": p.episode,
                    "score_trailing_mean": trailing,
                    "wall_time": p.wall_time,
                    "message": f"solved at episode {p.episode}: the mean score of the last "
                    f"{s.solved_window} episodes is {trailing:.2f} >= {s.solved_score}",
                }
            )

    def _report_round(self, r: RoundResult) -> None:
        params = self.conditions.round(r.round) if self.conditions else None
        self.sinks.write(r.record(self.profiler.variant, params))

    def _frames(
        self, episode: int, params: dict[str, float] | None = None
    ) -> Callable[[np.ndarray], None] | None:
        """For the first episode and every ``draw_every``-th after it, every ``frames_every``-th
        observation goes to the sinks as a ``frame`` (the Rerun 3D view draws it, with the
        episode's varying parameters: the goals' size)."""
        s = self.settings
        if s.frames_every is None or (episode - 1) % s.draw_every:
            return None
        start, counter = self.progress.decisions, itertools.count(1)

        def on_step(obs: np.ndarray) -> None:
            t = next(counter)
            if t % s.frames_every == 0:
                frame = {"event": "frame", "episode": episode, "env_step": start + t, "obs": obs}
                self.sinks.write(frame if params is None else {**frame, "env_params": params})

        return on_step

    def _note(self, message: str, **fields: Any) -> None:
        """A note in the run's records (what the environment's restarts say)."""
        self.sinks.write({"event": "note", **fields, "message": message})
