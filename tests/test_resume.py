"""--resume and --resume auto: the run folder's cases (reacher_agent.run.folder.prepare_run),
and the one command a restarting container runs, killed at random moments."""

import random
import shutil
import signal
import subprocess
import sys
import time

import pytest
from helpers import BIN, DATA, FAST, curve, records, records_exist, train

from reacher_agent.run.folder import RunError, RunPaths, prepare_run


def prepared(tmp_path, resume, force=False):
    result = prepare_run(tmp_path, "r", resume, force)
    result.lock.release()
    return result


def test_auto_starts_a_run_that_does_not_exist(tmp_path):
    result = prepared(tmp_path, "auto")
    assert result.resume is False
    assert result.note == f"--resume auto: {tmp_path / 'r'} held no run: starting it"
    assert (tmp_path / "r").is_dir()


def test_auto_continues_a_run_with_a_checkpoint(tmp_path):
    run = RunPaths.of(tmp_path, "r")
    (run.checkpoints / "episode-000002").mkdir(parents=True)
    run.metrics.write_text('{"event":"episode","episode":1}\n')
    result = prepared(tmp_path, "auto")
    assert result.resume is True and "has a checkpoint: continuing the run" in result.note
    assert run.metrics.exists()  # nothing cleared
    plain = prepared(tmp_path, True)
    assert plain.resume is True and plain.note is None  # plain --resume as before


@pytest.mark.parametrize("resume", [True, "auto"], ids=["resume", "auto"])
@pytest.mark.parametrize("left", ["lock", "config", "metrics"])
def test_a_run_without_a_checkpoint_is_started_over(tmp_path, resume, left):
    # killed in its first second (.lock only), a second later (config.yaml), or before its
    # first checkpoint (metrics.jsonl)
    run = RunPaths.of(tmp_path, "r")
    run.root.mkdir()
    {"lock": run.lock, "config": run.config, "metrics": run.metrics}[left].write_text("x\n")
    result = prepared(tmp_path, resume)
    assert result.resume is False
    assert "has no checkpoint yet" in result.note and "starting it over" in result.note
    assert result.note.startswith("--resume auto: ") == (resume == "auto")
    assert not run.config.exists() and not run.metrics.exists()


def test_plain_resume_still_refuses_a_folder_that_holds_no_run(tmp_path):
    (tmp_path / "r").mkdir()  # an empty folder is no run
    with pytest.raises(RunError, match="nothing to resume.*--resume auto does either"):
        prepare_run(tmp_path, "r", True, False)
    with pytest.raises(RunError, match="nothing to resume"):
        prepare_run(tmp_path, "absent", True, False)


def test_auto_still_refuses_a_folder_held_by_a_live_process(tmp_path):
    held = prepare_run(tmp_path, "r", "auto", False)
    try:
        code = (
            "import sys\nfrom reacher_agent.run.folder import prepare_run\n"
            f"prepare_run({str(tmp_path)!r}, 'r', 'auto', False)\n"
        )
        other = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
        assert other.returncode != 0 and "is in use by process" in other.stderr
    finally:
        held.lock.release()


def test_an_existing_run_without_resume_names_resume_auto(tmp_path):
    run = RunPaths.of(tmp_path, "r")
    run.root.mkdir()
    run.metrics.write_text("x\n")
    with pytest.raises(RunError, match="--resume auto continues a run or starts it"):
        prepare_run(tmp_path, "r", False, False)


def test_resume_takes_auto_or_nothing(tmp_path):
    result = train(tmp_path, "--resume", "sometimes", check=False)
    assert result.returncode == 2
    assert "--resume: takes no value, or auto (not 'sometimes')" in result.stderr


def test_the_same_command_starts_continues_and_restarts_a_run(tmp_path):
    config = tmp_path / "mine.yaml"
    config.write_text("train:\n  seed: 4\n")
    command = ["--run-id", "c", "--config", str(config), "--resume", "auto", "--rerun", "off"]
    first = train(tmp_path, *command, "--episodes", "1")
    assert "held no run: starting it" in first.stderr
    run = tmp_path / "c"
    assert "seed: 4" in (run / "config.yaml").read_text()  # the command's --config
    again = train(tmp_path, *command, "--episodes", "2")
    assert "has a checkpoint: continuing the run" in again.stderr
    assert [r["episode"] for r in records(run)] == [1, 2]
    notes = [n["message"] for n in records(run, "note")]
    assert "held no run: starting it" in notes[0]
    assert "continuing the run" in notes[1] and notes[2].startswith("resumed from")
    # killed in its first second: only the lock is left; the same command starts it over
    for entry in run.iterdir():
        if entry.name != ".lock":
            subprocess.run(["rm", "-r", str(entry)], check=True)
    over = train(tmp_path, *command, "--episodes", "1")
    assert "no checkpoint yet" in over.stderr and "starting it over" in over.stderr
    assert "seed: 4" in (run / "config.yaml").read_text()
    assert [r["episode"] for r in records(run)] == [1]


KILLED = ["--seed", "6", "--set", "checkpoint.every_episodes=2"]  # the kill -9 tests' runs


@pytest.fixture(scope="module")
def straight(tmp_path_factory):
    """6 uninterrupted episodes of the kill -9 tests' runs, and how long the run took."""
    folder = tmp_path_factory.mktemp("straight")
    started = time.monotonic()
    train(folder, "--run-id", "straight", "--episodes", "6", *KILLED)
    return curve(folder / "straight"), time.monotonic() - started  # start-up included


