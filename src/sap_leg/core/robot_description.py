"""The leg as ROS describes a robot: its URDF (``/robot_description``) and its frames' transforms (``/tf``),
generated from the plant's parameter block, the one source of the leg's geometry and masses.

Frames (REP 103 at the root: x forward, y left, z up):

- ``base_link``: the bench's hip mount; the root.
- ``sap_leg_platform``: the paper's platform frame H at the hip (x forward, y up, z out of the leg's plane),
  the frame of foot_wrench: ``base_link`` turned +90 deg about x (H's y is ROS's z, H's z is ROS's -y).
- ``thigh``: turned q1 about H's z (joint ``hip``); its x axis runs along the thigh.
- ``shank``: at l1 along the thigh, turned q2 (joint ``knee``); its x axis runs along the shank.
- ``pad``: the force-sensing pad at l2 along the shank (its springs' deflection, under 1 mm at the
  forces here, is left out of the picture).
- ``belt``: the belt's surface under the hip, at the true ground height (the plant's truth: this is the
  simulator's description).

The robot (:func:`robot_urdf`, :func:`robot_transforms`): ``odom`` at the belt's surface under the boom
(REP 105; x forward, z up) -> ``base_link``, the trunk, at its height, pitched about -y (nose up) -> per leg
``lf_hip_mount`` ... at its hip (drawn :data:`LATERAL_M` left or right of the centre line: the model is
planar) -> that leg's frames above, prefixed ``lf_``, ``rf_``, ``lh_``, ``rh_``.

So the pad's origin in H is the paper's G(q) = (l1 cos q1 + l2 cos(q1 + q2), l1 sin q1 + l2 sin(q1 + q2)).
No ROS import: the nodes turn :func:`leg_transforms` into tf2_msgs/TFMessage (sap_leg.nodes.wire).
"""

from __future__ import annotations

import math
from typing import NamedTuple

from sap_leg.core.config import PlantParams
from sap_leg.core.config.robot import LEGS, RobotParams

__all__ = [
    "LEG_FRAMES",
    "ODOM_FRAME",
    "ROOT_FRAME",
    "Transform",
    "leg_transforms",
    "leg_urdf",
    "robot_tf_pairs",
    "robot_transforms",
    "robot_urdf",
    "tf_pairs",
]

ROOT_FRAME = "base_link"
"""The bench's hip mount; on the robot, the trunk (REP 105's base_link)."""
ODOM_FRAME = "odom"
"""The robot's world frame (REP 105): at the belt's surface under the boom, x forward, z up."""
PLATFORM_FRAME = "sap_leg_platform"
"""The paper's platform frame H (sap_leg.nodes.wire.PLATFORM_FRAME names foot_wrench's frame the same)."""
LEG_FRAMES = ("sap_leg_platform", "thigh", "shank", "pad", "belt")
"""The leg's frames below the root, in the order of every /tf message."""

# display only (no dynamics reads them): a link drawn as a 40 mm cylinder (the pneumatic cylinder's bore),
# the pad as a 40 mm ball, the belt as a 1 m x 0.3 m band 20 mm thick
LINK_RADIUS_M = 0.02
PAD_RADIUS_M = 0.02
BELT_SIZE_M = (1.0, 0.02, 0.3)  # along x (H), thickness (H's y), width (H's z)
TRUNK_SIZE_M = (0.6, 0.1)  # the trunk's plate in its plane: length along x, thickness (MuJoCo's geom too)
TRUNK_WIDTH_M = 0.3  # display only: the plate's width across the (planar) robot
LATERAL_M = 0.12
"""Display only: the planar model's left legs drawn 0.12 m left of the trunk's centre line, the right
legs 0.12 m right (a pair shares its hip in the sagittal plane: drawn there, they would overlap)."""
_HALF_TURN_X = (math.sin(math.pi / 4), 0.0, 0.0, math.cos(math.pi / 4))  # quaternion (x, y, z, w): +90 deg about x
_IDENTITY = (0.0, 0.0, 0.0, 1.0)


class Transform(NamedTuple):
    """One frame's pose in its parent's frame: translation (m) and rotation (unit quaternion x, y, z, w)."""

    parent: str
    child: str
    translation_m: tuple[float, float, float]
    rotation: tuple[float, float, float, float]


def _about_z(angle_rad: float) -> tuple[float, float, float, float]:
    return (0.0, 0.0, math.sin(angle_rad / 2.0), math.cos(angle_rad / 2.0))


