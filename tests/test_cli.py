"""End-to-end runs through the console scripts: what a short run leaves, configuration errors,
reacher-eval, --help."""

import os
import subprocess

import pytest
from helpers import BIN, records, train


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


def test_an_unwritable_results_folder_is_an_error_before_anything_runs(tmp_path):
    not_a_folder = tmp_path / "file"
    not_a_folder.write_text("")
    result = train(not_a_folder, "--run-id", "r", "--episodes", "1", check=False)
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert f"cannot create the run folder {not_a_folder / 'r'}" in result.stderr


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
    # the checkpoint named directly: the same policy, and no noise, so the same scores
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
