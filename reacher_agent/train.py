"""The composition root: builds the environment, learner, replay, noise and sinks, runs the
episodes, keeps the results folder the way ``mlagents-learn`` users expect::

    results/<run-id>/
        config.yaml        the fully resolved configuration
        metrics.jsonl      one JSON object per line (episode, solved, checkpoint, ...)
        checkpoints/       episode-NNNNNN/ folders (see reacher_agent.checkpoint)
"""

from __future__ import annotations

import itertools
import sys
import time
import uuid
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch

from reacher_agent import checkpoint as ckpt
from reacher_agent.config import BetaLambda, Config, write_config
from reacher_agent.consensus import MixLambda, RewardProfiler, RoundResult, Scored, split_voters
from reacher_agent.ddpg import Learner, NoisyPolicy, OUNoise, ReplayBuffer
from reacher_agent.evaluation import evaluate, evaluate_candidates, plan_evaluation
from reacher_agent.loop import EpisodeResult, Learning, UpdateSchedule, run_episode
from reacher_agent.metrics import MetricsSink, Sinks
from reacher_agent.metrics.console import ConsoleSink
from reacher_agent.metrics.jsonl import JsonlSink, read_records, truncate_lines
from reacher_agent.run import (
    LineCounter,
    Progress,
    RunError,
    RunPaths,
    TrainSummary,
    episode_seed,
    eval_seed,
    exploration_sigma,
)
from reacher_agent.threads import ThreadGovernor
from unity_env import make_env
from unity_env.arms import ArmsEnv, EnvironmentCrashed


def resolve_device(name: str) -> torch.device:
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    device = torch.device(name)
    if device.type == "cuda" and not torch.cuda.is_available():
        raise RunError(f"device {name!r} asked for, but CUDA is not available; use --device cpu")
    return device


def make_profiler(
    config: Config, env: ArmsEnv, learner: Learner, replay: ReplayBuffer
) -> RewardProfiler:
    """Reward profiling wired to this learner and environment; the profiler sees only
    functions to copy, load and score parameters."""
    p = config.profiling
    lam = p.mix_lambda
    mix_lambda = (
        MixLambda(alpha=lam.beta[0], beta=lam.beta[1], clip=lam.clip)
        if isinstance(lam, BetaLambda)
        else MixLambda(fixed=lam)
    )
    voter_arms = split_voters(env.num_arms, p.voters) if p.variant != "vanilla" else []

    def evaluate(candidates: dict, round_: int) -> Scored:
        plan = plan_evaluation(voter_arms, len(candidates), p.eval_episodes)
        seeds = [eval_seed(config.train.seed, round_, j) for j in range(plan.episodes)]
        return Scored(*evaluate_candidates(env, learner.act_with, candidates, plan, seeds, replay))

    return RewardProfiler(
        p.variant,
        p.every_episodes,
        mix_lambda,
        np.random.default_rng([config.train.seed, 5]),
        get_params=lambda: learner.profiled_parameters(p.scope),
        set_params=learner.load_profiled_parameters,
        evaluate=evaluate,
    )


def frame_logger(config: Config, sinks: Sinks, progress: Progress) -> Callable | None:
    """For the first episode and the one after each profiling round, every ``frames_every``-th
    observation goes to the sinks as a ``frame`` (the Rerun 3D view draws it)."""
    episode = progress.episode + 1
    if config.rerun.mode == "off" or (episode - 1) % config.profiling.every_episodes:
        return None
    start, every = progress.decisions, config.rerun.frames_every
    counter = itertools.count(1)

    def on_step(obs: np.ndarray) -> None:
        t = next(counter)
        if t % every == 0:
            sinks.write({"event": "frame", "episode": episode, "env_step": start + t, "obs": obs})

    return on_step


def make_rerun_sink(config: Config, paths: RunPaths, num_arms: int, resume: bool) -> MetricsSink:
    """The Rerun dashboard; a resumed run logs its history again into the same recording."""
    from reacher_agent.metrics.rerun_sink import RerunSink  # rerun loads only when used

    r = config.rerun
    history = read_records(paths.metrics) if resume and paths.metrics.exists() else []
    sink = RerunSink(
        r.mode,
        recording_id=r.recording_id or paths.root.name,
        num_arms=num_arms,
        path=paths.rerun,
        url=r.url,
        bind=r.bind,
        web_port=r.web_port,
        grpc_port=r.grpc_port,
        goal_radius=0.5 * config.env.params["goal_size"],
        history=history,
    )
    if sink.viewer_url:
        print(f"Rerun web viewer: {sink.viewer_url}", file=sys.stderr, flush=True)
    return sink


