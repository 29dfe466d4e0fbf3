"""The MuJoCo model of the Reacher scene: ``n`` double-jointed arms, in Unity's frame.

Unity's frame is kept as it is (y up, gravity along -y), so positions, rotations and velocities
read straight off MuJoCo have the build's values and need no conversion.

Per arm, from the prefab (Unity units):

- an anchor (kinematic, at the arm's root) that the shoulder hangs from;
- the upper link (pendulumA): capsule radius 0.5, 6 long, mass 1, centre (0, -4, 0);
- the lower link (pendulumB): the same capsule, centre (0, -10, 0), and the hand;
- the hand: a sphere of radius 1 at (0, -13, 0). It is a non-trigger collider of the lower
  link's rigidbody, so Unity spreads that link's mass of 1 over capsule and hand by volume
  (0.515 and 0.485) and puts its centre of mass 1.45 towards the hand: so does this model;
- shoulder at (0, 0.02, 0) (the prefab's anchor (0, -1.34, 0) on a link of y scale 3) and
  elbow at (0, -7, 0): Unity ConfigurableJoints with angular X and Z free and the twist (Y)
  locked. MuJoCo models each as two hinges about the link's local x and z axes (a Cardan
  joint), which locks the twist the same way to first order.

The links' body frames are Unity's transforms: centred on the link and rotated 180 degrees about
x (``Quaternion.Euler(180, 0, 0)``) so that a link's local +y points down the arm, as in the
build; the hand is at local (0, 3, 0) of the lower link (the build's localPosition (0, 1, 0)
times the link's y scale of 3).

Nothing collides: in the build the joints disable collision between the links, and the arms are
far apart (the one contact left out is the hand folding back onto the anchor sphere). The goal
is not part of the physics (it is a trigger); the environment moves it.

Sensors give the 26 link observations per arm in the build's order, so one gather reads them
all: position relative to the anchor, world rotation (MuJoCo's w, x, y, z; reordered by the
environment), world angular velocity, and the velocity of the centre of mass (what Unity's
``Rigidbody.velocity`` is), for the upper and then the lower link.
"""

from __future__ import annotations

from typing import NamedTuple

import mujoco
import numpy as np

from unity_env.spec import HAND_RADIUS, LINK_HALF_LENGTH, PHYSICS_DT, SHOULDER_TO_UPPER_CENTRE

LINK_SENSORS_PER_ARM = 26  # 2 links x (pos 3 + quat 4 + angvel 3 + linvel 3)
ARM_SPACING = 40.0  # distance between arm roots; any value works, nothing collides
CAPSULE_RADIUS = 0.5
CAPSULE_HALF_SEGMENT = 2.5  # capsule of total length 6: a 5-long segment plus two caps
LINK_MASS = 1.0
UPPER_CENTRE = (0.0, -4.0, 0.0)  # relative to the root
LINK_OFFSET = 6.0  # lower link centre is 6 further along the arm than the upper one
JOINT_TO_CENTRE = (SHOULDER_TO_UPPER_CENTRE, LINK_HALF_LENGTH)  # shoulder, elbow -> link centre
HAND_OFFSET = LINK_HALF_LENGTH  # lower link centre -> hand centre
ANCHOR_RADIUS = 0.5


