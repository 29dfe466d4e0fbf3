"""The same seed, the same curve: for the thread counts a run may use, and as recorded (the
golden curve: behaviour unchanged across refactorings, on every x86-64 CPU with AVX2)."""

import json
import os
from pathlib import Path

import pytest
from helpers import DATA, curve, records, train


def test_the_thread_count_does_not_change_the_curve(tmp_path):
    """The same machine, seed and config: the same curve for the thread counts a run may use.
    Where its matrix products repeat for any thread count (MKL's strict mode on Intel, or, on
    AMD, as the run measured its networks at the start), 1 and 2 threads; elsewhere the count
    that adapts to the load stays at one thread, and gives what one fixed thread gives."""
    # The paper's network sizes, whose matrix products MKL would otherwise split differently
    # for 1 and 2 threads at these 4-arm batch sizes; profiling every episode (small batches).
    common = ["--episodes", "2", "--seed", "2", "--set", "profiling.every_episodes=1",
              "--set", "ddpg.actor_hidden=[400,300]",
              "--set", "ddpg.critic_hidden=[400,300]"]  # fmt: skip
    train(tmp_path, "--run-id", "one", *common, "--set", "train.torch_threads=1")
    (host,) = records(tmp_path / "one", "host")
    if host["products_repeat_for_any_thread_count"]:
        # Two fixed threads beside the suite's other tests (pytest-xdist) would spin for cores
        # they don't get (reacher_agent.host.threads); sleeping threads compute the same bits.
        train(tmp_path, "--run-id", "other", *common, "--set", "train.torch_threads=2",
              env={"OMP_WAIT_POLICY": "PASSIVE"})  # fmt: skip
        counts = [2, 2]
    else:
        train(tmp_path, "--run-id", "other", *common, "--set", "train.torch_threads=0")
        counts = [1, 1]
    assert curve(tmp_path / "one") == curve(tmp_path / "other")
    assert [r["torch_threads"] for r in records(tmp_path / "other")] == counts
    rounds = [
        {k: r[k] for k in ("scores", "winner")} for r in records(tmp_path / "one", "profiling")
    ]
    assert rounds == [{k: r[k] for k in ("scores", "winner")}
                      for r in records(tmp_path / "other", "profiling")]  # fmt: skip


# -- the curve as recorded: behaviour unchanged across refactorings ----------------------------

GOLDEN = DATA / "golden_curve.json"
# Recorded with train.reproducibility every_cpu (MKL's compatible branch, torch's AVX2 kernels,
# one thread): the same seed gives the same curve on every x86-64 CPU with AVX2 and FMA, Intel
# or AMD (scripts/cpu_paths_check.sh runs this test on emulated AMD and Haswell CPUs). The
# recording names the CPU it was made on, for the record only.

ISA = ("sse4_2", "avx", "avx2", "fma", "avx512f", "avx512bw", "avx512vl", "avx512_vnni",
       "avx512_bf16", "amx_tile")  # fmt: skip


def cpu_features():
    flags = set()
    for line in Path("/proc/cpuinfo").read_text().splitlines():
        if line.startswith("flags"):
            flags = set(line.split(":", 1)[1].split())
            break
    return [f for f in ISA if f in flags]


def golden_run(tmp_path):
    """A short run with two profiling rounds, stopped after a checkpoint and resumed; its
    update schedule switches between the early and the later one as the episodes score above
    and below a low ``early_score`` (the default's schedule, at the scores of 5 short
    episodes), so the resumed run must carry which it was on."""
    common = ["--seed", "11", "--set", "profiling.every_episodes=2",
              "--set", "checkpoint.every_episodes=2",
              "--set", "ddpg.early_update_every=10", "--set", "ddpg.early_score=0.3",
              "--set", "train.reproducibility=every_cpu"]  # fmt: skip
    train(tmp_path, "--run-id", "golden", "--episodes", "3", *common)
    train(tmp_path, "--run-id", "golden", "--episodes", "5", "--resume", *common)
    run = tmp_path / "golden"
    keep = ("episode", "scores", "score_mean", "env_steps", "updates", "losses")
    return {
        "episodes": [
            {**{k: r[k] for k in keep}, "trailing_mean": r["score_trailing_mean"]}
            for r in records(run)
        ],
        "rounds": [
            {k: r[k] for k in ("round", "episode", "lambda", "scores", "ballots", "winner")}
            for r in records(run, "profiling")
        ],
    }


def test_the_same_seed_gives_the_recorded_curve_bit_for_bit(tmp_path):
    """Recorded with REACHER_RECORD_GOLDEN=1 (which writes tests/data/golden_curve.json): only
    when a change is meant to change the curve."""
    if os.environ.get("REACHER_RECORD_GOLDEN"):
        recording = golden_run(tmp_path / "recording")
        GOLDEN.write_text(json.dumps({"cpu": cpu_features(), "run": recording}))
    recorded = json.loads(GOLDEN.read_text())
    if not {"avx2", "fma"} <= set(cpu_features()):
        pytest.skip(f"every_cpu runs torch's AVX2 kernels, which need AVX2 and FMA; this CPU "
                    f"has {cpu_features()}")  # fmt: skip
    run = golden_run(tmp_path)
    assert len(run["episodes"]) == 5 and [r["episode"] for r in run["rounds"]] == [2, 4]
    [host, _] = records(tmp_path / "golden", "host")  # the start, and the resumed start
    assert (host["mkl_branch"], host["torch_cpu_capability"]) == ("COMPATIBLE", "AVX2")
    assert run == recorded["run"]
