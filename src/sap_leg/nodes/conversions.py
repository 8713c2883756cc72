"""Messages <-> core signals (sap_leg.core.signals). Stamps carry graph time: tick * tick_s.

Float64 fields travel exactly, so a lockstep graph computes the same numbers as the reference run. The
nodes' 1 kHz path sends and takes bytes (sap_leg.nodes.wire); the message objects here serve the
tools, the tests, and a node's rare message of a foreign layout (:func:`flat_values`).
"""

from __future__ import annotations

from typing import Any

from builtin_interfaces.msg import Time
from geometry_msgs.msg import WrenchStamped
from rclpy.serialization import serialize_message
from sap_leg_interfaces.msg import (
    ActuatorState,
    Contact,
    LegState,
    ValveCurrents,
)
from sap_leg_interfaces.msg import GroundEstimate as GroundEstimateMsg
from sap_leg_interfaces.msg import ParameterEstimate as ParameterEstimateMsg
from sap_leg_interfaces.msg import Reference as ReferenceMsg
from sap_leg_interfaces.msg import TorqueCommand as TorqueCommandMsg
from sensor_msgs.msg import JointState

from sap_leg.core.config import SafetyParams
from sap_leg.core.signals import GroundEstimate, ParameterEstimate, Reference, SensorSample, TorqueCommand, ValveCommand
from sap_leg.nodes import wire
from sap_leg.core.validation import (
    check_actuator_state,
    check_currents,
    check_joint_state,
    check_odometry,
    check_reference,
    check_torque_command,
    check_wrench,
)

__all__ = [
    "JOINT_NAMES",
    "PLATFORM_FRAME",
    "flat_values",
    "ground_estimate_to_msg",
    "leg_state_to_msg",
    "message_problem",
    "parameter_estimate_to_msg",
    "reference_to_msg",
    "sample_to_msgs",
    "stamp_of_tick",
    "torque_command_to_msg",
    "valve_command_to_msg",
]

JOINT_NAMES = list(wire.JOINT_NAMES)
PLATFORM_FRAME = wire.PLATFORM_FRAME
_NS = 1_000_000_000