def test_kill_9_at_random_moments_then_the_same_command_gives_the_uninterrupted_curve(
    tmp_path, straight
):
    common = [*FAST, *KILLED, "--episodes", "6", "--rerun", "off"]
    uninterrupted, whole = straight
    command = [str(BIN / "reacher-train"), "--results-dir", str(tmp_path), "--run-id", "killed",
               *common, "--resume", "auto"]  # fmt: skip
    moments = random.Random(27)
    kills, done = 0, None
    while done is None:
        proc = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        if kills < 6:
            # from before the folder exists to late in the run (a resumed attempt has less to
            # do, so it may finish first: then the run is done)
            deadline = time.monotonic() + moments.uniform(0.0, 0.7 * whole)
            while proc.poll() is None and time.monotonic() < deadline:
                time.sleep(0.01)
        if proc.poll() is None and kills < 6:
            proc.send_signal(signal.SIGKILL)
            proc.wait()
            kills += 1
            continue
        _, stderr = proc.communicate(timeout=300)
        assert proc.returncode == 0, stderr.decode()
        done = proc.returncode
    assert kills >= 1  # the first attempt, from nothing, cannot end before its moment
    assert curve(tmp_path / "killed") == uninterrupted
    assert [r["episode"] for r in records(tmp_path / "killed")] == list(range(1, 7))


def test_train_resume_auto_in_the_config_file_is_the_flag(tmp_path):
    config = tmp_path / "job.yaml"
    config.write_text("train:\n  resume: auto\n")
    command = ["--run-id", "cfg", "--config", str(config), "--rerun", "off"]
    first = train(tmp_path, *command, "--episodes", "1")
    assert "held no run: starting it" in first.stderr
    again = train(tmp_path, *command, "--episodes", "2")
    assert "has a checkpoint: continuing the run" in again.stderr
    refused = train(tmp_path, *command, "--episodes", "2", "--set", "train.resume=false",
                    check=False)  # fmt: skip
    assert refused.returncode == 2 and "--resume" in refused.stderr
    bad = train(tmp_path, *command, "--set", "train.resume=sometimes", check=False)
    assert bad.returncode == 2 and "train.resume: must be true, false or auto" in bad.stderr


def test_resumed_run_gives_the_same_curve_as_one_that_never_stopped(tmp_path):
    # with profiling every episode (of one evaluation episode per candidate), so the
    # profiler's state is carried over too
    common = ["--seed", "5", "--set", "checkpoint.every_episodes=1", "--set",
              "profiling.every_episodes=1", "--set", "profiling.eval_episodes=1"]  # fmt: skip
    train(tmp_path, "--run-id", "straight", "--episodes", "4", *common)
    train(tmp_path, "--run-id", "stopped", "--episodes", "2", *common)
    train(tmp_path, "--run-id", "stopped", "--episodes", "4", "--resume", *common)
    assert curve(tmp_path / "stopped") == curve(tmp_path / "straight")
    assert len(records(tmp_path / "straight")) == 4

    def decisions(run):
        keep = ("round", "lambda", "scores", "ballots", "winner")
        return [{k: r[k] for k in keep} for r in records(tmp_path / run, "profiling")]

    assert decisions("stopped") == decisions("straight") and len(decisions("straight")) == 4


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


def test_corrupt_checkpoint_on_resume_says_what_to_do(tmp_path):
    train(tmp_path, "--run-id", "bad", "--episodes", "1")
    state = tmp_path / "bad" / "checkpoints" / "episode-000001" / "state.pt"
    state.write_bytes(b"garbage")
    result = train(tmp_path, "--run-id", "bad", "--resume", "--episodes", "2", check=False)
    assert result.returncode == 1
    assert "corrupt" in result.stderr and "--force" in result.stderr
    assert "Traceback" not in result.stderr


def test_a_run_checkpointed_by_an_earlier_version_resumes(tmp_path):
    shutil.copytree(DATA / "v1-run", tmp_path / "v1")
    result = train(tmp_path, "--run-id", "v1", "--resume", "--episodes", "3")
    assert "resumed from" in result.stderr
    assert [r["episode"] for r in records(tmp_path / "v1")] == [1, 2, 3]
    assert [r["round"] for r in records(tmp_path / "v1", "profiling")] == [1, 2, 3]
    assert "score_trailing_mean" in records(tmp_path / "v1")[0]  # old names read as today's
    # its config.yaml predates ddpg.n_step: it resumes on the one-step targets it computed with
    assert "n_step" not in (DATA / "v1-run" / "config.yaml").read_text()
    assert "n_step: 1" in (tmp_path / "v1" / "config.yaml").read_text()


def test_a_run_folder_is_held_by_one_process_for_its_whole_life(tmp_path):
    cmd = [str(BIN / "reacher-train"), "--results-dir", str(tmp_path), "--run-id", "same",
           "--episodes", "50", *FAST, "--set", "checkpoint.every_episodes=1"]  # fmt: skip
    first = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        checkpoint = tmp_path / "same" / "checkpoints" / "episode-000001"
        deadline = time.time() + 240
        while not checkpoint.exists() and time.time() < deadline:
            time.sleep(0.05)
        # paused, it still holds the folder's flock and leaves the cores to the commands below
        first.send_signal(signal.SIGSTOP)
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
