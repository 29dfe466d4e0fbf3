"""End-to-end runs through the console scripts: reacher-train and reacher-eval."""

import json
import os
import shlex
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from reacher_agent import cpu_paths
from reacher_agent.metrics.jsonl import read_records

BIN = Path(sys.executable).parent
DATA = Path(__file__).parent / "data"
# Small and fast, but every part real: the stand-in, DDPG updates, checkpoints with replay. No
# final round (its own tests, test_final_round, hold one): it would add two evaluation episodes
# per candidate to every short run.
FAST = [
    "--set", "ddpg.actor_hidden=[32]", "--set", "ddpg.critic_hidden=[32]",
    "--set", "ddpg.buffer_size=30000", "--set", "ddpg.learning_starts=200",
    "--set", "ddpg.update_every=25", "--set", "env.num_arms=4",
    "--set", "train.torch_threads=1",
    "--set", "profiling.voters=2", "--set", "profiling.eval_episodes=2",
    "--set", "profiling.final_episodes=0",
]  # fmt: skip


# The Rerun and TensorBoard sinks, off for runs whose tests read neither (their own tests,
# test_rerun and test_tensorboard, and the stop-signal tests here run with them): importing
# Rerun and writing both costs each short run about a second.
SINKS_OFF = ["--rerun", "off", "--set", "tensorboard.enabled=false"]


# A command that runs reacher-train on another (emulated) CPU, e.g. "qemu-x86_64 -cpu EPYC-Rome"
# (scripts/cpu_paths_check.sh): the script then runs as ``python reacher-train``.
LAUNCHER = shlex.split(os.environ.get("REACHER_TEST_LAUNCHER", ""))


def train(tmp_path, *args, check=True, env=None, sinks=False):
    launch = [*LAUNCHER, sys.executable] if LAUNCHER else []
    cmd = [*launch, str(BIN / "reacher-train"), "--results-dir", str(tmp_path), *FAST,
           *([] if sinks else SINKS_OFF), *args]  # fmt: skip
    env = {**os.environ, **env} if env else None
    timeout = 300 if not LAUNCHER else 3600  # an emulated CPU is tens of times slower
    result = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env)
    if check:
        assert result.returncode == 0, result.stderr
    return result


def records(run_dir, event="episode"):
    return read_records(Path(run_dir) / "metrics.jsonl", event)


def curve(run_dir):
    """What must not change between a run and its resumed twin (not the times)."""
    keep = ("episode", "scores", "score_mean", "score_trailing_mean", "env_steps", "updates",
            "losses")  # fmt: skip
    return [{k: r[k] for k in keep} for r in records(run_dir)]


def test_short_run_writes_results_the_mlagents_way(tmp_path):
    result = train(tmp_path, "--run-id", "short", "--episodes", "2", "--seed", "3")
    run = tmp_path / "short"
    assert f"results in {run}" in result.stderr
    assert "Results in" in result.stderr and "metrics.jsonl" in result.stderr
    episodes = records(run)
    assert [r["episode"] for r in episodes] == [1, 2]
    first = episodes[0]
    assert len(first["scores"]) == 4 and first["env_steps"] == 1000
    assert first["score_mean"] == pytest.approx(sum(first["scores"]) / 4, abs=1e-3)
    assert set(first["time"]) == {"env", "act", "learn"} and first["wall_time"] > 0
    assert episodes[1]["updates"] > 0 and "critic_loss" in episodes[1]["losses"]
    config = (run / "config.yaml").read_text()
    assert "seed: 3" in config and "episodes: 2" in config and "num_arms: 4" in config
    assert (run / "checkpoints" / "episode-000002" / "replay.npz").exists()
    # not a TTY: plain progress lines
    assert "episode 1/2" in result.stderr and "avg100" in result.stderr


