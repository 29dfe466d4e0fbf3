"""Stand-in speed against raw MuJoCo, and the scores of the scripted and random policies.

    python -m benchmarks.timings.bench_standin            # full run, as recorded in docs/benchmarks
    python -m benchmarks.timings.bench_standin --quick    # a smoke run

Speed: time per 20-arm decision of ``StandinReacher.step`` (the batched face learners use)
against the floor of the same MuJoCo model stepped raw, 4 ``mj_step`` calls from the same state
with the same torques, timed decision by decision and interleaved, so drift on a shared machine
cancels. The env is driven by the scripted controller's actions (recorded beforehand, so the
controller's own cost is not counted) and by random ones.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time
from pathlib import Path

import mujoco
import numpy as np

from unity_env.scripted import ReachController
from unity_env.spec import DECISION_PERIOD, MAX_DECISIONS
from unity_env.standin import StandinReacher

SENSORS = int(mujoco.mjtDisableBit.mjDSBL_SENSOR)


def record_actions(env: StandinReacher, policy: str, seed: int) -> list[np.ndarray]:
    """One episode of actions from ``policy`` ("scripted" or "random")."""
    rng = np.random.default_rng(seed)
    controller = ReachController()
    obs = env.reset(seed=seed)
    actions = []
    for _ in range(MAX_DECISIONS):
        if policy == "scripted":
            a = controller(obs)
        else:
            a = np.clip(rng.standard_normal((env.num_arms, 4)), -1.0, 1.0)
        actions.append(a)
        obs = env.step(a).obs
    return actions


def time_side_by_side(env: StandinReacher, actions: list[np.ndarray]) -> dict[str, float]:
    """Per-decision times (microseconds) of the env and of raw mj_step x 4 from the same state.

    Before each decision the env's state and torques are copied into a second MjData of the
    same model, which is then stepped raw: 4 ``mj_step`` calls and nothing else (no speed cap,
    no reward, no observation). Both are timed decision by decision, interleaved.
    """
    raw_data = mujoco.MjData(env.model)
    env_ns, raw_ns = [], []
    env.reset(seed=0)
    for a in actions:
        raw_data.qpos[:] = env.data.qpos
        raw_data.qvel[:] = env.data.qvel
        raw_data.xfrc_applied[:] = env.data.xfrc_applied
        raw_data.xfrc_applied[1:].reshape(env.num_arms, 3, 6)[:, 1:, 3::2] = (
            np.clip(a, -1, 1).reshape(-1, 2, 2) * 150.0
        )
        sensors_before = env.model.opt.disableflags
        env.model.opt.disableflags = sensors_before & ~SENSORS  # as built: sensors every step
        t0 = time.perf_counter_ns()
        for _ in range(DECISION_PERIOD):
            mujoco.mj_step(env.model, raw_data)
        t1 = time.perf_counter_ns()
        env.model.opt.disableflags = sensors_before
        env.step(a)
        t2 = time.perf_counter_ns()
        raw_ns.append(t1 - t0)
        env_ns.append(t2 - t1)
    env_us, raw_us = np.sum(env_ns) / len(actions) / 1e3, np.sum(raw_ns) / len(actions) / 1e3
    return {"env_us": env_us, "raw_us": raw_us, "ratio": env_us / raw_us}


def episode_scores(policy: str, seeds: list[int], num_arms: int) -> np.ndarray:
    """Mean-over-arms episode score for each seed."""
    env = StandinReacher(num_arms)
    controller = ReachController()
    scores = []
    for seed in seeds:
        rng = np.random.default_rng(seed)
        obs = env.reset(seed=seed)
        total = np.zeros(num_arms)
        for _ in range(MAX_DECISIONS):
            if policy == "scripted":
                a = controller(obs)
            elif policy == "zero":
                a = np.zeros((num_arms, 4))
            else:
                a = np.clip(rng.standard_normal((num_arms, 4)), -1.0, 1.0)
            step = env.step(a)
            total += step.reward
            obs = step.obs
        scores.append(total.mean())
    return np.array(scores)


def cpu_name() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.machine()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a short smoke run")
    parser.add_argument("--arms", type=int, default=20)
    args = parser.parse_args()
    episodes, seeds = (1, [0]) if args.quick else (5, list(range(10)))

    print(
        f"machine: {cpu_name()}, {os.cpu_count()} cores, python {platform.python_version()}, "
        f"mujoco {mujoco.__version__}, numpy {np.__version__}"
    )
    env = StandinReacher(args.arms)
    for policy in ("scripted", "random"):
        runs = [
            time_side_by_side(env, record_actions(env, policy, seed)) for seed in range(episodes)
        ]
        env_us = statistics.median(r["env_us"] for r in runs)
        raw_us = statistics.median(r["raw_us"] for r in runs)
        ratio = statistics.median(r["ratio"] for r in runs)
        print(
            f"speed [{policy} actions, {episodes} episodes]: env {env_us:.1f} us/decision "
            f"({1e6 / env_us:.0f} decisions/s, {args.arms} arms), "
            f"raw 4 x mj_step {raw_us:.1f} us, ratio {ratio:.3f} (median of per-episode ratios)"
        )
    for policy in ("scripted", "random", "zero"):
        s = episode_scores(policy, seeds, args.arms)
        print(
            f"score [{policy}]: mean {s.mean():.3f} +- {s.std(ddof=1):.3f} (sample std) over "
            f"{len(seeds)} episodes "
            f"(min {s.min():.3f}, max {s.max():.3f}), mean over {args.arms} arms per episode"
        )


if __name__ == "__main__":
    main()
