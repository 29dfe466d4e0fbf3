"""Several stand-in builds for one learner (``--num-envs N``): decisions and arms per second
for N = 1, 2, 4, side by side in one run.

    python -m benchmarks.timings.bench_num_envs                   # as recorded in docs/benchmarks
    python -m benchmarks.timings.bench_num_envs --decisions 300   # quicker

Each N launches N stand-in builds through mlagents-envs as ``reacher-train --num-envs N
--unity-binary ...`` does (one build, in this process; several, each driven from a process of
its own) and steps them with random actions, no learning; the Ns take turns in blocks of
decisions so that drift on a shared machine cancels. It also reports the CPU all of it used
(this process and every process under it, from psutil) per decision.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import psutil

from unity_env.player_side.cli import install
from unity_env.trainer_side.multi import InSubprocess, MultiArmsEnv
from unity_env.trainer_side.unity import UnityReacher


def cpu_seconds() -> float:
    """User + system CPU of this process and every process under it."""
    me = psutil.Process()
    total = 0.0
    for p in [me, *me.children(recursive=True)]:
        try:
            t = p.cpu_times()
        except psutil.NoSuchProcess:
            continue
        total += t.user + t.system
    return total


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--counts", type=int, nargs="+", default=[1, 2, 4])
    parser.add_argument("--decisions", type=int, default=1000, help="per N")
    parser.add_argument("--block", type=int, default=100)
    parser.add_argument("--port", type=int, default=5600)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    with tempfile.TemporaryDirectory() as tmp:
        build = install(Path(tmp) / "build")
        setups = {}
        for i, n in enumerate(args.counts):
            base = args.port + 10 * i
            if n == 1:
                setups[n] = UnityReacher(build, base_port=base, seed=0)
            else:
                kwargs = [dict(file_name=build, worker_id=k, base_port=base, seed=k)
                          for k in range(n)]  # fmt: skip
                setups[n] = MultiArmsEnv([InSubprocess("unity", kw) for kw in kwargs])
            setups[n].reset()
        walls = {n: [] for n in args.counts}
        cpus = {n: [] for n in args.counts}
        try:
            for _ in range(args.decisions // args.block):
                for n, env in setups.items():
                    actions = rng.uniform(-1, 1, (env.num_arms, 4)).astype(np.float32)
                    w0, c0 = time.perf_counter(), cpu_seconds()
                    for _ in range(args.block):
                        if env.step(actions).truncated.all():
                            env.reset()
                    walls[n].append((time.perf_counter() - w0) / args.block)
                    cpus[n].append((cpu_seconds() - c0) / args.block)
        finally:
            for env in setups.values():
                env.close()
    print(f"{os.cpu_count()} cores; random actions; median of {args.decisions // args.block} "
          f"interleaved blocks of {args.block} decisions:")  # fmt: skip
    base = statistics.median(walls[args.counts[0]])
    for n in args.counts:
        w, c = statistics.median(walls[n]), statistics.median(cpus[n])
        print(
            f"  N={n}: {20 * n:3d} arms, {w * 1e3:5.2f} ms per decision, {1 / w:6.0f} decisions/s, "
            f"{20 * n / w:7.0f} arms/s ({20 * n / w / (20 / base):.2f}x N=1); CPU "
            f"{c * 1e3:.2f} ms per decision ({c / w:.2f} cores busy)"
        )


if __name__ == "__main__":
    main()
