"""The graph's topics (DESIGN.md section 3): names relative to the namespace, types, who publishes,
who subscribes. The plant's readiness check and the tools read this table."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["TOPICS", "TopicSpec", "qos_for"]


@dataclass(frozen=True)
class TopicSpec:
    """One topic: relative name (absolute when it starts with /), ROS type, publisher, subscribers, and
    whether it exists in lockstep mode only."""

    name: str
    type_name: str
    publisher: str
    subscribers: tuple[str, ...]
    rate: str
    lockstep_only: bool = False


TOPICS: tuple[TopicSpec, ...] = (
    TopicSpec("joint_states", "sensor_msgs/msg/JointState", "plant", ("coordinator", "controller", "valve_loop"), "1 kHz"),
    TopicSpec("foot_wrench", "geometry_msgs/msg/WrenchStamped", "plant", ("coordinator", "controller"), "1 kHz"),
    TopicSpec("actuator_state", "sap_leg_interfaces/msg/ActuatorState", "plant", ("valve_loop",), "1 kHz"),
    TopicSpec("contact", "sap_leg_interfaces/msg/Contact", "plant", (), "1 kHz"),
    TopicSpec("valve_currents", "sap_leg_interfaces/msg/ValveCurrents", "valve_loop", ("plant",), "1 kHz"),
    TopicSpec("torque_command", "sap_leg_interfaces/msg/TorqueCommand", "controller", ("valve_loop",), "333 Hz"),
    TopicSpec("reference", "sap_leg_interfaces/msg/Reference", "coordinator", ("controller",), "333 Hz"),
    TopicSpec("ground_estimate", "sap_leg_interfaces/msg/GroundEstimate", "coordinator", (), "333 Hz"),
    TopicSpec("parameter_estimate", "sap_leg_interfaces/msg/ParameterEstimate", "controller", (), "333 Hz"),
    TopicSpec("/clock", "rosgraph_msgs/msg/Clock", "plant", (), "per tick", lockstep_only=True),
)


def qos_for(mode: str, depth: int, *, reader: bool = False):  # noqa: ANN201 - rclpy type, imported lazily
    """QoS of the graph's data topics.

    Writers are reliable (a tool that asks for it, like the recorder, gets every message), transient-local
    in lockstep so a reader matched late still receives the first ticks (the plant waits for it, so
    nothing is published past the depth). The nodes' own readers are reliable in lockstep (every message
    is needed) and best effort in realtime: a sample re-sent late is of no use there, and Fast DDS makes
    a reliable writer whose history is full wait (up to 100 ms a sample, then drop it) for the
    acknowledgement of every reliable reader, also of one whose process died, until that participant's
    lease expires (5 s, config/fastdds.xml): with best-effort readers a killed node cannot stall the
    others' writers that way.
    """
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    lockstep = mode == "lockstep"
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if lockstep or not reader else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if lockstep else DurabilityPolicy.VOLATILE,
    )
