"""The nodes in process (rclpy, no graph): bad messages rejected and counted, watchdogs driving the
safe states, resuming on fresh inputs. The wall clock of arrivals and watchdogs is a fake one."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from sap_leg.core.config import load_scenario
from sap_leg.core.plant import Plant
from sap_leg.core.valve_loop import ValveLoop
from sap_leg.nodes.conversions import sample_to_msgs, stamp_of_tick

TICK_NS = 1_000_000
SCENARIO = load_scenario("stage12")


class FakeClock:
    def __init__(self) -> None:
        self.t = 1000.0

    def __call__(self) -> float:
        return self.t


def _sensor_msgs(tick: int = 0) -> dict[str, Any]:
    plant = Plant(SCENARIO.plant, 0.001)
    sample = plant.sample()
    js, fw, act, contact = sample_to_msgs(sample, TICK_NS)
    for msg in (js, fw, act, contact):
        msg.header.stamp = stamp_of_tick(tick, TICK_NS)
    return {"joint_states": js, "foot_wrench": fw, "actuator_state": act, "sample": sample}


def _torque_command(tick: int, tau: list[float]) -> Any:
    from sap_leg_interfaces.msg import TorqueCommand

    msg = TorqueCommand()
    msg.header.stamp = stamp_of_tick(tick, TICK_NS)
    msg.torque = np.array(tau)
    return msg


def _reference(tick: int) -> Any:
    from sap_leg_interfaces.msg import Reference

    msg = Reference()
    msg.header.stamp = stamp_of_tick(tick, TICK_NS)
    msg.position = np.array([-0.05, -0.42])
    return msg


def _feed(node: Any, messages: dict[str, Any], topics: Any) -> None:
    """Hand ``messages`` of ``topics`` to the node's subscription callbacks."""
    for topic in topics:
        node.receiver(topic)(messages[topic])


@pytest.fixture
def nodes(ros, realtime_params_dir: Path, params_dir: Path):
    """``nodes(module, cls, clock, lockstep=False)`` builds a node of the stage12 params files (realtime
    by default) on the fake clock; every node built is destroyed at the end of the test."""
    import importlib

    made: list[Any] = []

    def make(module: str, cls: str, clock: FakeClock, *, lockstep: bool = False) -> Any:
        if not made:
            params = params_dir if lockstep else realtime_params_dir
            ros("-r", "__ns:=/sap/leg", "--params-file", str(params / f"{module}.yaml"))
        node = getattr(importlib.import_module(f"sap_leg.nodes.{module}"), cls)()
        node.clock_s = clock
        made.append(node)
        return node

    yield make
    for node in made:
        node.destroy_node()


def _capture(node: Any, publisher_attr: str, monkeypatch: pytest.MonkeyPatch) -> list[Any]:
    sent: list[Any] = []
    monkeypatch.setattr(getattr(node, publisher_attr), "publish", sent.append)
    return sent


def _diagnostics(node: Any, monkeypatch: pytest.MonkeyPatch) -> Any:
    sent: list[Any] = []
    monkeypatch.setattr(node._diag_pub, "publish", sent.append)
    node._publish_diagnostics()
    status = sent[-1].status[0]
    return status, {kv.key: kv.value for kv in status.values}


def test_valve_loop_goes_limp_after_10_ms_without_torque_command_and_resumes(nodes, monkeypatch) -> None:
    from diagnostic_msgs.msg import DiagnosticStatus

    clock = FakeClock()
    node = nodes("valve_loop", "ValveLoopNode", clock)
    sent = _capture(node, "pub_i", monkeypatch)
    sensors = _sensor_msgs()
    core = ValveLoop(SCENARIO.valve_loop)
    expected = core.step(np.array([-3.0, -6.0]), sensors["sample"]).current_a
    assert np.all(expected != 0.0)
    start = clock.t
    _feed(node, sensors, ("joint_states", "actuator_state"))
    node.receiver("torque_command")(_torque_command(0, [-3.0, -6.0]))
    timeout = SCENARIO.safety.torque_command_timeout_s
    for dt, zero in ((0.0, False), (timeout - 1e-4, False), (timeout + 1e-4, True), (timeout + 2e-3, True)):
        clock.t = start + dt
        for topic in ("joint_states", "actuator_state"):  # the sensors stay fresh
            node.receiver(topic)(sensors[topic])
        node._realtime_step()
        current = np.array(sent[-1].current)
        if zero:
            np.testing.assert_array_equal(current, [0.0, 0.0])
        else:
            np.testing.assert_allclose(current, expected, rtol=1e-12)
    status, values = _diagnostics(node, monkeypatch)
    assert status.level == DiagnosticStatus.ERROR and "stale input: torque_command" in status.message
    assert "zero valve currents" in status.message and values["watchdog_trips"] == "1"
    node.receiver("torque_command")(_torque_command(12, [-3.0, -6.0]))  # the controller is back
    node._realtime_step()
    np.testing.assert_allclose(np.array(sent[-1].current), expected, rtol=1e-12)
    status, _ = _diagnostics(node, monkeypatch)
    assert status.level == DiagnosticStatus.OK


