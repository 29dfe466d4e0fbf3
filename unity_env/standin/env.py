"""The MuJoCo stand-in for the Reacher build, with the batched array interface (:class:`ArmsEnv`).

One decision, as the build runs it (ReacherAgent.cs with a DecisionRequester of period 4 that
takes actions between decisions), repeated for 4 physics steps of 0.02 s:

1. the goal moves: ``goal_degree += goal_speed`` and the goal is placed on its circle;
2. the action, clipped to [-1, 1] and times 150, is applied as world torques (x, 0, z) on the
   upper and lower links (``Rigidbody.AddTorque``); gravity and angular drag act;
3. the physics step; angular speeds are capped (``Rigidbody.maxAngularVelocity``);
4. +0.01 if the hand overlaps the goal (``OnTriggerStay``).

Then the observation is read. After 1000 decisions every arm is truncated (max step); an
ML-Agents 0.4 player's episode has 1001 (``max_decisions``: its max-step check comes after the
action, so the 1001st decision's answer carries the end).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping
from typing import Any

import mujoco
import numpy as np

from unity_env.arms import ArmStep, StepsAtOnce, check_actions
from unity_env.errors import EnvironmentFault
from unity_env.geometry import goal_radius
from unity_env.spec import (
    ACT_DIM,
    BEHAVIOR_NAME,
    DECISION_PERIOD,
    HAND_RADIUS,
    MAX_DECISIONS,
    OBS_DIM,
    OBS_SCALE,
    PHYSICS_DT,
    REWARD_PER_PHYSICS_STEP,
    TORQUE_SCALE,
    EnvParams,
    agent_name,
)
from unity_env.standin.model import LINK_SENSORS_PER_ARM, build_model

GOAL_RADIUS = 8.0  # the goal circles the root at this distance
# Height of the goal's circle below the root: -1 in the Udacity build the paper used
# (``new Vector3(goalY, -1f, goalX)``); current ML-Agents builds use 0 and add the deviation.
DEFAULT_GOAL_HEIGHT = -1.0
ANGULAR_DRAG = 0.05  # Rigidbody.angularDrag of both links in the prefab
# Unity 2018 (the Udacity 20-arm build the paper used) caps angular speed at 7 rad/s by
# default; current Unity versions use 50.
DEFAULT_MAX_ANGULAR_SPEED = 7.0

_SENSORS_OFF = int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
# MuJoCo's warnings of a blown-up state (NaN, Inf or huge values), on which it resets the
# simulation and carries on silently
_UNSTABLE = {int(mujoco.mjtWarning.mjWARN_BADQPOS): "position",
             int(mujoco.mjtWarning.mjWARN_BADQVEL): "velocity",
             int(mujoco.mjtWarning.mjWARN_BADQACC): "acceleration"}  # fmt: skip
# MuJoCo's framequat is (w, x, y, z); the build sends (x, y, z, w).
_LINK_OBS_ORDER = np.array(
    [0, 1, 2, 4, 5, 6, 3, 7, 8, 9, 10, 11, 12, 13, 14, 15, 17, 18, 19, 16, *range(20, 26)]
)
# Unity adds 0.01f to a float32 reward once per physics step in the goal: the float32 sum of
# k such additions, for k = 0..4 steps of one decision.
_REWARD_TABLE = np.cumsum(
    np.array([0.0] + [REWARD_PER_PHYSICS_STEP] * DECISION_PERIOD, dtype=np.float32),
    dtype=np.float32,
)


class SimulationUnstable(EnvironmentFault):
    """The stand-in's physics blew up: a bug, not a crash that a replay would mend."""


