"""What the TensorBoard sink costs per training episode, against a default learning episode.

    python -m benchmarks.timings.bench_tensorboard

1. The sink's own time: ``--episodes`` episode records written to a TensorBoardSink, with a
   profiling record every 50 and a checkpoint (a flush) every 10 episodes, as a default run
   writes them; timed call by call, close included.
2. A default learning episode on this machine, for the ratio: the second episode (the first
   that learns) of a default ``reacher-train --episodes 2 --rerun off`` with TensorBoard off.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from benchmarks.runner import Train
from reacher_agent.metrics.tensorboard_sink import TensorBoardSink


def sink_cost(tmp: Path, episodes: int) -> tuple[float, float]:
    """Mean seconds per episode of the sink's calls, and the close."""
    rng = np.random.default_rng(0)
    sink = TensorBoardSink(tmp / "Reacher", num_arms=20)
    spent = 0.0
    for n in range(1, episodes + 1):
        records = [{
            "event": "episode", "episode": n, "transitions": 20_000 * n, "env_steps": 1000 * n,
            "scores": list(rng.random(20) * 40), "score_mean": 20.0, "score_trailing_mean": 10.0,
            "decisions": 1000, "episode_time": 6.0, "time": {"env": 0.4, "act": 0.3, "learn": 5.3},
            "losses": {"critic_loss": 0.01, "actor_loss": -1.0, "q": 1.0},
        }]  # fmt: skip
        if n % 50 == 0:
            scores = {c: list(rng.random(5) * 40) for c in ("old", "new", "mix")}
            records.append({"event": "profiling", "episode": n, "winner": "new", "lambda": 0.8,
                            "scores": scores})  # fmt: skip
        if n % 10 == 0:
            records.append({"event": "checkpoint", "episode": n, "message": "checkpoint"})
        for record in records:
            started = time.perf_counter()
            sink.write(record)
            spent += time.perf_counter() - started
    started = time.perf_counter()
    sink.close()
    return spent / episodes, time.perf_counter() - started


def learning_episode(tmp: Path) -> float:
    run = Train(tmp, "ep", ["--episodes", "2", "--rerun", "off"], ["tensorboard.enabled=false"])
    run.run()
    return run.records("episode")[1]["episode_time"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=300)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        per_episode, close = sink_cost(Path(tmp), args.episodes)
        episode = learning_episode(Path(tmp))
    print(f"sink: {per_episode * 1e3:.3f} ms per episode ({args.episodes} episodes, a round "
          f"every 50, a flush every 10), close {close * 1e3:.1f} ms")  # fmt: skip
    print(f"a default learning episode: {episode:.2f} s; the sink costs "
          f"{100 * per_episode / episode:.4f}% of it")  # fmt: skip


if __name__ == "__main__":
    main()
