"""The quadruped's in-process run as a rosbag2 MCAP recording of its picture: ``/robot_description`` (the
robot's URDF, sap_leg.core.robot_description) once and ``/tf`` (the trunk in odom and every frame of the
four legs) from the run's trace, so ``sapleg foxglove --bag`` (or Foxglove opening the file) shows the
robot walking in its 3D panel. Log times and stamps are the run's graph time. No ROS import: the CDR comes
from rosbags and sap_leg.nodes.wire."""

from __future__ import annotations

from pathlib import Path

from sap_leg.core.config.robot import LEGS, RobotScenario
from sap_leg.core.quadruped import QuadrupedResult
from sap_leg.core.robot_description import robot_tf_pairs, robot_transforms, robot_urdf

__all__ = ["PICTURE_RATE_HZ", "write_robot_bag"]

PICTURE_RATE_HZ = 100.0
"""/tf's rate in the file (Hz): a display's, not the plant's 1 kHz (each leg's trace.npz has every tick)."""


def write_robot_bag(path: Path, result: QuadrupedResult, scenario: RobotScenario) -> int:
    """Write the recording into the new directory ``path``; returns the number of /tf messages.

    Raises:
        FileExistsError: ``path`` exists.
    """
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
    from rosbags.rosbag2 import StoragePlugin, Writer

    from sap_leg.nodes.wire import TfLayout
    from sap_leg.tools.bag.schemas import typestore

    if path.exists():
        raise FileExistsError(f"{path} exists already")
    store = typestore()
    t = result.body["t"]
    tick_s = scenario.leg.schedule.tick_s
    tick_ns = int(round(tick_s * 1e9))
    every = max(1, int(round(1.0 / (PICTURE_RATE_HZ * tick_s))))
    never = QosTime(0, 0)
    latched = Qos(
        QosHistory.KEEP_LAST,
        1,
        QosReliability.RELIABLE,
        QosDurability.TRANSIENT_LOCAL,
        never,
        never,
        QosLiveliness.AUTOMATIC,
        never,
        False,
    )
    layout = TfLayout(robot_tf_pairs())
    plant, robot = scenario.leg.plant, scenario.robot
    q = [result.legs[leg]["q"] for leg in LEGS]
    String = store.types["std_msgs/msg/String"]
    written = 0
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        writer.set_custom_data("scenario", scenario.name)
        description = writer.add_connection(
            "/robot_description", "std_msgs/msg/String", typestore=store, offered_qos_profiles=(latched,)
        )
        tf = writer.add_connection("/tf", "tf2_msgs/msg/TFMessage", typestore=store)
        urdf = robot_urdf(plant, robot)
        writer.write(description, 0, bytes(store.serialize_cdr(String(data=urdf), "std_msgs/msg/String")))
        for k in range(0, len(t), every):
            legs = [(float(qs[k, 0]), float(qs[k, 1])) for qs in q]
            frames = robot_transforms(
                plant, robot, float(result.body["height"][k]), float(result.body["pitch"][k]), legs
            )
            writer.write(tf, k * tick_ns, layout.encode(k, frames, tick_ns))
            written += 1
    return written
