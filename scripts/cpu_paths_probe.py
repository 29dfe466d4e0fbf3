"""What a short piece of training computes, as hashes: the same on every CPU, or not.

Twenty updates of the default learner (or TD3) on a seeded replay buffer, then 200 decisions of
the stand-in's 20 arms acting with that learner plus seeded noise. It prints the hash of the
learner's parameters and of the environment's observations and rewards. Run it on two CPUs, or
on an emulated one of another vendor or generation (scripts/cpu_paths_check.sh), and compare.
The code paths are ``train.reproducibility``'s (reacher_agent.host.cpu_paths); an MKL_CBWR or
ATEN_CPU_CAPABILITY set in the environment is kept under ``machine``.

    python scripts/cpu_paths_probe.py [ddpg|td3] [machine|every_cpu]
"""

from __future__ import annotations

import hashlib
import sys

from reacher_agent.host import cpu_paths

cpu_paths.choose(sys.argv[2] if len(sys.argv) > 2 else "machine")  # before torch loads

import numpy as np  # noqa: E402
import torch  # noqa: E402

from reacher_agent.config import DDPGConfig  # noqa: E402
from reacher_agent.ddpg import Learner, ReplayBuffer  # noqa: E402
from unity_env import make_env  # noqa: E402
from unity_env.spec import ACT_DIM, OBS_DIM, OBS_SCALE  # noqa: E402


def main() -> None:
    algorithm = sys.argv[1] if len(sys.argv) > 1 else "ddpg"
    torch.set_num_threads(1)
    config = DDPGConfig(algorithm=algorithm)
    learner = Learner(config, OBS_DIM, ACT_DIM, OBS_SCALE, torch.device("cpu"), seed=0)
    rng = np.random.default_rng(0)
    n = 5000
    replay = ReplayBuffer(n, OBS_DIM, ACT_DIM)
    obs = (rng.standard_normal((n, OBS_DIM)) * OBS_SCALE).astype(np.float32)
    actions = rng.uniform(-1, 1, (n, ACT_DIM)).astype(np.float32)
    rewards = rng.random(n).astype(np.float32) * 0.1
    replay.add(obs, actions, rewards, obs, np.zeros(n, dtype=np.float32))
    for _ in range(20):
        learner.update(replay.sample(config.batch_size, rng))
    params = hashlib.sha256()
    for p in [*learner.actor.parameters(), *learner.critics.parameters()]:
        params.update(p.detach().numpy().tobytes())

    arms = make_env("standin", goal_speed=2.0).arms
    o = arms.reset(seed=0)
    steps = hashlib.sha256()
    for _ in range(200):
        a = learner.act(o)
        step = arms.step(np.clip(a + rng.normal(0, 0.3, a.shape), -1, 1))
        steps.update(step.obs.tobytes())
        steps.update(step.reward.tobytes())
        o = step.obs
    arms.close()
    host = cpu_paths.describe()
    print(f"{algorithm}: learner {params.hexdigest()[:16]}  env {steps.hexdigest()[:16]}  "
          f"(MKL {host['mkl_branch']}, torch {host['torch_cpu_capability']})")  # fmt: skip


if __name__ == "__main__":
    main()
