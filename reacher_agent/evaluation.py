"""Deterministic rollouts of a policy: no exploration noise, no learning, nothing stored."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from reacher_agent import checkpoint as ckpt
from reacher_agent.config import Config
from reacher_agent.ddpg import Learner, NoisyPolicy
from reacher_agent.loop import run_episode
from unity_env.arms import ArmsEnv


def find_checkpoint(target: Path) -> tuple[Path, Path]:
    """``(checkpoint folder, config.yaml)`` for a run folder (its last checkpoint) or a
    checkpoint folder (``<run>/checkpoints/episode-NNNNNN``)."""
    target = Path(target)
    if not target.exists():
        raise FileNotFoundError(f"{target} does not exist")
    if (target / ckpt.STATE_FILE).exists():
        run_dir = target.parent.parent
        checkpoint = target
    else:
        run_dir = target
        found = ckpt.list_checkpoints(target / "checkpoints")
        if not found:
            raise FileNotFoundError(f"{target} is neither a checkpoint nor a run with checkpoints")
        checkpoint = found[-1]
    config = run_dir / "config.yaml"
    if not config.exists():
        raise FileNotFoundError(f"{config} is missing: cannot tell how the policy was trained")
    return checkpoint, config


def evaluate(env: ArmsEnv, learner: Learner, episodes: int, seed: int) -> np.ndarray:
    """Per-arm returns ``[episodes, n_arms]`` of the learner's deterministic policy."""
    policy = NoisyPolicy(learner, noise=None)
    scores = [
        run_episode(env, policy, seed=seed + episode).scores.copy() for episode in range(episodes)
    ]
    return np.array(scores)


def evaluate_checkpoint(config: Config, checkpoint: Path, episodes: int, seed: int) -> np.ndarray:
    from reacher_agent.train import make_arms_env, resolve_device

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
