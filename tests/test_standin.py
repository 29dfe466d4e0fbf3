"""The MuJoCo stand-in behaves like the Reacher build (shared/reference/unity-reacher.md, 1)."""

import mujoco
import numpy as np
import pytest

from unity_env.arms import ArmsEnv
from unity_env.spec import MAX_DECISIONS, OBS_SLICES
from unity_env.standin import StandinReacher


def run_episode(env, policy, seed=0):
    """Rewards [decisions, arms] and observations [decisions + 1, arms, 33] of one episode."""
    obs = env.reset(seed=seed)
    observations, rewards = [obs], []
    for t in range(MAX_DECISIONS):
        step = env.step(policy(t, obs))
        observations.append(step.obs)
        rewards.append(step.reward)
        obs = step.obs
        if step.truncated.any():
            break
    return np.array(rewards), np.array(observations)


def zeros(env):
    return lambda t, obs: np.zeros((env.num_arms, 4))


def random_policy(env, seed=0):
    rng = np.random.default_rng(seed)
    return lambda t, obs: rng.uniform(-1, 1, (env.num_arms, 4))


@pytest.fixture
def env():
    return StandinReacher(num_arms=4)


def test_implements_the_batched_face(env):
    assert isinstance(env, ArmsEnv)
    assert (env.num_arms, env.obs_dim, env.act_dim) == (4, 33, 4)
    assert env.agent_ids[2] == "Reacher?team=0?agent_id=2"
    assert StandinReacher().num_arms == 20


def test_reset_observation_has_the_builds_layout(env):
    obs = env.reset(seed=3)
    assert obs.shape == (4, 33) and obs.dtype == np.float32
    expected_links = np.array(
        [0, -4, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, -10, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0],
        dtype=np.float32,
    )
    np.testing.assert_allclose(obs[:, :26], np.tile(expected_links, (4, 1)), atol=1e-6)
    goal = obs[:, OBS_SLICES["goal_pos"]]
    np.testing.assert_allclose(np.hypot(goal[:, 0], goal[:, 2]), 8.0, rtol=1e-6)
    np.testing.assert_allclose(goal[:, 1], -1.0)  # the Udacity build's goal height
    np.testing.assert_array_equal(obs[:, OBS_SLICES["hand_pos"]], np.tile([0, 1, 0], (4, 1)))
    speed = obs[:, OBS_SLICES["goal_speed"]]
    assert np.all(np.abs(speed) <= 1.0) and len(np.unique(speed)) == 4  # drawn per arm


def test_goal_height_for_current_mlagents_builds():
    obs = StandinReacher(num_arms=2, goal_height=0.0).reset(seed=0)
    np.testing.assert_allclose(obs[:, 27], 0.0)


def test_zero_actions_hang_still_for_exactly_1000_decisions(env):
    rewards, observations = run_episode(env, zeros(env))
    assert len(rewards) == MAX_DECISIONS
    still = np.broadcast_to(observations[:1, :, :26], observations[:, :, :26].shape)
    np.testing.assert_allclose(observations[:, :, :26], still, atol=1e-5)
    assert rewards.sum() == 0.0  # hanging straight down, the hand never reaches the goal


def test_episode_ends_in_truncation_not_termination(env):
    env.reset(seed=0)
    for _ in range(MAX_DECISIONS - 1):
        step = env.step(np.zeros((4, 4)))
        assert not step.truncated.any() and not step.terminated.any()
    step = env.step(np.zeros((4, 4)))
    assert step.truncated.all() and not step.terminated.any()
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(np.zeros((4, 4)))


def test_step_before_reset_is_an_error(env):
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(np.zeros((4, 4)))


def test_goal_moves_each_physics_step_by_its_speed(env):
    obs0 = env.reset(seed=5)
    obs1 = env.step(np.zeros((4, 4))).obs
    speed = np.deg2rad(obs0[:, 32].astype(np.float64))
    angle0 = np.arctan2(obs0[:, 26], obs0[:, 28])  # goal at (8 sin r, h, 8 cos r)
    angle1 = np.arctan2(obs1[:, 26], obs1[:, 28])
    turned = np.angle(np.exp(1j * (angle1 - angle0)))
    np.testing.assert_allclose(turned, 4 * speed, atol=1e-5)  # 4 physics steps per decision


def test_rewards_come_in_steps_of_001_and_an_episode_scores_at_most_40():
    env = StandinReacher(num_arms=8)
    rewards, _ = run_episode(env, random_policy(env))
    counts = rewards / 0.01
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-4)
    assert rewards.min() >= 0.0 and rewards.max() <= 0.04 + 1e-6
    assert rewards.sum(axis=0).max() <= 40.0 + 1e-3
    assert rewards.sum() > 0  # random flailing does pass through the goal now and then