def test_valve_loop_goes_limp_without_fresh_sensor_samples(nodes, monkeypatch) -> None:
    clock = FakeClock()
    node = nodes("valve_loop", "ValveLoopNode", clock)
    sent = _capture(node, "pub_i", monkeypatch)
    sensors = _sensor_msgs()
    start = clock.t
    _feed(node, sensors, ("joint_states", "actuator_state"))
    node.receiver("torque_command")(_torque_command(0, [-3.0, -6.0]))
    node._realtime_step()
    assert np.any(np.array(sent[-1].current) != 0.0)
    clock.t = start + SCENARIO.safety.sensor_timeout_s + 1e-4
    node.receiver("torque_command")(_torque_command(9, [-3.0, -6.0]))  # commands fresh, the plant silent
    node._realtime_step()
    np.testing.assert_array_equal(np.array(sent[-1].current), [0.0, 0.0])
    assert set(node.watchdog.stale) == {"joint_states", "actuator_state"}


@pytest.mark.parametrize("silent", ["joint_states", "foot_wrench", "reference"])
def test_controller_commands_zero_torque_and_stops_adapting_on_a_stale_input(nodes, monkeypatch, silent: str) -> None:
    clock = FakeClock()
    node = nodes("controller", "ControllerNode", clock)
    sent = _capture(node, "pub_tau", monkeypatch)
    inputs = {**_sensor_msgs(), "reference": _reference(0)}
    start = clock.t
    _feed(node, inputs, ("joint_states", "foot_wrench", "reference"))
    node._realtime_step()
    assert np.any(np.array(sent[-1].torque) != 0.0)
    theta = node.core.theta_hat.copy()
    timeout = SCENARIO.safety.reference_timeout_s if silent == "reference" else SCENARIO.safety.sensor_timeout_s
    clock.t = start + timeout + 1e-4
    _feed(node, inputs, {"joint_states", "foot_wrench", "reference"} - {silent})
    node._realtime_step()
    np.testing.assert_array_equal(np.array(sent[-1].torque), [0.0, 0.0])
    np.testing.assert_array_equal(node.core.theta_hat, theta)
    assert list(node.watchdog.stale) == [silent]


def test_coordinator_publishes_nothing_from_a_stale_sample(nodes, monkeypatch) -> None:
    clock = FakeClock()
    node = nodes("coordinator", "CoordinatorNode", clock)
    sent = _capture(node, "pub_ref", monkeypatch)
    sensors = _sensor_msgs()
    start = clock.t
    _feed(node, sensors, ("joint_states", "foot_wrench"))
    node._realtime_step()
    assert len(sent) == 1
    clock.t = start + SCENARIO.safety.sensor_timeout_s + 1e-4
    node._realtime_step()
    assert len(sent) == 1 and set(node.watchdog.stale) == {"joint_states", "foot_wrench"}


def test_plant_applies_zero_current_once_valve_currents_are_stale(nodes, monkeypatch) -> None:
    from sap_leg_interfaces.msg import ValveCurrents

    clock = FakeClock()
    node = nodes("plant", "PlantNode", clock)
    msg = ValveCurrents()
    msg.current = np.array([-0.004, -0.009])
    start = clock.t
    node._on_currents(msg)
    np.testing.assert_array_equal(node.current_to_apply(), [-0.004, -0.009])
    clock.t = start + SCENARIO.safety.current_timeout_s - 1e-4
    np.testing.assert_array_equal(node.current_to_apply(), [-0.004, -0.009])
    clock.t = start + SCENARIO.safety.current_timeout_s + 1e-4
    np.testing.assert_array_equal(node.current_to_apply(), [0.0, 0.0])
    msg.header.stamp = stamp_of_tick(1, TICK_NS)
    node._on_currents(msg)
    np.testing.assert_array_equal(node.current_to_apply(), [-0.004, -0.009])


