"""The leg's URDF and /tf frames (sap_leg.core.robot_description) against the config and the paper's
kinematics G(q), read by an independent URDF parser (yourdfpy)."""

from __future__ import annotations

import io

import numpy as np
import pytest
import yourdfpy

from sap_leg.core.config import load_scenario
from sap_leg.core.leg import forward_kinematics, geometry_from
from sap_leg.core.robot_description import LEG_FRAMES, ROOT_FRAME, leg_transforms, leg_urdf, tf_pairs

PLANT = load_scenario("stage12").plant
POSES = [(-1.0, 1.2), (-1.9, 0.4), (0.3, -2.5), (-1.2, 1.5)]


def _urdf() -> yourdfpy.URDF:
    return yourdfpy.URDF.load(io.StringIO(leg_urdf(PLANT)), build_scene_graph=True, load_meshes=False)


def _matrix(translation: tuple[float, float, float], rotation: tuple[float, float, float, float]) -> np.ndarray:
    """The homogeneous matrix of a translation and a unit quaternion (x, y, z, w)."""
    x, y, z, w = rotation
    m = np.eye(4)
    m[:3, :3] = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]
    m[:3, 3] = translation
    return m


def _tf_in_root(q1: float, q2: float) -> dict[str, np.ndarray]:
    """Each frame's pose in the root, composed from the /tf transforms (parents come first)."""
    poses = {ROOT_FRAME: np.eye(4)}
    for t in leg_transforms(PLANT, q1, q2):
        poses[t.child] = poses[t.parent] @ _matrix(t.translation_m, t.rotation)
    return poses


def test_the_urdf_parses_with_every_link_and_joint_and_the_configs_masses() -> None:
    urdf = _urdf()
    assert urdf.validate()
    assert set(urdf.link_map) == {ROOT_FRAME, *LEG_FRAMES}
    assert set(urdf.joint_map) == {"platform", "hip", "knee", "pad_mount", "belt_surface"}
    assert urdf.actuated_joint_names == ["hip", "knee"]  # joint_states' names, in its order
    links = urdf.link_map
    assert links["thigh"].inertial.mass == PLANT.link_masses_kg[0]
    assert links["shank"].inertial.mass == PLANT.link_masses_kg[1]
    assert links["pad"].inertial.mass == PLANT.pad_mass_kg
    assert links["thigh"].inertial.inertia[2, 2] == PLANT.link_inertias_kg_m2[0]
    assert links["shank"].inertial.inertia[2, 2] == PLANT.link_inertias_kg_m2[1]
    assert links["thigh"].inertial.origin[0, 3] == PLANT.com_fraction[0] * PLANT.link_lengths_m[0]
    assert urdf.joint_map["knee"].origin[0, 3] == PLANT.link_lengths_m[0]
    assert urdf.joint_map["pad_mount"].origin[0, 3] == PLANT.link_lengths_m[1]


@pytest.mark.parametrize(("q1", "q2"), POSES)
def test_the_pad_is_at_the_papers_g_of_q_in_rep_103(q1: float, q2: float) -> None:
    """H's (x, y) is ROS's (x, z): the pad at G(q) = (gx, gy) in H is at (gx, 0, gy) under base_link."""
    urdf = _urdf()
    urdf.update_cfg({"hip": q1, "knee": q2})
    gx, gy = forward_kinematics(np.array([q1, q2]), geometry_from(PLANT.link_lengths_m, PLANT.com_fraction, 9.81))
    np.testing.assert_allclose(urdf.get_transform("pad", ROOT_FRAME)[:3, 3], [gx, 0.0, gy], atol=1e-12)
    belt = urdf.get_transform("belt", ROOT_FRAME)[:3, 3]
    np.testing.assert_allclose(belt, [0.0, 0.0, PLANT.ground_height_m], atol=1e-12)


@pytest.mark.parametrize(("q1", "q2"), POSES)
def test_the_tf_frames_are_the_urdfs_at_the_joint_angles(q1: float, q2: float) -> None:
    urdf = _urdf()
    urdf.update_cfg({"hip": q1, "knee": q2})
    poses = _tf_in_root(q1, q2)
    for frame in LEG_FRAMES:
        np.testing.assert_allclose(poses[frame], urdf.get_transform(frame, ROOT_FRAME), atol=1e-12, err_msg=frame)


def test_every_frame_comes_after_its_parent_and_each_rotation_is_a_unit_quaternion() -> None:
    seen = {ROOT_FRAME}
    for parent, child in tf_pairs():
        assert parent in seen, parent
        seen.add(child)
    for t in leg_transforms(PLANT, -1.3, 1.7):
        assert np.linalg.norm(t.rotation) == pytest.approx(1.0, abs=1e-15)


