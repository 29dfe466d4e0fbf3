"""The composition root: builds the environment, learner, policy, replay, profiler and sinks of
a run from its configuration and folder, wires them into a
:class:`~reacher_agent.training.trainer.Trainer`, and hands them over as a
:class:`~reacher_agent.run.run.Run` (:func:`build_run`); a resumed run's steps are
:func:`resume_point` and :func:`restore`. What runs a trained
policy (``reacher-eval``, ``-select``, ``-export``) is :mod:`reacher_agent.deploy.policies`; the
run folder's layout is :class:`~reacher_agent.run.folder.RunPaths`'.
"""

from __future__ import annotations

import sys
import uuid
from pathlib import Path
from typing import Any, NamedTuple

import torch

from reacher_agent.config import BetaLambda, Config, write_config
from reacher_agent.consensus import MixLambda, RewardProfiler
from reacher_agent.ddpg import (
    ExplorationPolicy,
    Learner,
    NoiseSchedule,
    OUNoise,
    Profiled,
    ReplayBuffer,
)
from reacher_agent.deploy.final_round import FinalRound
from reacher_agent.deploy.onnx_model import export_policy
from reacher_agent.host import cpu_paths
from reacher_agent.host.threads import govern_threads
from reacher_agent.metrics import MetricsSink, Sinks
from reacher_agent.metrics.console import ConsoleSink
from reacher_agent.metrics.jsonl import JsonlSink, read_records, truncate_lines
from reacher_agent.run import checkpoint as ckpt
from reacher_agent.run.environments import make_arms_env, resolve_device
from reacher_agent.run.folder import RunError, RunPaths
from reacher_agent.run.run import Run, copy_atomically
from reacher_agent.training.conditions import EnvConditions
from reacher_agent.training.episode import StoreAndLearn, UpdateSchedule
from reacher_agent.training.rollouts import CandidateRollouts
from reacher_agent.training.streams import Stream, rng
from reacher_agent.training.trainer import Trainer, TrainSettings, TrainSummary
from unity_env.arms import ArmsEnv
from unity_env.geometry import goal_radius


def make_profiler(
    config: Config,
    env: ArmsEnv,
    learner: Learner,
    replay: ReplayBuffer,
    conditions: EnvConditions | None = None,
) -> RewardProfiler:
    """Reward profiling wired to this learner and environment; the profiler sees only
    functions to copy, load and score parameters (with fewer arms than voters, the voters take
    turns: :func:`voter_turns` says so in the run's records)."""
    p = config.profiling
    lam = p.mix_lambda
    mix_lambda = (
        MixLambda(alpha=lam.beta[0], beta=lam.beta[1], clip=lam.clip)
        if isinstance(lam, BetaLambda)
        else MixLambda(fixed=lam)
    )
    return RewardProfiler(
        p.variant,
        p.every_episodes,
        num_arms=env.num_arms,
        voters=p.voters,
        eval_episodes=p.eval_episodes,
        mix_lambda=mix_lambda,
        rng=rng(config.train.seed, Stream.MIX_LAMBDA),
        get_params=lambda: learner.profiled(p.scope, p.restore),
        set_params=learner.load_profiled,
        from_state_dict=Profiled.from_state_dict,
        rollouts=CandidateRollouts(
            env,
            learner.policy_with,
            config.train.seed,
            store=replay,
            conditions=conditions.round if conditions is not None else None,
        ),
        old_margin=p.old_margin,
    )


def make_final_round(
    config: Config, env: ArmsEnv, paths: RunPaths, learner: Learner, profiler: RewardProfiler
) -> FinalRound | None:
    """The run's last round (``profiling.final_episodes``; 0: none), against the policy the
    profiler accepted last, or with profiling off the last checkpoints'."""
    p = config.profiling
    if not p.final_episodes:
        return None

    def accepted() -> tuple[int, dict[str, torch.Tensor]] | None:
        if profiler.rounds == 0 or profiler.accepted is None:
            return None
        return profiler.rounds * p.every_episodes, profiler.accepted.actor

    return FinalRound(
        env,
        paths,
        env.behavior_name,
        export=lambda params, path: export_policy(learner, path, params),
        accepted=accepted,
        episodes=p.final_episodes,
        # as reacher-eval scores it: the build's defaults for the parameters that vary
        options=config.env.fixed_params if config.env.varying_params else None,
        solved_score=config.train.solved_score,
        seeded=config.env.kind != "unity",  # a build takes its seed once, at launch
    )


def make_rerun_sink(
    config: Config, paths: RunPaths, num_arms: int, recording_id: str, resume: bool
) -> MetricsSink:
    """The Rerun dashboard; a resumed run logs its history again into the same recording."""
    from reacher_agent.metrics.rerun_sink import RerunSink  # rerun loads only when used

    r = config.rerun
    history = read_records(paths.metrics) if resume and paths.metrics.exists() else []
    sink = RerunSink(
        r.mode,
        recording_id=recording_id,
        num_arms=num_arms,
        path=paths.rerun,
        url=r.url,
        bind=r.bind,
        web_port=r.web_port,
        grpc_port=r.grpc_port,
        goal_radius=goal_radius(config.env.fixed_params["goal_size"]),
        solved_score=config.train.solved_score,
        window=config.train.solved_window,
        history=history,
        keep_viewer=r.keep_viewer,
        conditions=bool(config.env.varying_params),
        voters=config.profiling.voters,
    )
    if sink.viewer_url:
        print(f"Rerun web viewer: {sink.viewer_url}", file=sys.stderr, flush=True)
    return sink


