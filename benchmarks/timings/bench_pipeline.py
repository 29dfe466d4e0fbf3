"""Learning episodes of default runs, pipelined or not, directly or through the stand-in build,
against a checkout of an earlier commit, side by side in one run (issue 23).

    python -m benchmarks.timings.bench_pipeline --baseline 0185361  # as in docs/benchmarks
    python -m benchmarks.timings.bench_pipeline --baseline 0185361 --busy  # beside one busy process
    python -m benchmarks.timings.bench_pipeline --episodes 4 --rounds 1       # quicker
    python -m benchmarks.timings.bench_pipeline --baseline 0185361 --only baseline direct --rounds 4
    python -m benchmarks.timings.bench_pipeline --only build --set ddpg.update_every=4

Each setting is a default ``reacher-train`` run of ``--episodes`` episodes (the stand-in, the
default config, Rerun off), started in turn, ``--rounds`` times (so that drift on a shared
machine cancels):

- ``baseline``: the ``--baseline`` commit's code (a ``git worktree`` of it, run with this
  environment's packages), directly;
- ``direct`` and ``direct, pipelined``: this checkout, the stand-in in the learner's process,
  then in a process of its own stepping while the learner learns (``train.pipeline``);
- ``build`` and ``build, pipelined``: through the stand-in build and mlagents-envs (a process
  for the build, one for the client when pipelined).

``--set`` passes config values to this checkout's runs (not the baseline's), e.g. another
update schedule. It prints the median wall time of a learning episode (every episode after the
first, the warm-up) of each, and the ratios the issue names. ``--busy`` runs ``python -c 'while
True: pass'`` beside all of them.
"""

from __future__ import annotations

import argparse
import math
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from benchmarks.runner import Train
from unity_env.player_side.cli import install

ROOT = Path(__file__).resolve().parents[2]


def run(code: Path, results: Path, run_id: str, episodes: int, extra: list[str]) -> list[float]:
    """The wall times of the learning episodes of one run of ``code``'s reacher-train."""
    trial = Train(results, run_id, ["--episodes", episodes, "--rerun", "off", *extra], code=code)
    trial.run()
    return [e["episode_time"] for e in trial.records("episode")[1:]]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", help="a commit to compare with (a git worktree of it)")
    parser.add_argument("--episodes", type=int, default=20, help="of each run (the first warms up)")
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--busy", action="store_true", help="beside one busy process")
    parser.add_argument(
        "--only", nargs="+", metavar="SETTING", help="these settings only, e.g. baseline direct"
    )
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a config value for this checkout's runs, as reacher-train --set",
    )
    args = parser.parse_args()
    ours = [x for kv in args.set for x in ("--set", kv)]
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        build = str(install(tmp / "build"))
        pipelined = ["--set", "train.pipeline=true"]
        unpipelined = ["--set", "train.pipeline=false"]  # a build would pipeline by default
        settings: dict[str, tuple[Path, list[str]]] = {}
        if args.baseline:
            baseline = tmp / "baseline"
            subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(baseline),
                            args.baseline], check=True, capture_output=True)  # fmt: skip
            settings["baseline"] = (baseline, [])
        settings |= {
            "direct": (ROOT, [*unpipelined, *ours]),
            "direct, pipelined": (ROOT, [*pipelined, *ours]),
            "build": (ROOT, ["--unity-binary", build, *unpipelined, *ours]),
            "build, pipelined": (ROOT, ["--unity-binary", build, *pipelined, *ours]),
        }
        if args.only:
            unknown = set(args.only) - set(settings)
            if unknown:
                parser.error(f"unknown settings {sorted(unknown)}; known: {list(settings)}")
            settings = {name: settings[name] for name in settings if name in args.only}
        busy = subprocess.Popen([sys.executable, "-c", "while True: pass"]) if args.busy else None
        try:
            times: dict[str, list[float]] = {name: [] for name in settings}
            for r in range(args.rounds):
                for k, (name, (code, extra)) in enumerate(settings.items()):
                    times[name] += run(code, tmp / "runs", f"r{r}-{k}", args.episodes, extra)
        finally:
            if busy is not None:
                busy.kill()
            if args.baseline:
                subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force",
                                str(tmp / "baseline")], check=False)  # fmt: skip
    median = {name: statistics.median(v) for name, v in times.items()}
    print(f"{args.episodes}-episode default runs x {args.rounds}"
          + (f" ({' '.join(args.set)})" if args.set else "")
          + (", beside one busy process" if args.busy else "")
          + ": median learning episode (s)")  # fmt: skip
    for name, value in median.items():
        print(f"  {name:18s} {value:6.2f}  ({len(times[name])} episodes)")
    best_direct = min(("direct", "direct, pipelined"), key=lambda k: median.get(k, math.inf))
    ratios = {
        "direct / baseline": ("direct", "baseline"),
        "best direct / baseline": (best_direct, "baseline"),
        "direct pipelined / direct": ("direct, pipelined", "direct"),
        "build / direct": ("build", "direct"),
        "build pipelined / direct": ("build, pipelined", "direct"),
        "build pipelined / build": ("build, pipelined", "build"),
    }
    for label, (a, b) in ratios.items():
        if a in median and b in median:
            print(f"  {label:26s} {median[a] / median[b]:.2f}x")


if __name__ == "__main__":
    main()