def tf_pairs(prefix: str = "", mount: str = ROOT_FRAME, belt: bool = True) -> tuple[tuple[str, str], ...]:
    """(parent, child) of each transform :func:`leg_transforms` gives, in its order: a leg's frames with
    ``prefix`` (``lf_`` ... on the robot) below ``mount``, and its belt when ``belt`` (the bench's)."""
    p = prefix
    pairs = (
        (mount, f"{p}{PLATFORM_FRAME}"),
        (f"{p}{PLATFORM_FRAME}", f"{p}thigh"),
        (f"{p}thigh", f"{p}shank"),
        (f"{p}shank", f"{p}pad"),
    )
    return (*pairs, (f"{p}{PLATFORM_FRAME}", f"{p}belt")) if belt else pairs


def leg_transforms(
    params: PlantParams, q1_rad: float, q2_rad: float, prefix: str = "", mount: str = ROOT_FRAME, belt: bool = True
) -> list[Transform]:
    """Every frame of the leg at joint angles (q1, q2) (rad), in :func:`tf_pairs`' order."""
    l1, l2 = params.link_lengths_m
    poses = (
        ((0.0, 0.0, 0.0), _HALF_TURN_X),
        ((0.0, 0.0, 0.0), _about_z(q1_rad)),
        ((float(l1), 0.0, 0.0), _about_z(q2_rad)),
        ((float(l2), 0.0, 0.0), _IDENTITY),
        ((0.0, float(params.ground_height_m), 0.0), _IDENTITY),
    )
    return [Transform(parent, child, t, r) for (parent, child), (t, r) in zip(tf_pairs(prefix, mount, belt), poses)]


def _inertial(mass_kg: float, izz_kg_m2: float, x_m: float) -> str:
    # the paper's inertia is about the plane's normal (H's z); the other two only have to be valid
    i = repr(float(izz_kg_m2))
    return (
        f'<inertial><origin xyz="{x_m!r} 0 0" rpy="0 0 0"/><mass value="{float(mass_kg)!r}"/>'
        f'<inertia ixx="{i}" ixy="0" ixz="0" iyy="{i}" iyz="0" izz="{i}"/></inertial>'
    )


def _rod(length_m: float) -> str:
    """A link drawn as a cylinder from its origin along its x axis."""
    return (
        f'<visual><origin xyz="{length_m / 2!r} 0 0" rpy="0 {math.pi / 2!r} 0"/>'
        f'<geometry><cylinder radius="{LINK_RADIUS_M!r}" length="{length_m!r}"/></geometry></visual>'
    )


def leg_urdf_elements(params: PlantParams, prefix: str = "", mount: str = ROOT_FRAME, belt: bool = True) -> str:
    """The leg's links and joints below ``mount`` (its frames as :func:`tf_pairs` names them)."""
    p = params
    (l1, l2), (c1, c2) = p.link_lengths_m, p.com_fraction
    (m1, m2), (i1, i2) = p.link_masses_kg, p.link_inertias_kg_m2
    platform = tf_pairs(prefix, mount)[0][1]
    pad = 1e-9  # kg m^2: the pad is a point mass (the numba model's M_f); URDF wants a valid inertia
    text = f"""  <link name="{platform}"/>
  <joint name="{prefix}platform" type="fixed">
    <parent link="{mount}"/><child link="{platform}"/><origin xyz="0 0 0" rpy="{math.pi / 2!r} 0 0"/>
  </joint>
  <link name="{prefix}thigh">{_inertial(m1, i1, c1 * l1)}{_rod(float(l1))}</link>
  <joint name="{prefix}hip" type="continuous">
    <parent link="{platform}"/><child link="{prefix}thigh"/><origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
  </joint>
  <link name="{prefix}shank">{_inertial(m2, i2, c2 * l2)}{_rod(float(l2))}</link>
  <joint name="{prefix}knee" type="continuous">
    <parent link="{prefix}thigh"/><child link="{prefix}shank"/><origin xyz="{float(l1)!r} 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="{prefix}pad">{_inertial(p.pad_mass_kg, pad, 0.0)}
    <visual><geometry><sphere radius="{PAD_RADIUS_M!r}"/></geometry></visual></link>
  <joint name="{prefix}pad_mount" type="fixed">
    <parent link="{prefix}shank"/><child link="{prefix}pad"/><origin xyz="{float(l2)!r} 0 0" rpy="0 0 0"/>
  </joint>
"""
    if belt:
        text += f"""{_belt_link(f"{prefix}belt")}
  <joint name="{prefix}belt_surface" type="fixed">
    <parent link="{platform}"/><child link="{prefix}belt"/>
    <origin xyz="0 {float(p.ground_height_m)!r} 0" rpy="0 0 0"/>
  </joint>
"""
    return text


