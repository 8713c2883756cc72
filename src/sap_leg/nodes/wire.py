"""The graph's messages as bytes: fixed-layout CDR encoders and decoders (no ROS import).

Every message the 1 kHz path carries has a layout fixed by the graph's conventions (two joints named
``hip`` and ``knee``, the platform frame, fixed-size arrays), so its serialized form (CDR, little-endian,
the encapsulation ROS 2 uses; doubles 8-aligned from the start of the payload) is one ``struct``
layout: encoding is one ``pack`` of the values into bytes that ``Publisher.publish`` sends as they are,
decoding one ``unpack_from`` plus a check that the lengths and constant strings are ours. A message of
another layout (a foreign publisher's JointState with three joints, a big-endian writer) does not
decode here (``decode`` returns None): the node then deserializes it with rclpy and its checks judge it.

Each layout's ``values`` are the message's variable fields in order, flat: the stamp as (sec, nanosec)
first, then numbers and flags (see :data:`LAYOUTS`). The tests hold every field against rclpy's own
serializer both ways.
"""

from __future__ import annotations

import operator
import struct
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from sap_leg.core.signals import GroundEstimate, ParameterEstimate, Reference, SensorSample

__all__ = [
    "JOINT_NAMES",
    "LAYOUTS",
    "PLATFORM_FRAME",
    "FixedLayout",
    "actuator_sample",
    "encode_leg_state",
    "leg_state_sample",
    "TfLayout",
    "encode_clock",
    "encode_odometry",
    "odometry_of",
    "encode_ground_estimate",
    "encode_parameter_estimate",
    "encode_reference",
    "encode_sample",
    "encode_torque_command",
    "encode_valve_currents",
    "reference_of",
    "stamp_ns",
    "stamp_of",
    "tick_of_bytes",
]

JOINT_NAMES = ("hip", "knee")
"""The leg's joints, in the order of every joint vector (joint_states ``name``)."""
PLATFORM_FRAME = "sap_leg_platform"
"""The frame of foot_wrench: the platform frame H at the hip (x forward, y up)."""
ODOM_FRAME, BASE_FRAME = "odom", "base_link"
"""The robot's odometry: the trunk (base_link) in the world at the belt (odom), REP 105
(sap_leg.core.robot_description names them the same)."""

_ENCAPSULATION = b"\x00\x01\x00\x00"  # CDR, little-endian, no options
_STAMP = struct.Struct("<iI")
_NS = 1_000_000_000


