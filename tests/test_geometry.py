"""An arm's parts from its observations alone, as a 3D view or a controller reads them."""

import numpy as np

from unity_env.geometry import arm_points, goal_radius, link_direction
from unity_env.standin import StandinReacher


def test_the_reset_pose_is_the_prefabs():
    obs = StandinReacher(num_arms=2).reset(seed=0)
    g = arm_points(obs)
    np.testing.assert_allclose(g["shoulder"], [[0, 0.02, 0]] * 2, atol=1e-5)
    np.testing.assert_allclose(g["elbow"], [[0, -7, 0]] * 2, atol=1e-5)
    np.testing.assert_allclose(g["hand"], [[0, -13, 0]] * 2, atol=1e-5)
    np.testing.assert_allclose(g["goal"], obs[:, 26:29])


def test_links_keep_their_lengths_as_the_arms_move():
    env = StandinReacher(num_arms=3)
    env.reset(seed=1)
    rng = np.random.default_rng(0)
    for _ in range(50):
        obs = env.step(rng.uniform(-1, 1, (3, 4))).obs
    g = arm_points(obs)
    np.testing.assert_allclose(np.linalg.norm(g["elbow"] - g["shoulder"], axis=1), 7.02, atol=1e-3)
    np.testing.assert_allclose(np.linalg.norm(g["hand"] - g["elbow"], axis=1), 6.0, atol=1e-3)
    # stacked observations: the first 33 are read
    np.testing.assert_allclose(arm_points(np.tile(obs, 3))["hand"], g["hand"])


def test_link_direction_of_the_identity_and_a_half_turn():
    np.testing.assert_allclose(link_direction(np.array([[0, 0, 0, 1.0]])), [[0, 1, 0]])
    np.testing.assert_allclose(link_direction(np.array([[1.0, 0, 0, 0]])), [[0, -1, 0]])
    assert goal_radius(5.0) == 2.5
