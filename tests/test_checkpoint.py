"""Checkpoint files: round trip, atomic folders, last K kept, clear errors."""

from pathlib import Path

import numpy as np
import pytest
import torch

from reacher_agent.ddpg.replay import ReplayBuffer
from reacher_agent.run import checkpoint as ckpt


def state(episode):
    return {
        "episode": episode,
        "weights": {"w": torch.arange(6.0).reshape(2, 3) * episode},
        "rng": np.random.default_rng(episode).bit_generator.state,
        "scores": [0.5, 1.5],
    }


def small_replay():
    replay = ReplayBuffer(10, 2, 1)
    replay.add(np.ones((3, 2)), np.ones((3, 1)), np.ones(3), np.ones((3, 2)), np.zeros(3))
    return replay


def test_round_trip_with_weights_only_loading(tmp_path):
    path = ckpt.save_checkpoint(tmp_path, 7, state(7), small_replay(), keep_last=3)
    assert path.name == "episode-000007"
    loaded = ckpt.load_checkpoint(path)
    assert loaded["episode"] == 7 and loaded["has_replay"] is True
    torch.testing.assert_close(loaded["weights"]["w"], torch.arange(6.0).reshape(2, 3) * 7)
    rng = np.random.default_rng()
    rng.bit_generator.state = loaded["rng"]
    assert rng.random() == np.random.default_rng(7).random()
    replay = ReplayBuffer(10, 2, 1)
    replay.load(ckpt.replay_file(path))
    assert len(replay) == 3


def test_only_the_last_k_are_kept_and_no_partial_folder_stays(tmp_path):
    for episode in (10, 20, 30, 40):
        ckpt.save_checkpoint(tmp_path, episode, state(episode), None, keep_last=2)
    names = [p.name for p in ckpt.list_checkpoints(tmp_path)]
    assert names == ["episode-000030", "episode-000040"]
    assert not list(tmp_path.glob("*.partial"))
    assert ckpt.replay_file(tmp_path / "episode-000040") is None


def test_a_leftover_partial_folder_is_not_a_checkpoint(tmp_path):
    ckpt.save_checkpoint(tmp_path, 1, state(1), None, keep_last=3)
    (tmp_path / "episode-000002.partial").mkdir()  # a run killed while writing
    assert [p.name for p in ckpt.list_checkpoints(tmp_path)] == ["episode-000001"]


def test_corrupt_file_says_what_to_do(tmp_path):
    path = ckpt.save_checkpoint(tmp_path, 1, state(1), None, keep_last=3)
    data = (path / "state.pt").read_bytes()
    (path / "state.pt").write_bytes(data[: len(data) // 2])
    with pytest.raises(ckpt.CheckpointError, match="corrupt.*Delete its folder.*--force"):
        ckpt.load_checkpoint(path)


def test_foreign_files_are_refused(tmp_path):
    torch.save({"something": torch.ones(2)}, tmp_path / "other.pt")
    with pytest.raises(ckpt.CheckpointError, match="not a reacher-agent checkpoint"):
        ckpt.load_checkpoint(tmp_path / "other.pt")
    torch.save({"format": ckpt.FORMAT, "version": 99}, tmp_path / "future.pt")
    with pytest.raises(
        ckpt.CheckpointError, match="format version 99; this reacher-agent reads versions 1 to 3"
    ):
        ckpt.load_checkpoint(tmp_path / "future.pt")
    with pytest.raises(ckpt.CheckpointError, match="state.pt is missing"):
        ckpt.load_checkpoint(tmp_path / "nowhere")


class Evil:
    """Any class: weights_only loading must refuse to build it."""


def test_pickled_objects_are_not_loaded(tmp_path):
    torch.save({"format": ckpt.FORMAT, "version": ckpt.VERSION, "x": Evil()}, tmp_path / "e.pt")
    with pytest.raises(ckpt.CheckpointError, match="corrupt or not a reacher-agent checkpoint"):
        ckpt.load_checkpoint(tmp_path / "e.pt")


V1_RUN = Path(__file__).parent / "data" / "v1-run"


def test_a_version_1_checkpoint_is_read_in_todays_layout():
    # written by reacher-agent before the Trainer (one flat dict, the config inside)
    state = ckpt.load_checkpoint(V1_RUN / "checkpoints" / "episode-000002")
    assert state["version"] == ckpt.VERSION
    assert set(state) >= {"trainer", "learner", "policy", "learning", "profiler"}
    assert state["trainer"]["episode"] == 2 and state["trainer"]["recording_id"] is None
    assert set(state["policy"]) == {"noise", "warmup_rng"}
    assert state["learning"]["decisions_done"] == 2000 and state["profiler"]["rounds"] == 2
    # its profiler's snapshot, one flat dict of "actor.net.0.weight" keys then, by part now
    accepted = state["profiler"]["accepted"]
    assert set(accepted) == {"actor"} and "net.0.weight" in accepted["actor"]


def test_a_version_2_snapshot_of_a_full_restore_is_read_by_part(tmp_path):
    flat = {"actor.net.0.weight": torch.ones(2), "critics.0.net.0.weight": torch.ones(3),
            "target_actor.net.0.weight": torch.ones(2), "actor_optimizer.0.step": torch.ones(()),
            "critic_optimizer.0.exp_avg": torch.ones(3)}  # fmt: skip
    torch.save({"format": ckpt.FORMAT, "version": 2, "profiler": {"rounds": 1, "accepted": flat}},
               tmp_path / "state.pt")  # fmt: skip
    accepted = ckpt.load_checkpoint(tmp_path)["profiler"]["accepted"]
    assert {part: sorted(tensors) for part, tensors in accepted.items()} == {
        "actor": ["net.0.weight"], "critics": ["0.net.0.weight"],
        "target_actor": ["net.0.weight"], "actor_moments": ["0.step"],
        "critic_moments": ["0.exp_avg"],
    }  # fmt: skip


def test_a_version_1_checkpoint_missing_a_part_is_refused(tmp_path):
    old = torch.load(V1_RUN / "checkpoints" / "episode-000002" / "state.pt", weights_only=True)
    del old["noise"]
    torch.save(old, tmp_path / "state.pt")
    with pytest.raises(ckpt.CheckpointError, match="version-1 checkpoint without 'noise'"):
        ckpt.load_checkpoint(tmp_path)


def test_find_checkpoint_gives_the_run_of_a_checkpoint_or_run_folder():
    checkpoint, run = ckpt.find_checkpoint(V1_RUN)
    assert checkpoint.name == "episode-000002" and run.config == V1_RUN / "config.yaml"
    assert ckpt.find_checkpoint(checkpoint) == (checkpoint, run)


def test_a_full_disk_removes_the_half_checkpoint_and_says_where_to_go_on(tmp_path, monkeypatch):
    ckpt.save_checkpoint(tmp_path, 1, state(1), small_replay(), keep_last=3)

    def no_space(self, path):
        raise OSError(28, "No space left on device", str(path))

    monkeypatch.setattr(ReplayBuffer, "save", no_space)
    with pytest.raises(ckpt.CheckpointError) as error:
        ckpt.save_checkpoint(tmp_path, 2, state(2), small_replay(), keep_last=3)
    message = str(error.value)
    assert "could not write" in message and "replay.npz (No space left on device)" in message
    assert "a checkpoint needs about" in message and "MB are free in" in message
    assert f"the last good checkpoint is {tmp_path / 'episode-000001'}" in message
    assert "--resume" in message
    assert [p.name for p in tmp_path.iterdir()] == ["episode-000001"]  # no .partial left