class FixedLayout:
    """One message type's CDR layout, built field by field with CDR's alignment rules.

    Args:
        type_name: ROS type, ``pkg/msg/Name``.
        fields: ``(kind, argument)`` in declaration order: ``("header", frame_id)``, ``("time", None)``,
            ``("f64", n)`` (n doubles: scalars or a fixed array), ``("f64seq", n)`` (a sequence that
            always holds n doubles), ``("strseq", names)``, ``("bool", n)``, ``("u8", 1)``, ``("u32", 1)``.
        names: the name of each value (for messages and tests), as many as the layout has values.
    """

    def __init__(self, type_name: str, fields: Sequence[tuple[str, Any]], names: Sequence[str]) -> None:
        self.type_name = type_name
        self._fmt = ["<4s"]
        self._pos = 0  # offset in the payload, after the 4-byte encapsulation
        self._template: list[Any] = [_ENCAPSULATION]
        self._variable: list[int] = []
        for kind, arg in fields:
            getattr(self, f"_add_{kind}")(arg)
        self.struct = struct.Struct("".join(self._fmt))
        self.size = self.struct.size
        self.names = tuple(names)
        if len(self.names) != len(self._variable):
            raise ValueError(f"{type_name}: {len(self.names)} names for {len(self._variable)} values")
        variable = set(self._variable)
        constant = [i for i in range(1, len(self._template)) if i not in variable]  # the encapsulation is checked apart
        self._constants = tuple(self._template[i] for i in constant)
        self._get_constants = _tuple_getter(constant)
        self._get_values = _tuple_getter(self._variable)

    # --- building ------------------------------------------------------------------------------
    def _align(self, size: int) -> None:
        pad = -self._pos % size
        if pad:
            self._fmt.append(f"{pad}x")
            self._pos += pad

    def _item(self, code: str, size: int, constant: Any = None, variable: bool = True) -> None:
        self._align(min(size, 8))
        self._fmt.append(code)
        self._pos += size
        if variable:
            self._variable.append(len(self._template))
        self._template.append(constant)

    def _add_string(self, text: str) -> None:
        raw = text.encode() + b"\x00"
        self._item("I", 4, len(raw), variable=False)
        self._fmt.append(f"{len(raw)}s")
        self._pos += len(raw)
        self._template.append(raw)

    def _add_time(self, _: None) -> None:
        self._item("i", 4)
        self._item("I", 4)

    def _add_header(self, frame_id: str) -> None:
        self._add_time(None)
        self._add_string(frame_id)

    def _add_f64(self, n: int) -> None:
        for _ in range(n):
            self._item("d", 8)

    def _add_f64seq(self, n: int) -> None:
        self._item("I", 4, n, variable=False)
        self._add_f64(n)

    def _add_strseq(self, names: Sequence[str]) -> None:
        self._item("I", 4, len(names), variable=False)
        for name in names:
            self._add_string(name)

    def _add_bool(self, n: int) -> None:
        for _ in range(n):
            self._item("?", 1)

    def _add_u8(self, _: int) -> None:
        self._item("B", 1)

    def _add_u32(self, _: int) -> None:
        self._item("I", 4)

    def _add_transforms(self, pairs: Sequence[tuple[str, str]]) -> None:
        # tf2_msgs/TFMessage: a sequence of geometry_msgs/TransformStamped (header with the parent's frame,
        # child_frame_id, translation x y z, rotation x y z w)
        self._item("I", 4, len(pairs), variable=False)
        for parent, child in pairs:
            self._add_header(parent)
            self._add_string(child)
            self._add_f64(7)

    # --- use -----------------------------------------------------------------------------------
    def encode(self, *values: Any) -> bytes:
        """The serialized message of ``values`` (as many as :attr:`names`), ready for ``publish``."""
        items = list(self._template)
        for index, value in zip(self._variable, values, strict=True):
            items[index] = value
        return self.struct.pack(*items)

    def decode(self, data: bytes) -> tuple[Any, ...] | None:
        """The values of a serialized message of this layout, or None when it has another layout."""
        if len(data) < self.size or data[:2] != b"\x00\x01":
            return None
        items = self.struct.unpack_from(data)
        if self._get_constants(items) != self._constants:
            return None
        return self._get_values(items)


def _tuple_getter(indices: Sequence[int]) -> Any:
    """items -> tuple of the items at ``indices`` (operator.itemgetter gives a bare item for one index)."""
    if len(indices) == 1:
        (only,) = indices
        return lambda items: (items[only],)
    if not indices:
        return lambda items: ()
    return operator.itemgetter(*indices)


def stamp_ns(data: bytes) -> int:
    """The header stamp (ns) of a serialized stamped message: CDR bytes 4..12, little-endian."""
    sec, nanosec = _STAMP.unpack_from(data, 4)
    return sec * _NS + nanosec


