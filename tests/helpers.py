"""What the test files share (no test file imports another): the console scripts' folder, a
small and fast training configuration, ``train()`` through ``reacher-train``, readers of a
run's records, its recording and its TensorBoard files, a small learner and random batches, a
crashing build, a cloned policy. (Helpers, not fixtures: plain functions the tests call; what
they need of torch, rerun or TensorBoard is imported when they are called.)"""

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
    "--set", "ddpg.update_every=25", "--set", "ddpg.early_update_every=null",
    "--set", "env.num_arms=4",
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


# -- a small learner, random transitions, and a deep comparison of states ------------------

OBS, ACT = 6, 2  # the sizes of small_learner's networks and random_batch's transitions


def small_learner(algorithm="ddpg", **kw):
    """A Learner of ``[16]`` hidden units on OBS observations and ACT actions (``kw``: more of
    ``DDPGConfig``'s values)."""
    import numpy as np
    import torch

    from reacher_agent.config import DDPGConfig
    from reacher_agent.ddpg.learner import Learner

    config = DDPGConfig(algorithm=algorithm, actor_hidden=[16], critic_hidden=[16], **kw)
    return Learner(config, OBS, ACT, np.full(OBS, 2.0, np.float32), torch.device("cpu"), seed=0)


def random_batch(n=32, seed=0, terminated=0.0):
    """``n`` random transitions of OBS observations and ACT actions (one-step)."""
    import numpy as np

    from reacher_agent.ddpg.replay import Batch

    rng = np.random.default_rng(seed)
    f = np.float32
    return Batch(
        rng.standard_normal((n, OBS)).astype(f),
        rng.uniform(-1, 1, (n, ACT)).astype(f),
        rng.uniform(0, 0.04, n).astype(f),
        rng.standard_normal((n, OBS)).astype(f),
        np.full(n, terminated, dtype=f),
    )


def assert_same(a, b, path="state"):
    """Nested dicts, lists and tensors equal bit for bit (``path`` names where they differ)."""
    import torch

    if isinstance(a, torch.Tensor):
        assert torch.equal(a, b), path
    elif isinstance(a, dict):
        assert a.keys() == b.keys(), path
        for k in a:
            assert_same(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, list | tuple):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            assert_same(x, y, f"{path}[{i}]")
    else:
        assert a == b, path


# -- a crashing build -----------------------------------------------------------------------


def dying_build(tmp_path, after_steps):
    """A test double of a crashing player around the real stand-in build: its first launch
    dies (exit 1, no goodbye) after ``after_steps`` steps, mid-episode; later launches run
    normally."""
    marker = tmp_path / "crashed-once"
    script = tmp_path / "Dying.x86_64"
    script.write_text(
        f"#!{sys.executable}\n"
        "import os, sys\n"
        "from unity_env.player_side import api1, cli\n"
        f"if not os.path.exists({str(marker)!r}):\n"
        f"    open({str(marker)!r}, 'w').close()\n"
        "    step, steps = api1.Api1Player._step, [0]\n"
        "    def dying(self, rl_input):\n"
        "        steps[0] += 1\n"
        f"        if steps[0] > {after_steps}:\n"
        "            os._exit(1)\n"
        "        return step(self, rl_input)\n"
        "    api1.Api1Player._step = dying\n"
        "sys.exit(cli.main())\n"
    )
    script.chmod(0o755)
    return script


# -- a skilled policy without training ------------------------------------------------------


def cloned_actor(learner, seed=0):
    """Fit ``learner``'s actor to the scripted controller's actions (behaviour cloning, 1000
    steps, a few seconds): a policy that scores about 37 of 40, what a trained one scores,
    without training (3000 steps scored no better)."""
    import numpy as np
    import torch

    from unity_env.scripted import ReachController
    from unity_env.standin import StandinReacher

    env, controller, rng = StandinReacher(20), ReachController(), np.random.default_rng(seed)
    observations, actions = [], []
    for episode in range(2):
        obs = env.reset(seed=episode)
        for _ in range(1000):
            target = np.clip(controller(obs), -1, 1)
            observations.append(obs)
            actions.append(target)
            obs = env.step(np.clip(target + rng.normal(0, 0.3, target.shape), -1, 1)).obs
    x = torch.as_tensor(np.concatenate(observations), dtype=torch.float32)
    y = torch.as_tensor(np.concatenate(actions), dtype=torch.float32)
    optimizer = torch.optim.Adam(learner.actor.parameters(), lr=1e-3)
    generator = torch.Generator().manual_seed(seed)
    threads = torch.get_num_threads()
    # one thread: beside the other worker's test, two spinning OpenMP threads collapse (this
    # fit took 93 s instead of 16 beside a training test)
    torch.set_num_threads(1)
    try:
        for _ in range(1000):
            batch = torch.randint(0, len(x), (256,), generator=generator)
            loss = ((learner.actor(learner.normalizer(x[batch])) - y[batch]) ** 2).mean()
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
    finally:
        torch.set_num_threads(threads)


# -- a run's recording and TensorBoard files, read back -------------------------------------


def recording(path):
    """A Rerun recording: entity path -> list of (episode, values) rows, and its reader."""
    import rerun.chunk as rc

    reader = rc.RrdReader(path)
    rows: dict[str, list] = {}
    for chunk in reader.stream().to_chunks():
        batch = chunk.to_record_batch()
        names = batch.schema.names
        if "episode" not in names:
            continue
        value_col = next((n for n in names if n.endswith((":scalars", ":text", ":strips"))), None)
        if value_col is None:
            value_col = next(n for n in names if ":" in n)
        for ep, value in zip(
            batch.column("episode").to_pylist(), batch.column(value_col).to_pylist(), strict=True
        ):
            rows.setdefault(chunk.entity_path, []).append((ep, value))
    return rows, reader


def view_names(reader):
    """The display names of the views in a recording's default blueprint."""
    [blueprint] = reader.blueprints()
    names = set()
    for chunk in reader.stream(store=blueprint).to_chunks():
        batch = chunk.to_record_batch()
        if "ViewBlueprint:display_name" in batch.schema.names:
            for value in batch.column("ViewBlueprint:display_name").to_pylist():
                names.update(value or [])
    return names


def tensorboard_events(folder):
    """TensorBoard's own reader over an event-file folder, everything loaded."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    everything = {"scalars": 0, "histograms": 0, "tensors": 0}
    events = EventAccumulator(str(folder), size_guidance=everything)
    events.Reload()
    return events


def scalars(events, tag):
    return [(e.step, e.value) for e in events.Scalars(tag)]