class StandinReacher(StepsAtOnce):
    """``num_arms`` Reacher arms in one MuJoCo scene, behind the :class:`ArmsEnv` interface.

    Args:
        num_arms: number of arms (20 in the build the paper used).
        max_angular_speed: ``Rigidbody.maxAngularVelocity`` of the links in rad/s: 7 in the
            Unity 2018 builds (the default), 50 in current Unity.
        goal_height: height of the goal's circle relative to the root: -1 in the Udacity
            build (the default), 0 in current ML-Agents builds.
        max_decisions: decisions in an episode: 1000 for a current build (MaxStep 4000), 1001
            as an ML-Agents 0.4 player plays the same MaxStep.
        **env_params: the build's environment parameters (see :class:`EnvParams`).
    """

    obs_dim = OBS_DIM
    act_dim = ACT_DIM
    obs_scale = OBS_SCALE
    behavior_name = BEHAVIOR_NAME

    def __init__(
        self,
        num_arms: int = 20,
        *,
        max_angular_speed: float = DEFAULT_MAX_ANGULAR_SPEED,
        goal_height: float = DEFAULT_GOAL_HEIGHT,
        max_decisions: int = MAX_DECISIONS,
        **env_params: float,
    ) -> None:
        if max_angular_speed <= 0:
            raise ValueError(f"max_angular_speed must be > 0, got {max_angular_speed}")
        if max_decisions < 1:
            raise ValueError(f"max_decisions must be >= 1, got {max_decisions}")
        self.max_decisions = int(max_decisions)
        self.params = EnvParams().updated(env_params)
        self.max_angular_speed = float(max_angular_speed)
        self.goal_height = float(goal_height)
        arm_model = build_model(num_arms)
        self.model = arm_model.model
        self.model.opt.disableflags |= _SENSORS_OFF  # on only at decisions, see step()
        self.data = mujoco.MjData(self.model)
        self.roots = arm_model.roots
        self.agent_ids = tuple(agent_name(i) for i in range(num_arms))
        self._rng = np.random.default_rng()

        n = num_arms
        # Views into MuJoCo's memory: writing them drives the simulation, no copies per step.
        self._qpos = self.data.qpos.reshape(n, 4)  # shoulder x, z, elbow x, z per arm
        self._qvel = self.data.qvel.reshape(n, 4)
        hand_sites = arm_model.hand_sites
        assert np.array_equal(hand_sites, np.arange(n))  # the only sites, so a view works
        self._hand_pos = self.data.site_xpos[:n]
        # Bodies are ordered world, then (anchor, upper, lower) per arm; columns 3 and 5 of
        # xfrc_applied are the x and z torques.
        assert np.array_equal(arm_model.link_bodies, np.arange(n)[:, None] * 3 + [2, 3])
        self._torques = self.data.xfrc_applied[1:].reshape(n, 3, 6)[:, 1:, 3::2]  # [n, 2, 2]
        self._obs_gather = (
            np.arange(n)[:, None] * LINK_SENSORS_PER_ARM + _LINK_OBS_ORDER[None, :]
        )  # [n, 26]

        # cvel rows are [angular, linear] velocity, world frame: the links' angular parts.
        self._link_angvel = self.data.cvel[1:].reshape(n, 3, 6)[:, 1:, :3]  # [n, 2, 3]
        self._abs_angvel = np.zeros((n, 2, 3))
        self._cap_component = self.max_angular_speed / np.sqrt(3.0)

        self._actions = np.zeros((n, ACT_DIM))
        self._hands = np.zeros((DECISION_PERIOD, n, 3))  # hand after each physics step
        # Unity's angular drag scales each link's angular velocity by (1 - dt * drag) per
        # step; scaling all four joint rates of an arm does exactly that to both links.
        self._drag_factor = 1.0 - PHYSICS_DT * ANGULAR_DRAG

        self._goal_world = np.zeros((1, n, 3))  # [physics step, arm, xyz] for the episode
        self._obs_tail = np.zeros((n, 4), dtype=np.float32)  # hand local position, goal speed
        self._hit_radius_sq = 0.0
        self._decision = 0
        self._episode_over = True

    @property
    def num_arms(self) -> int:
        return len(self.agent_ids)

    def reset(
        self, seed: int | None = None, options: Mapping[str, Any] | None = None
    ) -> np.ndarray:
        """Start a new episode. ``options`` may set any of :meth:`EnvParams.names`; like the
        build's EnvironmentParametersChannel, a value set stays for later episodes. Other keys
        are ignored, with a warning (the build ignores parameters it does not know)."""
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        if options:
            known = {k: v for k, v in options.items() if k in EnvParams.names()}
            for key in sorted(set(options) - set(known)):
                warnings.warn(
                    f"reset option {key!r} is not a Reacher environment parameter "
                    f"({', '.join(EnvParams.names())}); ignored",
                    stacklevel=2,
                )
            self.params = self.params.updated(known)

        mujoco.mj_resetData(self.model, self.data)  # arms hang straight down, at rest
        self.model.opt.gravity[:] = (0.0, -self.params.gravity, 0.0)
        self._start_goals()
        self._hit_radius_sq = (goal_radius(self.params.goal_size) + HAND_RADIUS) ** 2
        self._decision = 0
        self._episode_over = False
        self.model.opt.disableflags &= ~_SENSORS_OFF
        mujoco.mj_step1(self.model, self.data)
        self.model.opt.disableflags |= _SENSORS_OFF
        return self._observe(physics_step=0)

    def step(self, actions: np.ndarray) -> ArmStep:
        """One decision: ``actions`` ``[n_arms, 4]`` applied for 4 physics steps."""
        if self._episode_over:
            raise RuntimeError("the episode is over (or never started): call reset() first")
        actions = check_actions(actions, self.agent_ids, ACT_DIM)
        # Mathf.Clamp(a, -1, 1); minimum/maximum cost half of what np.clip does here
        np.minimum(np.maximum(actions, -1.0, out=self._actions), 1.0, out=self._actions)
        np.multiply(self._actions.reshape(-1, 2, 2), TORQUE_SCALE, out=self._torques)

        model, data = self.model, self.data
        for k in range(DECISION_PERIOD):
            # mj_step split in two, so that what mj_step1 derives (the hand for the reward, the
            # links' angular velocities for the cap, the sensors at the decision) belongs to
            # the state after the step. Sensors are only read at decisions; the 3 physics
            # steps between skip them.
            mujoco.mj_step2(model, data)
            self._qvel *= self._drag_factor
            read_sensors = k == DECISION_PERIOD - 1
            if read_sensors:
                model.opt.disableflags &= ~_SENSORS_OFF
            mujoco.mj_step1(model, data)
            if np.abs(self._link_angvel, out=self._abs_angvel).max() > self._cap_component:
                self._cap_angular_speed()
            if read_sensors:
                model.opt.disableflags |= _SENSORS_OFF
            self._hands[k] = self._hand_pos

        first = self._decision * DECISION_PERIOD + 1
        goals = self._goal_world[first : first + DECISION_PERIOD]  # [4, n, 3]
        offset = self._hands - goals
        inside = np.einsum("kni,kni->kn", offset, offset) < self._hit_radius_sq
        reward = _REWARD_TABLE[inside.sum(axis=0)]

        if any(data.warning[w].number for w in _UNSTABLE):  # MuJoCo has reset the simulation
            self._episode_over = True
            raise SimulationUnstable(self._unstable_message())
        self._decision += 1
        self._episode_over = self._decision >= self.max_decisions
        n = self.num_arms
        return ArmStep(
            obs=self._observe(physics_step=first + DECISION_PERIOD - 1),
            reward=reward,
            terminated=np.zeros(n, dtype=bool),  # Reacher never terminates
            truncated=np.ones(n, dtype=bool) if self._episode_over else np.zeros(n, dtype=bool),
        )

    def physics_step(self, actions: np.ndarray) -> np.ndarray:
        """One physics step (not a decision) with ``actions`` ``[n_arms, 4]``, and its reward
        ``[n_arms]``: what a Unity player simulates between the command it received and the
        reset that command asks for (ML-Agents 0.4 answers a RESET with that step's reward).
        It ends the episode: a reset must follow."""
        if self._episode_over:
            raise RuntimeError("the episode is over (or never started): call reset() first")
        actions = check_actions(actions, self.agent_ids, ACT_DIM)
        np.minimum(np.maximum(actions, -1.0, out=self._actions), 1.0, out=self._actions)
        np.multiply(self._actions.reshape(-1, 2, 2), TORQUE_SCALE, out=self._torques)
        mujoco.mj_step2(self.model, self.data)
        self._qvel *= self._drag_factor
        mujoco.mj_step1(self.model, self.data)
        if np.abs(self._link_angvel, out=self._abs_angvel).max() > self._cap_component:
            self._cap_angular_speed()
        offset = self._hand_pos - self._goal_world[self._decision * DECISION_PERIOD + 1]
        inside = np.einsum("ni,ni->n", offset, offset) < self._hit_radius_sq
        self._episode_over = True
        return _REWARD_TABLE[inside.astype(np.int64)]

    def _unstable_message(self) -> str:
        """What blew up, from MuJoCo's warning: which arm, and in what."""
        w = next(w for w in _UNSTABLE if self.data.warning[w].number)
        dof = int(self.data.warning[w].lastinfo)
        arm = min(dof // (self.model.nv // self.num_arms), self.num_arms - 1)
        return (
            f"the stand-in's MuJoCo simulation became unstable at decision {self._decision + 1} "
            f"of its episode: NaN, Inf or a huge value in the {_UNSTABLE[w]} of arm "
            f"{self.agent_ids[arm]!r} (degree of freedom {dof}). Replaying the episode would "
            "meet the same physics: this is a bug in the stand-in, or environment parameters "
            "outside its range; please report it with the run's config.yaml"
        )

    def close(self) -> None:
        self._episode_over = True

    def restart(self) -> None:
        """The stand-in does not crash; this only ends the current episode."""
        self._episode_over = True

    # -- internals ---------------------------------------------------------------------------

    def _start_goals(self) -> None:
        """Draw each arm's goal angle and speed (OnEpisodeBegin) and lay out the goal's path for
        the whole episode, one row per physics step."""
        # one physics step more than the episode's: where physics_step() may take the goal
        n, steps = self.num_arms, self.max_decisions * DECISION_PERIOD + 1
        p = self.params
        degree0 = self._rng.integers(0, 360, size=n)  # Random.Range(0, 360): an int
        speed = (self._rng.uniform(-1.0, 1.0, size=n) * p.goal_speed).astype(np.float32)
        degrees = np.empty((steps + 1, n), dtype=np.float32)
        degrees[0] = degree0
        degrees[1:] = speed
        # Unity accumulates the angle in float32, one addition per physics step; numpy's
        # cumsum adds sequentially too, so the drift is the build's.
        np.cumsum(degrees, axis=0, dtype=np.float32, out=degrees)
        radians = np.deg2rad(degrees.astype(np.float64))
        local = np.stack(
            [
                GOAL_RADIUS * np.sin(radians),
                self.goal_height + p.deviation * np.cos(p.deviation_freq * radians),
                GOAL_RADIUS * np.cos(radians),
            ],
            axis=-1,
        )
        self._goal_world = local + self.roots
        self._obs_tail[:, 0:3] = (0.0, 1.0, 0.0)
        self._obs_tail[:, 3] = speed

    def _cap_angular_speed(self) -> None:
        """Unity's ``maxAngularVelocity``, applied in joint coordinates.

        An upper link over the cap has its shoulder rates scaled down to it (its two hinge
        axes are orthonormal, so its speed is that of the shoulder rates). Then a lower link
        still over the cap has its elbow rates scaled by the largest t in [0, 1] with
        ``|w_upper + t w_elbow| = cap``, ``w_elbow = w_lower - w_upper``. PhysX clamps each
        body and lets the joints reconcile; this clamps the same speeds and keeps the joints
        exact. Velocity-dependent quantities (and sensors, if on) are then derived again.
        """
        angvel = self._link_angvel  # [n, 2, 3] world angular velocities, from mj_step1
        vmax_sq = self.max_angular_speed**2
        sq = np.einsum("nki,nki->nk", angvel, angvel)
        if sq.max() <= vmax_sq:
            return
        dots = np.einsum("ni,ni->n", angvel[:, 0], angvel[:, 1])
        # Only the arms at the cap change: 1 to 4 of the 20 at most steps where any does. Their
        # scales are worked out one arm at a time in Python floats, the same IEEE operations
        # in the same order as the array formula's (the same bits: tests/test_standin.py),
        # without 25 array operations on all 20 arms (a decision 0.91x as long under random
        # actions; docs/benchmarks/standin.md). An arm below the cap by more than rounding
        # (1e-12 of it) keeps both scales at exactly 1, so it is left out.
        for arm in np.flatnonzero(sq.max(axis=1) > vmax_sq * (1.0 - 1e-12)).tolist():
            upper_sq, lower_sq = sq[arm].tolist()
            upper_dot_lower = float(dots[arm])
            upper_scale = math.sqrt(vmax_sq / max(upper_sq, vmax_sq))
            # With w = upper_scale * w_upper: |w + t w_elbow|^2 = u + 2 b t + e t^2, u <= vmax^2.
            u = upper_scale * upper_scale * upper_sq
            b = upper_scale * (upper_dot_lower - upper_sq)
            e = lower_sq - 2.0 * upper_dot_lower + upper_sq
            elbow_scale = 1.0
            if u + 2.0 * b + e > vmax_sq:
                root = math.sqrt(max(b * b - e * (u - vmax_sq), 0.0))
                elbow_scale = min(max((root - b) / max(e, 1e-300), 0.0), 1.0)
            shoulder_x, shoulder_z, elbow_x, elbow_z = self._qvel[arm].tolist()
            self._qvel[arm] = (shoulder_x * upper_scale, shoulder_z * upper_scale,
                               elbow_x * elbow_scale, elbow_z * elbow_scale)  # fmt: skip
        mujoco.mj_fwdVelocity(self.model, self.data)
        mujoco.mj_sensorVel(self.model, self.data)  # does nothing while sensors are off

    def _observe(self, physics_step: int) -> np.ndarray:
        obs = np.empty((self.num_arms, OBS_DIM), dtype=np.float32)
        obs[:, :26] = self.data.sensordata[self._obs_gather]
        obs[:, 26:29] = self._goal_world[physics_step] - self.roots
        obs[:, 29:] = self._obs_tail
        return obs
