"""A 20-arm decision through the ML-Agents protocol against the direct stand-in, side by side.

    python -m benchmarks.timings.bench_unity                   # as recorded in docs/benchmarks
    python -m benchmarks.timings.bench_unity --decisions 500 --runs 1   # quicker

The stand-in build is launched by mlagents-envs' UnityEnvironment (through the adapter, as
training uses it) and stepped with the same actions as a direct StandinReacher, alternating
blocks of decisions so that drift on a shared machine cancels. For each block it records the
wall time, the CPU time of this process (the client: every thread, gRPC's included) and the
CPU time of the build's process (from /proc), per decision. A real Unity build answers in C#,
so the client's CPU is what a Unity user pays in Python. Then short training runs both ways
through ``reacher-train`` (same seed, alternated): the whole run's wall time.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from benchmarks.runner import Train
from unity_env.player_side.cli import install
from unity_env.standin import StandinReacher
from unity_env.trainer_side.unity import UnityReacher

TICKS = os.sysconf("SC_CLK_TCK")


def process_cpu(pid: int) -> float:
    """User + system CPU seconds of process ``pid`` (all its threads)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICKS


def side_by_side(build: Path, decisions: int, block: int, port: int) -> dict[str, float]:
    unity = UnityReacher(build, base_port=port, seed=0)
    build_pid = unity._env._process.pid
    direct = StandinReacher(unity.num_arms)
    rng = np.random.default_rng(0)
    per_block: dict[str, list[float]] = {k: [] for k in ("wall", "client", "build", "direct")}
    direct_wall: list[float] = []
    try:
        unity.reset()
        direct.reset(seed=0)
        done = 0
        while done < decisions:
            actions = [rng.uniform(-1, 1, (20, 4)).astype(np.float32) for _ in range(block)]
            w0, c0, b0 = time.perf_counter(), time.process_time(), process_cpu(build_pid)
            for a in actions:
                if unity.step(a).truncated.all():
                    unity.reset()
            per_block["wall"].append(time.perf_counter() - w0)
            per_block["client"].append(time.process_time() - c0)
            per_block["build"].append(process_cpu(build_pid) - b0)
            w0, c0 = time.perf_counter(), time.process_time()
            for a in actions:
                if direct.step(a).truncated.all():
                    direct.reset()
            direct_wall.append(time.perf_counter() - w0)
            per_block["direct"].append(time.process_time() - c0)
            done += block
    finally:
        unity.close()
    ms = {key: statistics.median(values) / block * 1e3 for key, values in per_block.items()}
    ms["direct_wall"] = statistics.median(direct_wall) / block * 1e3
    return ms


def training_run(tmp: Path, name: str, episodes: int, extra: list[str]) -> dict[str, float]:
    flags = ["--episodes", episodes, "--seed", "0", "--rerun", "off", "--force", *extra]
    trial = Train(tmp, name, flags, ["profiling.variant=vanilla"])
    started = time.perf_counter()
    trial.run()
    wall = time.perf_counter() - started
    episodes_ = trial.records("episode")
    return {
        "wall_s": wall,
        "env_s": sum(r["time"]["env"] for r in episodes_),
        "learn_s": sum(r["time"]["learn"] for r in episodes_),
        "scores": [round(r["score_mean"], 3) for r in episodes_],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--decisions", type=int, default=2000)
    parser.add_argument("--block", type=int, default=100)
    parser.add_argument("--port", type=int, default=5400)
    parser.add_argument("--episodes", type=int, default=2, help="of each training run")
    parser.add_argument("--runs", type=int, default=3, help="training runs each way")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        build = install(tmp / "build")
        t = side_by_side(build, args.decisions, args.block, args.port)
        print(
            f"per decision (20 arms, random actions, median of {args.decisions // args.block} "
            f"interleaved blocks of {args.block}): through the protocol {t['wall']:.2f} ms wall, "
            f"client CPU {t['client']:.2f} ms, build CPU {t['build']:.2f} ms; direct "
            f"{t['direct_wall']:.3f} ms wall, {t['direct']:.3f} ms CPU; client CPU / direct "
            f"CPU {t['client'] / t['direct']:.1f}"
        )
        walls: dict[str, list[float]] = {"direct": [], "protocol": []}
        for _ in range(args.runs):
            for name, extra in (
                ("direct", []),
                ("protocol", ["--unity-binary", str(build), "--base-port", str(args.port + 1)]),
            ):
                r = training_run(tmp, name, args.episodes, extra)
                walls[name].append(r["wall_s"])
                print(
                    f"reacher-train, {args.episodes} episodes, {name}: {r['wall_s']:.1f} s wall, "
                    f"environment {r['env_s']:.1f} s, learning {r['learn_s']:.1f} s, "
                    f"scores {r['scores']}"
                )
        d, p = statistics.median(walls["direct"]), statistics.median(walls["protocol"])
        print(
            f"reacher-train wall, median of {args.runs}: direct {d:.1f} s, protocol {p:.1f} s, "
            f"ratio {p / d:.2f}"
        )


if __name__ == "__main__":
    main()
