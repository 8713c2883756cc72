"""Is an input value one a node may use? Each check returns None (usable) or a one-line reason.

A value is rejected when it is not finite, has the wrong number of entries, or lies beyond what the
hardware can produce (sap_leg.core.config.SafetyParams: joint range, speeds, torques, pressures, the
force sensor's range, the valve amplifier's current). Nodes count rejected messages in /diagnostics
and keep their last good input (or their safe state when it gets too old).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from sap_leg.core.config import SafetyParams

__all__ = [
    "check_actuator_state",
    "check_currents",
    "check_joint_state",
    "check_reference",
    "check_torque_command",
    "check_odometry",
    "check_wrench",
    "values_checks",
]


def _vector(name: str, values: Sequence[float] | np.ndarray, length: int, limit: float, unit: str) -> str | None:
    """Reason why ``values`` is not ``length`` finite numbers of magnitude <= ``limit``, or None.

    Plain floats, not numpy: this runs on every message a 1 kHz node receives. The usual case (all
    good) is one sum and a min and max; the reason is worked out only for a bad vector."""
    if len(values) != length:
        return f"{name} has {len(values)} values, expected {length}"
    plain = values.tolist() if isinstance(values, np.ndarray) else values
    if (
        math.isfinite(sum(plain)) and max(plain) <= limit and min(plain) >= -limit
    ):  # a NaN or inf makes the sum non-finite
        return None
    for j, x in enumerate(plain):
        x = float(x)
        if not math.isfinite(x):
            return f"{name}[{j}] = {x} is not finite"
        if abs(x) > limit:
            return f"{name}[{j}] = {x:g} {unit} is beyond +-{limit:g} {unit}"
    return None


def check_joint_state(
    q_rad: Sequence[float], qd_rad_s: Sequence[float], tau_n_m: Sequence[float], limits: SafetyParams
) -> str | None:
    """joint_states: q within each joint's range, |q'| and |tau| within the hardware's."""
    problem = _vector("position", q_rad, 2, np.inf, "rad") or _vector(
        "velocity", qd_rad_s, 2, limits.joint_speed_max_rad_s, "rad/s"
    )
    problem = problem or _vector("effort", tau_n_m, 2, limits.joint_torque_max_n_m, "N m")
    if problem:
        return problem
    for j, q in enumerate(q_rad):
        low, high = limits.joint_position_min_rad[j], limits.joint_position_max_rad[j]
        if not low <= q <= high:
            return f"position[{j}] = {q:g} rad is outside the joint range [{low:g}, {high:g}] rad"
    return None


def check_wrench(force_n: Sequence[float], torque_n_m: Sequence[float], limits: SafetyParams) -> str | None:
    """foot_wrench: every component finite, |F| within the sensor's range."""
    problem = _vector("force", force_n, 3, np.inf, "N") or _vector("torque", torque_n_m, 3, np.inf, "N m")
    if problem:
        return problem
    magnitude = math.sqrt(sum(float(f) * float(f) for f in force_n))
    if magnitude > limits.force_max_n:
        return f"|force| = {magnitude:g} N is beyond the sensor's range {limits.force_max_n:g} N"
    return None


def check_actuator_state(
    pressure_pa: Sequence[float],
    torque_n_m: Sequence[float],
    limits: SafetyParams,
    velocity_rad_s: Sequence[float] = (0.0, 0.0),
) -> str | None:
    """actuator_state: differential pressures, torques and shaft speeds within the actuators'."""
    return (
        _vector("pressure", pressure_pa, 2, limits.pressure_max_pa, "Pa")
        or _vector("torque", torque_n_m, 2, limits.joint_torque_max_n_m, "N m")
        or _vector("velocity", velocity_rad_s, 2, limits.joint_speed_max_rad_s, "rad/s")
    )


def check_torque_command(tau_d_n_m: Sequence[float], limits: SafetyParams) -> str | None:
    """torque_command: two finite torques of plausible size."""
    return _vector("torque", tau_d_n_m, 2, limits.torque_command_max_n_m, "N m")


def check_currents(current_a: Sequence[float], limits: SafetyParams) -> str | None:
    """valve_currents: two finite currents the valve amplifier can give."""
    return _vector("current", current_a, 2, limits.current_max_a, "A")


def check_reference(
    x_d_m: Sequence[float],
    xd_d_m_s: Sequence[float],
    xdd_d_m_s2: Sequence[float],
    f_d_n: Sequence[float],
    limits: SafetyParams,
) -> str | None:
    """reference: position, velocity, acceleration and force of plausible size."""
    return (
        _vector("position", x_d_m, 2, limits.reference_position_max_m, "m")
        or _vector("velocity", xd_d_m_s, 2, limits.reference_speed_max_m_s, "m/s")
        or _vector("acceleration", xdd_d_m_s2, 2, limits.reference_acceleration_max_m_s2, "m/s^2")
        or _vector("force", f_d_n, 2, limits.force_max_n, "N")
    )


QUATERNION_NORM_TOLERANCE = 1e-6
"""How far from 1 the norm of an orientation quaternion may be (a unit quaternion, to rounding)."""


