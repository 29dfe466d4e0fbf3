"""A trained policy run or written out: the wiring of ``reacher-eval`` (a checkpoint's policy or
an exported model scored on deterministic episodes), ``reacher-select`` (several models on the
same episodes) and ``reacher-export`` (a checkpoint's policy as an ML-Agents model).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from reacher_agent.config import Config
from reacher_agent.ddpg import GreedyPolicy, Learner
from reacher_agent.deploy.evaluation import evaluate
from reacher_agent.deploy.onnx_model import OnnxPolicy, export_policy, learner_from_state
from reacher_agent.training import checkpoint as ckpt
from reacher_agent.training.environments import make_arms_env, resolve_device
from reacher_agent.training.folder import RunPaths, model_file_name
from unity_env.spec import BEHAVIOR_NAME


def _does_not_fit(checkpoint: Path, error: Exception) -> ckpt.CheckpointError:
    run = RunPaths.of_checkpoint(checkpoint)
    return ckpt.CheckpointError(
        f"{checkpoint} does not fit the networks of {run.config} ({str(error).splitlines()[0]})"
    )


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
    environment (a build starts once)."""
    env = make_arms_env(config)
    try:
        return [
            evaluate(env, OnnxPolicy(model, env.obs_dim, env.act_dim), episodes, seed)
            for model in models
        ]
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