def build_run(
    config: Config,
    paths: RunPaths,
    resume: bool = False,
    console: MetricsSink | None = None,
    note: str | None = None,
    editor_port: Any = None,
) -> Run:
    """The run of ``config`` in ``paths``, built and ready to :meth:`~Run.train`: continued
    from its last checkpoint with ``resume``. ``note`` goes into the run's records first (what
    was done about its folder); ``editor_port`` is the Unity Editor's port, if the command
    opened it already (:func:`unity_env.trainer_side.port.open_editor_port`). What it opened is
    closed if building fails."""
    problem = cpu_paths.mismatch(config.train.reproducibility)  # chosen before torch loaded
    if problem is not None:
        raise RunError(problem)
    threads, host = govern_threads(config)
    device = resolve_device(config.ddpg.device)
    seed, d = config.train.seed, config.ddpg

    env = make_arms_env(
        config, log_folder=paths.logs, pipelined=config.pipelined is True, port=editor_port
    )
    sinks: Sinks | None = None
    try:
        learner = Learner(d, env.obs_dim, env.act_dim, env.obs_scale, device, seed)
        initialized = None  # before the profiler takes its first old: the networks started from
        if config.train.initialize_from is not None and not resume:
            initialized = initialize_networks(learner, config.train.initialize_from, paths)
        noise = OUNoise(env.num_arms, env.act_dim, d.ou_theta, d.ou_sigma, rng(seed, Stream.NOISE))
        policy = ExplorationPolicy(
            learner,
            noise,
            NoiseSchedule(d.ou_sigma, d.ou_sigma_decay, d.ou_sigma_min),
            rng(seed, Stream.WARMUP),
        )
        replay = ReplayBuffer(d.buffer_size, env.obs_dim, env.act_dim, d.n_step, d.gamma)
        schedule = UpdateSchedule(d.update_every, d.gradient_steps, d.learning_starts,
                                  d.batch_size, d.early_update_every, d.early_score)  # fmt: skip
        learning = StoreAndLearn(learner, replay, schedule, rng(seed, Stream.REPLAY),
                                 around_updates=threads.round)  # fmt: skip
        conditions = None
        if config.env.varying_params:
            conditions = EnvConditions(config.env.varying_params, seed, config.train.episodes,
                                       env.behavior_name)  # fmt: skip
        profiler = make_profiler(config, env, learner, replay, conditions)

        point = resume_point(paths) if resume else None
        saved = point.state["trainer"] if point else {"metrics_lines": 0, "episode": 0}
        recording_id = (
            config.rerun.recording_id
            or saved.get("recording_id")
            or f"{paths.run_id}-{uuid.uuid4().hex[:12]}"
        )
        write_config(config, paths.config)

        journal = JsonlSink(paths.metrics, lines=saved["metrics_lines"])
        sinks = Sinks([journal])
        if config.rerun.mode != "off":
            sinks.sinks.append(make_rerun_sink(config, paths, env.num_arms, recording_id, resume))
        if config.tensorboard.enabled:
            from reacher_agent.metrics.tensorboard_sink import TensorBoardSink

            # a resumed run: TensorBoard hides what was logged after its checkpoint's step
            purge = saved["decisions"] * env.num_arms + 1 if point is not None else None
            sinks.sinks.append(
                TensorBoardSink(paths.behavior(env.behavior_name), env.num_arms, purge)
            )
        t = config.train
        sinks.sinks.append(console or ConsoleSink(t.episodes, saved["episode"], t.solved_window))

        model = paths.model(env.behavior_name)  # Reacher.onnx, beside every checkpoint too

        def keep_model(episode: int, checkpoint: Path) -> None:  # checkpoint.keep_models
            kept = paths.kept_model(env.behavior_name, episode)
            kept.parent.mkdir(exist_ok=True)
            copy_atomically(checkpoint / model.name, kept)

        writer = ckpt.CheckpointWriter(
            paths.checkpoints,
            config.checkpoint.keep_last,
            replay if config.checkpoint.save_replay else None,
            extras=lambda folder: export_policy(learner, folder / model.name),
            keep=keep_model if config.checkpoint.keep_models else None,
        )
        final = make_final_round(config, env, paths, learner, profiler)
        trainer = Trainer(
            env, learner, policy, learning, profiler, sinks, journal, writer,
            TrainSettings.from_config(config), recording_id, conditions, final,
            torch_threads=lambda: threads.threads,
        )  # fmt: skip
        sinks.write({"event": "host", **host})
        about = getattr(env, "about", None)  # a Unity player: which protocol it speaks
        if about:
            sinks.write({"event": "environment", **about})
        turns = voter_turns(config, env.num_arms, profiler)
        for message in (note, initialized, turns, *(f"warning: {w}" for w in config.warnings)):
            if message is not None:
                sinks.write({"event": "note", "message": message})
        if point is not None:
            restore(trainer, replay, point)
        return Run(trainer, env, sinks, paths, model)
    except BaseException:
        try:
            env.close()  # first: a build is never left running, whatever the sinks do
        finally:
            if sinks is not None:
                sinks.close()
        raise