def make_arms_env(config: Config, log_folder: Path | None = None) -> ArmsEnv:
    """The environment of ``config``; a Unity build writes its log into ``log_folder``."""
    env = config.env
    if env.kind == "unity":
        u = env.unity
        return make_env(
            "unity",
            file_name=u.binary,
            worker_id=u.worker_id,
            base_port=u.base_port,
            bind=u.bind,
            no_graphics=u.no_graphics,
            time_scale=u.time_scale,
            env_params=env.params,
            timeout_wait=u.timeout_wait,
            seed=config.train.seed,
            log_folder=log_folder,
            quality_level=u.quality_level,
            width=u.width,
            height=u.height,
        ).arms
    return make_env(
        env.kind,
        num_arms=env.num_arms,
        max_angular_speed=env.max_angular_speed,
        goal_height=env.goal_height,
        **env.params,
    ).arms


def train(
    config: Config,
    paths: RunPaths,
    resume: bool = False,
    console: MetricsSink | None = None,
) -> TrainSummary:
    """Train until ``train.episodes`` episodes are done (or solved, if asked to stop then)."""
    threads = ThreadGovernor(config.train.torch_threads)
    # Units that stop learning leave Adam moments decaying into subnormal floats, which x86
    # CPUs handle tens of times slower; flushing them to zero changes nothing else.
    torch.set_flush_denormal(True)
    device = resolve_device(config.ddpg.device)
    seed = config.train.seed

    env = make_arms_env(config, log_folder=paths.root)
    if config.profiling.variant != "vanilla" and config.profiling.voters > env.num_arms:
        env.close()
        raise RunError(
            f"profiling.voters is {config.profiling.voters} but the environment has "
            f"{env.num_arms} arms: every voter needs at least one arm of its own"
        )
    learner = Learner(config.ddpg, env.obs_dim, env.act_dim, env.obs_scale, device, seed)
    noise = OUNoise(
        env.num_arms,
        env.act_dim,
        config.ddpg.ou_theta,
        config.ddpg.ou_sigma,
        np.random.default_rng([seed, 1]),
    )
    policy = NoisyPolicy(learner, noise, np.random.default_rng([seed, 6]))
    replay = ReplayBuffer(config.ddpg.buffer_size, env.obs_dim, env.act_dim)
    learning = Learning(
        learner=learner,
        replay=replay,
        schedule=UpdateSchedule(
            config.ddpg.update_every,
            config.ddpg.gradient_steps,
            config.ddpg.learning_starts,
            config.ddpg.batch_size,
        ),
        rng=np.random.default_rng([seed, 2]),
        threads=threads,
    )

    profiler = make_profiler(config, env, learner, replay)

    progress = Progress()
    if resume:
        restored = _restore(paths, learner, policy, learning, progress, profiler)
        truncate_lines(paths.metrics, progress.metrics_lines)
    if config.rerun.mode != "off" and config.rerun.recording_id is None:
        config.rerun.recording_id = f"{paths.root.name}-{uuid.uuid4().hex[:12]}"
    write_config(config, paths.config)

    sink_list: list[MetricsSink] = [JsonlSink(paths.metrics), LineCounter(progress)]
    if config.rerun.mode != "off":
        sink_list.append(make_rerun_sink(config, paths, env.num_arms, resume))
    sink_list.append(console or ConsoleSink(config.train.episodes, progress.episode))
    sinks = Sinks(sink_list)
    if resume:
        sinks.write(
            {"event": "note", "message": f"resumed from {restored} (episode {progress.episode})"}
        )

    last_checkpoint: Path | None = None
    interrupted = False

    def checkpoint(event: str = "checkpoint", message: str = "checkpoint {path}") -> None:
        nonlocal last_checkpoint
        # A checkpoint of this episode already written is exact; don't write it twice.
        current = last_checkpoint is not None and last_checkpoint.name == ckpt.checkpoint_name(
            progress.episode
        )
        if current and event == "checkpoint":
            return
        if not current:
            last_checkpoint = ckpt.save_checkpoint(
                paths.checkpoints,
                progress.episode,
                _state(config, learner, policy, learning, progress, profiler),
                replay if config.checkpoint.save_replay else None,
                config.checkpoint.keep_last,
            )
        sinks.write(
            {
                "event": event,
                "episode": progress.episode,
                "path": str(last_checkpoint),
                "message": message.format(path=last_checkpoint),
            }
        )

    restarts = 0

    def recover(error: EnvironmentCrashed, what: str) -> None:
        """A build that died is started again, up to env.unity.max_restarts times a run."""
        nonlocal restarts
        if restarts >= config.env.unity.max_restarts:
            raise EnvironmentCrashed(
                f"the environment crashed again ({error}); it was restarted {restarts} times "
                f"already (env.unity.max_restarts). Resume with --resume once it is fixed."
            ) from None
        restarts += 1
        sinks.write(
            {"event": "note", "restarts": restarts,
             "message": f"environment crashed ({error}); restarting it "
             f"({restarts}/{config.env.unity.max_restarts}) and {what}"}
        )  # fmt: skip
        env.restart()

    try:
        while progress.episode < config.train.episodes:
            if config.train.stop_when_solved and progress.solved_episode is not None:
                break
            started = time.perf_counter()
            noise.sigma = exploration_sigma(config, progress.episode + 1)
            policy.uniform = len(replay) < config.ddpg.learning_starts  # the warm-up
            try:
                result = run_episode(
                    env,
                    policy,
                    episode_seed(seed, progress.episode + 1),
                    learning,
                    on_step=frame_logger(config, sinks, progress),
                )
            except EnvironmentCrashed as error:
                recover(error, f"playing episode {progress.episode + 1} again")
                continue
            episode_time = time.perf_counter() - started
            progress.episode += 1
            progress.decisions += result.decisions
            progress.wall_time += episode_time
            _report(sinks, config, env, progress, result, episode_time, learner.updates)
            if profiler.due(progress.episode):
                while True:
                    try:
                        round_result = profiler.run_round(progress.episode)
                        break
                    except EnvironmentCrashed as error:
                        recover(error, "running the profiling round again")
                progress.wall_time += round_result.eval_time
                progress.decisions += round_result.eval_decisions
                _report_round(sinks, config, round_result)
            if progress.episode % config.checkpoint.every_episodes == 0:
                checkpoint()
    except KeyboardInterrupt:
        interrupted = True
        # A new checkpoint holds the interrupted episode's transitions too; that episode is
        # not counted, and a resumed run starts the next one.
        checkpoint("interrupted", "interrupted: saved {path}; continue with --resume")
    else:
        checkpoint()
    finally:
        sinks.close()
        env.close()
    return TrainSummary(
        paths, progress.episode, progress.solved_episode, interrupted, last_checkpoint
    )


