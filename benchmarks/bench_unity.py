"""A 20-arm decision through the ML-Agents protocol against the direct stand-in, side by side.

    python benchmarks/bench_unity.py                   # as recorded in BENCHMARKS.md
    python benchmarks/bench_unity.py --decisions 200   # quicker

The stand-in build is launched by mlagents-envs' UnityEnvironment (through the adapter, as
training uses it) and stepped with the same actions as a direct StandinReacher, alternating
blocks of decisions so that drift on a shared machine cancels. Then one short training run
both ways through ``reacher-train`` (same seed, few updates, so the environment dominates).
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from reacher_agent.metrics.jsonl import read_records
from unity_env.standin import StandinReacher
from unity_env.standin_build import install
from unity_env.unity import UnityReacher


def side_by_side(build: Path, decisions: int, block: int, port: int) -> dict[str, float]:
    unity = UnityReacher(build, base_port=port, seed=0)
    direct = StandinReacher(unity.num_arms)
    rng = np.random.default_rng(0)
    unity_ms, direct_ms = [], []
    try:
        unity.reset()
        direct.reset(seed=0)
        done = 0
        while done < decisions:
            actions = [rng.uniform(-1, 1, (20, 4)).astype(np.float32) for _ in range(block)]
            for env, times in ((unity, unity_ms), (direct, direct_ms)):
                t0 = time.perf_counter()
                for a in actions:
                    step = env.step(a)
                    if step.truncated.all():
                        env.reset()
                times.append((time.perf_counter() - t0) / block * 1e3)
            done += block
    finally:
        unity.close()
    u, d = statistics.median(unity_ms), statistics.median(direct_ms)
    return {"unity_ms": u, "direct_ms": d, "ratio": u / d}


def training_run(tmp: Path, name: str, extra: list[str]) -> dict[str, float]:
    exe = Path(sys.executable).parent / "reacher-train"
    cmd = [
        str(exe), "--results-dir", str(tmp), "--run-id", name, "--episodes", "2", "--seed", "0",
        "--set", "profiling.variant=vanilla", *extra,
    ]  # fmt: skip
    started = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wall = time.perf_counter() - started
    episodes = read_records(tmp / name / "metrics.jsonl", "episode")
    return {
        "wall_s": wall,
        "env_s": sum(r["time"]["env"] for r in episodes),
        "learn_s": sum(r["time"]["learn"] for r in episodes),
        "scores": [round(r["score_mean"], 3) for r in episodes],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--decisions", type=int, default=2000)
    parser.add_argument("--block", type=int, default=100)
    parser.add_argument("--port", type=int, default=5400)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        build = install(tmp / "build")
        t = side_by_side(build, args.decisions, args.block, args.port)
        print(
            f"decision through the protocol {t['unity_ms']:.2f} ms, direct {t['direct_ms']:.3f} "
            f"ms (20 arms, median of {args.decisions // args.block} interleaved blocks): "
            f"ratio {t['ratio']:.0f}"
        )
        for name, extra in (
            ("direct", []),
            ("protocol", ["--unity-binary", str(build), "--base-port", str(args.port + 1)]),
        ):
            r = training_run(tmp, name, extra)
            print(
                f"reacher-train, 2 episodes, {name}: {r['wall_s']:.1f} s wall, environment "
                f"{r['env_s']:.1f} s, learning {r['learn_s']:.1f} s, scores {r['scores']}"
            )


if __name__ == "__main__":
    main()
