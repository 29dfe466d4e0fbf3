"""The shared replay buffer: ring behaviour, sampling, truncation, save/load."""

import numpy as np
import pytest

from reacher_agent.ddpg.replay import ReplayBuffer


def fill(buffer, start, n, obs_dim=3, act_dim=2):
    """n transitions whose values encode their index (start .. start+n-1)."""
    idx = np.arange(start, start + n, dtype=np.float32)
    buffer.add(
        np.repeat(idx[:, None], obs_dim, 1),
        np.repeat(idx[:, None], act_dim, 1),
        idx,
        np.repeat(idx[:, None] + 0.5, obs_dim, 1),
        np.zeros(n),
    )


def test_add_and_sample_shapes_and_dtypes():
    buffer = ReplayBuffer(100, obs_dim=3, act_dim=2)
    fill(buffer, 0, 20)
    assert len(buffer) == 20
    batch = buffer.sample(16, np.random.default_rng(0))
    assert batch.obs.shape == (16, 3) and batch.action.shape == (16, 2)
    assert batch.reward.shape == (16,) and batch.terminated.shape == (16,)
    assert all(a.dtype == np.float32 for a in batch)
    # each sampled row is one stored transition, fields kept together
    np.testing.assert_array_equal(batch.obs[:, 0], batch.reward)
    np.testing.assert_array_equal(batch.next_obs[:, 0], batch.reward + 0.5)


def test_ring_overwrites_the_oldest():
    buffer = ReplayBuffer(50, obs_dim=3, act_dim=2)
    for start in range(0, 120, 20):
        fill(buffer, start, 20)
    assert len(buffer) == 50 and buffer.position == 120 % 50
    kept = set(buffer.reward.tolist())
    assert kept == set(range(70, 120))


def test_sampling_is_reproducible_with_the_same_generator():
    buffer = ReplayBuffer(100, obs_dim=3, act_dim=2)
    fill(buffer, 0, 60)
    a = buffer.sample(32, np.random.default_rng(5))
    b = buffer.sample(32, np.random.default_rng(5))
    np.testing.assert_array_equal(a.obs, b.obs)


def test_empty_and_oversized():
    buffer = ReplayBuffer(10, obs_dim=3, act_dim=2)
    with pytest.raises(ValueError, match="empty"):
        buffer.sample(4, np.random.default_rng(0))
    with pytest.raises(ValueError, match="cannot add 20 transitions to a buffer of 10"):
        fill(buffer, 0, 20)


def test_save_load_round_trip(tmp_path):
    buffer = ReplayBuffer(64, obs_dim=3, act_dim=2)
    for start in range(0, 100, 20):
        fill(buffer, start, 20)
    buffer.save(tmp_path / "replay.npz")
    loaded = ReplayBuffer(64, obs_dim=3, act_dim=2)
    loaded.load(tmp_path / "replay.npz")
    assert (loaded.size, loaded.position) == (buffer.size, buffer.position)
    for name in ReplayBuffer.FIELDS:
        np.testing.assert_array_equal(getattr(loaded, name), getattr(buffer, name))


def test_load_rejects_other_sizes_and_garbage(tmp_path):
    buffer = ReplayBuffer(64, obs_dim=3, act_dim=2)
    fill(buffer, 0, 10)
    buffer.save(tmp_path / "replay.npz")
    with pytest.raises(ValueError, match=r"capacity 64, this run's is 32 \(ddpg.buffer_size\)"):
        ReplayBuffer(32, obs_dim=3, act_dim=2).load(tmp_path / "replay.npz")
    with pytest.raises(ValueError, match="does not fit"):
        ReplayBuffer(64, obs_dim=4, act_dim=2).load(tmp_path / "replay.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="not a replay buffer file"):
        buffer.load(tmp_path / "junk.npz")
