"""--initialize-from: a new run whose networks start from another run's last checkpoint."""

import torch
from helpers import records, train

from reacher_agent.run.checkpoint import load_checkpoint

NETWORKS = ("normalizer", "actor", "critics", "target_actor", "target_critics")
NO_UPDATES = ["--set", "ddpg.learning_starts=1000000"]  # an episode that learns nothing


def learner_state(run, episode):
    return load_checkpoint(run / "checkpoints" / f"episode-{episode:06d}")["learner"]


def test_the_networks_start_from_the_other_runs_last_checkpoint_and_nothing_else(tmp_path):
    train(tmp_path, "--run-id", "a", "--episodes", "2", "--rerun", "off")
    result = train(tmp_path, "--run-id", "b", "--episodes", "1", "--initialize-from", "a",
                   "--seed", "9", "--rerun", "off", *NO_UPDATES)  # fmt: skip
    source, started = learner_state(tmp_path / "a", 2), learner_state(tmp_path / "b", 1)
    for part in NETWORKS:
        for key, tensor in source[part].items():
            assert torch.equal(started[part][key], tensor), (part, key)
    assert started["updates"] == 0 and source["updates"] > 0
    assert started["actor_optimizer"]["state"] == {}  # fresh Adam moments
    assert "the networks start from" in result.stderr and "episode-000002" in result.stderr
    notes = [n["message"] for n in records(tmp_path / "b", "note")]
    assert any("--initialize-from a" in n and "start fresh" in n for n in notes)
    assert "initialize_from: a" in (tmp_path / "b" / "config.yaml").read_text()
    # a run folder works as well as a run id; the resumed run continues its own networks
    train(tmp_path, "--run-id", "c", "--episodes", "1", "--initialize-from",
          str(tmp_path / "a"), "--rerun", "off", *NO_UPDATES)  # fmt: skip
    assert torch.equal(learner_state(tmp_path / "c", 1)["actor"]["net.0.weight"],
                       source["actor"]["net.0.weight"])  # fmt: skip
    again = train(tmp_path, "--run-id", "b", "--episodes", "2", "--resume", "--rerun", "off")
    assert "the networks start from" not in again.stderr
    assert [r["episode"] for r in records(tmp_path / "b")] == [1, 2]
    # a restarting container's one command: the first start initializes, a restart continues
    command = ["--run-id", "job", "--resume", "auto", "--initialize-from", "a", "--rerun", "off",
               *NO_UPDATES]  # fmt: skip
    first = train(tmp_path, *command, "--episodes", "1")
    assert "the networks start from" in first.stderr
    restart = train(tmp_path, *command, "--episodes", "2")
    assert (
        "continuing the run" in restart.stderr and "the networks start from" not in restart.stderr
    )


def test_networks_that_do_not_fit_are_named_with_both_shapes(tmp_path):
    train(tmp_path, "--run-id", "small", "--episodes", "1", "--rerun", "off")
    result = train(tmp_path, "--run-id", "big", "--episodes", "1", "--initialize-from", "small",
                   "--set", "ddpg.actor_hidden=[64]", "--rerun", "off", check=False)  # fmt: skip
    assert result.returncode == 1 and "Traceback" not in result.stderr
    assert "do not fit this run's configuration" in result.stderr
    assert "actor net.0.weight: [32, 33] there, [64, 33] here" in result.stderr


def test_what_cannot_be_initialized_from_is_refused(tmp_path):
    both = train(tmp_path, "--run-id", "x", "--resume", "--initialize-from", "a", check=False)
    assert both.returncode == 2
    assert "drop --initialize-from to continue it, or --resume" in both.stderr
    absent = train(tmp_path, "--run-id", "x", "--initialize-from", "nowhere", check=False)
    assert absent.returncode == 2 and f"there is no run {tmp_path / 'nowhere'}" in absent.stderr
    (tmp_path / "empty").mkdir()
    (tmp_path / "empty" / "config.yaml").write_text("{}\n")
    bare = train(tmp_path, "--run-id", "y", "--initialize-from", "empty", check=False)
    assert bare.returncode == 2 and "has no checkpoint to start from" in bare.stderr