def check_odometry(pose: Sequence[float], twist: Sequence[float]) -> str | None:
    """Reason why the trunk's odometry (pose: position x y z, orientation x y z w; twist: linear, angular)
    cannot be used, or None: every value finite and the orientation a unit quaternion. (No bound on the
    trunk's place or speed: the body level acts on whatever state the trunk is in.)"""
    problem = _vector("pose", pose, 7, math.inf, "") or _vector("twist", twist, 6, math.inf, "")
    if problem:
        return problem
    norm = math.sqrt(sum(v * v for v in pose[3:7]))
    if abs(norm - 1.0) > QUATERNION_NORM_TOLERANCE:
        return f"orientation is not a unit quaternion: |q| = {norm:.9g}"
    return None


def values_checks(limits: SafetyParams) -> dict[str, Callable[[tuple[Any, ...]], str | None]]:
    """Per message type (``pkg/msg/Name``, a topic's type in the wiring table: sap_leg.core.wiring), the check
    of its decoded values (sap_leg.nodes.wire's layout) with ``limits`` bound: values -> reason or None.

    Each first tries chained comparisons of the plain floats against the limits (a NaN fails every
    comparison, an infinity every bound), and only for a message that fails works the reason out with the
    checks above: the good message, every one of them at 1 kHz, costs a fraction of a
    microsecond."""
    (qlo0, qlo1), (qhi0, qhi1) = limits.joint_position_min_rad, limits.joint_position_max_rad
    v, t, p, f2 = (
        limits.joint_speed_max_rad_s,
        limits.joint_torque_max_n_m,
        limits.pressure_max_pa,
        limits.force_max_n**2,
    )
    tc, i = limits.torque_command_max_n_m, limits.current_max_a
    rp, rv, ra, rf = (
        limits.reference_position_max_m,
        limits.reference_speed_max_m_s,
        limits.reference_acceleration_max_m_s2,
        limits.force_max_n,
    )
    inf = math.inf

    def joint_states(x: tuple[Any, ...]) -> str | None:
        if (
            qlo0 <= x[2] <= qhi0
            and qlo1 <= x[3] <= qhi1
            and -v <= x[4] <= v
            and -v <= x[5] <= v
            and -t <= x[6] <= t
            and -t <= x[7] <= t
        ):
            return None
        return check_joint_state(x[2:4], x[4:6], x[6:8], limits)

    def foot_wrench(x: tuple[Any, ...]) -> str | None:
        if (
            x[2] * x[2] + x[3] * x[3] + x[4] * x[4] <= f2
            and -inf < x[5] < inf
            and -inf < x[6] < inf
            and -inf < x[7] < inf
        ):
            return None
        return check_wrench(x[2:5], x[5:8], limits)

    def actuator_state(x: tuple[Any, ...]) -> str | None:
        if (
            -p <= x[2] <= p
            and -p <= x[3] <= p
            and -t <= x[4] <= t
            and -t <= x[5] <= t
            and -v <= x[6] <= v
            and -v <= x[7] <= v
        ):
            return None
        return check_actuator_state(x[2:4], x[4:6], limits, x[6:8])

    def leg_state(x: tuple[Any, ...]) -> str | None:
        joints = joint_states(x[:8])
        if joints is not None:
            return joints
        if x[8] * x[8] + x[9] * x[9] <= f2:
            return None
        return check_wrench((x[8], x[9], 0.0), (0.0, 0.0, 0.0), limits)

    def torque_command(x: tuple[Any, ...]) -> str | None:
        if -tc <= x[2] <= tc and -tc <= x[3] <= tc:
            return None
        return check_torque_command(x[2:4], limits)

    def reference(x: tuple[Any, ...]) -> str | None:
        if (
            -rp <= x[2] <= rp
            and -rp <= x[3] <= rp
            and -rv <= x[4] <= rv
            and -rv <= x[5] <= rv
            and -ra <= x[6] <= ra
            and -ra <= x[7] <= ra
            and -rf <= x[8] <= rf
            and -rf <= x[9] <= rf
        ):
            return None
        return check_reference(x[2:4], x[4:6], x[6:8], x[8:10], limits)

    def valve_currents(x: tuple[Any, ...]) -> str | None:
        if -i <= x[2] <= i and -i <= x[3] <= i:
            return None
        return check_currents(x[2:4], limits)

    def odometry(x: tuple[Any, ...]) -> str | None:
        # values: stamp, position (3), orientation (4), pose covariance (36), linear (3), angular (3), twist covariance
        return check_odometry(x[2:9], x[45:51])

    return {
        "sensor_msgs/msg/JointState": joint_states,
        "nav_msgs/msg/Odometry": odometry,
        "geometry_msgs/msg/WrenchStamped": foot_wrench,
        "sap_leg_interfaces/msg/ActuatorState": actuator_state,
        "sap_leg_interfaces/msg/LegState": leg_state,
        "sap_leg_interfaces/msg/TorqueCommand": torque_command,
        "sap_leg_interfaces/msg/Reference": reference,
        "sap_leg_interfaces/msg/ValveCurrents": valve_currents,
    }
