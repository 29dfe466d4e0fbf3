"""checkpoint.keep_models and reacher-select: every checkpoint's model kept, the best deployed."""

import json
import subprocess
import sys
from pathlib import Path

import pytest
from helpers import BIN, train

from reacher_agent.deploy.selection import (
    Saved,
    SelectionError,
    deployed_path,
    saved_models,
    select,
)
from reacher_agent.run.folder import RunPaths

KEEP = ["--set", "checkpoint.keep_models=true", "--set", "checkpoint.every_episodes=2",
        "--rerun", "off"]  # fmt: skip


def reacher_select(*args, check=True):
    cmd = [str(BIN / "reacher-select"), *map(str, args)]
    result = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    if check:
        assert result.returncode == 0, result.stderr
    return result


def eval_score(model: Path, episodes: int, seed: int) -> float:
    cmd = [str(BIN / "reacher-eval"), str(model), "--episodes", str(episodes), "--seed", str(seed)]
    result = subprocess.run(cmd, capture_output=True, text=True, timeout=300, check=True)
    return float(result.stdout.strip().splitlines()[-1].rsplit(":", 1)[1])


@pytest.fixture(scope="module")
def kept_run(tmp_path_factory):
    """A 6-episode run that kept the model of each of its checkpoints (2, 4, 6)."""
    results = tmp_path_factory.mktemp("kept")
    train(results, "--run-id", "k", "--episodes", "6", *KEEP)
    return results / "k"


def test_keep_models_keeps_every_checkpoints_model_beyond_keep_last(kept_run, tmp_path):
    run = RunPaths(kept_run)
    kept = run.kept_models()
    assert [e for e, _ in kept] == [2, 4, 6]
    assert [p.relative_to(kept_run).as_posix() for _, p in kept] == [
        f"Reacher/Reacher-episode-00000{e}.onnx" for e in (2, 4, 6)
    ]
    # each is its checkpoint's model, and the last is the one the run ends with
    for episode, path in kept:
        assert path.read_bytes() == (run.checkpoints / f"episode-00000{episode}" /
                                     "Reacher.onnx").read_bytes()  # fmt: skip
    assert kept[-1][1].read_bytes() == (kept_run / "Reacher.onnx").read_bytes()
    # keep_last 1: the checkpoints go, the kept models stay
    results = tmp_path / "results"
    train(results, "--run-id", "one", "--episodes", "4", *KEEP, "--set", "checkpoint.keep_last=1")
    one = RunPaths(results / "one")
    assert [p.name for p in (one.checkpoints).iterdir()] == ["episode-000004"]
    assert [e for e, _ in one.kept_models()] == [2, 4]


def test_a_resumed_run_forgets_the_models_kept_after_its_checkpoint(tmp_path):
    train(tmp_path, "--run-id", "r", "--episodes", "6", *KEEP)
    run = RunPaths(tmp_path / "r")
    for later in ("episode-000004", "episode-000006"):  # as if killed after checkpoint 2
        for file in (run.checkpoints / later).iterdir():
            file.unlink()
        (run.checkpoints / later).rmdir()
    kept_at_2 = run.kept_models()[0][1].read_bytes()
    train(tmp_path, "--run-id", "r", "--resume", "--episodes", "3")
    assert [e for e, _ in run.kept_models()] == [2, 3]
    assert run.kept_models()[0][1].read_bytes() == kept_at_2


def test_select_deploys_the_best_model_and_records_every_score(kept_run, tmp_path):
    run_dir = tmp_path / "k"
    subprocess.run(["cp", "-r", str(kept_run), str(run_dir)], check=True)
    run = RunPaths(run_dir)
    result = reacher_select(run_dir, "--episodes", "2", "--seed", "31")
    record = json.loads(run.selection.read_text())
    assert record["episodes"] == 2 and record["seed"] == 31 and record["every"] is None
    assert list(record["scores"]) == ["2", "4", "6"]
    best = max(record["scores"], key=record["scores"].get)
    assert record["selected_episode"] == int(best)
    assert record["selected_model"] == f"Reacher/Reacher-episode-00000{best}.onnx"
    assert record["deployed"] == "Reacher.onnx"
    chosen = run_dir / record["selected_model"]
    assert (run_dir / "Reacher.onnx").read_bytes() == chosen.read_bytes()
    # the scores are reacher-eval's of each model, on the same episodes
    for episode, score in record["scores"].items():
        model = run_dir / f"Reacher/Reacher-episode-00000{episode}.onnx"
        assert eval_score(model, 2, 31) == pytest.approx(score, abs=0.006)
    lines = result.stdout.splitlines()
    assert lines[0].split() == ["episode", "score", "model"]
    assert [line.split()[0] for line in lines[1:4]] == ["2", "4", "6"]
    assert lines[1 + ["2", "4", "6"].index(best)].endswith("<- best")
    assert "deployed" in lines[-1] and "reacher-eval" in lines[-1]