def _report(
    sinks: Sinks,
    config: Config,
    env: ArmsEnv,
    progress: Progress,
    result: EpisodeResult,
    episode_time: float,
    total_updates: int,
) -> None:
    score_mean = float(result.scores.mean())
    progress.score_means.append(score_mean)
    window = config.train.solved_window
    avg = float(np.mean(progress.score_means[-window:]))
    sinks.write(
        {
            "event": "episode",
            "episode": progress.episode,
            "scores": [round(float(s), 4) for s in result.scores],
            "score_mean": score_mean,
            "score_avg100": avg,
            "env_steps": progress.decisions,
            "transitions": progress.decisions * env.num_arms,
            "wall_time": progress.wall_time,
            "episode_time": episode_time,
            "decisions": result.decisions,
            "time": {"env": result.env_time, "act": result.act_time, "learn": result.learn_time},
            "updates": total_updates,
            "losses": result.losses,
            "torch_threads": torch.get_num_threads(),
        }
    )
    full_window = len(progress.score_means) >= window
    if progress.solved_episode is None and full_window and avg >= config.train.solved_score:
        progress.solved_episode = progress.episode
        sinks.write(
            {
                "event": "solved",
                "episode": progress.episode,
                "score_avg100": avg,
                "wall_time": progress.wall_time,
                "message": f"solved at episode {progress.episode}: the mean score of the last "
                f"{window} episodes is {avg:.2f} >= {config.train.solved_score}",
            }
        )


