"""A hand-written Reacher controller that reads nothing but the 33 observations.

It proves that the observations mean what they say (a controller built on their documented
meaning scores near the maximum) and gives learners a reference score. It is not a learner: it
knows the prefab's geometry and masses and plans with them.

Per arm and decision: predict where the goal will be, solve the two-link inverse kinematics
for the elbow (bent downwards), and drive each link's direction to the solution with a PD law
on world torques plus gravity compensation. Torques can only have x and z components (the
build applies ``(a0, 0, a1) * 150``), so the y part of each torque is dropped.
"""

from __future__ import annotations

import numpy as np

from unity_env.geometry import link_direction
from unity_env.spec import LINK_HALF_LENGTH, OBS_SLICES, SHOULDER_TO_UPPER_CENTRE, TORQUE_SCALE

UPPER_LENGTH = SHOULDER_TO_UPPER_CENTRE + LINK_HALF_LENGTH  # shoulder to elbow: 7.02
LOWER_LENGTH = 2 * LINK_HALF_LENGTH  # elbow to hand: 6
LOWER_COM_OFFSET = 1.4545  # the hand's share of the lower link's mass moves its centre of mass
GRAVITY = 9.81


class ReachController:
    """Inverse kinematics plus PD on link directions.

    Args:
        stiffness: torque per radian of link-direction error.
        damping: torque per rad/s of link angular velocity.
        lead_steps: how many physics steps ahead of the goal to aim.
    """

    def __init__(self, stiffness: float = 600.0, damping: float = 60.0, lead_steps: float = 8.0):
        self.stiffness = stiffness
        self.damping = damping
        self.lead_steps = lead_steps

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """Actions ``[n_arms, 4]`` in [-1, 1] for observations ``[n_arms, 33]``."""
        obs = np.asarray(obs, dtype=np.float64)
        upper_centre = obs[:, OBS_SLICES["upper_pos"]]
        upper_dir = link_direction(obs[:, OBS_SLICES["upper_rot"]])  # shoulder -> elbow
        upper_angvel = obs[:, OBS_SLICES["upper_angvel"]]
        lower_centre = obs[:, OBS_SLICES["lower_pos"]]
        lower_dir = link_direction(obs[:, OBS_SLICES["lower_rot"]])  # elbow -> hand
        lower_angvel = obs[:, OBS_SLICES["lower_angvel"]]
        goal = obs[:, OBS_SLICES["goal_pos"]]
        goal_speed = obs[:, OBS_SLICES["goal_speed"]][:, 0]

        shoulder = upper_centre - SHOULDER_TO_UPPER_CENTRE * upper_dir
        elbow = upper_centre + LINK_HALF_LENGTH * upper_dir

        target = self._lead(goal, goal_speed)
        elbow_target = self._elbow_for(shoulder, target)
        upper_goal_dir = _unit(elbow_target - shoulder)
        lower_goal_dir = _unit(target - elbow_target)

        torque_upper = self.stiffness * np.cross(upper_dir, upper_goal_dir)
        torque_upper -= self.damping * upper_angvel
        torque_lower = self.stiffness * np.cross(lower_dir, lower_goal_dir)
        torque_lower -= self.damping * lower_angvel

        # Gravity compensation: the lower link's weight hangs on the elbow, both on the shoulder.
        weight = np.array([0.0, -GRAVITY, 0.0])
        lower_com = lower_centre + LOWER_COM_OFFSET * lower_dir
        torque_lower -= np.cross(lower_com - elbow, weight)
        torque_upper -= np.cross(upper_centre - shoulder, weight) + np.cross(
            elbow - shoulder, weight
        )

        actions = np.stack(
            [torque_upper[:, 0], torque_upper[:, 2], torque_lower[:, 0], torque_lower[:, 2]], axis=1
        )
        return np.clip(actions / TORQUE_SCALE, -1.0, 1.0)

    def _lead(self, goal: np.ndarray, goal_speed: np.ndarray) -> np.ndarray:
        """The goal turned ahead about the vertical axis by ``lead_steps`` physics steps."""
        angle = np.deg2rad(goal_speed * self.lead_steps)
        cos, sin = np.cos(angle), np.sin(angle)
        # The goal sits at (8 sin r, h, 8 cos r): increasing r turns it from z towards x.
        x = goal[:, 0] * cos + goal[:, 2] * sin
        z = -goal[:, 0] * sin + goal[:, 2] * cos
        return np.stack([x, goal[:, 1], z], axis=1)

    @staticmethod
    def _elbow_for(shoulder: np.ndarray, target: np.ndarray) -> np.ndarray:
        """Elbow position that puts the hand on ``target``, bent downwards."""
        reach = target - shoulder
        distance = np.linalg.norm(reach, axis=1, keepdims=True)
        lo, hi = abs(UPPER_LENGTH - LOWER_LENGTH) + 1e-3, UPPER_LENGTH + LOWER_LENGTH - 1e-3
        distance_c = np.clip(distance, lo, hi)
        along = _unit(reach)
        down = np.array([0.0, -1.0, 0.0])
        bend = down - np.sum(down * along, axis=1, keepdims=True) * along
        bend = _unit(bend)
        a = (UPPER_LENGTH**2 - LOWER_LENGTH**2 + distance_c**2) / (2 * distance_c)
        h = np.sqrt(np.maximum(UPPER_LENGTH**2 - a**2, 0.0))
        return shoulder + a * along + h * bend


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-9)


__all__ = ["ReachController"]