def test_select_every_and_dry_run_leave_the_deployed_model_alone(kept_run):
    before = (kept_run / "Reacher.onnx").read_bytes()
    result = reacher_select(kept_run, "--episodes", "1", "--every", "4", "--dry-run")
    rows = [line.split()[0] for line in result.stdout.splitlines()[1:-1]]
    assert rows == ["4"]
    assert "nothing written" in result.stdout
    assert (kept_run / "Reacher.onnx").read_bytes() == before
    assert not RunPaths(kept_run).selection.exists()


def test_a_run_that_kept_no_models_selects_among_its_last_checkpoints(tmp_path):
    train(tmp_path, "--run-id", "plain", "--episodes", "4", "--set",
          "checkpoint.every_episodes=1", "--rerun", "off")  # fmt: skip
    run = RunPaths(tmp_path / "plain")
    assert run.kept_models() == []
    assert [s.episode for s in saved_models(run)] == [2, 3, 4]  # keep_last 3
    result = reacher_select(run.root, "--episodes", "1", "--dry-run")
    assert [line.split()[0] for line in result.stdout.splitlines()[1:4]] == ["2", "3", "4"]
    none = reacher_select(run.root, "--every", "5", check=False)
    assert none.returncode == 2
    assert "no saved model at multiples of 5" in none.stderr
    assert "checkpoint.keep_models=true" in none.stderr


def test_select_refuses_what_it_cannot_use(tmp_path, kept_run):
    not_a_run = reacher_select(tmp_path, check=False)
    assert not_a_run.returncode == 2 and "is not a run folder" in not_a_run.stderr
    bad = reacher_select(kept_run, "--set", "ddpg.tau=0.1", check=False)
    assert bad.returncode == 2 and "only changes the env section" in bad.stderr
    assert "Traceback" not in bad.stderr + not_a_run.stderr


def test_select_refuses_a_run_that_is_still_training(kept_run):
    code = (
        "import time\n"
        "from pathlib import Path\n"
        "from reacher_agent.run.folder import RunPaths\n"
        "from reacher_agent.run.folder import RunLock\n"
        f"lock = RunLock(RunPaths(Path({str(kept_run)!r})))\n"
        "lock.acquire()\n"
        "print('held', flush=True); time.sleep(60)\n"
    )
    holder = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        refused = reacher_select(kept_run, check=False)
        assert refused.returncode == 2
        assert f"still training (process {holder.pid})" in refused.stderr
        assert "--dry-run" in refused.stderr
    finally:
        holder.kill()
        holder.wait()


def test_select_picks_the_best_and_the_earliest_of_equals():
    saved = [Saved(e, Path(f"m{e}.onnx")) for e in (10, 20, 30)]
    chosen = select(saved, lambda models: [1.0, 3.0, 3.0])
    assert chosen.best == saved[1] and chosen.best_score == 3.0
    assert [score for _, score in chosen.scored] == [1.0, 3.0, 3.0]
    with pytest.raises(SelectionError, match="no saved model"):
        select([], lambda models: [])


def test_the_deployed_model_is_named_after_the_kept_models_behavior(kept_run):
    run = RunPaths(kept_run)
    kept = run.kept_models()[0][1]
    assert deployed_path(run, kept) == kept_run / "Reacher.onnx"
    checkpoint_model = run.checkpoints / "episode-000002" / "Reacher.onnx"
    assert deployed_path(run, checkpoint_model) == kept_run / "Reacher.onnx"
