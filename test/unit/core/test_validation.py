"""Input checks (sap_leg.core.validation) and the realtime watchdog (sap_leg.core.watchdog)."""

from __future__ import annotations

import math
import re

import pytest

from sap_leg.core.config import load_scenario
from sap_leg.core.validation import (
    check_actuator_state,
    check_currents,
    check_joint_state,
    check_reference,
    check_torque_command,
    check_wrench,
)
from sap_leg.core.watchdog import Watchdog

LIMITS = load_scenario("stage12").safety
GOOD_Q = [-2.3, 1.4]


def test_values_of_a_normal_run_pass_every_check() -> None:
    assert check_joint_state(GOOD_Q, [0.5, -0.7], [-3.6, 1.6], LIMITS) is None
    assert check_wrench([3.0, 45.0, 0.0], [0.0, 0.0, 0.0], LIMITS) is None
    assert check_actuator_state([-1.1e5, 5.2e4], [-3.6, 1.6], LIMITS) is None
    assert check_torque_command([-3.6, -7.2], LIMITS) is None
    assert check_currents([-0.02, 0.02], LIMITS) is None
    assert check_reference([-0.05, -0.48], [-0.1, 0.0], [0.0, 9.0], [4.0, 45.0], LIMITS) is None


@pytest.mark.parametrize(
    ("q", "qd", "tau", "reason"),
    [
        ([math.nan, 1.4], [0.0, 0.0], [0.0, 0.0], r"position\[0\] = nan is not finite"),
        (GOOD_Q, [0.0, math.inf], [0.0, 0.0], r"velocity\[1\] = inf is not finite"),
        (GOOD_Q, [0.0, 0.0], [-math.inf, 0.0], r"effort\[0\] = -inf is not finite"),
        (
            [-2.3, 3.5],
            [0.0, 0.0],
            [0.0, 0.0],
            r"position\[1\] = 3.5 rad is outside the joint range \[-3.14159, 3.14159\] rad",
        ),
        ([0.2, 1.4], [0.0, 0.0], [0.0, 0.0], r"position\[0\] = 0.2 rad is outside the joint range \[-3.14159, 0\] rad"),
        (GOOD_Q, [150.0, 0.0], [0.0, 0.0], r"velocity\[0\] = 150 rad/s is beyond \+-100 rad/s"),
        (GOOD_Q, [0.0, 0.0], [0.0, 80.0], r"effort\[1\] = 80 N m is beyond \+-50 N m"),
        ([-2.3], [0.0, 0.0], [0.0, 0.0], r"position has 1 values, expected 2"),
    ],
    ids=["nan_q", "inf_qd", "inf_tau", "knee_past_range", "hip_past_range", "too_fast", "impossible_torque", "short"],
)
def test_joint_state_rejections(q, qd, tau, reason: str) -> None:
    problem = check_joint_state(q, qd, tau, LIMITS)
    assert problem is not None
    assert re.search(reason, problem), problem


@pytest.mark.parametrize(
    ("check", "args", "reason"),
    [
        (
            check_wrench,
            ([0.0, 2.0e6, 0.0], [0.0, 0.0, 0.0]),
            r"\|force\| = 2e\+06 N is beyond the sensor's range 2000 N",
        ),
        (check_wrench, ([0.0, 10.0, 0.0], [math.nan, 0.0, 0.0]), r"torque\[0\] = nan is not finite"),
        (check_actuator_state, ([2.0e6, 0.0], [0.0, 0.0]), r"pressure\[0\] = 2e\+06 Pa is beyond \+-1e\+06 Pa"),
        (check_torque_command, ([math.nan, 0.0],), r"torque\[0\] = nan is not finite"),
        (check_torque_command, ([0.0, -500.0],), r"torque\[1\] = -500 N m is beyond \+-100 N m"),
        (check_currents, ([0.0, 0.5],), r"current\[1\] = 0.5 A is beyond \+-0.04 A"),
        (check_currents, ([math.inf, 0.0],), r"current\[0\] = inf is not finite"),
        (check_reference, ([0.0, -5.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]), r"position\[1\] = -5 m is beyond \+-1 m"),
        (
            check_reference,
            ([0.0, -0.5], [0.0, 0.0], [0.0, 0.0], [0.0, 1.0e6]),
            r"force\[1\] = 1e\+06 N is beyond \+-2000 N",
        ),
    ],
    ids=[
        "megaNewton_wrench",
        "nan_wrench_torque",
        "impossible_pressure",
        "nan_torque_command",
        "huge_torque_command",
        "current_far_above_limit",
        "inf_current",
        "reference_out_of_reach",
        "reference_force_megaNewton",
    ],
)
def test_other_inputs_rejections(check, args, reason: str) -> None:
    problem = check(*args, LIMITS)
    assert problem is not None and re.search(reason, problem), problem


