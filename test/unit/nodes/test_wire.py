"""The fixed-layout CDR codecs of the 1 kHz path against rclpy's own serializer, both ways, every field."""

from __future__ import annotations

import math
import re
import struct

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message

from sap_leg.core.signals import GroundEstimate, ParameterEstimate, Reference, SensorSample
from sap_leg.nodes import wire
from sap_leg.core.wiring import ROBOT_TOPICS
from sap_leg.nodes.topics import TOPICS

TICK_NS = 1_000_000


def _message_class(type_name: str):
    import importlib

    package, _, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), name)


def _place(msg, name: str):
    """A layout value's place in the message object: (object, attribute, index or None). ``sec`` ->
    header.stamp.sec, ``position1`` -> position[1], ``force.x`` -> wrench.force.x, ``pose.pose.position.z``
    and ``pose.covariance35`` as the path says."""
    if name in ("sec", "nanosec"):
        return (msg.clock if hasattr(msg, "clock") else msg.header.stamp), name, None
    *path, last = name.split(".")
    obj = msg.wrench if path and path[0] in ("force", "torque") else msg
    for part in path:
        obj = getattr(obj, part)
    match = re.fullmatch(r"([a-z_]*?)(\d+)", last)
    if match and not hasattr(obj, last):
        return obj, match[1], int(match[2])
    return obj, last, None


def _field(msg, name: str):
    obj, attr, index = _place(msg, name)
    return getattr(obj, attr) if index is None else getattr(obj, attr)[index]


def _same(got, value) -> bool:
    """Equal, and for floats with the same sign bit (-0.0 travels as -0.0)."""
    if isinstance(value, float):
        return got == value and math.copysign(1.0, got) == math.copysign(1.0, value)
    return got == value


def _values(layout: wire.FixedLayout, rng: np.random.Generator) -> list:
    """Values of every kind the layout holds, with awkward floats (subnormal, -0.0, large)."""
    awkward = [5e-324, -0.0, 1.0e300, -123.456e-7, math.pi]
    out: list = []
    for i, name in enumerate(layout.names):
        if name == "sec":
            out.append(int(rng.integers(0, 2**31 - 1)))
        elif name in ("nanosec", "step_index"):
            out.append(int(rng.integers(0, 999_999_999)))
        elif name == "phase":
            out.append(int(rng.integers(0, 255)))
        elif name.startswith(("in_contact", "slipping", "saturated", "active", "carrying", "holding")):
            out.append(bool(rng.integers(0, 2)))
        else:
            out.append(awkward[i % len(awkward)] if i % 3 == 0 else float(rng.normal(scale=100.0)))
    return out


def _set(msg, name: str, value) -> None:
    obj, attr, index = _place(msg, name)
    if index is None:
        setattr(obj, attr, value)
        return
    current = getattr(obj, attr)
    seq = list(current) if len(current) else []
    seq.extend([0.0] * (index + 1 - len(seq)))
    seq[index] = value
    kind = type(current)
    setattr(obj, attr, np.array(seq, dtype=bool if isinstance(value, bool) else float) if kind is np.ndarray else seq)


_FRAMES = {"geometry_msgs/msg/WrenchStamped": wire.PLATFORM_FRAME, "nav_msgs/msg/Odometry": wire.ODOM_FRAME}


@pytest.mark.parametrize("type_name", sorted(wire.LAYOUTS))
def test_encode_gives_what_rclpy_reads_back_field_by_field(type_name: str) -> None:
    layout = wire.LAYOUTS[type_name]
    rng = np.random.default_rng(len(type_name))
    for _ in range(20):
        values = _values(layout, rng)
        data = layout.encode(*values)
        assert len(data) == layout.size
        msg = deserialize_message(data, _message_class(type_name))
        for name, value in zip(layout.names, values):
            assert _same(_field(msg, name), value), name
        if hasattr(msg, "header"):
            assert msg.header.frame_id == _FRAMES.get(type_name, "")
        if type_name.endswith("Odometry"):
            assert msg.child_frame_id == wire.BASE_FRAME
        if type_name.endswith("JointState"):
            assert list(msg.name) == list(wire.JOINT_NAMES)


@pytest.mark.parametrize("type_name", sorted(wire.LAYOUTS))
def test_decode_reads_what_rclpy_serializes_field_by_field(type_name: str) -> None:
    layout = wire.LAYOUTS[type_name]
    rng = np.random.default_rng(7 + len(type_name))
    cls = _message_class(type_name)
    for _ in range(20):
        msg = cls()
        if hasattr(msg, "header"):
            msg.header.frame_id = _FRAMES.get(type_name, "")
        if type_name.endswith("Odometry"):
            msg.child_frame_id = wire.BASE_FRAME
        if type_name.endswith("JointState"):
            msg.name = list(wire.JOINT_NAMES)
        values = _values(layout, rng)
        for name, value in zip(layout.names, values):
            _set(msg, name, value)
        data = serialize_message(msg)
        assert wire.stamp_ns(data) == values[0] * 1_000_000_000 + values[1]
        decoded = layout.decode(data)
        assert decoded is not None
        for name, got, value in zip(layout.names, decoded, values):
            assert _same(got, value), name


