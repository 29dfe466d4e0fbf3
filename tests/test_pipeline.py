"""Pipelined training (train.pipeline) end to end: the environment, in a process of its own,
steps while the learner learns; one curve per seed, and checkpoints, resumes, profiling
rounds, crashed builds and stop signals behave as they do without the pipeline."""

import signal
import subprocess
import time

from helpers import BIN, FAST, curve, dying_build, records, train
from ports import free_port

PIPELINED = ["--set", "train.pipeline=true"]
# with profiling every episode, so that rounds fall between pipelined episodes (of one
# evaluation episode per candidate: the rounds' length is not the subject here), and n-step
# targets, whose windows reach across the pipeline's hand-over (one step: a window of 1)
PLAIN = ["--seed", "3", "--set", "checkpoint.every_episodes=1", "--set", "ddpg.n_step=3",
         "--set", "profiling.every_episodes=1", "--set", "profiling.eval_episodes=1"]  # fmt: skip
COMMON = [*PIPELINED, *PLAIN]


def test_a_pipelined_run_gives_one_curve_per_seed_and_resumes_onto_it(tmp_path):
    train(tmp_path, "--run-id", "straight", "--episodes", "3", *COMMON)
    # a second run of the seed, stopped after 2 episodes and resumed: the same curve (its
    # first two episodes are a run of their own, so this checks one curve per seed as well)
    train(tmp_path, "--run-id", "stopped", "--episodes", "2", *COMMON)
    train(tmp_path, "--run-id", "stopped", "--episodes", "3", "--resume", *COMMON)
    straight = curve(tmp_path / "straight")
    assert curve(tmp_path / "stopped") == straight
    assert [r["episode"] for r in records(tmp_path / "straight", "profiling")] == [1, 2, 3]
    # the actions lag one update behind: a different curve from the same seed unpipelined
    train(tmp_path, "--run-id", "plain", "--episodes", "2", *PLAIN)
    plain = curve(tmp_path / "plain")
    assert [r["updates"] for r in plain] == [r["updates"] for r in straight[:2]]
    assert plain[1]["scores"] != straight[1]["scores"]


def test_a_pipelined_build_that_dies_is_restarted_and_the_episode_played_again(tmp_path):
    port = free_port()
    build = dying_build(tmp_path, after_steps=300)
    flags = ["--unity-binary", build, "--base-port", str(port), "--timeout-wait", "20"]
    result = train(tmp_path, "--run-id", "dies", "--episodes", "2", *PIPELINED, *flags)
    notes = [r["message"] for r in records(tmp_path / "dies", "note")]
    assert any("restarting it (1/3)" in n and "playing episode 1 again" in n for n in notes), notes
    assert [r["episode"] for r in records(tmp_path / "dies")] == [1, 2]
    assert "Traceback" not in result.stderr


def test_a_stop_signal_in_a_pipelined_run_saves_and_the_run_resumes(tmp_path):
    cmd = [str(BIN / "reacher-train"), "--results-dir", str(tmp_path), "--run-id", "int",
           "--episodes", "50", *FAST, *PIPELINED,
           "--set", "checkpoint.every_episodes=100"]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 240
    while time.time() < deadline and not (
        (tmp_path / "int" / "metrics.jsonl").exists() and records(tmp_path / "int")
    ):
        time.sleep(0.05)
    time.sleep(0.5)  # mid-episode: updates running beside a step
    proc.send_signal(signal.SIGTERM)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 143, stderr
    assert "interrupted (SIGTERM): saved" in stderr and "Traceback" not in stderr
    done = len(records(tmp_path / "int"))
    train(tmp_path, "--run-id", "int", "--resume", "--episodes", str(done + 1), *PIPELINED)
    assert [r["episode"] for r in records(tmp_path / "int")] == list(range(1, done + 2))