def test_watchdog_counts_from_arming_then_from_each_arrival() -> None:
    dog = Watchdog({"torque_command": 0.010, "joint_states": 0.010})
    assert dog.check(100.0, {"joint_states": 100.0, "torque_command": None}) == {}  # armed now
    assert dog.check(100.0099, {"joint_states": 100.009, "torque_command": None}) == {}
    stale = dog.check(100.0101, {"joint_states": 100.010, "torque_command": None})
    assert list(stale) == ["torque_command"] and stale["torque_command"] == pytest.approx(0.0101)
    assert dog.trips == 1 and "torque_command 10.1 ms old (limit 10.0 ms)" in dog.describe()
    assert dog.check(100.0102, {"joint_states": 100.010, "torque_command": 100.0102}) == {}  # fresh again
    assert dog.check(100.0201, {"joint_states": 100.020, "torque_command": 100.0102}) == {}
    assert list(dog.check(100.0203, {"joint_states": 100.020, "torque_command": 100.0102})) == ["torque_command"]
    assert dog.trips == 2 and dog.stale_checks == 2


def test_the_nodes_fast_checks_agree_with_the_detailed_ones_on_every_topic() -> None:
    """The nodes judge each decoded message by chained comparisons first (sap_leg.nodes.conversions):
    for values at, inside and beyond every limit, NaN and infinities included, they accept exactly what
    sap_leg.core.validation accepts, and give its reason for what it rejects."""
    import math

    import numpy as np

    from sap_leg.core.config import load_scenario
    from sap_leg.core.validation import (
        check_actuator_state,
        check_currents,
        check_joint_state,
        check_reference,
        check_torque_command,
        check_wrench,
        values_checks,
    )

    limits = load_scenario("stage12").safety
    detailed = {
        "sensor_msgs/msg/JointState": lambda x: check_joint_state(x[2:4], x[4:6], x[6:8], limits),
        "geometry_msgs/msg/WrenchStamped": lambda x: check_wrench(x[2:5], x[5:8], limits),
        "sap_leg_interfaces/msg/ActuatorState": lambda x: check_actuator_state(x[2:4], x[4:6], limits, x[6:8]),
        "sap_leg_interfaces/msg/LegState": lambda x: (
            check_joint_state(x[2:4], x[4:6], x[6:8], limits)
            or check_wrench((x[8], x[9], 0.0), (0.0, 0.0, 0.0), limits)
        ),
        "sap_leg_interfaces/msg/TorqueCommand": lambda x: check_torque_command(x[2:4], limits),
        "sap_leg_interfaces/msg/Reference": lambda x: check_reference(x[2:4], x[4:6], x[6:8], x[8:10], limits),
        "sap_leg_interfaces/msg/ValveCurrents": lambda x: check_currents(x[2:4], limits),
    }
    scale = {
        "sensor_msgs/msg/JointState": [3.2, 3.2, 100, 100, 50, 50],
        "geometry_msgs/msg/WrenchStamped": [2000, 2000, 2000, 1, 1, 1],
        "sap_leg_interfaces/msg/ActuatorState": [1e6, 1e6, 50, 50, 100, 100],
        "sap_leg_interfaces/msg/LegState": [3.2, 3.2, 100, 100, 50, 50, 1500, 1500],
        "sap_leg_interfaces/msg/TorqueCommand": [100, 100],
        "sap_leg_interfaces/msg/Reference": [1, 1, 10, 10, 1000, 1000, 2000, 2000],
        "sap_leg_interfaces/msg/ValveCurrents": [0.04, 0.04],
    }
    fast = values_checks(limits)
    # every type a node reads (the wiring table) has its check
    from sap_leg.core.wiring import LEG_GRAPH, ROBOT_GRAPH

    read = {t.type_name for g in (LEG_GRAPH, ROBOT_GRAPH) for t in g.topics if t.subscribers}
    assert read <= set(fast) and set(scale) | {"nav_msgs/msg/Odometry"} == set(fast)
    rng = np.random.default_rng(3)
    specials = [math.nan, math.inf, -math.inf, 0.0, -0.0]
    for topic, sizes in scale.items():
        judged = {True: 0, False: 0}
        for _ in range(3000):
            values = [float(rng.uniform(-1.05, 1.05) * s) for s in sizes]
            if rng.random() < 0.3:
                values[int(rng.integers(len(values)))] = specials[int(rng.integers(len(specials)))]
            if rng.random() < 0.2:
                j = int(rng.integers(len(values)))
                values[j] = math.copysign(float(sizes[j]), values[j])  # exactly at the limit
            x = (0, 0, *values, 0, 0, 0.0) if topic.endswith("/Reference") else (0, 0, *values)
            want = detailed[topic](x)
            assert fast[topic](x) == want, (topic, x)
            judged[want is None] += 1
        assert judged[True] > 100 and judged[False] > 100, (topic, judged)  # both outcomes were exercised


