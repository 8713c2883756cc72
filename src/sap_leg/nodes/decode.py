"""Decoded messages -> core signals (sap_leg.core.signals), without ROS.

Any message object with the ROS field names will do: rclpy's generated classes, or rosbags' decoded
dataclasses, which is how ``sapleg analyze`` reads a bag where no ROS is installed. Stamps carry graph
time: tick * tick_s. The other direction (signals -> rclpy messages) is sap_leg.nodes.conversions.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from sap_leg.core.signals import GroundEstimate, ParameterEstimate, Reference, SensorSample, TorqueCommand, ValveCommand
from sap_leg.nodes import wire

__all__ = [
    "ground_estimate_from_msg",
    "parameter_estimate_from_msg",
    "reference_from_msg",
    "sample_from_msgs",
    "tick_of_stamp",
    "torque_command_from_msg",
    "valve_command_from_msg",
]

_NS = 1_000_000_000


def tick_of_stamp(stamp: Any, tick_ns: int) -> int:
    """The tick a stamp belongs to (nearest)."""
    return wire.tick_of_ns(stamp.sec * _NS + stamp.nanosec, tick_ns)


def sample_from_msgs(js: Any, fw: Any = None, act: Any = None, contact: Any = None, *, tick_ns: int) -> SensorSample:
    """A SensorSample from the messages a node receives; parts it does not subscribe to are zero."""
    return SensorSample(
        tick=tick_of_stamp(js.header.stamp, tick_ns),
        q_rad=np.array(js.position, dtype=np.float64),
        qd_rad_s=np.array(js.velocity, dtype=np.float64),
        tau_n_m=np.array(js.effort, dtype=np.float64),
        pressure_pa=np.array(act.pressure, dtype=np.float64) if act is not None else np.zeros(2),
        wrench_raw_n=np.array([fw.wrench.force.x, fw.wrench.force.y]) if fw is not None else np.zeros(2),
        in_contact=bool(contact.in_contact) if contact is not None else False,
        slipping=bool(contact.slipping) if contact is not None else False,
        belt_position_m=float(contact.belt_position) if contact is not None else 0.0,
    )


def reference_from_msg(msg: Any, tick_ns: int) -> Reference:
    """sap_leg_interfaces/Reference -> Reference."""
    return Reference(
        tick=tick_of_stamp(msg.header.stamp, tick_ns),
        x_d_m=np.array(msg.position, dtype=np.float64),
        xd_d_m_s=np.array(msg.velocity, dtype=np.float64),
        xdd_d_m_s2=np.array(msg.acceleration, dtype=np.float64),
        f_d_n=np.array(msg.force, dtype=np.float64),
        phase=int(msg.phase),
        step_index=int(msg.step_index),
        phase_start_s=float(msg.phase_start),
    )


def ground_estimate_from_msg(msg: Any, tick_ns: int) -> GroundEstimate:
    """sap_leg_interfaces/GroundEstimate -> GroundEstimate."""
    return GroundEstimate(
        tick=tick_of_stamp(msg.header.stamp, tick_ns),
        stiffness_hat_n_per_m=float(msg.stiffness),
        height_hat_m=float(msg.height),
        force_hat_n=float(msg.force_prediction),
        prediction_error_n=float(msg.prediction_error),
        active=bool(msg.active),
    )


def torque_command_from_msg(msg: Any, tick_ns: int) -> TorqueCommand:
    """sap_leg_interfaces/TorqueCommand -> TorqueCommand."""
    return TorqueCommand(
        tick=tick_of_stamp(msg.header.stamp, tick_ns), tau_d_n_m=np.array(msg.torque, dtype=np.float64)
    )


def parameter_estimate_from_msg(msg: Any, tick_ns: int) -> ParameterEstimate:
    """sap_leg_interfaces/ParameterEstimate -> ParameterEstimate."""
    return ParameterEstimate(
        tick=tick_of_stamp(msg.header.stamp, tick_ns),
        theta_hat=np.array(msg.theta_hat, dtype=np.float64),
        s_m_s=np.array(msg.impedance_error, dtype=np.float64),
    )


def valve_command_from_msg(msg: Any, tick_ns: int) -> ValveCommand:
    """sap_leg_interfaces/ValveCurrents -> ValveCommand."""
    return ValveCommand(
        tick=tick_of_stamp(msg.header.stamp, tick_ns),
        current_a=np.array(msg.current, dtype=np.float64),
        saturated=np.array(msg.saturated, dtype=bool),
    )