def test_config_error_names_key_and_section_with_exit_code_2(tmp_path):
    result = train(tmp_path, "--set", "ddpg.lerning_rate=0.1", check=False)
    assert result.returncode == 2
    assert "unknown key 'lerning_rate' in section 'ddpg'" in result.stderr
    assert "Traceback" not in result.stderr
    result = train(tmp_path, "--set", "ddpg.tau=7", check=False)
    assert result.returncode == 2 and "ddpg.tau" in result.stderr


def test_existing_run_needs_resume_or_force(tmp_path):
    train(tmp_path, "--run-id", "again", "--episodes", "1")
    result = train(tmp_path, "--run-id", "again", "--episodes", "1", check=False)
    assert result.returncode == 2 and "--resume" in result.stderr and "--force" in result.stderr
    train(tmp_path, "--run-id", "again", "--episodes", "1", "--force")
    assert len(records(tmp_path / "again")) == 1
    result = train(tmp_path, "--run-id", "never", "--resume", check=False)
    assert result.returncode == 2 and "nothing to resume" in result.stderr


def test_resumed_run_gives_the_same_curve_as_one_that_never_stopped(tmp_path):
    # with profiling every episode, so the profiler's state is carried over too
    common = ["--seed", "5", "--set", "checkpoint.every_episodes=1",
              "--set", "profiling.every_episodes=1"]  # fmt: skip
    train(tmp_path, "--run-id", "straight", "--episodes", "4", *common)
    train(tmp_path, "--run-id", "stopped", "--episodes", "2", *common)
    train(tmp_path, "--run-id", "stopped", "--episodes", "4", "--resume", *common)
    assert curve(tmp_path / "stopped") == curve(tmp_path / "straight")
    assert len(records(tmp_path / "straight")) == 4

    def decisions(run):
        keep = ("round", "lambda", "scores", "ballots", "winner")
        return [{k: r[k] for k in keep} for r in records(tmp_path / run, "profiling")]

    assert decisions("stopped") == decisions("straight") and len(decisions("straight")) == 4


def test_short_run_with_profiling_every_episode(tmp_path):
    result = train(
        tmp_path, "--run-id", "prof", "--episodes", "3", "--set", "profiling.every_episodes=1",
        "--set", "profiling.variant=three_points",
    )  # fmt: skip
    rounds = records(tmp_path / "prof", "profiling")
    assert [r["round"] for r in rounds] == [1, 2, 3] and [r["episode"] for r in rounds] == [1, 2, 3]
    for r in rounds:
        assert r["variant"] == "three_points" and r["winner"] in ("old", "new", "mix")
        assert set(r["scores"]) == {"old", "new", "mix"}
        assert all(len(per_voter) == 2 for per_voter in r["scores"].values())  # 2 voters
        assert sum(r["ballots"].values()) == 2
        assert 0.75 <= r["lambda"] <= 0.9
        assert r["eval_episodes"] == 3  # 2 arms per voter: ceil(3 candidates x 2 / 2)
    assert "profiling round 1 at episode 1" in result.stderr
    # evaluation decisions count as environment steps: 3 training + 9 evaluation episodes
    assert records(tmp_path / "prof")[-1]["env_steps"] == 1000 * (3 + 6)
    vanilla = train(
        tmp_path, "--run-id", "van", "--episodes", "2", "--set", "profiling.every_episodes=1",
        "--set", "profiling.variant=vanilla",
    )  # fmt: skip
    assert records(tmp_path / "van", "profiling") == [] and "profiling round" not in vanilla.stderr


def test_resume_after_kill_9_continues_where_the_checkpoint_left_it(tmp_path):
    common = ["--seed", "8", "--set", "checkpoint.every_episodes=2"]
    train(tmp_path, "--run-id", "straight", "--episodes", "4", *common)
    cmd = [
        str(BIN / "reacher-train"), "--results-dir", str(tmp_path), "--run-id", "killed",
        "--episodes", "4", *FAST, *common,
    ]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    checkpoint = tmp_path / "killed" / "checkpoints" / "episode-000002"
    deadline = time.time() + 240
    while not checkpoint.exists() and time.time() < deadline and proc.poll() is None:
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert len(records(tmp_path / "killed")) <= 3  # killed before the end
    train(tmp_path, "--run-id", "killed", "--episodes", "4", "--resume", *common)
    assert curve(tmp_path / "killed") == curve(tmp_path / "straight")


