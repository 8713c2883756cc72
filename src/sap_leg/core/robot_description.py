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

So the pad's origin in H is the paper's G(q) = (l1 cos q1 + l2 cos(q1 + q2), l1 sin q1 + l2 sin(q1 + q2)).
No ROS import: the nodes turn :func:`leg_transforms` into tf2_msgs/TFMessage (sap_leg.nodes.wire).
"""

from __future__ import annotations

import math
from typing import NamedTuple

from sap_leg.core.config import PlantParams

__all__ = ["LEG_FRAMES", "ROOT_FRAME", "Transform", "leg_transforms", "leg_urdf", "tf_pairs"]

ROOT_FRAME = "base_link"
PLATFORM_FRAME = "sap_leg_platform"
"""The paper's platform frame H (sap_leg.nodes.wire.PLATFORM_FRAME names foot_wrench's frame the same)."""
LEG_FRAMES = ("sap_leg_platform", "thigh", "shank", "pad", "belt")
"""The leg's frames below the root, in the order of every /tf message."""

# display only (no dynamics reads them): a link drawn as a 40 mm cylinder (the pneumatic cylinder's bore),
# the pad as a 40 mm ball, the belt as a 1 m x 0.3 m band 20 mm thick
LINK_RADIUS_M = 0.02
PAD_RADIUS_M = 0.02
BELT_SIZE_M = (1.0, 0.02, 0.3)  # along x (H), thickness (H's y), width (H's z)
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


def tf_pairs(prefix: str = "") -> tuple[tuple[str, str], ...]:
    """(parent, child) of each transform :func:`leg_transforms` gives, in its order."""
    p = prefix
    return (
        (ROOT_FRAME if not p else f"{p}hip_mount", f"{p}{PLATFORM_FRAME}"),
        (f"{p}{PLATFORM_FRAME}", f"{p}thigh"),
        (f"{p}thigh", f"{p}shank"),
        (f"{p}shank", f"{p}pad"),
        (f"{p}{PLATFORM_FRAME}", f"{p}belt"),
    )


def leg_transforms(params: PlantParams, q1_rad: float, q2_rad: float, prefix: str = "") -> list[Transform]:
    """Every frame of the leg at joint angles (q1, q2) (rad), in :data:`LEG_FRAMES`'s order."""
    l1, l2 = params.link_lengths_m
    poses = (
        ((0.0, 0.0, 0.0), _HALF_TURN_X),
        ((0.0, 0.0, 0.0), _about_z(q1_rad)),
        ((float(l1), 0.0, 0.0), _about_z(q2_rad)),
        ((float(l2), 0.0, 0.0), _IDENTITY),
        ((0.0, float(params.ground_height_m), 0.0), _IDENTITY),
    )
    return [Transform(parent, child, t, r) for (parent, child), (t, r) in zip(tf_pairs(prefix), poses)]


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


def leg_urdf_elements(params: PlantParams, prefix: str = "") -> str:
    """The leg's links and joints below its mount (``base_link``, or ``{prefix}hip_mount`` on a robot)."""
    p = params
    (l1, l2), (c1, c2) = p.link_lengths_m, p.com_fraction
    (m1, m2), (i1, i2) = p.link_masses_kg, p.link_inertias_kg_m2
    (mount, platform), _, _, _, _ = tf_pairs(prefix)
    pad = 1e-9  # kg m^2: the pad is a point mass (the numba model's M_f); URDF wants a valid inertia
    bx, by, bz = BELT_SIZE_M
    return f"""  <link name="{platform}"/>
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
  <link name="{prefix}belt">
    <visual><origin xyz="0 {-by / 2!r} 0" rpy="0 0 0"/><geometry><box size="{bx!r} {by!r} {bz!r}"/></geometry></visual>
  </link>
  <joint name="{prefix}belt_surface" type="fixed">
    <parent link="{platform}"/><child link="{prefix}belt"/>
    <origin xyz="0 {float(p.ground_height_m)!r} 0" rpy="0 0 0"/>
  </joint>
"""


def leg_urdf(params: PlantParams) -> str:
    """The single leg on its bench as a URDF document (SI units, radians; joint names as joint_states')."""
    return f"""<?xml version="1.0"?>
<robot name="sap_leg">
  <link name="{ROOT_FRAME}"/>
{leg_urdf_elements(params)}</robot>
"""