def stamp_of_tick(tick: int, tick_ns: int) -> Time:
    """Graph-time stamp of a tick."""
    ns = tick * tick_ns
    return Time(sec=ns // _NS, nanosec=ns % _NS)


def sample_to_msgs(sample: SensorSample, tick_ns: int) -> tuple[JointState, WrenchStamped, ActuatorState, Contact]:
    """The plant's four sensor messages of every tick."""
    stamp = stamp_of_tick(sample.tick, tick_ns)
    js = JointState()
    js.header.stamp = stamp
    js.name = JOINT_NAMES
    js.position = sample.q_rad.tolist()
    js.velocity = sample.qd_rad_s.tolist()
    js.effort = sample.tau_n_m.tolist()
    fw = WrenchStamped()
    fw.header.stamp = stamp
    fw.header.frame_id = PLATFORM_FRAME
    fw.wrench.force.x = float(sample.wrench_raw_n[0])
    fw.wrench.force.y = float(sample.wrench_raw_n[1])
    act = ActuatorState()
    act.header.stamp = stamp
    act.pressure = sample.pressure_pa
    act.torque = sample.tau_n_m
    act.velocity = sample.qd_rad_s
    contact = Contact()
    contact.header.stamp = stamp
    contact.in_contact = sample.in_contact
    contact.slipping = sample.slipping
    contact.belt_position = sample.belt_position_m
    return js, fw, act, contact


def leg_state_to_msg(sample: SensorSample, tick_ns: int) -> LegState:
    """The plant's leg_state of a control tick."""
    msg = LegState()
    msg.header.stamp = stamp_of_tick(sample.tick, tick_ns)
    msg.position = sample.q_rad
    msg.velocity = sample.qd_rad_s
    msg.effort = sample.tau_n_m
    msg.force = sample.wrench_raw_n
    return msg


def reference_to_msg(ref: Reference, tick_ns: int) -> ReferenceMsg:
    """Reference -> sap_leg_interfaces/Reference."""
    msg = ReferenceMsg()
    msg.header.stamp = stamp_of_tick(ref.tick, tick_ns)
    msg.position = ref.x_d_m
    msg.velocity = ref.xd_d_m_s
    msg.acceleration = ref.xdd_d_m_s2
    msg.force = ref.f_d_n
    msg.phase = ref.phase
    msg.step_index = ref.step_index
    msg.phase_start = ref.phase_start_s
    return msg


def ground_estimate_to_msg(est: GroundEstimate, tick_ns: int) -> GroundEstimateMsg:
    """GroundEstimate -> sap_leg_interfaces/GroundEstimate."""
    msg = GroundEstimateMsg()
    msg.header.stamp = stamp_of_tick(est.tick, tick_ns)
    msg.stiffness = est.stiffness_hat_n_per_m
    msg.height = est.height_hat_m
    msg.force_prediction = est.force_hat_n
    msg.prediction_error = est.prediction_error_n
    msg.active = est.active
    return msg


def torque_command_to_msg(cmd: TorqueCommand, tick_ns: int) -> TorqueCommandMsg:
    """TorqueCommand -> sap_leg_interfaces/TorqueCommand."""
    msg = TorqueCommandMsg()
    msg.header.stamp = stamp_of_tick(cmd.tick, tick_ns)
    msg.torque = cmd.tau_d_n_m
    return msg


def parameter_estimate_to_msg(est: ParameterEstimate, tick_ns: int) -> ParameterEstimateMsg:
    """ParameterEstimate -> sap_leg_interfaces/ParameterEstimate."""
    msg = ParameterEstimateMsg()
    msg.header.stamp = stamp_of_tick(est.tick, tick_ns)
    msg.theta_hat = est.theta_hat
    msg.impedance_error = est.s_m_s
    return msg


def valve_command_to_msg(cmd: ValveCommand, tick_ns: int) -> ValveCurrents:
    """ValveCommand -> sap_leg_interfaces/ValveCurrents."""
    msg = ValveCurrents()
    msg.header.stamp = stamp_of_tick(cmd.tick, tick_ns)
    msg.current = cmd.current_a
    msg.saturated = [bool(v) for v in cmd.saturated]
    return msg


def message_problem(type_name: str, msg: Any, limits: SafetyParams) -> str | None:
    """Why a message of type ``type_name`` (a topic's in the wiring table) must not be used, or None
    (sap_leg.core.validation)."""
    if type_name == "sensor_msgs/msg/JointState":
        return check_joint_state(msg.position, msg.velocity, msg.effort, limits)
    if type_name == "geometry_msgs/msg/WrenchStamped":
        f, t = msg.wrench.force, msg.wrench.torque
        return check_wrench([f.x, f.y, f.z], [t.x, t.y, t.z], limits)
    if type_name == "sap_leg_interfaces/msg/ActuatorState":
        return check_actuator_state(msg.pressure, msg.torque, limits, msg.velocity)
    if type_name == "sap_leg_interfaces/msg/LegState":
        return check_joint_state(msg.position, msg.velocity, msg.effort, limits) or check_wrench(
            [msg.force[0], msg.force[1], 0.0], [0.0, 0.0, 0.0], limits
        )
    if type_name == "sap_leg_interfaces/msg/TorqueCommand":
        return check_torque_command(msg.torque, limits)
    if type_name == "sap_leg_interfaces/msg/Reference":
        return check_reference(msg.position, msg.velocity, msg.acceleration, msg.force, limits)
    if type_name == "sap_leg_interfaces/msg/ValveCurrents":
        return check_currents(msg.current, limits)
    if type_name == "nav_msgs/msg/Odometry":
        pose, twist = msg.pose.pose, msg.twist.twist
        p, o, v, w = pose.position, pose.orientation, twist.linear, twist.angular
        return check_odometry([p.x, p.y, p.z, o.x, o.y, o.z, o.w], [v.x, v.y, v.z, w.x, w.y, w.z])
    raise ValueError(f"no validity check for type '{type_name}'")


def flat_values(type_name: str, msg: Any) -> tuple[Any, ...]:
    """The values of a (checked) message of ``type_name`` as sap_leg.nodes.wire decodes them, for a message
    that did not come in the graph's own layout (a foreign publisher's)."""
    stamp = (msg.header.stamp.sec, msg.header.stamp.nanosec)
    if type_name == "sensor_msgs/msg/JointState":
        return (*stamp, *map(float, msg.position), *map(float, msg.velocity), *map(float, msg.effort))
    if type_name == "geometry_msgs/msg/WrenchStamped":
        f, t = msg.wrench.force, msg.wrench.torque
        return (*stamp, f.x, f.y, f.z, t.x, t.y, t.z)
    if type_name == "sap_leg_interfaces/msg/ActuatorState":
        return (*stamp, *map(float, msg.pressure), *map(float, msg.torque), *map(float, msg.velocity))
    if type_name == "sap_leg_interfaces/msg/LegState":
        return (
            *stamp,
            *map(float, msg.position),
            *map(float, msg.velocity),
            *map(float, msg.effort),
            *map(float, msg.force),
        )
    if type_name == "sap_leg_interfaces/msg/TorqueCommand":
        return (*stamp, *map(float, msg.torque))
    if type_name == "sap_leg_interfaces/msg/Reference":
        return (
            *stamp,
            *map(float, msg.position),
            *map(float, msg.velocity),
            *map(float, msg.acceleration),
            *map(float, msg.force),
            int(msg.phase),
            int(msg.step_index),
            float(msg.phase_start),
        )
    if type_name == "sap_leg_interfaces/msg/ValveCurrents":
        return (*stamp, *map(float, msg.current), *map(bool, msg.saturated))
    if type_name == "nav_msgs/msg/Odometry":
        return wire.ODOMETRY.decode(serialize_message(msg)) or ()
    raise ValueError(f"no flat values for type '{type_name}'")