def test_every_topic_of_the_graph_has_a_layout() -> None:
    """The data path's topics; the picture's (/tf: TfLayout, /robot_description: one string at start) apart."""
    for table in (TOPICS, ROBOT_TOPICS):
        assert {spec.type_name for spec in table if not spec.picture} <= set(wire.LAYOUTS)
        assert {spec.name for spec in table if spec.picture} == {"/tf", "/robot_description"}


def test_tf_layout_is_rclpys_tfmessage_every_field() -> None:
    from sap_leg.core.config import load_scenario
    from sap_leg.core.robot_description import leg_transforms, tf_pairs
    from tf2_msgs.msg import TFMessage

    layout = wire.TfLayout(tf_pairs())
    transforms = leg_transforms(load_scenario("stage12").plant, -1.234, 1.567)
    data = layout.encode(4321, transforms, TICK_NS)
    msg = deserialize_message(data, TFMessage)
    assert len(msg.transforms) == len(transforms) == 5
    for got, t in zip(msg.transforms, transforms):
        assert (got.header.stamp.sec, got.header.stamp.nanosec) == (4, 321_000_000)
        assert (got.header.frame_id, got.child_frame_id) == (t.parent, t.child)
        v, r = got.transform.translation, got.transform.rotation
        assert (v.x, v.y, v.z) == t.translation_m and (r.x, r.y, r.z, r.w) == t.rotation
    assert len(serialize_message(msg)) == len(data)  # the same layout (Fast CDR leaves padding bytes unset)


@pytest.mark.parametrize(
    ("change", "why"),
    [
        (lambda m: setattr(m, "name", ["hip", "knee", "ankle"]), "a third name"),
        (lambda m: setattr(m, "name", ["knee", "hip"]), "other joint names"),
        (lambda m: setattr(m.header, "frame_id", "base"), "a frame_id"),
        (lambda m: setattr(m, "position", [0.1]), "a short array"),
    ],
    ids=["three_joints", "other_names", "frame_id", "short_array"],
)
def test_a_joint_state_of_another_layout_does_not_decode(change, why: str) -> None:
    from sensor_msgs.msg import JointState

    msg = JointState()
    msg.name = list(wire.JOINT_NAMES)
    msg.position, msg.velocity, msg.effort = [0.1, 0.2], [0.0, 0.0], [0.0, 0.0]
    assert wire.JOINT_STATE.decode(serialize_message(msg)) is not None
    change(msg)
    assert wire.JOINT_STATE.decode(serialize_message(msg)) is None, why


def test_big_endian_or_truncated_bytes_do_not_decode() -> None:
    data = wire.encode_torque_command(3, [1.0, 2.0], TICK_NS)
    assert wire.TORQUE_COMMAND.decode(data) is not None
    assert wire.TORQUE_COMMAND.decode(b"\x00\x00" + data[2:]) is None  # CDR big-endian
    assert wire.TORQUE_COMMAND.decode(data[:-1]) is None


def test_a_layout_needs_a_name_per_value() -> None:
    with pytest.raises(ValueError, match="2 names for 3 values"):
        wire.FixedLayout("x/msg/Y", [("time", None), ("f64", 1)], ("sec", "nanosec"))