def _bad(topic: str) -> Any:
    """A message of ``topic`` with a value no hardware gives."""
    from sap_leg_interfaces.msg import ValveCurrents

    msgs = _sensor_msgs(tick=0)
    if topic == "joint_states":
        msgs[topic].position = [math.nan, 1.4]
        return msgs[topic]
    if topic == "foot_wrench":
        msgs[topic].wrench.force.y = 3.0e6
        return msgs[topic]
    if topic == "actuator_state":
        msgs[topic].pressure = np.array([math.inf, 0.0])
        return msgs[topic]
    if topic == "torque_command":
        return _torque_command(0, [math.nan, 0.0])
    if topic == "reference":
        ref = _reference(0)
        ref.force = np.array([0.0, math.inf])
        return ref
    cur = ValveCurrents()
    cur.current = np.array([0.0, 5.0])
    return cur


@pytest.mark.parametrize(
    ("module", "cls", "topic", "publisher", "field"),
    [
        ("valve_loop", "ValveLoopNode", "joint_states", "pub_i", "current"),
        ("valve_loop", "ValveLoopNode", "actuator_state", "pub_i", "current"),
        ("valve_loop", "ValveLoopNode", "torque_command", "pub_i", "current"),
        ("controller", "ControllerNode", "joint_states", "pub_tau", "torque"),
        ("controller", "ControllerNode", "foot_wrench", "pub_tau", "torque"),
        ("controller", "ControllerNode", "reference", "pub_tau", "torque"),
        ("coordinator", "CoordinatorNode", "joint_states", "pub_ref", "position"),
        ("coordinator", "CoordinatorNode", "foot_wrench", "pub_ref", "force"),
    ],
)
def test_a_bad_message_is_rejected_counted_and_never_reaches_an_output(
    nodes, monkeypatch, module: str, cls: str, topic: str, publisher: str, field: str
) -> None:
    """Node A gets good inputs, steps, gets the bad message, steps; twin B the same without the bad
    message: both publish the same numbers, bit for bit (the node's state moves on between steps)."""
    from diagnostic_msgs.msg import DiagnosticStatus

    clock = FakeClock()
    node = nodes(module, cls, clock)
    twin = nodes(module, cls, clock)
    outputs = {}
    good = {**_sensor_msgs(), "reference": _reference(0), "torque_command": _torque_command(0, [-3.0, -6.0])}
    for who, n in (("node", node), ("twin", twin)):
        sent = _capture(n, publisher, monkeypatch)
        subscribed = {s.topic_name.rsplit("/", 1)[-1] for s in n.subscriptions}
        for name in subscribed & set(good):
            n.receiver(name)(good[name])
        n._realtime_step()
        if who == "node":
            n.receiver(topic)(_bad(topic))
            assert n.latest[topic] is good[topic]  # the last good message is kept
        n._realtime_step()
        outputs[who] = np.array(getattr(sent[-1], field), dtype=float)
    assert np.all(np.isfinite(outputs["node"]))
    np.testing.assert_array_equal(outputs["node"], outputs["twin"])
    status, values = _diagnostics(node, monkeypatch)
    assert values["rejected_messages"] == "1" and values[f"rejected_{topic}"] == "1"
    assert values["last_rejection"].startswith(f"{topic}: ")
    assert status.level == DiagnosticStatus.WARN


def test_plant_rejects_currents_far_above_the_limit(nodes, monkeypatch) -> None:
    clock = FakeClock()
    node = nodes("plant", "PlantNode", clock)
    node._on_currents(_bad("valve_currents"))
    assert node.stats.rejected_messages == 1 and node.latest_current_tick == -1
    np.testing.assert_array_equal(node.current_to_apply(), [0.0, 0.0])
    assert "current[1] = 5 A is beyond +-0.04 A" in node.last_rejection


def test_lockstep_a_bad_message_does_not_replace_the_good_one_of_its_tick(nodes, monkeypatch) -> None:
    clock = FakeClock()
    node = nodes("valve_loop", "ValveLoopNode", clock, lockstep=True)
    sent = _capture(node, "pub_i", monkeypatch)
    sensors = _sensor_msgs()
    node.receiver("joint_states")(sensors["joint_states"])
    node.receiver("joint_states")(_bad("joint_states"))  # same stamp (tick 0), arrives later
    node.receiver("actuator_state")(sensors["actuator_state"])
    assert not sent  # tick 0 also waits for its torque command
    node.receiver("torque_command")(_torque_command(0, [-3.0, -6.0]))
    expected = ValveLoop(SCENARIO.valve_loop).step(np.array([-3.0, -6.0]), sensors["sample"]).current_a
    np.testing.assert_allclose(np.array(sent[-1].current), expected, rtol=1e-12)
    assert node.stats.rejected_messages == 1