def _belt_link(name: str) -> str:
    """The belt's band, its top face at the link's origin (its thickness along H's y)."""
    length, thickness, width = BELT_SIZE_M
    return (
        f'  <link name="{name}">\n    <visual><origin xyz="0 {-thickness / 2!r} 0" rpy="0 0 0"/>'
        f'<geometry><box size="{length!r} {thickness!r} {width!r}"/></geometry></visual>\n  </link>'
    )


def leg_urdf(params: PlantParams) -> str:
    """The single leg on its bench as a URDF document (SI units, radians; joint names as joint_states')."""
    return f"""<?xml version="1.0"?>
<robot name="sap_leg">
  <link name="{ROOT_FRAME}"/>
{leg_urdf_elements(params)}</robot>
"""


def _leg_mount(leg: str) -> str:
    return f"{leg}_hip_mount"


def robot_tf_pairs() -> tuple[tuple[str, str], ...]:
    """(parent, child) of each transform :func:`robot_transforms` gives: the trunk in odom, then each leg's
    mount on the trunk and its frames (LF, RF, LH, RH)."""
    pairs = [(ODOM_FRAME, ROOT_FRAME)]
    for leg in LEGS:
        pairs += [(ROOT_FRAME, _leg_mount(leg)), *tf_pairs(f"{leg}_", _leg_mount(leg), belt=False)]
    return tuple(pairs)


def robot_transforms(
    plant: PlantParams, robot: RobotParams, height_m: float, pitch_rad: float, q_rad: list[tuple[float, float]]
) -> list[Transform]:
    """Every frame of the robot: the trunk at ``height_m`` above the belt, pitched ``pitch_rad`` (nose up
    > 0: about REP 103's -y), and each leg at its joint angles ``q_rad`` (LF, RF, LH, RH), in
    :func:`robot_tf_pairs`' order."""
    out = [Transform(ODOM_FRAME, ROOT_FRAME, (0.0, 0.0, float(height_m)), _about_y(-pitch_rad))]
    for leg, x, (q1, q2) in zip(LEGS, robot.hip_x_m, q_rad, strict=True):
        side = LATERAL_M if leg.startswith("l") else -LATERAL_M  # lf, lh: left; rf, rh: right
        out.append(Transform(ROOT_FRAME, _leg_mount(leg), (float(x), side, 0.0), _IDENTITY))
        out += leg_transforms(plant, q1, q2, f"{leg}_", _leg_mount(leg), belt=False)
    return out


def _about_y(angle_rad: float) -> tuple[float, float, float, float]:
    return (0.0, math.sin(angle_rad / 2.0), 0.0, math.cos(angle_rad / 2.0))


def robot_urdf(plant: PlantParams, robot: RobotParams) -> str:
    """The quadruped as a URDF document: base_link (the trunk) -> each leg's mount at its hip -> the leg
    (joints ``lf_hip``, ``lf_knee``, ...). As REP 105 has it, odom -> base_link (the trunk's height and
    pitch) is not in the URDF: it comes on /tf only."""
    length, thickness = TRUNK_SIZE_M
    i = repr(float(robot.trunk_pitch_inertia_kg_m2))
    legs = ""
    mounts = [t for t in robot_transforms(plant, robot, 0.0, 0.0, [(0.0, 0.0)] * len(LEGS)) if t.parent == ROOT_FRAME]
    for leg, mount in zip(LEGS, mounts, strict=True):
        x, y, _ = mount.translation_m
        legs += f"""  <link name="{mount.child}"/>
  <joint name="{leg}_mount" type="fixed">
    <parent link="{ROOT_FRAME}"/><child link="{mount.child}"/><origin xyz="{x!r} {y!r} 0" rpy="0 0 0"/>
  </joint>
{leg_urdf_elements(plant, f"{leg}_", mount.child, belt=False)}"""
    return f"""<?xml version="1.0"?>
<robot name="sap_quadruped">
  <link name="{ROOT_FRAME}">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="{float(robot.trunk_mass_kg)!r}"/>
      <inertia ixx="{i}" ixy="0" ixz="0" iyy="{i}" iyz="0" izz="{i}"/></inertial>
    <visual><geometry><box size="{length!r} {TRUNK_WIDTH_M!r} {thickness!r}"/></geometry></visual>
  </link>
{legs}</robot>
"""