def test_signals_round_trip_through_bytes_exactly() -> None:
    sample = SensorSample(
        tick=4321,
        q_rad=np.array([-2.4812345678901234, 1.5771]),
        qd_rad_s=np.array([0.1, -0.2]),
        tau_n_m=np.array([1.25, -3.5]),
        pressure_pa=np.array([39808.9, -111464.9]),
        wrench_raw_n=np.array([-2.1, 37.26731]),
        in_contact=True,
        slipping=False,
        belt_position_m=-0.4321,
    )
    js, fw, act, contact = wire.encode_sample(sample, TICK_NS)
    assert wire.JOINT_STATE.decode(js)[2:] == (*sample.q_rad, *sample.qd_rad_s, *sample.tau_n_m)
    assert wire.WRENCH.decode(fw)[2:4] == tuple(sample.wrench_raw_n)
    leg = wire.encode_leg_state(sample, TICK_NS)
    controls = wire.leg_state_sample(wire.tick_of_bytes(leg, TICK_NS), wire.LEG_STATE.decode(leg))
    valves = wire.actuator_sample(wire.tick_of_bytes(act, TICK_NS), wire.ACTUATOR_STATE.decode(act))
    assert controls.tick == valves.tick == 4321
    for name in ("q_rad", "qd_rad_s", "tau_n_m", "wrench_raw_n"):  # what the control blocks read
        np.testing.assert_array_equal(getattr(controls, name), getattr(sample, name), err_msg=name)
    for name in ("qd_rad_s", "tau_n_m", "pressure_pa"):  # what the valve loop reads
        np.testing.assert_array_equal(getattr(valves, name), getattr(sample, name), err_msg=name)
    assert wire.CONTACT.decode(contact)[2:] == (True, False, -0.4321)
    ref = Reference(
        tick=3003,
        x_d_m=np.array([0.05, -0.4801]),
        xd_d_m_s=np.array([-0.1, 1e-4]),
        xdd_d_m_s2=np.array([0.0, -3e-3]),
        f_d_n=np.array([0.1, 5.0]),
        phase=2,
        step_index=7,
        phase_start_s=7.0,
    )
    ref_back = wire.reference_of(3003, wire.REFERENCE.decode(wire.encode_reference(ref, TICK_NS)))
    assert (ref_back.phase, ref_back.step_index, ref_back.phase_start_s) == (2, 7, 7.0)
    for name in ("x_d_m", "xd_d_m_s", "xdd_d_m_s2", "f_d_n"):
        np.testing.assert_array_equal(getattr(ref_back, name), getattr(ref, name))
    ground = GroundEstimate(
        tick=9,
        stiffness_hat_n_per_m=33590.4,
        height_hat_m=-0.47998,
        force_hat_n=12.5,
        prediction_error_n=-0.25,
        active=True,
    )
    assert wire.GROUND_ESTIMATE.decode(wire.encode_ground_estimate(ground, TICK_NS))[2:] == (
        33590.4,
        -0.47998,
        12.5,
        -0.25,
        True,
    )
    est = ParameterEstimate(tick=6, theta_hat=np.array([0.001, 1.2, 0.007, 0.92]), s_m_s=np.array([1e-3, -2e-3]))
    assert wire.PARAMETER_ESTIMATE.decode(wire.encode_parameter_estimate(est, TICK_NS))[2:] == (
        0.001,
        1.2,
        0.007,
        0.92,
        1e-3,
        -2e-3,
    )
    assert wire.VALVE_CURRENTS.decode(wire.encode_valve_currents(11, [0.02, -0.0031], [True, False], TICK_NS))[2:] == (
        0.02,
        -0.0031,
        True,
        False,
    )
    assert struct.unpack_from("<iI", wire.encode_clock(8001, TICK_NS), 4) == (8, 1_000_000)


@pytest.mark.parametrize("tick", [0, 1, 999, 1000, 8000, 123_456_789])
def test_tick_of_bytes_inverts_the_stamp_of_a_tick(tick: int) -> None:
    assert wire.tick_of_bytes(wire.encode_torque_command(tick, [0.0, 0.0], TICK_NS), TICK_NS) == tick


def test_the_built_tf2_msgs_has_the_upstream_type_hash() -> None:
    """msg_schemas/tf2_msgs is built from Jazzy's TFMessage.msg unchanged: its RIHS01 hash (the one rmw
    advertises and matches on) is rosbags' own Jazzy store's, computed from the upstream definitions."""
    import json
    import sys
    from pathlib import Path

    from rosbags.typesys import Stores, get_typestore

    description = Path(sys.prefix) / "share" / "tf2_msgs" / "msg" / "TFMessage.json"  # installed into the venv
    hashes = {h["type_name"]: h["hash_string"] for h in json.loads(description.read_text())["type_hashes"]}
    upstream = get_typestore(Stores.ROS2_JAZZY).hash_rihs01("tf2_msgs/msg/TFMessage")
    assert hashes["tf2_msgs/msg/TFMessage"] == upstream


def test_odometry_carries_the_trunks_state_and_nothing_else() -> None:
    """body/odometry from the core's odometry tuple: the trunk's height, pitch quaternion and twist where
    nav_msgs puts them, every other pose and twist value 0, and back."""
    odometry = (0.5123, -0.0321, 0.99948, 0.0042, -0.131, 0.27)
    msg = deserialize_message(wire.encode_odometry(1234, odometry, TICK_NS), _message_class("nav_msgs/msg/Odometry"))
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (1, 234_000_000)
    p, q, v, w = msg.pose.pose.position, msg.pose.pose.orientation, msg.twist.twist.linear, msg.twist.twist.angular
    assert (p.x, p.y, p.z, q.x, q.y, q.z, q.w) == (0.0, 0.0, 0.5123, 0.0, -0.0321, 0.0, 0.99948)
    assert (v.x, v.y, v.z, w.x, w.y, w.z) == (0.0042, 0.0, -0.131, 0.0, 0.27, 0.0)
    assert not np.any(msg.pose.covariance) and not np.any(msg.twist.covariance)
    assert wire.odometry_of(wire.ODOMETRY.decode(serialize_message(msg))) == odometry
