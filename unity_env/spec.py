"""Facts about the Unity ML-Agents Reacher build that every environment here shares.

The numbers come from the build (ReacherAgent.cs, ReacherGoal.cs, Agent.prefab); see
``shared/reference/unity-reacher.md`` section 1. The stand-in is bound by them: change one only
if the build changes.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

BEHAVIOR_NAME = "Reacher?team=0"
OBS_DIM = 33
ACT_DIM = 4
TORQUE_SCALE = 150.0  # action in [-1, 1] times this is the torque (Unity AddTorque)
PHYSICS_DT = 0.02  # Unity Fixed Timestep
DECISION_PERIOD = 4  # physics steps per decision; the action is re-applied on each
MAX_DECISIONS = 1000  # MaxStep 4000 physics steps; ends by max step = truncation
REWARD_PER_PHYSICS_STEP = 0.01  # ReacherGoal.OnTriggerStay while the hand is in the goal
SOLVED_SCORE = 30.0  # mean over arms of the episode score, averaged over 100 episodes

# Observation layout (33 floats), positions relative to the arm's root, quaternions x, y, z, w.
OBS_SLICES: dict[str, slice] = {
    "upper_pos": slice(0, 3),
    "upper_rot": slice(3, 7),
    "upper_angvel": slice(7, 10),
    "upper_vel": slice(10, 13),
    "lower_pos": slice(13, 16),
    "lower_rot": slice(16, 20),
    "lower_angvel": slice(20, 23),
    "lower_vel": slice(23, 26),
    "goal_pos": slice(26, 29),
    "hand_pos": slice(29, 32),  # local to the lower link: the constant (0, 1, 0)
    "goal_speed": slice(32, 33),  # degrees per physics step
}


# The arm's body layout (Agent.prefab), as its observations see it: positions are link centres,
# and each link's local +y points down the arm.
LINK_HALF_LENGTH = 3.0  # a link's centre to either end (links are 6 long); lower centre to hand
SHOULDER_TO_UPPER_CENTRE = 4.02  # the shoulder joint sits 0.02 above the root
HAND_RADIUS = 1.0  # the hand sphere, at the lower link's end
GOAL_SIZE_TO_RADIUS = 0.5  # the goal sphere's radius is 0.5 * goal_size


# Typical magnitude of each observation, for learners that scale their inputs to about 1: the
# goal circle's radius for positions, 1 for quaternions and the goal speed, a few rad/s for
# angular velocities and the speed of a link end at that rate for velocities. Not bounds.
OBS_SCALE = np.array(
    [8.0] * 3
    + [1.0] * 4
    + [5.0] * 3
    + [40.0] * 3  # upper link
    + [8.0] * 3
    + [1.0] * 4
    + [5.0] * 3
    + [40.0] * 3  # lower link
    + [8.0] * 3
    + [8.0] * 3
    + [1.0],  # goal, hand, goal speed
    dtype=np.float32,
)


def agent_name(agent_id: int) -> str:
    """The agent name ML-Agents' own PettingZoo wrapper gives an arm."""
    return f"{BEHAVIOR_NAME}?agent_id={agent_id}"


@dataclasses.dataclass(frozen=True)
class EnvParams:
    """The build's environment parameters (EnvironmentParametersChannel keys), with its defaults.

    Args:
        goal_size: scale of the goal sphere; its radius is ``0.5 * goal_size``.
        goal_speed: bound of the goal's angular speed, degrees per physics step; each episode
            draws ``uniform(-1, 1) * goal_speed`` per arm.
        gravity: magnitude of gravity along -y.
        deviation: amplitude of the goal's vertical oscillation.
        deviation_freq: frequency of that oscillation, per radian of goal angle.
    """

    goal_size: float = 5.0
    goal_speed: float = 1.0
    gravity: float = 9.81
    deviation: float = 0.0
    deviation_freq: float = 0.0

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ValueError(
                    f"environment parameter {field.name!r} must be a number, got {value!r}"
                )
            if not math.isfinite(value):
                raise ValueError(
                    f"environment parameter {field.name!r} must be finite, got {value}"
                )
            object.__setattr__(self, field.name, float(value))
        if self.goal_size <= 0:
            raise ValueError(f"environment parameter 'goal_size' must be > 0, got {self.goal_size}")

    @classmethod
    def names(cls) -> tuple[str, ...]:
        return tuple(field.name for field in dataclasses.fields(cls))

    def updated(self, values: Mapping[str, Any]) -> EnvParams:
        """A copy with ``values`` applied; an unknown name is a ``ValueError`` that lists the
        known ones."""
        unknown = sorted(set(values) - set(self.names()))
        if unknown:
            raise ValueError(
                f"unknown environment parameter {unknown[0]!r}; "
                f"the Reacher build has {', '.join(self.names())}"
            )
        return dataclasses.replace(self, **values)

    def as_dict(self) -> dict[str, float]:
        return dataclasses.asdict(self)
