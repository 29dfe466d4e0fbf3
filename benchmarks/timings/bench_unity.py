"""A 20-arm decision through the ML-Agents protocol against the direct stand-in, side by side,
part by part; then training episodes through the stand-in build against the direct stand-in.

    python -m benchmarks.timings.bench_unity                   # as recorded in docs/benchmarks
    python -m benchmarks.timings.bench_unity --decisions 500 --runs 1   # quicker

1. **A decision**, for each protocol (API 1.x, and API-4 as the Udacity build speaks it): the
   stand-in build, launched through the adapter as training launches it, stepped with the same
   random actions as a direct ``StandinReacher``, alternating blocks of decisions so that drift
   on a shared machine cancels. Each block's wall time, the CPU time of this process (the
   trainer: every thread, gRPC's included) and of the build's (from /proc), per decision. A
   real Unity build answers in C#, so the trainer's CPU is what a Unity user pays in Python.
2. **Its parts**: the trainer's Python (the adapter's two halves of a step, the action message
   and the answer's conversion to arrays) timed on the build's own answer replayed without
   the port; gRPC's part is the rest of the trainer's CPU. And the floor of a round trip on
   this machine: the same port answering a client of the same message sizes (the stand-in's
   HTTP/2 client) with canned bytes, no work on either side.
3. **Training**: ``reacher-train`` runs of the same seed, direct and through each build (and
   through the API 1.x build with ``train.pipeline=true``), alternated: the warm-up episode
   (random actions, no learning) and the median learning episode, and each one's ratio to
   the direct one.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from benchmarks.runner import Train
from unity_env.player_side.cli import install
from unity_env.player_side.http2 import Exchange
from unity_env.standin import StandinReacher
from unity_env.trainer_side.port import API1, SERVICES, open_port
from unity_env.trainer_side.unity import UnityReacher

PROTOCOLS = ("api1", "api4")


def process_cpu(pid: int) -> float:
    """CPU seconds of process ``pid``, all its threads (the scheduler's nanoseconds: the
    clock ticks of /proc/PID/stat are too coarse for a block of decisions)."""
    return sum(int((task / "schedstat").read_text().split()[0])
               for task in Path(f"/proc/{pid}/task").iterdir()) / 1e9  # fmt: skip


def side_by_side(build: Path, decisions: int, block: int, port: int) -> dict[str, float]:
    """Milliseconds a decision: through ``build`` (wall, trainer CPU, build CPU, the
    trainer's Python) and direct (wall, CPU)."""
    unity = UnityReacher(build, base_port=port, seed=0)
    build_pid = unity._env.process.pid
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
        ms = {key: statistics.median(values) / block * 1e3 for key, values in per_block.items()}
        ms["direct_wall"] = statistics.median(direct_wall) / block * 1e3
        ms["python"] = python_side(unity, actions[0])
    finally:
        unity.close()
    return ms


def python_side(unity: UnityReacher, actions: np.ndarray, n: int = 2000) -> float:
    """Milliseconds of the trainer's Python a decision: both halves of a step, the build's
    last answer given back at once and the actions sent nowhere (the port left out)."""
    port = unity._env.port if unity.about["protocol"] == "api4" else (
        unity._env._communicator.player_port)  # fmt: skip
    receive, send = port.receive_bytes, port.send_bytes
    answers: list[bytes] = []
    port.receive_bytes = lambda *a: answers.append(receive(*a)) or answers[-1]
    if unity._done.all():
        unity.reset()
    unity.step(actions)  # the build's answer, once more
    port.receive_bytes, port.send_bytes = (lambda *_: answers[-1]), (lambda _: None)
    try:
        unity._done[:] = False
        times = []
        for _ in range(5):
            c0 = time.process_time()
            for _ in range(n):
                unity.step_async(actions)
                unity.step_wait()
                unity._done[:] = False
            times.append((time.process_time() - c0) / n * 1e3)
        return min(times)
    finally:
        port.receive_bytes, port.send_bytes = receive, send


def round_trip_floor(port_number: int, n: int = 3000, asked: int = 3600, answer: int = 560
                     ) -> float:  # fmt: skip
    """Milliseconds of a round trip through the trainer's port with canned messages of a
    decision's sizes (``asked``: the build's message; ``answer``: the actions), both ends in
    this process: the port in this thread, the client in another."""
    port = open_port(port_number, "127.0.0.1")
    done = threading.Event()

    def client() -> None:
        exchange = Exchange(port_number, f"/{SERVICES[API1][0]}/Exchange", wait=10.0)
        try:
            while not done.is_set():
                exchange(b"\x00" * asked)
        except ConnectionError:
            pass
        finally:
            exchange.close()

    thread = threading.Thread(target=client, daemon=True)
    thread.start()
    try:
        port.receive_bytes(10.0)
        for _ in range(200):  # warm up
            port.send_bytes(b"\x00" * answer)
            port.receive_bytes(10.0)
        started = time.perf_counter()
        for _ in range(n):
            port.send_bytes(b"\x00" * answer)
            port.receive_bytes(10.0)
        return (time.perf_counter() - started) / n * 1e3
    finally:
        done.set()
        port.close()
        thread.join(5.0)


def training_runs(tmp: Path, builds: dict[str, Path], runs: int, episodes: int, port: int
                  ) -> dict[str, dict[str, float]]:  # fmt: skip
    """Each way's warm-up episode and median learning episode (seconds), over ``runs``
    alternated rounds of ``episodes`` episodes."""
    ways = {"direct": []}
    for k, (protocol, build) in enumerate(builds.items()):
        flags = ["--unity-binary", str(build), "--base-port", str(port + 10 * k)]
        ways[f"build, {protocol}"] = [*flags, "--set", "train.pipeline=false"]
        if protocol == "api1":
            ways[f"build, {protocol}, pipelined"] = [*flags, "--set", "train.pipeline=true"]
    seen: dict[str, dict[str, list[float]]] = {w: {"warm": [], "learn": []} for w in ways}
    for r in range(runs):
        for name, extra in ways.items():
            flags = ["--episodes", str(episodes), "--seed", "0", "--rerun", "off", "--force"]
            trial = Train(tmp, f"run-{r}", [*flags, *extra],
                          ["profiling.variant=vanilla", "tensorboard.enabled=false"])  # fmt: skip
            trial.run()
            times = [e["episode_time"] for e in trial.records("episode")]
            seen[name]["warm"].append(times[0])
            seen[name]["learn"] += times[1:]
    return {
        name: {kind: statistics.median(values) for kind, values in parts.items()}
        for name, parts in seen.items()
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--decisions", type=int, default=3000)
    parser.add_argument("--block", type=int, default=100)
    parser.add_argument("--port", type=int, default=5400)
    parser.add_argument("--episodes", type=int, default=6, help="of each training run")
    parser.add_argument("--runs", type=int, default=3, help="training runs each way")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        builds = {p: install(tmp / p, protocol=p) for p in PROTOCOLS}
        print(f"per decision (20 arms, random actions, medians of {args.decisions // args.block} "
              f"alternated blocks of {args.block}), ms:")  # fmt: skip
        print("| | wall | trainer CPU | of it Python | of it gRPC | build CPU | direct step "
              "CPU | trainer CPU / direct |\n|---|---|---|---|---|---|---|---|")  # fmt: skip
        for k, (protocol, build) in enumerate(builds.items()):
            t = side_by_side(build, args.decisions, args.block, args.port + k)
            print(f"| {protocol} | {t['wall']:.3f} | {t['client']:.3f} | {t['python']:.3f} | "
                  f"{t['client'] - t['python']:.3f} | {t['build']:.3f} | {t['direct']:.3f} | "
                  f"{t['client'] / t['direct']:.2f} |")  # fmt: skip
        floor = round_trip_floor(args.port + 5)
        print(f"the floor: a round trip through the port of a decision's message sizes, canned "
              f"bytes, {floor:.3f} ms wall")  # fmt: skip
        ways = training_runs(tmp, builds, args.runs, args.episodes, args.port + 20)
        direct = ways["direct"]
        print(f"\nreacher-train, seed 0, {args.runs} alternated runs of {args.episodes} episodes "
              "each way, seconds (ratio to direct):\n| | warm-up episode | learning episode, "
              "median |\n|---|---|---|")  # fmt: skip
        for name, t in ways.items():
            print(f"| {name} | {t['warm']:.2f} ({t['warm'] / direct['warm']:.2f}x) | "
                  f"{t['learn']:.2f} ({t['learn'] / direct['learn']:.2f}x) |")  # fmt: skip


if __name__ == "__main__":
    main()
