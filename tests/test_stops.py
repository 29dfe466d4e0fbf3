"""How a run stops: Ctrl-C, SIGTERM and SIGHUP save and exit with their codes (as PID 1 too),
and a full disk ends it with one message and no half checkpoint."""

import os
import signal
import subprocess
import time
from pathlib import Path

import pytest
from helpers import BIN, FAST, records, records_exist, train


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