@pytest.mark.parametrize(
    ("signum", "code"),
    [(signal.SIGINT, 130), (signal.SIGTERM, 143), (signal.SIGHUP, 129)],
    ids=["ctrl-c", "sigterm", "sighup"],
)
def test_a_stop_signal_saves_a_checkpoint_and_exits_with_its_code(tmp_path, signum, code):
    # docker stop, Kubernetes, systemd and batch schedulers send SIGTERM; a closed terminal
    # SIGHUP: each does what Ctrl-C does
    cmd = [
        str(BIN / "reacher-train"), "--results-dir", str(tmp_path), "--run-id", "int",
        "--episodes", "50", *FAST, "--set", "checkpoint.every_episodes=100",
    ]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    metrics = tmp_path / "int" / "metrics.jsonl"
    deadline = time.time() + 240
    while time.time() < deadline and not (metrics.exists() and records(tmp_path / "int")):
        time.sleep(0.05)
    proc.send_signal(signum)
    sent = time.monotonic()
    time.sleep(0.2)
    proc.send_signal(signum)  # a second one, while it saves: waits, corrupts nothing
    _, stderr = proc.communicate(timeout=120)
    assert time.monotonic() - sent < 10  # within docker stop's grace
    assert proc.returncode == code, stderr
    name = signal.Signals(signum).name
    assert f"interrupted ({name}): saved" in stderr and "--resume" in stderr
    assert "Traceback" not in stderr
    done = len(records(tmp_path / "int"))
    assert records(tmp_path / "int", "interrupted")[0]["episode"] == done
    train(tmp_path, "--run-id", "int", "--resume", "--episodes", str(done + 1))
    assert [r["episode"] for r in records(tmp_path / "int")] == list(range(1, done + 2))


def test_a_run_killed_before_its_first_checkpoint_starts_over_on_resume(tmp_path):
    cmd = [str(BIN / "reacher-train"), "--results-dir", str(tmp_path), "--run-id", "early",
           "--episodes", "50", *FAST, "--set", "checkpoint.every_episodes=100"]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 240
    while time.time() < deadline and not records_exist(tmp_path / "early"):
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    again = train(tmp_path, "--run-id", "early", "--episodes", "1", check=False)
    assert again.returncode == 2
    assert "no checkpoint yet: use --resume to start it over" in again.stderr
    result = train(tmp_path, "--run-id", "early", "--episodes", "1", "--resume")
    assert "starting it over, as nothing it learned was saved" in result.stderr
    notes = records(tmp_path / "early", "note")
    assert "starting it over" in notes[0]["message"]
    assert [r["episode"] for r in records(tmp_path / "early")] == [1]


def records_exist(run_dir):
    return (run_dir / "metrics.jsonl").exists() and bool(records(run_dir))


def test_corrupt_checkpoint_on_resume_says_what_to_do(tmp_path):
    train(tmp_path, "--run-id", "bad", "--episodes", "1")
    state = tmp_path / "bad" / "checkpoints" / "episode-000001" / "state.pt"
    state.write_bytes(b"garbage")
    result = train(tmp_path, "--run-id", "bad", "--resume", "--episodes", "2", check=False)
    assert result.returncode == 1
    assert "corrupt" in result.stderr and "--force" in result.stderr
    assert "Traceback" not in result.stderr