def voter_turns(config: Config, num_arms: int, profiler: RewardProfiler) -> str | None:
    """What the run says when its voters take turns (fewer arms than voters), else None."""
    plan, p = profiler.plan, config.profiling
    if plan is None or plan.turns == 1:
        return None
    arms = f"{num_arms} arm" + ("s" if num_arms > 1 else "")
    return (
        f"profiling: {p.voters} voters and {arms}, so the voters take turns ({plan.turns} of "
        f"them), each voter with its own {p.eval_episodes} rollouts of every candidate as the "
        f"paper's: {plan.episodes} evaluation episodes a round, every "
        f"{p.every_episodes} training episodes (fewer profiling.voters or a larger "
        "profiling.every_episodes make rounds cheaper)"
    )


def train(config: Config, paths: RunPaths, **build: Any) -> TrainSummary:
    """Build the run (:func:`build_run`'s arguments), train it, close it."""
    with build_run(config, paths, **build) as run:
        return run.train()


# -- resuming: the checkpoint a run continues from, and what it gives back -------------------


class ResumePoint(NamedTuple):
    checkpoint: Path
    state: dict[str, Any]


def resume_point(paths: RunPaths) -> ResumePoint:
    """The run's last checkpoint, and the folder made to agree with it: ``metrics.jsonl`` cut
    back to the lines the checkpoint counted, and the models kept after it removed (they belong
    to a future the resumed run plays again)."""
    latest = ckpt.list_checkpoints(paths.checkpoints)[-1]
    state = ckpt.load_checkpoint(latest)
    truncate_lines(paths.metrics, state["trainer"]["metrics_lines"])
    for episode, kept in paths.kept_models():
        if episode > state["trainer"]["episode"]:
            kept.unlink()
    return ResumePoint(latest, state)


def restore(trainer: Trainer, replay: ReplayBuffer, point: ResumePoint) -> None:
    """Load a checkpoint into the trainer (its components) and the replay buffer, and say so
    in the run's records."""
    try:
        trainer.load_state_dict(point.state)
    except (KeyError, RuntimeError, ValueError) as error:
        raise ckpt.CheckpointError(
            f"{point.checkpoint} does not fit this run's networks ({error.__class__.__name__}: "
            f"{str(error).splitlines()[0]}); was the configuration changed since?"
        ) from None
    replay_path = ckpt.replay_file(point.checkpoint)
    if replay_path is not None:
        try:
            replay.load(replay_path)
        except ValueError as error:
            raise ckpt.CheckpointError(f"cannot resume: {error}") from None
    done = trainer.progress.episode
    trainer.sinks.write(
        {"event": "note", "message": f"resumed from {point.checkpoint} (episode {done})"}
    )


def initialize_networks(learner: Learner, source: str, paths: RunPaths) -> str:
    """Load the networks of ``source``'s last checkpoint (a run id in this run's results
    folder, or a run folder) into ``learner``; returns what was done, for the run's records."""
    run = RunPaths(paths.root.parent / source)  # a run id first, as mlagents-learn's
    if not run.root.is_dir() and RunPaths(Path(source)).config.exists():
        run = RunPaths(Path(source))
    if not run.root.is_dir():
        raise RunError(f"--initialize-from {source}: there is no run {run.root}")
    found = ckpt.list_checkpoints(run.checkpoints)
    if not found:
        raise RunError(f"--initialize-from {source}: {run.root} has no checkpoint to start from")
    state = ckpt.load_checkpoint(found[-1])["learner"]
    ours = learner.network_shapes()
    theirs = {part: {k: list(v.shape) for k, v in state[part].items()} for part in ours}
    if theirs != ours:
        differences = [
            f"{part} {key}: {there or 'none'} there, {here or 'none'} here"
            for part in ours
            for key in sorted(set(theirs[part]) | set(ours[part]))
            if (there := theirs[part].get(key)) != (here := ours[part].get(key))
        ]
        more = f" (and {len(differences) - 4} more)" if len(differences) > 4 else ""
        raise ckpt.CheckpointError(
            f"--initialize-from {source}: the networks of {found[-1]} do not fit this run's "
            f"configuration ({'; '.join(differences[:4])}{more}); give ddpg the sizes that run "
            f"had (its {run.config.name} says them)"
        )
    learner.load_networks(state)
    return (f"the networks start from {found[-1]} (--initialize-from {source}); the replay, "
            "the optimizers and the counters start fresh")  # fmt: skip
