"""The quadruped run's picture as a recording (sap_leg.tools.outputs.robot_bag), read back by an
independent MCAP reader (mcap + mcap-ros2-support): the URDF once, /tf at 100 Hz holding the run's trunk
pose and joint angles at each stamp."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pytest
import yourdfpy
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from sap_leg.core.config.robot import LEGS, load_robot_scenario
from sap_leg.core.quadruped import simulate_quadruped
from sap_leg.core.robot_description import ODOM_FRAME, ROOT_FRAME, robot_transforms, robot_urdf
from sap_leg.tools.outputs.robot_bag import PICTURE_RATE_HZ, write_robot_bag

SCENARIO = load_robot_scenario("quadruped_trot")


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> tuple[object, dict[str, list], int]:
    result = simulate_quadruped(SCENARIO, 1.5)
    bag = tmp_path_factory.mktemp("robot") / "robot_bag"
    written = write_robot_bag(bag, result, SCENARIO)
    (mcap_file,) = bag.glob("*.mcap")
    decoded: dict[str, list] = {}
    with mcap_file.open("rb") as stream:
        for _schema, channel, message, ros_msg in make_reader(
            stream, decoder_factories=[DecoderFactory()]
        ).iter_decoded_messages():
            decoded.setdefault(channel.topic, []).append((message.log_time, ros_msg))
    return result, decoded, written


def test_the_urdf_is_there_once_and_parses(recorded) -> None:
    _, decoded, _ = recorded
    ((log_time, msg),) = decoded["/robot_description"]
    assert log_time == 0 and msg.data == robot_urdf(SCENARIO.leg.plant, SCENARIO.robot)
    urdf = yourdfpy.URDF.load(io.StringIO(msg.data), build_scene_graph=True, load_meshes=False)
    assert urdf.validate() and len(urdf.actuated_joint_names) == 2 * len(LEGS)


def test_tf_holds_the_runs_pose_at_each_stamp_at_100_hz(recorded) -> None:
    result, decoded, written = recorded
    frames = decoded["/tf"]
    every = int(round(1.0 / (PICTURE_RATE_HZ * 1e-3)))
    assert written == len(frames) == len(range(0, 1500, every)) == 150
    for log_time, msg in frames:
        stamp = msg.transforms[0].header.stamp
        k = (stamp.sec * 1_000_000_000 + stamp.nanosec) // 1_000_000
        assert log_time == k * 1_000_000 and k % every == 0
        q = [(float(result.legs[leg]["q"][k, 0]), float(result.legs[leg]["q"][k, 1])) for leg in LEGS]
        height, pitch = float(result.body["height"][k]), float(result.body["pitch"][k])
        want = robot_transforms(SCENARIO.leg.plant, SCENARIO.robot, height, pitch, q)
        assert [(t.header.frame_id, t.child_frame_id) for t in msg.transforms] == [(w.parent, w.child) for w in want]
        for t, w in zip(msg.transforms, want):
            v, r = t.transform.translation, t.transform.rotation
            assert (v.x, v.y, v.z) == w.translation_m and (r.x, r.y, r.z, r.w) == w.rotation
    trunk = [msg.transforms[0] for _, msg in frames]
    assert (trunk[0].header.frame_id, trunk[0].child_frame_id) == (ODOM_FRAME, ROOT_FRAME)
    heights = np.array([t.transform.translation.z for t in trunk])
    assert np.max(np.abs(heights - SCENARIO.robot.trunk_height_m)) < 0.01  # standing and trotting at its height


def test_an_existing_directory_is_refused(tmp_path: Path, recorded) -> None:
    result, _, _ = recorded
    (tmp_path / "robot_bag").mkdir()
    with pytest.raises(FileExistsError, match="exists already"):
        write_robot_bag(tmp_path / "robot_bag", result, SCENARIO)