def _odometry_values(pose: list[float], twist: list[float]) -> tuple:
    """Decoded body/odometry values (sap_leg.nodes.wire's layout): stamp, pose, covariance, twist, covariance."""
    return (0, 0, *pose, *([0.0] * 36), *twist, *([0.0] * 36))


@pytest.mark.parametrize(
    ("pose", "twist", "reason"),
    [
        ([0.0, 0.0, math.nan, 0.0, 0.0, 0.0, 1.0], [0.0] * 6, r"pose\[2\] = nan is not finite"),
        ([0.0, 0.0, 0.5, 0.0, 0.1, 0.0, 1.0], [0.0] * 6, r"orientation is not a unit quaternion: \|q\| = 1.00498756"),
        ([0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 1.0], [0.0, 0.0, 0.0, 0.0, math.inf, 0.0], r"twist\[4\] = inf is not finite"),
        ([0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 0.0], [0.0] * 6, r"\|q\| = 0\b"),
    ],
    ids=["nan_height", "not_unit_quaternion", "inf_pitch_rate", "zero_quaternion"],
)
def test_odometry_rejections(pose: list[float], twist: list[float], reason: str) -> None:
    from sap_leg.core.validation import check_odometry, values_checks

    problem = check_odometry(pose, twist)
    assert problem is not None and re.search(reason, problem), problem
    assert values_checks(LIMITS)["nav_msgs/msg/Odometry"](_odometry_values(pose, twist)) == problem


def test_the_odometry_of_a_pitched_trunk_passes() -> None:
    from sap_leg.core.plant_quadruped import odometry_of_body
    from sap_leg.core.validation import values_checks

    z, qy, qw, vx, vz, wy = odometry_of_body(0.52, 0.3, -0.4, 2.0)
    values = _odometry_values([0.0, 0.0, z, 0.0, qy, 0.0, qw], [vx, 0.0, vz, 0.0, wy, 0.0])
    assert values_checks(LIMITS)["nav_msgs/msg/Odometry"](values) is None
