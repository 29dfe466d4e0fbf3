"""Learning time per episode when the CPU is shared, side by side in one run.

    python -m benchmarks.timings.bench_contention                  # as recorded in docs/benchmarks
    python -m benchmarks.timings.bench_contention --rounds 1       # quicker
    python -m benchmarks.timings.bench_contention --baseline-python /path/to/old/.venv/bin/python

Each run is ``reacher-train`` for 2 episodes (the random warm-up, then one learning episode)
with the defaults (250 updates an episode since issue 36, 1000 before); the figure is the
learning episode's ``time.learn``.
Conditions, interleaved round by round so that drift on a shared machine cancels:

- ``adaptive``: the default, ``train.torch_threads: 0`` (one thread per free core);
- ``fixed``: ``train.torch_threads`` = this machine's cores, what torch does by default;
- ``baseline``: another checkout's ``reacher-train`` with its defaults (``--baseline-python``),
  for "today's default";

each alone, beside one busy process (``python -c 'while True: pass'``), and two of the same
started together.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from benchmarks.runner import Train, wait

BUSY = [sys.executable, "-c", "while True: pass"]


def trial(python: Path, results: Path, run_id: str, sets: list[str]) -> Train:
    flags = ["--episodes", "2", "--seed", "0", "--rerun", "off", "--force"]
    return Train(results, run_id, flags, ["profiling.variant=vanilla", *sets], bin=python.parent)


def run(runs: list[Train], busy: bool) -> list[float]:
    """Start ``runs`` together (beside a busy process if asked); their learning times."""
    hog = subprocess.Popen(BUSY) if busy else None
    try:
        wait([r.start() for r in runs])
    finally:
        if hog is not None:
            hog.kill()
            hog.wait()
    return [r.records("episode")[-1]["time"]["learn"] for r in runs]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--baseline-python", type=Path, help="another checkout's venv python")
    args = parser.parse_args()
    cores = len(os.sched_getaffinity(0))
    fixed = [f"train.torch_threads={cores}"]
    modes = {"adaptive": (Path(sys.executable), []), "fixed": (Path(sys.executable), fixed)}
    if args.baseline_python:
        modes["baseline"] = (args.baseline_python, [])
    times: dict[str, list[float]] = {}
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        for _ in range(args.rounds):
            for mode, (python, sets) in modes.items():
                one = [trial(python, tmp, f"{mode}-a", sets)]
                two = [*one, trial(python, tmp, f"{mode}-b", sets)]
                times.setdefault(f"{mode} alone", []).extend(run(one, busy=False))
                times.setdefault(f"{mode} beside a busy process", []).extend(run(one, busy=True))
                times.setdefault(f"{mode}, two runs together", []).extend(run(two, busy=False))
    median = {key: statistics.median(values) for key, values in times.items()}
    print(f"learning time of an episode, {cores} cores, median of {args.rounds} rounds:")
    for key, value in median.items():
        print(f"  {key:40s} {value:6.2f} s   (all: {', '.join(f'{v:.2f}' for v in times[key])})")
    reference = "baseline alone" if "baseline alone" in median else "fixed alone"
    print(f"against {reference}:")
    for key, value in median.items():
        print(f"  {key:40s} {value / median[reference]:5.2f}x")


if __name__ == "__main__":
    main()
