"""Where an arm's parts are, from its observations alone (the prefab's layout in
:mod:`unity_env.spec`): what a 3D view or a hand-written controller needs, for the stand-in and
a Unity build alike."""

from __future__ import annotations

import numpy as np

from unity_env.spec import (
    GOAL_SIZE_TO_RADIUS,
    LINK_HALF_LENGTH,
    OBS_DIM,
    OBS_SLICES,
    SHOULDER_TO_UPPER_CENTRE,
)


def link_direction(quat_xyzw: np.ndarray) -> np.ndarray:
    """World direction ``[n, 3]`` of each link's local +y axis (down the arm), from its
    quaternions ``[n, 4]`` (x, y, z, w)."""
    x, y, z, w = np.asarray(quat_xyzw).T
    return np.stack([2 * (x * y - w * z), 1 - 2 * (x * x + z * z), 2 * (y * z + w * x)], axis=1)


def arm_points(obs: np.ndarray) -> dict[str, np.ndarray]:
    """Shoulder, elbow, hand and goal ``[n_arms, 3]``, relative to each arm's root, from the
    observations ``[n_arms, 33]`` (the first 33 of stacked ones)."""
    obs = np.asarray(obs, dtype=np.float64)[:, :OBS_DIM]
    upper_centre, lower_centre = obs[:, OBS_SLICES["upper_pos"]], obs[:, OBS_SLICES["lower_pos"]]
    upper_dir = link_direction(obs[:, OBS_SLICES["upper_rot"]])
    lower_dir = link_direction(obs[:, OBS_SLICES["lower_rot"]])
    return {
        "shoulder": upper_centre - SHOULDER_TO_UPPER_CENTRE * upper_dir,
        "elbow": upper_centre + LINK_HALF_LENGTH * upper_dir,
        "hand": lower_centre + LINK_HALF_LENGTH * lower_dir,
        "goal": obs[:, OBS_SLICES["goal_pos"]],
    }


def goal_radius(goal_size: float) -> float:
    """The goal sphere's radius for the ``goal_size`` environment parameter."""
    return GOAL_SIZE_TO_RADIUS * goal_size
