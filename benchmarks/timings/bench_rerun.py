"""What the Rerun sink costs per training episode, against an episode's wall time.

    python -m benchmarks.timings.bench_rerun

1. The sink's own time: an episode record, a profiling record and one drawn episode (250
   frames of 20 arms), written to a RerunSink in ``save`` mode and timed call by call; per
   episode that is one episode record plus, amortised over ``profiling.every_episodes`` (50),
   one drawn episode and one profiling record.
2. Side by side: ``reacher-train`` runs of 3 episodes with ``--rerun off`` and ``--rerun save``
   (every episode drawn: the worst case), alternated; the mean episode time of each.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from benchmarks.runner import Train
from reacher_agent.metrics.rerun_sink import RerunSink
from unity_env.standin import StandinReacher


def sink_costs(tmp: Path) -> dict[str, float]:
    env = StandinReacher(20)
    obs = env.reset(seed=0)
    frames = []
    rng = np.random.default_rng(0)
    for t in range(1000):
        obs = env.step(rng.uniform(-1, 1, (20, 4))).obs
        if (t + 1) % 4 == 0:
            frames.append(obs)
    sink = RerunSink("save", "bench", num_arms=20, path=tmp / "bench.rrd")
    episode = {
        "event": "episode", "episode": 1, "env_steps": 1000, "scores": list(rng.random(20) * 40),
        "score_mean": 20.0, "score_trailing_mean": 10.0, "episode_time": 6.0, "decisions": 1000,
        "time": {"env": 0.4, "act": 0.3, "learn": 5.3},
        "losses": {"critic_loss": 0.01, "actor_loss": -1.0, "q": 1.0},
    }  # fmt: skip
    profiling = {
        "event": "profiling", "episode": 50, "round": 1, "winner": "new", "lambda": 0.8,
        "scores": {c: list(rng.random(5) * 40) for c in ("old", "new", "mix")},
        "ballots": {"old": 1, "new": 3, "mix": 1}, "message": "profiling round 1",
    }  # fmt: skip
    episode_ms, frame_ms = [], []
    for e in range(1, 201):
        t0 = time.perf_counter()
        sink.write({**episode, "episode": e, "env_steps": 1000 * e})
        episode_ms.append((time.perf_counter() - t0) * 1e3)
    t0 = time.perf_counter()
    sink.write(profiling)
    profiling_ms = (time.perf_counter() - t0) * 1e3
    t0 = time.perf_counter()
    for i, f in enumerate(frames):
        sink.write({"event": "frame", "episode": 1, "env_step": 4 * (i + 1), "obs": f})
    frame_ms.append((time.perf_counter() - t0) * 1e3)
    t0 = time.perf_counter()
    sink.close()
    close_ms = (time.perf_counter() - t0) * 1e3
    return {
        "episode_ms": statistics.median(episode_ms),
        "profiling_ms": profiling_ms,
        "drawn_episode_ms": frame_ms[0],
        "close_ms": close_ms,
    }


def run(tmp: Path, name: str, mode: str) -> list[float]:
    flags = ["--episodes", "3", "--seed", "0", "--rerun", mode]
    # profiling every episode draws every episode: the worst case
    trial = Train(tmp, name, flags, ["profiling.variant=vanilla", "profiling.every_episodes=1"])
    trial.run()
    return [r["episode_time"] for r in trial.records("episode")]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", type=int, default=2, help="off/save run pairs")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as name:
        tmp = Path(name)
        c = sink_costs(tmp)
        amortised = c["episode_ms"] + (c["drawn_episode_ms"] + c["profiling_ms"]) / 50
        print(
            f"sink: episode record {c['episode_ms']:.2f} ms, profiling record "
            f"{c['profiling_ms']:.2f} ms, one drawn episode (250 frames x 20 arms) "
            f"{c['drawn_episode_ms']:.1f} ms, close {c['close_ms']:.1f} ms; per training "
            f"episode (frames and a round every 50 episodes) {amortised:.2f} ms"
        )
        off_runs, on_runs = [], []
        for i in range(args.pairs):
            off_runs.append(statistics.mean(run(tmp, f"off{i}", "off")))
            on_runs.append(statistics.mean(run(tmp, f"save{i}", "save")))
        mean_off, mean_on = statistics.mean(off_runs), statistics.mean(on_runs)
        # the noise: how far apart runs of the same command are (spread of per-run means)
        spread = 100 * max((max(r) - min(r)) / statistics.mean(r) for r in (off_runs, on_runs))
        print(
            f"episode wall time, side by side: off {mean_off:.2f} s, save (every episode drawn) "
            f"{mean_on:.2f} s, mean of {args.pairs} runs of 3 episodes each "
            f"({100 * (mean_on / mean_off - 1):+.1f}%; runs of the same mode differ by up to "
            f"{spread:.1f}%)"
        )
        print(
            f"logging cost / episode time: {100 * amortised / 1e3 / mean_off:.3f}% with the "
            f"defaults, {100 * (c['episode_ms'] + c['drawn_episode_ms']) / 1e3 / mean_off:.2f}% "
            f"when every episode is drawn"
        )


if __name__ == "__main__":
    main()