def arm_roots(num_arms: int) -> np.ndarray:
    """World positions ``[num_arms, 3]`` of the arms' roots, on a square grid in the x-z plane."""
    side = int(np.ceil(np.sqrt(num_arms)))
    index = np.arange(num_arms)
    roots = np.zeros((num_arms, 3))
    roots[:, 0] = (index % side) * ARM_SPACING
    roots[:, 2] = (index // side) * ARM_SPACING
    return roots


def _volumes() -> tuple[float, float]:
    capsule = (
        np.pi * CAPSULE_RADIUS**2 * 2 * CAPSULE_HALF_SEGMENT + 4 / 3 * np.pi * CAPSULE_RADIUS**3
    )
    return capsule, 4 / 3 * np.pi * HAND_RADIUS**3


def _arm_xml(i: int, root: np.ndarray) -> str:
    x, y, z = root
    shoulder, elbow = JOINT_TO_CENTRE
    capsule_volume, hand_volume = _volumes()
    capsule = (
        f'type="capsule" size="{CAPSULE_RADIUS}" '
        f'fromto="0 {-CAPSULE_HALF_SEGMENT} 0 0 {CAPSULE_HALF_SEGMENT} 0"'
    )
    upper_density = LINK_MASS / capsule_volume
    lower_density = LINK_MASS / (capsule_volume + hand_volume)  # capsule and hand share it
    # Local y points down the arm (the 180-degree turn about x), so "towards the root" is -y.
    return f"""
    <body name="anchor{i}" pos="{x} {y} {z}">
      <geom type="sphere" size="{ANCHOR_RADIUS}" mass="0" rgba="0.5 0.5 0.5 1"/>
      <body name="upper{i}" pos="{UPPER_CENTRE[0]} {UPPER_CENTRE[1]} {UPPER_CENTRE[2]}"
            quat="0 1 0 0">
        <joint name="shoulder_x{i}" type="hinge" pos="0 {-shoulder} 0" axis="1 0 0"/>
        <joint name="shoulder_z{i}" type="hinge" pos="0 {-shoulder} 0" axis="0 0 1"/>
        <geom {capsule} density="{upper_density!r}" rgba="0.2 0.4 0.8 1"/>
        <body name="lower{i}" pos="0 {LINK_OFFSET} 0">
          <joint name="elbow_x{i}" type="hinge" pos="0 {-elbow} 0" axis="1 0 0"/>
          <joint name="elbow_z{i}" type="hinge" pos="0 {-elbow} 0" axis="0 0 1"/>
          <geom {capsule} density="{lower_density!r}" rgba="0.2 0.6 0.9 1"/>
          <geom type="sphere" pos="0 {HAND_OFFSET} 0" size="{HAND_RADIUS}"
                density="{lower_density!r}" rgba="0.9 0.9 0.9 1"/>
          <site name="hand{i}" pos="0 {HAND_OFFSET} 0" size="{HAND_RADIUS}"/>
        </body>
      </body>
    </body>"""


def _sensor_xml(i: int) -> str:
    lines = []
    for link in ("upper", "lower"):
        body = f'objtype="xbody" objname="{link}{i}"'
        lines.append(
            f'<framepos {body} reftype="xbody" refname="anchor{i}"/>'
            f"<framequat {body}/><frameangvel {body}/>"
            f'<framelinvel objtype="body" objname="{link}{i}"/>'
        )
    return "".join(lines)


def build_xml(num_arms: int, gravity: float = 9.81) -> str:
    """MJCF text of a scene with ``num_arms`` arms."""
    roots = arm_roots(num_arms)
    arms = "".join(_arm_xml(i, roots[i]) for i in range(num_arms))
    sensors = "".join(_sensor_xml(i) for i in range(num_arms))
    # Euler in MuJoCo is semi-implicit, as PhysX integrates.
    return f"""<mujoco model="reacher_standin">
  <option timestep="{PHYSICS_DT}" gravity="0 {-gravity} 0" integrator="Euler">
    <flag contact="disable"/>
  </option>
  <worldbody>{arms}
  </worldbody>
  <sensor>{sensors}</sensor>
</mujoco>"""


class ArmModel(NamedTuple):
    """A compiled scene and the indices the environment needs to read and drive it."""

    model: mujoco.MjModel
    roots: np.ndarray  # [n, 3] world position of each arm's root
    link_bodies: np.ndarray  # [n, 2] body ids of (upper, lower)
    hand_sites: np.ndarray  # [n] site ids


def build_model(num_arms: int) -> ArmModel:
    if num_arms < 1:
        raise ValueError(f"num_arms must be at least 1, got {num_arms}")
    model = mujoco.MjModel.from_xml_string(build_xml(num_arms))
    assert model.nsensordata == LINK_SENSORS_PER_ARM * num_arms
    assert model.nv == 4 * num_arms
    link_bodies = np.array(
        [[model.body(f"upper{i}").id, model.body(f"lower{i}").id] for i in range(num_arms)]
    )
    hand_sites = np.array([model.site(f"hand{i}").id for i in range(num_arms)])
    return ArmModel(model, arm_roots(num_arms), link_bodies, hand_sites)
