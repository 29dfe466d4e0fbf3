"""What each choice of code paths costs: one default update and one learning episode on each,
side by side in one run (issue 35).

    python -m benchmarks.timings.bench_cpu_paths                    # as in docs/benchmarks
    python -m benchmarks.timings.bench_cpu_paths --rounds 1 --episodes 3

The settings, each in processes of its own (the paths are fixed when torch loads):

- ``fastest``: ``train.reproducibility: machine``, the default: MKL's best branch in strict
  mode, torch's best kernels; the thread count adapts where that keeps the curve;
- ``every_cpu``: MKL's compatible branch, torch's AVX2 kernels, one thread: the same curve on
  every x86-64 CPU with AVX2;
- ``2026-12-16``: what every run computed with before (``MKL_CBWR=AVX2,STRICT``,
  ``ATEN_CPU_CAPABILITY=avx2``): the same curve on Intel CPUs with AVX2, not on AMD ones.

Per round and setting: ``bench_update`` (the median update on 1 thread, and on 2
where the setting may use them), then a default ``reacher-train`` of ``--episodes`` episodes
(the stand-in, Rerun off), whose learning episodes' (all but the first, the warm-up) median wall
time is taken. It prints the medians over the rounds and the ratios to ``fastest``.
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from benchmarks.runner import Train

SETTINGS = {
    "fastest": ({}, [], [1, 2]),
    "every_cpu": ({}, ["train.reproducibility=every_cpu"], [1]),
    "2026-12-16": ({"MKL_CBWR": "AVX2,STRICT", "ATEN_CPU_CAPABILITY": "avx2"}, [], [1, 2]),
}


PATH_VARIABLES = ("MKL_CBWR", "ATEN_CPU_CAPABILITY")  # each setting's own, or none


def update_ms(
    env: dict[str, str], choice: str, threads: list[int], blocks: int
) -> dict[int, float]:
    """bench_update's median ``update`` per thread count, in ms."""
    cmd = [sys.executable, "-m", "benchmarks.timings.bench_update", "--reproducibility", choice,
           "--threads", *map(str, threads), "--blocks", str(blocks)]  # fmt: skip
    environ = {**{k: v for k, v in os.environ.items() if k not in PATH_VARIABLES}, **env}
    out = subprocess.run(cmd, check=True, capture_output=True, text=True, env=environ)
    found = re.findall(r"^(\d) threads?: .*?, update ([\d.]+) ms", out.stdout, re.M)
    return {int(t): float(ms) for t, ms in found}


def episode_s(env: dict[str, str], sets: list[str], episodes: int, folder: Path) -> float:
    """The median wall time of a default run's learning episodes."""
    run = Train(folder, "run", ["--force", "--episodes", episodes, "--rerun", "off"], sets,
                env=env, unset=PATH_VARIABLES)  # fmt: skip
    run.run()
    return statistics.median([e["episode_time"] for e in run.records("episode")][1:])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--episodes", type=int, default=4, help="of each run (the first warms up)")
    parser.add_argument("--blocks", type=int, default=7, help="bench_update.py's blocks")
    parser.add_argument("--only", nargs="+", choices=list(SETTINGS), default=list(SETTINGS))
    args = parser.parse_args()
    cpu = next((line.split(":", 1)[1].strip() for line in
                Path("/proc/cpuinfo").read_text().splitlines() if line.startswith("model name")),
               "?")  # fmt: skip
    print(f"{cpu}, {os.cpu_count()} CPUs; {args.rounds} rounds, {args.episodes}-episode runs")
    updates: dict[str, dict[int, list[float]]] = {name: {} for name in args.only}
    episodes: dict[str, list[float]] = {name: [] for name in args.only}
    with tempfile.TemporaryDirectory() as tmp:
        for round_ in range(args.rounds):
            for name in args.only:
                env, extra, threads = SETTINGS[name]
                choice = "every_cpu" if "train.reproducibility=every_cpu" in extra else "machine"
                for t, ms in update_ms(env, choice, threads, args.blocks).items():
                    updates[name].setdefault(t, []).append(ms)
                episodes[name].append(episode_s(env, extra, args.episodes, Path(tmp) / name))
                print(f"round {round_ + 1} {name}: update "
                      + ", ".join(f"{t} thr {v[-1]:.2f} ms" for t, v in updates[name].items())
                      + f"; learning episode {episodes[name][-1]:.2f} s", flush=True)  # fmt: skip
    base_update = statistics.median(updates[args.only[0]][1])
    base_episode = statistics.median(episodes[args.only[0]])
    for name in args.only:
        per_thread = ", ".join(f"{t} thread{'s' * (t > 1)} {statistics.median(v):.2f} ms"
                               for t, v in updates[name].items())  # fmt: skip
        one = statistics.median(updates[name][1])
        episode = statistics.median(episodes[name])
        print(
            f"{name}: update {per_thread} ({one / base_update:.2f}x {args.only[0]}'s on 1 "
            f"thread); learning episode {episode:.2f} s ({episode / base_episode:.2f}x)"
        )


if __name__ == "__main__":
    main()