def test_eval_runs_the_trained_policy_deterministically(tmp_path):
    train(tmp_path, "--run-id", "ev", "--episodes", "1")
    cmd = [str(BIN / "reacher-eval"), str(tmp_path / "ev"), "--episodes", "2"]
    first = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert first.returncode == 0, first.stderr
    lines = first.stdout.splitlines()
    assert lines[0].startswith("checkpoint ") and "episode-000001" in lines[0]
    assert (
        lines[1].startswith("episode 1: mean") and len(lines[1].split("per arm:")[1].split()) == 4
    )
    assert lines[-1].startswith("mean over 2 episodes and 4 arms:")
    again = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert again.stdout == first.stdout  # no noise: the same scores
    checkpoint = tmp_path / "ev" / "checkpoints" / "episode-000001"
    direct = subprocess.run(
        [str(BIN / "reacher-eval"), str(checkpoint), "--episodes", "2"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert direct.stdout == first.stdout
    missing = subprocess.run(
        [str(BIN / "reacher-eval"), str(tmp_path / "nope")], capture_output=True, text=True
    )
    assert missing.returncode == 2 and "does not exist" in missing.stderr


@pytest.mark.skipif(os.name != "posix", reason="console scripts live in bin/")
def test_help_lists_the_mlagents_style_flags():
    out = subprocess.run(
        [str(BIN / "reacher-train"), "--help"], capture_output=True, text=True
    ).stdout
    for flag in (
        "--config",
        "--run-id",
        "--results-dir",
        "--episodes",
        "--seed",
        "--resume",
        "--force",
        "--device",
        "--set",
    ):
        assert flag in out


def test_the_thread_count_does_not_change_the_curve(tmp_path):
    """The same machine, seed and config: the same curve for the thread counts a run may use.
    Where MKL's strict mode holds (Intel), 1 and 2 threads; elsewhere (AMD) the count that
    adapts to the load stays at one thread, and gives what one fixed thread gives."""
    # The paper's network sizes, whose matrix products MKL would otherwise split differently
    # for 1 and 2 threads at these 4-arm batch sizes; profiling every episode (small batches).
    common = ["--episodes", "2", "--seed", "2", "--set", "profiling.every_episodes=1",
              "--set", "ddpg.actor_hidden=[400,300]",
              "--set", "ddpg.critic_hidden=[400,300]"]  # fmt: skip
    train(tmp_path, "--run-id", "one", *common, "--set", "train.torch_threads=1")
    if cpu_paths.describe()["products_repeat_for_any_thread_count"]:
        # Two fixed threads beside the suite's other tests (pytest-xdist) would spin for cores
        # they don't get (reacher_agent.threads); sleeping threads compute the same bits.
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
    """A short run with two profiling rounds, stopped after a checkpoint and resumed."""
    common = ["--seed", "11", "--set", "profiling.every_episodes=2",
              "--set", "checkpoint.every_episodes=2",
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


def test_a_run_checkpointed_by_an_earlier_version_resumes(tmp_path):
    shutil.copytree(DATA / "v1-run", tmp_path / "v1")
    result = train(tmp_path, "--run-id", "v1", "--resume", "--episodes", "3")
    assert "resumed from" in result.stderr
    assert [r["episode"] for r in records(tmp_path / "v1")] == [1, 2, 3]
    assert [r["round"] for r in records(tmp_path / "v1", "profiling")] == [1, 2, 3]
    assert "score_trailing_mean" in records(tmp_path / "v1")[0]  # old names read as today's


def test_a_run_folder_is_held_by_one_process_for_its_whole_life(tmp_path):
    cmd = [str(BIN / "reacher-train"), "--results-dir", str(tmp_path), "--run-id", "same",
           "--episodes", "50", *FAST, "--set", "checkpoint.every_episodes=3"]  # fmt: skip
    first = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        checkpoint = tmp_path / "same" / "checkpoints" / "episode-000003"
        deadline = time.time() + 240
        while not checkpoint.exists() and time.time() < deadline:
            time.sleep(0.05)
        for extra in ([], ["--resume"], ["--force"]):
            second = train(tmp_path, "--run-id", "same", "--episodes", "50", *extra, check=False)
            assert second.returncode == 2, second.stderr
            assert f"{tmp_path / 'same'} is in use by process {first.pid}" in second.stderr
        # reading it is fine
        evaluation = subprocess.run([str(BIN / "reacher-eval"), str(tmp_path / "same")],
                                    capture_output=True, text=True, timeout=300)  # fmt: skip
        assert evaluation.returncode == 0, evaluation.stderr
    finally:
        first.send_signal(signal.SIGKILL)
        first.wait()
    # kill -9 leaves no stale lock
    resumed = train(tmp_path, "--run-id", "same", "--resume", "--episodes", "2")
    assert "resumed from" in resumed.stderr


@pytest.fixture
def small_disk(tmp_path):
    """A 24 MB filesystem for the run's results (needs mount: root, as in CI)."""
    disk = tmp_path / "small"
    disk.mkdir()
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=24m", "tmpfs", str(disk)],
                             capture_output=True)  # fmt: skip
    if mounted.returncode != 0:
        pytest.skip(f"cannot mount a small filesystem here: {mounted.stderr.decode().strip()}")
    yield disk
    subprocess.run(["umount", str(disk)])


def test_a_full_disk_ends_the_run_with_one_clear_message(small_disk):
    # checkpoints every episode with the replay: the third does not fit in 24 MB
    result = train(small_disk, "--run-id", "full", "--episodes", "6", "--set",
                   "checkpoint.every_episodes=1", "--set", "env.num_arms=20",
                   "--set", "profiling.voters=5", check=False)  # fmt: skip
    assert result.returncode == 1
    assert "Traceback" not in result.stderr
    [line] = [x for x in result.stderr.splitlines() if x.startswith("error:")]
    assert "No space left on device" in line and "a checkpoint needs about" in line
    assert "the last good checkpoint is" in line and "--resume" in line
    left = sorted(p.name for p in (small_disk / "full" / "checkpoints").iterdir())
    assert left and not any(name.endswith(".partial") for name in left)


def test_an_unwritable_results_folder_is_an_error_before_anything_runs(tmp_path):
    not_a_folder = tmp_path / "file"
    not_a_folder.write_text("")
    result = train(not_a_folder, "--run-id", "r", "--episodes", "1", check=False)
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert f"cannot create the run folder {not_a_folder / 'r'}" in result.stderr


def test_sigterm_stops_the_run_when_it_is_pid_1_as_in_a_container(tmp_path):
    # In the image reacher-train is PID 1, which ignores a signal it has no handler for:
    # docker stop's SIGTERM would wait out its 10 s grace and end in SIGKILL. Here the run is
    # the first process of a new PID namespace, as in a container.
    probe = subprocess.run(["unshare", "--fork", "--pid", "true"], capture_output=True)
    if probe.returncode != 0:
        pytest.skip(f"cannot make a PID namespace here: {probe.stderr.decode().strip()}")
    cmd = ["unshare", "--fork", "--pid", "--kill-child", str(BIN / "reacher-train"),
           "--results-dir", str(tmp_path), "--run-id", "pid1", "--episodes", "50", *FAST,
           "--set", "checkpoint.every_episodes=100"]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 240
    while time.time() < deadline and not records_exist(tmp_path / "pid1"):
        time.sleep(0.05)
    pid, nspids = training_process("pid1")
    assert nspids[-1] == "1"  # PID 1 in its namespace
    os.kill(pid, signal.SIGTERM)
    _, stderr = proc.communicate(timeout=60)
    assert "interrupted (SIGTERM): saved" in stderr, stderr
    assert (tmp_path / "pid1" / "checkpoints").exists()


def training_process(run_id):
    """(host pid, its pids in each PID namespace) of the reacher-train of ``run_id``."""
    for entry in Path("/proc").iterdir():
        try:
            cmdline = (entry / "cmdline").read_bytes().split(b"\0")
            status = (entry / "status").read_text()
        except (OSError, ValueError):
            continue
        if (
            len(cmdline) > 1
            and cmdline[1].endswith(b"reacher-train")
            and run_id.encode() in cmdline
        ):
            return int(entry.name), status.split("NSpid:")[1].split("\n")[0].split()
    raise AssertionError(f"no reacher-train of {run_id} is running")
