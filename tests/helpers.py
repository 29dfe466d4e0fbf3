"""What the test files share: the console scripts' folder, a small and fast training
configuration, ``train()`` through ``reacher-train``, and readers of a run's records. (Helpers,
not fixtures: they are plain functions the tests call.)"""

import os
import shlex
import subprocess
import sys
from pathlib import Path

from reacher_agent.metrics.jsonl import read_records

BIN = Path(sys.executable).parent
DATA = Path(__file__).parent / "data"
# Small and fast, but every part real: the stand-in, DDPG updates, checkpoints with replay. No
# final round (its own tests, test_final_round, hold one): it would add two evaluation episodes
# per candidate to every short run.

FAST = [
    "--set", "ddpg.actor_hidden=[32]", "--set", "ddpg.critic_hidden=[32]",
    "--set", "ddpg.buffer_size=30000", "--set", "ddpg.learning_starts=200",
    "--set", "ddpg.update_every=25", "--set", "env.num_arms=4",
    "--set", "train.torch_threads=1",
    "--set", "profiling.voters=2", "--set", "profiling.eval_episodes=2",
    "--set", "profiling.final_episodes=0",
]  # fmt: skip


# The Rerun and TensorBoard sinks, off for runs whose tests read neither (their own tests,
# test_rerun and test_tensorboard, and the stop-signal tests here run with them): importing
# Rerun and writing both costs each short run about a second.

SINKS_OFF = ["--rerun", "off", "--set", "tensorboard.enabled=false"]


# A command that runs reacher-train on another (emulated) CPU, e.g. "qemu-x86_64 -cpu EPYC-Rome"
# (scripts/cpu_paths_check.sh): the script then runs as ``python reacher-train``.

LAUNCHER = shlex.split(os.environ.get("REACHER_TEST_LAUNCHER", ""))


def train(tmp_path, *args, check=True, env=None, sinks=False):
    launch = [*LAUNCHER, sys.executable] if LAUNCHER else []
    cmd = [*launch, str(BIN / "reacher-train"), "--results-dir", str(tmp_path), *FAST,
           *([] if sinks else SINKS_OFF), *args]  # fmt: skip
    env = {**os.environ, **env} if env else None
    timeout = 300 if not LAUNCHER else 3600  # an emulated CPU is tens of times slower
    result = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env)
    if check:
        assert result.returncode == 0, result.stderr
    return result


def records(run_dir, event="episode"):
    return read_records(Path(run_dir) / "metrics.jsonl", event)


def curve(run_dir):
    """What must not change between a run and its resumed twin (not the times)."""
    keep = ("episode", "scores", "score_mean", "score_trailing_mean", "env_steps", "updates",
            "losses")  # fmt: skip
    return [{k: r[k] for k in keep} for r in records(run_dir)]


def records_exist(run_dir):
    return (run_dir / "metrics.jsonl").exists() and bool(records(run_dir))
