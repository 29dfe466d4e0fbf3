"""How fast the console scripts answer: ``--help`` of each, and a configuration error, as wall
time of the whole process (interpreter start included), median of ``--repeat`` runs; a default
``reacher-train``'s start-up: launch to its first decision, which is the time to its first
episode's line less that episode's own ``episode_time`` (the warm-up episode, no learning); and
``reacher-train --unity-editor``'s: launch to the line that says to press Play (the port is open
then), on a free port.

    python -m benchmarks.timings.bench_startup                 # as recorded in docs/benchmarks
    python -m benchmarks.timings.bench_startup --baseline REV  # REV's commands side by side

With ``--baseline``, the scripts of a git revision run from a worktree of it, on this same
virtual environment, interleaved with the current ones so that drift on a shared machine
cancels. The commands answer from the argument parser and the config model; torch, onnx, ray,
rerun and mujoco load only for real work (tests/test_cli_startup.py checks which are loaded).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
COMMANDS = {
    "reacher-train --help": ["train", "--help"],
    "reacher-eval --help": ["eval", "--help"],
    "reacher-select --help": ["select", "--help"],
    "reacher-export --help": ["export", "--help"],
    "reacher-sweep --help": ["sweep", "--help"],
    "reacher-train, a config error": ["train", "--set", "ddpg.lerning_rate=0.1"],
}
# the console scripts' entry points, by command, at this revision and (for --baseline) before
# the split of cli.py into reacher_agent/cli/ (issue 24)
EDITOR = "reacher-train --unity-editor, launch to 'press Play'"
ENTRIES = {"train": "train", "eval": "evaluate", "select": "select", "export": "export",
           "sweep": "sweep"}  # fmt: skip


def command(tree: Path, name: str, args: list[str]) -> list[str]:
    if (tree / "reacher_agent" / "cli" / "__init__.py").exists():
        entry = f"from reacher_agent.cli.{ENTRIES[name]} import entry; entry()"
    else:
        entry = f"from reacher_agent.cli import {name}_entry; {name}_entry()"
    code = f"import sys; sys.argv = ['reacher-{name}', *{args[1:]!r}]; {entry}"
    return [sys.executable, "-c", code]


def wall(cmd: list[str], tree: Path, cwd: Path) -> float:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    started = time.perf_counter()
    subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, check=False)
    return time.perf_counter() - started


def first_decision(tree: Path, tmp: str, run: str) -> float:
    """Seconds from launching a default one-episode ``reacher-train`` to its first decision."""
    cmd = command(tree, "train", ["train", "--results-dir", tmp, "--run-id", run, "--episodes",
                                  "1", "--force"])  # fmt: skip
    env = {**os.environ, "PYTHONPATH": str(tree)}
    started = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=tmp, env=env, stderr=subprocess.PIPE, text=True)
    for line in proc.stderr:
        if line.startswith("episode 1/1"):
            seen = time.perf_counter() - started
            break
    proc.communicate()
    from reacher_agent.metrics.jsonl import read_records

    episode = read_records(Path(tmp) / run / "metrics.jsonl", "episode")[0]
    return seen - episode["episode_time"]


def editor_prompt(tree: Path, tmp: str, run: str) -> float:
    """Seconds from launching ``reacher-train --unity-editor`` to its "press Play" line."""
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    cmd = command(tree, "train", ["train", "--results-dir", tmp, "--run-id", run, "--force",
                                  "--unity-editor", "--base-port", str(port)])  # fmt: skip
    env = {**os.environ, "PYTHONPATH": str(tree)}
    started = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=tmp, env=env, stderr=subprocess.PIPE, text=True)
    seen = float("nan")
    for line in proc.stderr:
        if "press Play" in line:
            seen = time.perf_counter() - started
            break
    proc.terminate()
    proc.communicate()
    return seen


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument("--baseline", metavar="REV", help="a git revision to compare with")
    args = parser.parse_args()
    trees = {"now": ROOT}
    with tempfile.TemporaryDirectory() as tmp:
        if args.baseline:
            base = Path(tmp) / "baseline"
            subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(base),
                            args.baseline], check=True, capture_output=True)  # fmt: skip
            trees["baseline"] = base
        try:
            times: dict[tuple[str, str], list[float]] = {}
            for _ in range(args.repeat):
                for label, cmd_args in COMMANDS.items():
                    for which, tree in trees.items():
                        if which == "baseline" and cmd_args[0] == "select":
                            continue  # reacher-select is newer than any baseline measured
                        cmd = command(tree, cmd_args[0], cmd_args)
                        times.setdefault((label, which), []).append(wall(cmd, tree, tmp))
            for _ in range(args.repeat):
                for which, tree in trees.items():
                    t = first_decision(tree, tmp, f"startup-{which}")
                    times.setdefault(("reacher-train, launch to first decision", which),
                                     []).append(t)  # fmt: skip
                    if which == "now":  # --unity-editor is newer than any baseline measured
                        t = editor_prompt(tree, tmp, f"editor-{which}")
                        times.setdefault((EDITOR, which), []).append(t)
        finally:
            if args.baseline:
                subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force",
                                str(trees["baseline"])], check=False)  # fmt: skip
    print(f"median wall time of {args.repeat} runs each, fresh interpreters")
    for label in [*COMMANDS, "reacher-train, launch to first decision", EDITOR]:
        now = statistics.median(times[(label, "now")])
        line = f"{label:32s} {now:6.2f} s"
        if (label, "baseline") in times:
            before = statistics.median(times[(label, "baseline")])
            line += f"   baseline {before:6.2f} s   ({before / now:.1f}x)"
        print(line)


if __name__ == "__main__":
    main()