def tick_of_ns(ns: int, tick_ns: int) -> int:
    """The tick a stamp of ``ns`` nanoseconds belongs to (the nearest)."""
    return (ns + tick_ns // 2) // tick_ns


def tick_of_bytes(data: bytes, tick_ns: int) -> int:
    """The tick of a serialized stamped message (nearest tick of its stamp)."""
    return tick_of_ns(stamp_ns(data), tick_ns)


_HEADER = ("sec", "nanosec")

LAYOUTS: dict[str, FixedLayout] = {
    layout.type_name: layout
    for layout in (
        FixedLayout(
            "sensor_msgs/msg/JointState",
            [("header", ""), ("strseq", JOINT_NAMES), ("f64seq", 2), ("f64seq", 2), ("f64seq", 2)],
            (*_HEADER, "position0", "position1", "velocity0", "velocity1", "effort0", "effort1"),
        ),
        FixedLayout(
            "geometry_msgs/msg/WrenchStamped",
            [("header", PLATFORM_FRAME), ("f64", 3), ("f64", 3)],
            (*_HEADER, "force.x", "force.y", "force.z", "torque.x", "torque.y", "torque.z"),
        ),
        FixedLayout(
            "sap_leg_interfaces/msg/ActuatorState",
            [("header", ""), ("f64", 2), ("f64", 2), ("f64", 2)],
            (*_HEADER, "pressure0", "pressure1", "torque0", "torque1", "velocity0", "velocity1"),
        ),
        FixedLayout(
            "sap_leg_interfaces/msg/LegState",
            [("header", ""), ("f64", 2), ("f64", 2), ("f64", 2), ("f64", 2)],
            (
                *_HEADER,
                "position0",
                "position1",
                "velocity0",
                "velocity1",
                "effort0",
                "effort1",
                "force0",
                "force1",
            ),
        ),
        FixedLayout(
            "sap_leg_interfaces/msg/Contact",
            [("header", ""), ("bool", 2), ("f64", 1)],
            (*_HEADER, "in_contact", "slipping", "belt_position"),
        ),
        FixedLayout(
            "sap_leg_interfaces/msg/ValveCurrents",
            [("header", ""), ("f64", 2), ("bool", 2)],
            (*_HEADER, "current0", "current1", "saturated0", "saturated1"),
        ),
        FixedLayout(
            "sap_leg_interfaces/msg/TorqueCommand",
            [("header", ""), ("f64", 2)],
            (*_HEADER, "torque0", "torque1"),
        ),
        FixedLayout(
            "sap_leg_interfaces/msg/Reference",
            [("header", ""), ("f64", 8), ("u8", 1), ("u32", 1), ("f64", 1)],
            (
                *_HEADER,
                "position0",
                "position1",
                "velocity0",
                "velocity1",
                "acceleration0",
                "acceleration1",
                "force0",
                "force1",
                "phase",
                "step_index",
                "phase_start",
            ),
        ),
        FixedLayout(
            "sap_leg_interfaces/msg/GroundEstimate",
            [("header", ""), ("f64", 4), ("bool", 1)],
            (*_HEADER, "stiffness", "height", "force_prediction", "prediction_error", "active"),
        ),
        FixedLayout(
            "sap_leg_interfaces/msg/ParameterEstimate",
            [("header", ""), ("f64", 4), ("f64", 2)],
            (*_HEADER, "theta_hat0", "theta_hat1", "theta_hat2", "theta_hat3", "impedance_error0", "impedance_error1"),
        ),
        FixedLayout(
            "sap_leg_interfaces/msg/BodySupport",
            [("header", ""), ("bool", 4), ("bool", 4)],
            (*_HEADER, *(f"carrying{i}" for i in range(4)), *(f"holding{i}" for i in range(4))),
        ),
        FixedLayout("rosgraph_msgs/msg/Clock", [("time", None)], _HEADER),
        FixedLayout(
            "nav_msgs/msg/Odometry",
            [("header", ODOM_FRAME), ("string", BASE_FRAME), ("f64", 7), ("f64", 36), ("f64", 6), ("f64", 36)],
            (
                *_HEADER,
                *(f"pose.pose.position.{a}" for a in "xyz"),
                *(f"pose.pose.orientation.{a}" for a in "xyzw"),
                *(f"pose.covariance{i}" for i in range(36)),
                *(f"twist.twist.linear.{a}" for a in "xyz"),
                *(f"twist.twist.angular.{a}" for a in "xyz"),
                *(f"twist.covariance{i}" for i in range(36)),
            ),
        ),
    )
}
"""ROS type -> its fixed layout, for every message of the graph but /diagnostics, /tf (:class:`TfLayout`, one
per set of frames) and /robot_description (one string, published once)."""


# --- the graph's signals (sap_leg.core.signals) <-> bytes ------------------------------------------
JOINT_STATE = LAYOUTS["sensor_msgs/msg/JointState"]
WRENCH = LAYOUTS["geometry_msgs/msg/WrenchStamped"]
ACTUATOR_STATE = LAYOUTS["sap_leg_interfaces/msg/ActuatorState"]
LEG_STATE = LAYOUTS["sap_leg_interfaces/msg/LegState"]
CONTACT = LAYOUTS["sap_leg_interfaces/msg/Contact"]
VALVE_CURRENTS = LAYOUTS["sap_leg_interfaces/msg/ValveCurrents"]
TORQUE_COMMAND = LAYOUTS["sap_leg_interfaces/msg/TorqueCommand"]
REFERENCE = LAYOUTS["sap_leg_interfaces/msg/Reference"]
GROUND_ESTIMATE = LAYOUTS["sap_leg_interfaces/msg/GroundEstimate"]
PARAMETER_ESTIMATE = LAYOUTS["sap_leg_interfaces/msg/ParameterEstimate"]
BODY_SUPPORT = LAYOUTS["sap_leg_interfaces/msg/BodySupport"]
CLOCK = LAYOUTS["rosgraph_msgs/msg/Clock"]
ODOMETRY = LAYOUTS["nav_msgs/msg/Odometry"]
_NO_COVARIANCE = (0.0,) * 36


def stamp_of(tick: int, tick_ns: int) -> tuple[int, int]:
    """(sec, nanosec) of a tick's graph time."""
    return divmod(tick * tick_ns, _NS)


def encode_sample(sample: SensorSample, tick_ns: int) -> tuple[bytes, bytes, bytes, bytes]:
    """The plant's four messages of every tick: joint_states, foot_wrench, actuator_state, contact."""
    sec, nsec = stamp_of(sample.tick, tick_ns)
    q, qd, tau, z, f = (
        v.tolist() for v in (sample.q_rad, sample.qd_rad_s, sample.tau_n_m, sample.pressure_pa, sample.wrench_raw_n)
    )
    return (
        JOINT_STATE.encode(sec, nsec, *q, *qd, *tau),
        WRENCH.encode(sec, nsec, f[0], f[1], 0.0, 0.0, 0.0, 0.0),
        ACTUATOR_STATE.encode(sec, nsec, *z, *tau, *qd),
        CONTACT.encode(sec, nsec, sample.in_contact, sample.slipping, sample.belt_position_m),
    )


def encode_leg_state(sample: SensorSample, tick_ns: int) -> bytes:
    """The plant's leg_state of a control tick: the joints of its joint_states and the force of its foot_wrench."""
    sec, nsec = stamp_of(sample.tick, tick_ns)
    q, qd, tau, f = (v.tolist() for v in (sample.q_rad, sample.qd_rad_s, sample.tau_n_m, sample.wrench_raw_n))
    return LEG_STATE.encode(sec, nsec, *q, *qd, *tau, *f)


def leg_state_sample(tick: int, values: Sequence[Any]) -> SensorSample:
    """A SensorSample from decoded leg_state values (what the controller and the coordinator see of a control
    tick; the pressures and the ground truth, which they do not read, zero)."""
    return SensorSample(
        tick=tick,
        q_rad=np.array(values[2:4]),
        qd_rad_s=np.array(values[4:6]),
        tau_n_m=np.array(values[6:8]),
        pressure_pa=np.zeros(2),
        wrench_raw_n=np.array(values[8:10]),
        in_contact=False,
        slipping=False,
        belt_position_m=0.0,
    )


def actuator_sample(tick: int, values: Sequence[Any]) -> SensorSample:
    """A SensorSample from decoded actuator_state values (what the valve loop sees of a tick: pressures,
    torques, joint velocities; the joint angles, force and ground truth, which it does not read, zero)."""
    return SensorSample(
        tick=tick,
        q_rad=np.zeros(2),
        qd_rad_s=np.array(values[6:8]),
        tau_n_m=np.array(values[4:6]),
        pressure_pa=np.array(values[2:4]),
        wrench_raw_n=np.zeros(2),
        in_contact=False,
        slipping=False,
        belt_position_m=0.0,
    )


def encode_reference(ref: Reference, tick_ns: int) -> bytes:
    """reference of a control tick."""
    return REFERENCE.encode(
        *stamp_of(ref.tick, tick_ns),
        *ref.x_d_m.tolist(),
        *ref.xd_d_m_s.tolist(),
        *ref.xdd_d_m_s2.tolist(),
        *ref.f_d_n.tolist(),
        ref.phase,
        ref.step_index,
        ref.phase_start_s,
    )


def reference_of(tick: int, values: Sequence[Any]) -> Reference:
    """A Reference from decoded reference values."""
    return Reference(
        tick=tick,
        x_d_m=np.array(values[2:4]),
        xd_d_m_s=np.array(values[4:6]),
        xdd_d_m_s2=np.array(values[6:8]),
        f_d_n=np.array(values[8:10]),
        phase=int(values[10]),
        step_index=int(values[11]),
        phase_start_s=float(values[12]),
    )


def encode_ground_estimate(est: GroundEstimate, tick_ns: int) -> bytes:
    """ground_estimate of a control tick."""
    return GROUND_ESTIMATE.encode(
        *stamp_of(est.tick, tick_ns),
        est.stiffness_hat_n_per_m,
        est.height_hat_m,
        est.force_hat_n,
        est.prediction_error_n,
        est.active,
    )


def encode_body_support(tick: int, carrying: Iterable[Any], holding: Iterable[Any], tick_ns: int) -> bytes:
    """body/support of a control tick: each leg's flags (lf, rf, lh, rh)."""
    return BODY_SUPPORT.encode(*stamp_of(tick, tick_ns), *(bool(c) for c in carrying), *(bool(h) for h in holding))


def encode_torque_command(tick: int, tau_d: Sequence[float], tick_ns: int) -> bytes:
    """torque_command of a control tick (N m)."""
    return TORQUE_COMMAND.encode(*stamp_of(tick, tick_ns), float(tau_d[0]), float(tau_d[1]))


def encode_parameter_estimate(est: ParameterEstimate, tick_ns: int) -> bytes:
    """parameter_estimate of a control tick."""
    return PARAMETER_ESTIMATE.encode(*stamp_of(est.tick, tick_ns), *est.theta_hat.tolist(), *est.s_m_s.tolist())


def encode_valve_currents(tick: int, current_a: Sequence[float], saturated: Sequence[bool], tick_ns: int) -> bytes:
    """valve_currents of a tick (A)."""
    return VALVE_CURRENTS.encode(
        *stamp_of(tick, tick_ns), float(current_a[0]), float(current_a[1]), bool(saturated[0]), bool(saturated[1])
    )


def encode_odometry(tick: int, odometry: Sequence[float], tick_ns: int) -> bytes:
    """body/odometry of one tick from (z, orientation y, w, linear x, z, angular y) (sap_leg.core.plant_quadruped
    .odometry_of_body): x and y of the position, orientation x and z, linear y, angular x and z are 0 (the
    trunk slides in height and turns in pitch); no covariance given (zeros: unknown, as nav_msgs reads it)."""
    z, qy, qw, vx, vz, wy = odometry
    sec, nsec = stamp_of(tick, tick_ns)
    return ODOMETRY.encode(
        sec, nsec, 0.0, 0.0, z, 0.0, qy, 0.0, qw, *_NO_COVARIANCE, vx, 0.0, vz, 0.0, wy, 0.0, *_NO_COVARIANCE
    )


def odometry_of(values: Sequence[Any]) -> tuple[float, float, float, float, float, float]:
    """(z, orientation y, w, linear x, z, angular y) of decoded body/odometry values (:func:`encode_odometry`)."""
    pose, twist = values[2:9], values[45:51]
    return pose[2], pose[4], pose[6], twist[0], twist[2], twist[4]


def encode_clock(tick: int, tick_ns: int) -> bytes:
    """/clock at a tick's graph time."""
    return CLOCK.encode(*stamp_of(tick, tick_ns))


class TfLayout:
    """tf2_msgs/TFMessage of a fixed set of frames (``pairs``: (parent, child) of each transform, in order):
    ``encode(tick, transforms, tick_ns)`` with each transform's translation (m) and rotation (x, y, z, w),
    all stamped with the tick's graph time."""

    def __init__(self, pairs: Sequence[tuple[str, str]]) -> None:
        self.pairs = tuple(pairs)
        fields = ("sec", "nanosec", "x", "y", "z", "qx", "qy", "qz", "qw")
        self.layout = FixedLayout(
            "tf2_msgs/msg/TFMessage",
            [("transforms", self.pairs)],
            [f"{child}.{field}" for _, child in self.pairs for field in fields],
        )

    def encode(self, tick: int, transforms: Sequence[Any], tick_ns: int) -> bytes:
        """The /tf message of ``transforms`` (sap_leg.core.robot_description.Transform, in :attr:`pairs`' order)."""
        sec, nsec = stamp_of(tick, tick_ns)
        values: list[float] = []
        for t in transforms:
            values += (sec, nsec, *t.translation_m, *t.rotation)
        return self.layout.encode(*values)
