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
    assert all(a.dtype == np.float32 for a in batch[:5]) and batch.discount is None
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


# -- n-step targets ------------------------------------------------------------------------

GAMMA = 0.9
NEXT = np.array([0, 1, 0], np.float32)  # an observation code's next decision


def episodes(buffer, lengths, arms, ends="truncated", gap_rows=None):
    """Store episodes of ``arms`` arms, of the given lengths (decisions), one after another,
    as run_episode does (``end_episodes`` at each start). Arm a's reward at decision t of
    episode e is 1000 e + 10 t + a; its observation encodes (e, t, a). The last decision of
    each episode is a truncation, or a termination of every arm (``ends="terminated"``)."""
    for e, length in enumerate(lengths):
        buffer.end_episodes()
        for t in range(length):
            a = np.arange(arms)
            code = np.stack([np.full(arms, e), np.full(arms, t), a], 1).astype(np.float32)
            last = t == length - 1
            terminated = np.full(arms, last and ends == "terminated", dtype=np.float32)
            ended = np.full(arms, last, dtype=np.float32)
            buffer.add(code, np.zeros((arms, 1), np.float32), 1000 * e + 10 * t + a,
                       code + NEXT, terminated, ended)  # fmt: skip


def by_hand(e, t, a, length, n, terminated_end):
    """The n-step reward, discount, bootstrap state (e, t', a) and terminated of arm a's
    transition at decision t of an episode of ``length`` decisions."""
    steps = min(n, length - t)
    reward = sum(GAMMA**k * (1000 * e + 10 * (t + k) + a) for k in range(steps))
    last = t + steps - 1
    terminated = float(terminated_end and last == length - 1)
    return reward, GAMMA**steps, (e, last + 1, a), terminated


def every_row(buffer):
    """Sample each stored row once (the draws of ``sample`` replaced by all the rows)."""

    class AllRows:
        def integers(self, low, high, size):
            return np.arange(high)

    return buffer.sample(buffer.size, AllRows())


@pytest.mark.parametrize("ends", ["truncated", "terminated"])
@pytest.mark.parametrize("n", [1, 3, 5])
def test_n_step_targets_match_a_hand_computation_per_arm_within_episodes(n, ends):
    arms, lengths = 20, [7, 2, 6]
    buffer = ReplayBuffer(1000, obs_dim=3, act_dim=1, n_step=n, gamma=GAMMA)
    episodes(buffer, lengths, arms, ends)
    batch = every_row(buffer)
    row = 0
    for e, length in enumerate(lengths):
        for t in range(length):
            for a in range(arms):
                reward, discount, state, terminated = by_hand(e, t, a, length, n,
                                                              ends == "terminated")  # fmt: skip
                assert batch.reward[row] == pytest.approx(reward, rel=1e-6), (e, t, a)
                if n > 1:
                    assert batch.discount[row] == pytest.approx(discount, rel=1e-6)
                assert tuple(batch.next_obs[row]) == state, (e, t, a)
                assert batch.terminated[row] == terminated
                np.testing.assert_array_equal(batch.obs[row], [e, t, a])
                row += 1
    if n == 1:
        assert batch.discount is None  # one-step targets are today's: gamma itself


def test_the_window_stops_at_the_newest_transition_of_an_episode_under_way():
    buffer = ReplayBuffer(1000, obs_dim=3, act_dim=1, n_step=5, gamma=GAMMA)
    episodes(buffer, [4], arms=2)
    buffer.end_episodes()  # the next episode begins ...
    code = np.array([[1, 0, 0], [1, 0, 1]], np.float32)
    buffer.add(code, np.zeros((2, 1), np.float32), np.array([5.0, 6.0]), code + NEXT,
               np.zeros(2), np.zeros(2))  # fmt: skip
    buffer.add(code + NEXT, np.zeros((2, 1), np.float32), np.array([7.0, 8.0]),
               code + 2 * NEXT, np.zeros(2), np.zeros(2))  # fmt: skip
    batch = every_row(buffer)
    # ... two decisions in: its first transitions look 2 ahead, not across what is not there
    assert batch.reward[8:10].tolist() == pytest.approx([5 + GAMMA * 7, 6 + GAMMA * 8])
    assert batch.discount[8:10].tolist() == pytest.approx([GAMMA**2] * 2)
    assert batch.next_obs[8:10, :2].tolist() == [[1, 2], [1, 2]]
    # the episode before ends where it ended, though the next one follows in the buffer
    assert batch.next_obs[6:8, :2].tolist() == [[0, 4], [0, 4]]


def test_an_episode_cut_short_ends_where_it_was_cut():
    # a crash or a stop mid-episode: the next episode's start closes what was stored of it
    buffer = ReplayBuffer(1000, obs_dim=3, act_dim=1, n_step=3, gamma=GAMMA)
    episodes(buffer, [3], arms=1)
    buffer.ended[2] = 0.0  # as if cut after 3 decisions, no end recorded
    episodes(buffer, [3], arms=1)
    batch = every_row(buffer)
    assert batch.next_obs[2, :2].tolist() == [0, 3] and batch.reward[2] == pytest.approx(20)


def test_n_step_windows_wrap_around_the_ring():
    buffer = ReplayBuffer(10, obs_dim=3, act_dim=1, n_step=3, gamma=GAMMA)
    episodes(buffer, [7], arms=2)  # 14 rows in a ring of 10: decisions 2..6 are kept
    batch = every_row(buffer)
    # row 0 holds decision 5 of arm 0 (written after the wrap), row 6 decision 3 of arm 0
    oldest = int(np.flatnonzero((batch.obs[:, 1] == 3) & (batch.obs[:, 2] == 0))[0])
    reward, discount, state, _ = by_hand(0, 3, 0, 7, 3, False)
    assert batch.reward[oldest] == pytest.approx(reward)
    assert tuple(batch.next_obs[oldest]) == state and batch.discount[oldest] == pytest.approx(
        discount
    )


def test_n_step_round_trips_through_a_replay_file_and_reads_older_ones(tmp_path):
    buffer = ReplayBuffer(100, obs_dim=3, act_dim=1, n_step=3, gamma=GAMMA)
    episodes(buffer, [4, 3], arms=2)
    buffer.save(tmp_path / "replay.npz")
    loaded = ReplayBuffer(100, obs_dim=3, act_dim=1, n_step=3, gamma=GAMMA)
    loaded.load(tmp_path / "replay.npz")
    assert loaded.stride == 2
    for a, b in zip(every_row(loaded), every_row(buffer), strict=True):
        np.testing.assert_array_equal(a, b)
    # a file written before n-step targets: no ended, no stride; its terminations are ends
    with np.load(tmp_path / "replay.npz") as data:
        old = {k: data[k] for k in data.files if k not in ("ended", "stride")}
    np.savez(tmp_path / "old.npz", **old)
    older = ReplayBuffer(100, obs_dim=3, act_dim=1)
    older.load(tmp_path / "old.npz")
    np.testing.assert_array_equal(older.ended[: older.size], old["terminated"])
    assert older.stride is None


def test_n_step_needs_one_row_per_arm_in_every_add():
    buffer = ReplayBuffer(100, obs_dim=3, act_dim=2, n_step=2)
    fill(buffer, 0, 4)
    with pytest.raises(ValueError, match="one row per arm in every add: 3 rows after 4"):
        fill(buffer, 4, 3)
    with pytest.raises(ValueError, match="n_step must be at least 1"):
        ReplayBuffer(10, obs_dim=3, act_dim=2, n_step=0)