def _report_round(sinks: Sinks, config: Config, r: RoundResult) -> None:
    v = r.vote
    scores = {name: [round(x, 4) for x in means] for name, means in v.voter_means.items()}
    summary = ", ".join(
        f"{name} {v.overall_means[name]:.2f} ({v.ballots[name]} votes)" for name in v.ballots
    )
    sinks.write(
        {
            "event": "profiling",
            "round": r.round,
            "episode": r.episode,
            "variant": config.profiling.variant,
            "lambda": r.lam,
            "scores": scores,
            "ballots": v.ballots,
            "winner": v.winner,
            "eval_episodes": r.eval_episodes,
            "eval_time": r.eval_time,
            "message": f"profiling round {r.round} at episode {r.episode}: {summary} "
            f"-> {v.winner} (lambda {r.lam:.3f}, {r.eval_episodes} eval episodes, "
            f"{r.eval_time:.1f}s)",
        }
    )


def _state(
    config: Config,
    learner: Learner,
    policy: NoisyPolicy,
    learning: Learning,
    progress: Progress,
    profiler: RewardProfiler,
) -> dict[str, Any]:
    return {
        "profiler": profiler.state_dict(),
        "config": config.to_dict(),
        "learner": learner.state_dict(),
        "noise": policy.noise.state_dict(),
        "warmup_rng": policy.rng.bit_generator.state,
        "replay_rng": learning.rng.bit_generator.state,
        "decisions_done": learning.decisions_done,
        "episode": progress.episode,
        "decisions": progress.decisions,
        "wall_time": progress.wall_time,
        "solved_episode": progress.solved_episode,
        "metrics_lines": progress.metrics_lines,
        "score_means": list(progress.score_means),
    }


def _restore(
    paths: RunPaths,
    learner: Learner,
    policy: NoisyPolicy,
    learning: Learning,
    progress: Progress,
    profiler: RewardProfiler,
) -> Path:
    latest = ckpt.list_checkpoints(paths.checkpoints)[-1]
    state = ckpt.load_checkpoint(latest)
    try:
        learner.load_state_dict(state["learner"])
        policy.noise.load_state_dict(state["noise"])
        policy.rng.bit_generator.state = state["warmup_rng"]
        profiler.load_state_dict(state["profiler"])
    except (KeyError, RuntimeError, ValueError) as error:
        raise ckpt.CheckpointError(
            f"{latest} does not fit this run's networks ({error.__class__.__name__}: "
            f"{str(error).splitlines()[0]}); was the configuration changed since?"
        ) from None
    learning.rng.bit_generator.state = state["replay_rng"]
    learning.decisions_done = int(state["decisions_done"])
    replay_path = ckpt.replay_file(latest)
    if replay_path is not None:
        try:
            learning.replay.load(replay_path)
        except ValueError as error:
            raise ckpt.CheckpointError(f"cannot resume: {error}") from None
    progress.episode = int(state["episode"])
    progress.decisions = int(state["decisions"])
    progress.wall_time = float(state["wall_time"])
    progress.solved_episode = state["solved_episode"]
    progress.metrics_lines = int(state["metrics_lines"])
    progress.score_means[:] = [float(s) for s in state["score_means"]]
    return latest


def evaluate_checkpoint(config: Config, checkpoint: Path, episodes: int, seed: int) -> np.ndarray:
    """Per-arm returns ``[episodes, n_arms]`` of a checkpoint's deterministic policy."""
    state = ckpt.load_checkpoint(checkpoint)
    env = make_arms_env(config)
    try:
        device = resolve_device(config.ddpg.device)
        learner = Learner(config.ddpg, env.obs_dim, env.act_dim, env.obs_scale, device, seed=0)
        try:
            learner.load_state_dict(state["learner"])
        except (KeyError, RuntimeError) as error:
            raise ckpt.CheckpointError(
                f"{checkpoint} does not fit the networks of {checkpoint.parent.parent}/config.yaml "
                f"({str(error).splitlines()[0]})"
            ) from None
        return evaluate(env, learner, episodes, seed)
    finally:
        env.close()
