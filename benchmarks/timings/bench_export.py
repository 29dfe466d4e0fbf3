"""The ML-Agents ONNX export: how long it takes, how big the file is, and the exported model's
inference time for 20 arms under onnxruntime against the torch actor's, side by side.

    python -m benchmarks.timings.bench_export              # as recorded in docs/benchmarks

The learner has the default networks ([128, 128] since 2026-12-22; the recorded figures are of
the paper's [400, 300], the default then). Inference is one decision's worth of
observations ``[20, 33]`` (raw, the scaling inside both), in interleaved blocks so that drift
on a shared machine cancels; both on one thread (onnxruntime's ``OnnxPolicy`` uses one).
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from benchmarks.runner import choose_cpu_paths

if __name__ == "__main__":  # the program's code paths, before torch loads
    choose_cpu_paths()

import numpy as np
import torch

from reacher_agent.config import DDPGConfig
from reacher_agent.ddpg import Learner
from reacher_agent.deploy.onnx_model import OnnxPolicy, export_policy
from unity_env.spec import OBS_SCALE
from unity_env.standin import StandinReacher


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--exports", type=int, default=20)
    parser.add_argument("--blocks", type=int, default=30)
    parser.add_argument("--block", type=int, default=200, help="decisions per block")
    args = parser.parse_args()
    torch.set_num_threads(1)
    learner = Learner(DDPGConfig(), 33, 4, OBS_SCALE, torch.device("cpu"), seed=0)
    env = StandinReacher(20)
    obs = env.reset(seed=0)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "Reacher.onnx"
        export_policy(learner, path)  # the first export loads the exporter
        times = []
        for _ in range(args.exports):
            started = time.perf_counter()
            export_policy(learner, path)
            times.append(time.perf_counter() - started)
        size = path.stat().st_size
        policy = OnnxPolicy(path, 33, 4)
        np.testing.assert_allclose(policy(obs), learner.act(obs), atol=1e-5)
        per = {"torch": [], "onnxruntime": []}
        for _ in range(args.blocks):
            for name, act in (("torch", learner.act), ("onnxruntime", policy)):
                started = time.perf_counter()
                for _ in range(args.block):
                    act(obs)
                per[name].append((time.perf_counter() - started) / args.block * 1e6)
    export_ms = statistics.median(times) * 1e3
    print(f"export: {export_ms:.1f} ms (median of {args.exports}), file {size / 1024:.0f} KiB "
          f"({size} bytes), opset 9, weights inside")  # fmt: skip
    t, o = statistics.median(per["torch"]), statistics.median(per["onnxruntime"])
    print(
        f"inference, 20 arms x 33 observations, one thread, median of {args.blocks} blocks of "
        f"{args.block}: torch actor {t:.1f} us, onnxruntime {o:.1f} us (ratio {o / t:.2f})"
    )


if __name__ == "__main__":
    main()
