"""A trained policy run or written out: the wiring of ``reacher-eval`` (a checkpoint's policy or
an exported model scored on deterministic episodes), ``reacher-select`` (several models on the
same episodes) and ``reacher-export`` (a checkpoint's policy as an ML-Agents model).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from reacher_agent.config import Config
from reacher_agent.ddpg import GreedyPolicy, Learner
from reacher_agent.deploy.evaluation import can_play_together, evaluate, evaluate_together
from reacher_agent.deploy.onnx_model import OnnxPolicy, export_policy, learner_from_state
from reacher_agent.run import checkpoint as ckpt
from reacher_agent.run.environments import make_arms_env, resolve_device
from reacher_agent.run.folder import RunPaths, model_file_name
from unity_env.arms import ArmsEnv
from unity_env.spec import BEHAVIOR_NAME


def _does_not_fit(checkpoint: Path, error: Exception) -> ckpt.CheckpointError:
    run = RunPaths.of_checkpoint(checkpoint)
    return ckpt.CheckpointError(
        f"{checkpoint} does not fit the networks of {run.config} ({str(error).splitlines()[0]})"
    )


def seeded_env(config: Config, seed: int) -> ArmsEnv:
    """The environment of ``config`` to score on. The stand-in replays an episode for each
    seed (``seed + e`` for episode ``e``); a Unity build takes its seed once, at launch, so it is
    launched with ``seed``: the same seed gives it the same start (its own goals, not the
    stand-in's), and its later episodes follow from it."""
    if config.env.kind == "unity":
        config = config.model_copy(update={"train": config.train.model_copy(update={"seed": seed})})
    return make_arms_env(config)


def evaluate_checkpoint(config: Config, checkpoint: Path, episodes: int, seed: int) -> np.ndarray:
    """Per-arm returns ``[episodes, n_arms]`` of a checkpoint's deterministic policy."""
    state = ckpt.load_checkpoint(checkpoint)
    env = seeded_env(config, seed)
    try:
        device = resolve_device(config.ddpg.device)
        learner = Learner(config.ddpg, env.obs_dim, env.act_dim, env.obs_scale, device, seed=0)
        try:
            learner.load_state_dict(state["learner"])
        except (KeyError, RuntimeError) as error:
            raise _does_not_fit(checkpoint, error) from None
        return evaluate(env, GreedyPolicy(learner), episodes, seed)
    finally:
        env.close()


def evaluate_model(config: Config, model: Path, episodes: int, seed: int) -> np.ndarray:
    """Per-arm returns ``[episodes, n_arms]`` of an exported ``.onnx`` model, run by
    onnxruntime on the environment of ``config``."""
    return evaluate_models(config, [model], episodes, seed)[0]


def evaluate_models(
    config: Config, models: list[Path], episodes: int, seed: int
) -> list[np.ndarray]:
    """:func:`evaluate_model` of each model, on the same episodes (the same seeds) of one
    environment. A build (launched once) replays no episode: there the models play at once,
    each on its own arms, swapped every episode (:func:`evaluate_together`), where it has an
    arm for each."""
    env = seeded_env(config, seed)
    try:
        policies = [OnnxPolicy(model, env.obs_dim, env.act_dim) for model in models]
        if config.env.kind == "unity" and can_play_together(env, len(policies)):
            return evaluate_together(env, policies, episodes)
        return [evaluate(env, policy, episodes, seed) for policy in policies]
    finally:
        env.close()


def export_checkpoint(
    config: Config, checkpoint: Path, output: Path | None = None, folder: Path | None = None
) -> Path:
    """Write a checkpoint's policy as an ML-Agents model: at ``output``, or into ``folder``
    (default: the checkpoint's), named after the behavior it was trained on (``Reacher.onnx``)."""
    state = ckpt.load_checkpoint(checkpoint)
    try:
        learner = learner_from_state(config.ddpg, state["learner"])
    except (KeyError, RuntimeError, ValueError) as error:
        raise _does_not_fit(checkpoint, error) from None
    if output is None:
        behavior = state["trainer"].get("behavior_name") or BEHAVIOR_NAME  # format 1: none kept
        output = Path(folder or checkpoint) / model_file_name(behavior)
    return export_policy(learner, output)