def _compose(transforms: list) -> dict[str, np.ndarray]:
    """Each child's pose in the first transform's parent frame (parents come first)."""
    poses = {transforms[0].parent: np.eye(4)}
    for t in transforms:
        poses[t.child] = poses[t.parent] @ _matrix(t.translation_m, t.rotation)
    return poses


def test_the_robots_urdf_parses_with_the_trunk_and_four_legs_of_the_config() -> None:
    from sap_leg.core.config.robot import LEGS, load_robot_scenario
    from sap_leg.core.robot_description import robot_urdf

    scenario = load_robot_scenario("quadruped_trot")
    urdf = yourdfpy.URDF.load(
        io.StringIO(robot_urdf(scenario.leg.plant, scenario.robot)), build_scene_graph=True, load_meshes=False
    )
    assert urdf.validate() and urdf.base_link == ROOT_FRAME
    frames = ("hip_mount", "sap_leg_platform", "thigh", "shank", "pad")
    assert set(urdf.link_map) == {ROOT_FRAME, *(f"{leg}_{f}" for leg in LEGS for f in frames)}
    assert urdf.actuated_joint_names == [f"{leg}_{j}" for leg in LEGS for j in ("hip", "knee")]
    assert urdf.link_map[ROOT_FRAME].inertial.mass == scenario.robot.trunk_mass_kg
    for leg, x in zip(LEGS, scenario.robot.hip_x_m):
        assert urdf.joint_map[f"{leg}_mount"].origin[0, 3] == x


def test_the_robots_frames_are_mujocos_bodies_and_the_urdfs() -> None:
    """At a pose of the trunk and legs set in MuJoCo (a run's plant): each leg's hip, knee and pad mount
    from /tf's frames (REP 103) are MuJoCo's bodies (its world: x forward, y up), (x, y) -> (x, +-lateral, y);
    and the URDF at the same joint angles gives the same frames below base_link."""
    import mujoco

    from sap_leg.core.config.robot import LEGS, load_robot_scenario
    from sap_leg.core.quadruped import _robot_blocks
    from sap_leg.core.robot_description import LATERAL_M, ODOM_FRAME, robot_transforms, robot_urdf

    scenario = load_robot_scenario("quadruped_trot")
    *_, plant, _ = _robot_blocks(scenario, 1.0)
    m, d = plant.model, plant.data
    rng = np.random.default_rng(7)
    for leg in LEGS:
        for joint, centre in (("hip", -1.6), ("knee", 1.2)):
            d.qpos[m.joint(f"{leg}_{joint}").qposadr[0]] = centre + rng.uniform(-0.4, 0.4)
    d.qpos[m.joint("trunk_pitch").qposadr[0]] = 0.07
    mujoco.mj_forward(m, d)
    body, samples = plant.body(), plant.samples()
    q = [(float(s.q_rad[0]), float(s.q_rad[1])) for s in samples]
    leg_params, robot = scenario.leg.plant, scenario.robot
    poses = _compose(robot_transforms(leg_params, robot, body.height_m, body.pitch_rad, q))
    assert ODOM_FRAME in poses
    for leg in LEGS:
        lateral = LATERAL_M if leg.startswith("l") else -LATERAL_M
        shank = d.body(f"{leg}_shank")
        pad_mount = shank.xpos + shank.xmat.reshape(3, 3) @ np.array([leg_params.link_lengths_m[1], 0.0, 0.0])
        for frame, (x, y) in (
            ("hip_mount", d.body(f"{leg}_thigh").xpos[:2]),
            ("shank", shank.xpos[:2]),
            ("pad", pad_mount[:2]),
        ):
            np.testing.assert_allclose(
                poses[f"{leg}_{frame}"][:3, 3], [x, lateral, y], atol=1e-12, err_msg=(leg, frame)
            )
    urdf = yourdfpy.URDF.load(io.StringIO(robot_urdf(leg_params, robot)), build_scene_graph=True, load_meshes=False)
    urdf.update_cfg({f"{leg}_{j}": v for leg, qs in zip(LEGS, q) for j, v in zip(("hip", "knee"), qs)})
    in_trunk = np.linalg.inv(poses[ROOT_FRAME])
    for leg in LEGS:
        for frame in ("thigh", "shank", "pad"):
            np.testing.assert_allclose(
                in_trunk @ poses[f"{leg}_{frame}"], urdf.get_transform(f"{leg}_{frame}", ROOT_FRAME), atol=1e-12
            )