def test_torques_are_world_frame_and_act_on_each_link(env):
    env.reset(seed=0)
    # a[0] is torque +x on the upper link, a[3] torque +z on the lower link.
    actions = np.zeros((4, 4))
    actions[0, 0] = 1.0
    actions[1, 3] = 1.0
    obs = env.step(actions).obs
    upper_w, lower_w = obs[:, OBS_SLICES["upper_angvel"]], obs[:, OBS_SLICES["lower_angvel"]]
    assert upper_w[0, 0] > 0.1 and abs(upper_w[0, 2]) < 1e-3 and abs(upper_w[0, 1]) < 1e-3
    assert lower_w[1, 2] > 0.1 and abs(lower_w[1, 0]) < 1e-3
    np.testing.assert_allclose(obs[2:, :26], env.reset(seed=0)[2:, :26], atol=1e-6)


def test_angular_speed_is_capped_at_7_rad_per_s():
    env = StandinReacher(num_arms=4)
    env.reset(seed=0)
    speeds = []
    for t in range(300):  # full torque, flipping every 50 decisions: spins both links up
        sign = 1.0 if (t // 50) % 2 == 0 else -1.0
        obs = env.step(np.full((4, 4), sign)).obs
        for part in ("upper_angvel", "lower_angvel"):
            speeds.append(np.linalg.norm(obs[:, OBS_SLICES[part]], axis=1))
    speeds = np.concatenate(speeds)
    assert speeds.max() == pytest.approx(7.0, abs=1e-4)  # reached, and not exceeded


def test_a_higher_cap_for_current_unity_builds():
    env = StandinReacher(num_arms=2, max_angular_speed=50.0)
    env.reset(seed=0)
    fastest = 0.0
    for _ in range(200):
        obs = env.step(np.ones((2, 4))).obs
        fastest = max(fastest, np.linalg.norm(obs[:, 20:23], axis=1).max())
    assert 7.5 < fastest <= 50.0 + 1e-4


class ArrayCap(StandinReacher):
    """The speed cap as array operations on every arm (the stand-in's before it computed the
    arms at the cap one by one): the reference the per-arm arithmetic must repeat."""

    def _cap_angular_speed(self):
        angvel, vmax_sq = self._link_angvel, self.max_angular_speed**2
        sq = np.einsum("nki,nki->nk", angvel, angvel)
        if sq.max() <= vmax_sq:
            return
        upper_sq, lower_sq = sq[:, 0], sq[:, 1]
        upper_dot_lower = np.einsum("ni,ni->n", angvel[:, 0], angvel[:, 1])
        upper_scale = np.sqrt(vmax_sq / np.maximum(upper_sq, vmax_sq))
        u = upper_scale**2 * upper_sq
        b = upper_scale * (upper_dot_lower - upper_sq)
        e = lower_sq - 2.0 * upper_dot_lower + upper_sq
        root = np.sqrt(np.maximum(b * b - e * (u - vmax_sq), 0.0))
        over = u + 2.0 * b + e > vmax_sq
        elbow_scale = np.where(over, (root - b) / np.maximum(e, 1e-300), 1.0)
        self._qvel[:, :2] *= upper_scale[:, None]
        self._qvel[:, 2:] *= np.clip(elbow_scale, 0.0, 1.0)[:, None]
        mujoco.mj_fwdVelocity(self.model, self.data)
        mujoco.mj_sensorVel(self.model, self.data)


@pytest.mark.parametrize("scale", [0.1, 0.3, 1.0])
def test_the_speed_cap_gives_the_array_formulas_bits(scale):
    actions = np.clip(np.random.default_rng(4).standard_normal((300, 20, 4)) * scale, -1, 1)

    def observations(env):
        return np.array([env.reset(seed=2), *(env.step(a).obs for a in actions)])

    per_arm = observations(StandinReacher(max_angular_speed=3.0))
    array = observations(ArrayCap(max_angular_speed=3.0))
    speeds = np.linalg.norm(per_arm[:, :, 20:23], axis=2)  # the lower links'
    assert (speeds.max(axis=1) > 2.999).sum() > 10  # the cap bound at many decisions
    assert per_arm.tobytes() == array.tobytes()


def test_finite_out_of_range_actions_are_clipped_like_the_build(env):
    env.reset(seed=1)
    clipped = env.step(np.full((4, 4), 0.999999) * [[1, -1, 1, -1]]).obs
    env.reset(seed=1)
    wild = env.step(np.full((4, 4), 37.0) * [[1, -1, 1, -1]]).obs
    np.testing.assert_allclose(wild, clipped, atol=1e-4)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_nan_or_inf_action_is_an_error_naming_the_agent(env, bad):
    env.reset(seed=0)
    actions = np.zeros((4, 4))
    actions[2, 1] = bad
    with pytest.raises(ValueError, match=r"agent 'Reacher\?team=0\?agent_id=2'.*NaN or Inf"):
        env.step(actions)


def test_wrong_action_shape_is_an_error(env):
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(4, 4\).*got \(4, 3\)"):
        env.step(np.zeros((4, 3)))


def test_same_seed_and_actions_give_the_same_observations_bit_for_bit():
    a, b = StandinReacher(num_arms=3), StandinReacher(num_arms=3)
    ra, oa = run_episode(a, random_policy(a, seed=7), seed=11)
    rb, ob = run_episode(b, random_policy(b, seed=7), seed=11)
    np.testing.assert_array_equal(oa, ob)
    np.testing.assert_array_equal(ra, rb)
    _, oc = run_episode(a, random_policy(a, seed=7), seed=12)
    assert not np.array_equal(oa[0], oc[0])  # another seed, other goals


def test_unseeded_resets_continue_the_seeded_stream():
    a, b = StandinReacher(num_arms=2), StandinReacher(num_arms=2)
    a.reset(seed=4)
    b.reset(seed=4)
    np.testing.assert_array_equal(a.reset(), b.reset())


def test_env_params_set_at_construction_and_per_reset_and_they_persist():
    env = StandinReacher(num_arms=2, goal_speed=0.0)
    obs = env.reset(seed=0)
    assert np.all(obs[:, 32] == 0.0)
    env.reset(options={"goal_speed": 3.0, "deviation": 2.0, "deviation_freq": 1.0})
    obs = env.reset()  # the values stay, as with the EnvironmentParametersChannel
    assert env.params.goal_speed == 3.0 and np.abs(obs[:, 32]).max() > 1.0
    heights = [env.step(np.zeros((2, 4))).obs[:, 27] for _ in range(200)]
    assert np.ptp(np.array(heights)) > 1.0  # the goal bobs up and down


def test_gravity_parameter_changes_the_dynamics():
    heavy, light = StandinReacher(num_arms=1), StandinReacher(num_arms=1, gravity=4.0)
    kick = np.array([[1.0, 0.0, 0.0, 0.0]])
    for env in (heavy, light):
        env.reset(seed=0)
        for _ in range(10):
            env.step(kick)
    # the same push lifts the arm further against weaker gravity
    lower_y = [env.step(np.zeros((1, 4))).obs[0, 14] for env in (heavy, light)]
    assert lower_y[1] > lower_y[0]


def test_goal_size_sets_the_reward_radius():
    # The goal never moves (speed 0); with a huge goal the hanging hand is inside it.
    small = StandinReacher(num_arms=1, goal_speed=0.0)
    huge = StandinReacher(num_arms=1, goal_speed=0.0, goal_size=40.0)
    for env, expected in ((small, 0.0), (huge, 0.04)):
        env.reset(seed=0)
        assert env.step(np.zeros((1, 4))).reward[0] == pytest.approx(expected)


def test_unknown_reset_option_warns_and_bad_value_changes_nothing(env):
    with pytest.warns(UserWarning, match="'goal_sise' is not a Reacher environment parameter"):
        env.reset(seed=0, options={"goal_sise": 2.0})
    with pytest.raises(ValueError, match="'goal_size' must be > 0"):
        env.reset(options={"goal_size": -1.0})
    assert env.params.goal_size == 5.0


def test_unknown_construction_parameter_is_an_error():
    with pytest.raises(ValueError, match="unknown environment parameter 'speed'"):
        StandinReacher(num_arms=1, speed=2.0)
    with pytest.raises(ValueError, match="num_arms must be at least 1"):
        StandinReacher(num_arms=0)


# -- importing it --------------------------------------------------------------------------


def fresh_interpreter(code, **env):
    import os
    import subprocess
    import sys

    environ = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env={**environ, **env}, check=True)  # fmt: skip
    return out.stdout.split()


def test_mujoco_is_imported_without_an_opengl_library_and_leaves_no_mujoco_gl_behind():
    code = (
        "import os, sys, unity_env.standin; from mujoco.rendering.classic import gl_context\n"
        "print('glfw' in sys.modules, os.environ.get('MUJOCO_GL'), gl_context._MUJOCO_GL)"
    )
    assert fresh_interpreter(code) == ["False", "None", "disable"]
    # a user's own choice (to render in the same process) is kept
    assert fresh_interpreter(code, MUJOCO_GL="glfw") == ["True", "glfw", "glfw"]
