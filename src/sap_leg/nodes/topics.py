"""The graph's topics (DESIGN.md section 3): names relative to the namespace, types, who publishes,
who subscribes. The plant's readiness check and the tools read this table."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["TOPICS", "TopicSpec", "qos_for"]


@dataclass(frozen=True)
class TopicSpec:
    """One topic: relative name (absolute when it starts with /), ROS type, publisher, subscribers."""

    name: str
    type_name: str
    publisher: str
    subscribers: tuple[str, ...]
    rate: str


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
    TopicSpec("/clock", "rosgraph_msgs/msg/Clock", "plant", (), "per tick"),
)


def qos_for(mode: str, depth: int):  # noqa: ANN201 - rclpy type, imported lazily
    """Reliable QoS of every data topic; transient-local in lockstep so a reader matched late still
    receives the first ticks (the plant waits for it, so nothing is published past the depth)."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if mode == "lockstep" else DurabilityPolicy.VOLATILE,
    )
