"""What ``reacher-sweep`` costs: 4 small trials on an embedded local Ray (1 node) and on a
2-node cluster on this machine, against the same 4 runs started by hand, 2 at a time.

    python -m benchmarks.timings.bench_sweep                 # as recorded in docs/benchmarks

The trials are ordinary ``reacher-train`` runs (4 arms, small networks, 3 episodes; no final
evaluation, so the work is the same as by hand). Overhead per trial = (sweep wall time - by
hand wall time) / trials; Ray's start is part of it.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from reacher_agent.sweeps.scheduler import trial_command
from reacher_agent.sweeps.spec import load_sweep

BIN = Path(sys.executable).parent
SETTINGS = {
    "ddpg.actor_hidden": [32], "ddpg.critic_hidden": [32], "ddpg.buffer_size": 30000,
    "ddpg.learning_starts": 200, "ddpg.update_every": 25, "env.num_arms": 4,
    "profiling.voters": 2, "profiling.eval_episodes": 1, "profiling.every_episodes": 1,
    "train.stop_when_solved": False, "rerun.mode": "off",
}  # fmt: skip


def sweep_file(folder: Path, name: str) -> Path:
    spec = {"name": name, "set": SETTINGS, "grid": {"train.seed": [0, 1, 2, 3]},
            "trial": {"episodes": 3, "eval_episodes": 0, "cpus": 1}}  # fmt: skip
    path = folder / f"{name}.yaml"
    path.write_text(json.dumps(spec))
    return path


def by_hand(folder: Path) -> float:
    spec, trials = load_sweep(sweep_file(folder, "hand"))
    commands = [trial_command(spec, t, folder / "hand", resume=False) for t in trials]
    started = time.perf_counter()
    with ThreadPoolExecutor(2) as pool:
        list(pool.map(lambda c: subprocess.run(c, check=True, capture_output=True), commands))
    return time.perf_counter() - started


def sweep(folder: Path, name: str, address: str | None = None) -> float:
    cmd = [str(BIN / "reacher-sweep"), str(sweep_file(folder, name)), "--results-dir",
           str(folder)] + (["--address", address] if address else [])  # fmt: skip
    started = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True)
    return time.perf_counter() - started


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def two_nodes(folder: Path) -> float:
    port = free_port()
    common = ["--num-cpus", "1", "--node-ip-address", "127.0.0.1", "--block",
              "--disable-usage-stats"]  # fmt: skip
    ray = str(BIN / "ray")
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "start_new_session": True}
    nodes = [subprocess.Popen([ray, "start", "--head", "--port", str(port),
                               "--include-dashboard", "false", *common], **quiet)]  # fmt: skip
    try:
        time.sleep(8)
        nodes.append(subprocess.Popen([ray, "start", "--address", f"127.0.0.1:{port}",
                                       *common], **quiet))  # fmt: skip
        time.sleep(8)
        return sweep(folder, "two-nodes", f"127.0.0.1:{port}")
    finally:
        for node in reversed(nodes):
            os.killpg(node.pid, signal.SIGTERM)
        for node in nodes:
            node.wait(timeout=60)


def main() -> None:
    argparse.ArgumentParser(description=__doc__.splitlines()[0]).parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        hand = by_hand(folder)
        local = sweep(folder, "one-node")
        cluster = two_nodes(folder)
    print("4 trials of 3 episodes each (4 arms, [32] networks), 2 at a time:")
    print(f"  by hand (2 at a time): {hand:6.1f} s")
    for name, wall in (("reacher-sweep, embedded local Ray (1 node, 2 CPUs)", local),
                       ("reacher-sweep, 2-node cluster (1 CPU each)", cluster)):  # fmt: skip
        print(f"  {name}: {wall:6.1f} s, overhead {(wall - hand) / 4:5.2f} s per trial")


if __name__ == "__main__":
    main()
