"""Several stand-in builds for one learner (``--num-envs N``): decisions and arms per second
for N = 1, 2, 4, side by side in one run.

    python benchmarks/bench_num_envs.py                   # as recorded in BENCHMARKS.md
    python benchmarks/bench_num_envs.py --decisions 300   # quicker

Each N launches N stand-in builds through mlagents-envs (as ``reacher-train --num-envs N
--unity-binary ...`` does) and steps them with random actions, no learning; the Ns take turns
in blocks of decisions so that drift on a shared machine cancels. It also reports where the CPU
went: this process's CPU time (the client, every thread) and the builds' (from /proc).
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from unity_env.multi import MultiArmsEnv
from unity_env.standin_build import install
from unity_env.unity import UnityReacher

TICKS = os.sysconf("SC_CLK_TCK")


def process_cpu(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICKS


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
            envs = [UnityReacher(build, worker_id=k, base_port=base, seed=k) for k in range(n)]
            setups[n] = MultiArmsEnv(envs) if n > 1 else envs[0]
            setups[n].reset()
        walls = {n: [] for n in args.counts}
        client = {n: [] for n in args.counts}
        builds = {n: [] for n in args.counts}
        try:
            for _ in range(args.decisions // args.block):
                for n, env in setups.items():
                    pids = [e._env._process.pid for e in getattr(env, "envs", [env])]
                    actions = rng.uniform(-1, 1, (env.num_arms, 4)).astype(np.float32)
                    w0, c0 = time.perf_counter(), time.process_time()
                    b0 = sum(process_cpu(p) for p in pids)
                    for _ in range(args.block):
                        if env.step(actions).truncated.all():
                            env.reset()
                    walls[n].append((time.perf_counter() - w0) / args.block)
                    client[n].append((time.process_time() - c0) / args.block)
                    builds[n].append((sum(process_cpu(p) for p in pids) - b0) / args.block)
        finally:
            for env in setups.values():
                env.close()
    print(f"{os.cpu_count()} cores; random actions; median of {args.decisions // args.block} "
          f"interleaved blocks of {args.block} decisions:")  # fmt: skip
    base = statistics.median(walls[args.counts[0]])
    for n in args.counts:
        w = statistics.median(walls[n])
        c, b = statistics.median(client[n]) * 1e3, statistics.median(builds[n]) * 1e3
        print(
            f"  N={n}: {20 * n:3d} arms, {w * 1e3:5.2f} ms per decision, {1 / w:6.0f} decisions/s, "
            f"{20 * n / w:7.0f} arms/s ({20 * n / w / (20 / base):.2f}x N=1); CPU per decision: "
            f"client {c:.2f} ms, builds {b:.2f} ms ({(c + b) / (w * 1e3):.2f} cores busy)"
        )


if __name__ == "__main__":
    main()
