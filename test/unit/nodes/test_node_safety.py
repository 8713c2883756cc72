"""The nodes in process (rclpy, no graph): bad messages rejected and counted, watchdogs driving the
safe states, resuming on fresh inputs. Messages are handed to the nodes as the bytes the graph carries;
the clock of arrivals and watchdogs is a fake one, and each node's data step is called by hand."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from sap_leg.core.config import load_scenario
from sap_leg.core.plant import Plant
from sap_leg.core.signals import SensorSample
from sap_leg.core.valve_loop import ValveLoop
from sap_leg.nodes import wire

TICK_NS = 1_000_000
SCENARIO = load_scenario("stage12")
CORE_SAMPLE = Plant(SCENARIO.plant, 0.001).sample()


class FakeClock:
    def __init__(self) -> None:
        self.t = 1000.0

    def __call__(self) -> float:
        return self.t


def _sample(tick: int) -> SensorSample:
    s = CORE_SAMPLE
    return SensorSample(
        tick, s.q_rad, s.qd_rad_s, s.tau_n_m, s.pressure_pa, s.wrench_raw_n, s.in_contact, s.slipping, s.belt_position_m
    )


def _sensors(tick: int) -> dict[str, bytes]:
    """The plant's samples of ``tick`` as the nodes read them: leg_state (a control tick's) and actuator_state."""
    _, _, act, _ = wire.encode_sample(_sample(tick), TICK_NS)
    return {"leg_state": wire.encode_leg_state(_sample(tick), TICK_NS), "actuator_state": act}


def _torque_command(tick: int, tau: list[float]) -> bytes:
    return wire.encode_torque_command(tick, tau, TICK_NS)


def _reference(tick: int) -> bytes:
    return wire.REFERENCE.encode(*wire.stamp_of(tick, TICK_NS), -0.05, -0.42, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0, 0, 0.0)


def _inputs(tick: int) -> dict[str, bytes]:
    """Good messages of every input topic of the graph's nodes for ``tick``."""
    return {**_sensors(tick), "reference": _reference(tick), "torque_command": _torque_command(tick, [-3.0, -6.0])}


def _feed(node: Any, messages: dict[str, bytes], topics: Any, at: float) -> None:
    for topic in topics:
        node.receive(topic, messages[topic], at)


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


def _capture(node: Any, sender_attr: str, layout: Any, monkeypatch: pytest.MonkeyPatch) -> list[tuple]:
    """What the node sends through ``sender_attr``, decoded (stamp first)."""
    sent: list[tuple] = []
    monkeypatch.setattr(node, sender_attr, lambda data: sent.append(layout.decode(data)))
    return sent


def _tick(values: tuple) -> int:
    return (values[0] * 1_000_000_000 + values[1]) // TICK_NS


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
    sent = _capture(node, "send_i", wire.VALVE_CURRENTS, monkeypatch)
    expected = ValveLoop(SCENARIO.valve_loop).step(np.array([-3.0, -6.0]), _sample(0)).current_a
    assert np.all(expected != 0.0)
    start = clock.t
    timeout = SCENARIO.safety.torque_command_timeout_s
    node.receive("torque_command", _torque_command(0, [-3.0, -6.0]), start)
    # ticks 0, 1, 2 use the command of tick 0; the sensors stay fresh, the command grows old
    for tick, dt, zero in ((0, 0.0, False), (1, timeout - 1e-4, False), (2, timeout + 1e-4, True)):
        clock.t = start + dt
        _feed(node, _sensors(tick), ("actuator_state",), clock.t)
        node.step()
        assert _tick(sent[-1]) == tick  # each sample answered, stamped with its tick
        current = np.array(sent[-1][2:4])
        if zero:
            np.testing.assert_array_equal(current, [0.0, 0.0])
        else:
            np.testing.assert_allclose(current, expected, rtol=1e-12)
    status, values = _diagnostics(node, monkeypatch)
    assert status.level == DiagnosticStatus.ERROR and "stale input: torque_command" in status.message
    assert "zero valve currents" in status.message and values["watchdog_trips"] == "1"
    clock.t = start + timeout + 2e-3  # the controller is back
    node.receive("torque_command", _torque_command(3, [-3.0, -6.0]), clock.t)
    _feed(node, _sensors(3), ("actuator_state",), clock.t)
    node.step()
    assert _tick(sent[-1]) == 3
    np.testing.assert_allclose(np.array(sent[-1][2:4]), expected, rtol=1e-12)
    status, values = _diagnostics(node, monkeypatch)  # the period it left the safe state in
    assert status.level == DiagnosticStatus.WARN and status.message.startswith("RECOVERING: left its safe state")
    assert (values["safe_state_periods"], values["safe_state_exits"]) == ("1", "1")
    status, _ = _diagnostics(node, monkeypatch)  # a stateless block is back at once
    assert status.level == DiagnosticStatus.OK


def test_valve_loop_goes_limp_without_fresh_sensor_samples(nodes, monkeypatch) -> None:
    clock = FakeClock()
    node = nodes("valve_loop", "ValveLoopNode", clock)
    sent = _capture(node, "send_i", wire.VALVE_CURRENTS, monkeypatch)
    start = clock.t
    _feed(node, _inputs(0), ("actuator_state", "torque_command"), start)
    node.step()
    assert np.any(np.array(sent[-1][2:4]) != 0.0)
    clock.t = start + SCENARIO.safety.sensor_timeout_s + 1e-4
    node.receive("torque_command", _torque_command(9, [-3.0, -6.0]), clock.t)  # commands fresh, the plant silent
    node.step()  # no sample to answer: the watchdog's own look
    assert len(sent) == 2 and _tick(sent[-1]) == 1  # the safe output, once, for the tick it would answer next
    np.testing.assert_array_equal(np.array(sent[-1][2:4]), [0.0, 0.0])
    assert set(node.runner.watchdog.stale) == {"actuator_state"}
    node.step()
    assert len(sent) == 2  # and not again while the state lasts


@pytest.mark.parametrize("silent", ["leg_state", "reference"])
def test_controller_commands_zero_torque_and_stops_adapting_on_a_stale_input(nodes, monkeypatch, silent: str) -> None:
    clock = FakeClock()
    node = nodes("controller", "ControllerNode", clock)
    sent = _capture(node, "send_tau", wire.TORQUE_COMMAND, monkeypatch)
    start = clock.t
    _feed(node, _inputs(0), ("leg_state", "reference"), start)
    node.step()
    assert np.any(np.array(sent[-1][2:4]) != 0.0)
    theta = node.core.theta_hat.copy()
    timeout = SCENARIO.safety.reference_timeout_s if silent == "reference" else SCENARIO.safety.sensor_timeout_s
    clock.t = start + timeout + 1e-4
    _feed(node, _inputs(3), {"leg_state", "reference"} - {silent}, clock.t)
    node.step()
    np.testing.assert_array_equal(np.array(sent[-1][2:4]), [0.0, 0.0])
    assert _tick(sent[-1]) == 3  # a control tick: the one it would run next
    np.testing.assert_array_equal(node.core.theta_hat, theta)
    assert list(node.runner.watchdog.stale) == [silent]


def test_coordinator_publishes_nothing_from_a_stale_sample(nodes, monkeypatch) -> None:
    clock = FakeClock()
    node = nodes("coordinator", "CoordinatorNode", clock)
    sent = _capture(node, "send_ref", wire.REFERENCE, monkeypatch)
    start = clock.t
    _feed(node, _inputs(0), ("leg_state",), start)
    node.step()
    assert len(sent) == 1
    clock.t = start + SCENARIO.safety.sensor_timeout_s + 1e-4
    node.step()
    assert len(sent) == 1 and set(node.runner.watchdog.stale) == {"leg_state"}


def test_a_late_reference_is_replaced_by_the_freshest_once_the_next_sample_is_in(nodes, monkeypatch) -> None:
    """Realtime: control tick 3's reference has not come; when a newer sample is seen, tick 3 runs with
    the reference of tick 0 (counted as substituted), so every control tick is answered once."""
    clock = FakeClock()
    node = nodes("controller", "ControllerNode", clock)
    sent = _capture(node, "send_tau", wire.TORQUE_COMMAND, monkeypatch)
    _feed(node, _inputs(0), ("leg_state", "reference"), clock.t)
    node.step()
    clock.t += 3e-3
    _feed(node, _inputs(3), ("leg_state",), clock.t)
    node.step()
    assert [_tick(v) for v in sent] == [0]  # tick 3 waits for its reference
    clock.t += 3e-3
    node.receive("leg_state", _sensors(6)["leg_state"], clock.t)  # the next control tick's sample
    node.step()
    assert [_tick(v) for v in sent] == [0, 3] and node.runner.substituted == 1
    assert np.any(np.array(sent[-1][2:4]) != 0.0)  # a command from the held reference, not the safe state


def test_plant_applies_zero_current_once_valve_currents_are_stale(nodes, monkeypatch) -> None:
    clock = FakeClock()
    node = nodes("plant", "PlantNode", clock)
    start = clock.t
    node.receive("valve_currents", wire.encode_valve_currents(0, [-0.004, -0.009], [False, False], TICK_NS), start)
    assert node.current_to_apply(start) == (-0.004, -0.009)
    assert node.current_to_apply(start + SCENARIO.safety.current_timeout_s - 1e-4) == (-0.004, -0.009)
    assert node.current_to_apply(start + SCENARIO.safety.current_timeout_s + 1e-4) == (0.0, 0.0)
    later = start + SCENARIO.safety.current_timeout_s + 2e-4
    node.receive("valve_currents", wire.encode_valve_currents(1, [-0.004, -0.009], [False, False], TICK_NS), later)
    assert node.current_to_apply(later) == (-0.004, -0.009)


def _bad(topic: str, tick: int) -> bytes:
    """A message of ``topic`` with a value no hardware gives."""
    s = _sample(tick)
    sec, nsec = wire.stamp_of(tick, TICK_NS)
    if topic == "leg_state":  # an angle no joint reaches
        return wire.LEG_STATE.encode(sec, nsec, math.nan, 1.4, *s.qd_rad_s.tolist(), *s.tau_n_m.tolist(), 0.0, 0.0)
    if topic == "leg_state_force":  # a force beyond the sensor's range
        return wire.LEG_STATE.encode(
            sec, nsec, *s.q_rad.tolist(), *s.qd_rad_s.tolist(), *s.tau_n_m.tolist(), 0.0, 3.0e6
        )
    if topic == "actuator_state":
        return wire.ACTUATOR_STATE.encode(sec, nsec, math.inf, 0.0, *s.tau_n_m.tolist(), *s.qd_rad_s.tolist())
    if topic == "actuator_state_speed":  # a shaft speed beyond any joint's
        return wire.ACTUATOR_STATE.encode(sec, nsec, *s.pressure_pa.tolist(), *s.tau_n_m.tolist(), 0.0, 1.0e3)
    if topic == "torque_command":
        return _torque_command(tick, [math.nan, 0.0])
    if topic == "reference":
        return wire.REFERENCE.encode(sec, nsec, -0.05, -0.42, 0.0, 0.0, 0.0, 0.0, 0.0, math.inf, 0, 0, 0.0)
    return wire.encode_valve_currents(tick, [0.0, 5.0], [False, False], TICK_NS)


@pytest.mark.parametrize(
    ("module", "cls", "bad", "sender", "layout"),
    [
        ("valve_loop", "ValveLoopNode", "actuator_state", "send_i", "VALVE_CURRENTS"),
        ("valve_loop", "ValveLoopNode", "actuator_state_speed", "send_i", "VALVE_CURRENTS"),
        ("valve_loop", "ValveLoopNode", "torque_command", "send_i", "VALVE_CURRENTS"),
        ("controller", "ControllerNode", "leg_state", "send_tau", "TORQUE_COMMAND"),
        ("controller", "ControllerNode", "leg_state_force", "send_tau", "TORQUE_COMMAND"),
        ("controller", "ControllerNode", "reference", "send_tau", "TORQUE_COMMAND"),
        ("coordinator", "CoordinatorNode", "leg_state", "send_ref", "REFERENCE"),
        ("coordinator", "CoordinatorNode", "leg_state_force", "send_ref", "REFERENCE"),
    ],
)
def test_a_bad_message_is_rejected_counted_and_never_reaches_an_output(
    nodes, monkeypatch, module: str, cls: str, bad: str, sender: str, layout: str
) -> None:
    """Node A and twin B get the good inputs of ticks 0 and 3; A also gets a bad message of tick 3
    before the good one: both publish the same numbers, bit for bit, and A keeps its last good input."""
    from diagnostic_msgs.msg import DiagnosticStatus

    topic = bad.removesuffix("_force").removesuffix("_speed")

    clock = FakeClock()
    node = nodes(module, cls, clock)
    twin = nodes(module, cls, clock)
    outputs = {}
    for who, n in (("node", node), ("twin", twin)):
        sent = _capture(n, sender, getattr(wire, layout), monkeypatch)
        _feed(n, _inputs(0), n.io.handles, clock.t)
        n.step()
        if who == "node":
            held = n.runner.latest[topic]
            n.receive(topic, _bad(bad, 3), clock.t + 3e-3)
            assert n.runner.latest[topic] is held  # the last good message is kept
        _feed(n, _inputs(3), n.io.handles, clock.t + 3e-3)  # tick 3, 3 ms later (its stamp is checked too)
        n.step()
        assert [_tick(v) for v in sent] == [0, 3]
        outputs[who] = np.array(sent[-1][2:], dtype=float)
    assert np.all(np.isfinite(outputs["node"]))
    np.testing.assert_array_equal(outputs["node"], outputs["twin"])
    status, values = _diagnostics(node, monkeypatch)
    assert values["rejected_messages"] == "1" and values[f"rejected_{topic}"] == "1"
    assert values["last_rejection"].startswith(f"{topic}: ")
    assert status.level == DiagnosticStatus.WARN


def test_plant_rejects_currents_far_above_the_limit(nodes, monkeypatch) -> None:
    clock = FakeClock()
    node = nodes("plant", "PlantNode", clock)
    node.receive("valve_currents", _bad("valve_currents", 0), clock.t)
    assert node.stats.rejected_messages == 1 and node.latest_current_tick == -1
    assert node.current_to_apply(clock.t) == (0.0, 0.0)
    assert "current[1] = 5 A is beyond +-0.04 A" in node.last_rejection


def test_lockstep_a_bad_message_does_not_replace_the_good_one_of_its_tick(nodes, monkeypatch) -> None:
    clock = FakeClock()
    node = nodes("valve_loop", "ValveLoopNode", clock, lockstep=True)
    sent = _capture(node, "send_i", wire.VALVE_CURRENTS, monkeypatch)
    sensors = _sensors(0)
    node.receive("actuator_state", sensors["actuator_state"], clock.t)
    node.receive("actuator_state", _bad("actuator_state", 0), clock.t)  # same stamp (tick 0), arrives later
    node.step()
    assert not sent  # tick 0 also waits for its torque command
    node.receive("torque_command", _torque_command(0, [-3.0, -6.0]), clock.t)
    node.step()
    expected = ValveLoop(SCENARIO.valve_loop).step(np.array([-3.0, -6.0]), _sample(0)).current_a
    np.testing.assert_allclose(np.array(sent[-1][2:4]), expected, rtol=1e-12)
    assert node.stats.rejected_messages == 1


def test_a_message_of_a_foreign_layout_is_read_through_rclpy_and_judged_alike(nodes, monkeypatch) -> None:
    """A LegState from another publisher (a frame_id) does not fit the graph's fixed layout: rclpy
    deserializes it; a good one is used as ours would be, a bad one is rejected with the same reason."""
    from rclpy.serialization import serialize_message
    from sap_leg_interfaces.msg import LegState

    clock = FakeClock()
    node = nodes("controller", "ControllerNode", clock)
    twin = nodes("controller", "ControllerNode", clock)
    out = {
        "node": _capture(node, "send_tau", wire.TORQUE_COMMAND, monkeypatch),
        "twin": _capture(twin, "send_tau", wire.TORQUE_COMMAND, monkeypatch),
    }
    foreign = LegState()
    foreign.header.stamp.sec, foreign.header.stamp.nanosec = 0, 0
    foreign.header.frame_id = "sap_leg_base"
    foreign.position, foreign.velocity, foreign.effort, foreign.force = (
        v.tolist() for v in (CORE_SAMPLE.q_rad, CORE_SAMPLE.qd_rad_s, CORE_SAMPLE.tau_n_m, CORE_SAMPLE.wrench_raw_n)
    )
    data = serialize_message(foreign)
    assert wire.LEG_STATE.decode(data) is None
    for n, sample in ((node, data), (twin, _sensors(0)["leg_state"])):
        n.receive("leg_state", sample, clock.t)
        _feed(n, _inputs(0), ("reference",), clock.t)
        n.step()
    assert out["node"] == out["twin"] and len(out["node"]) == 1
    foreign.position = [math.nan, *foreign.position[1:]]
    foreign.header.stamp.nanosec = 3 * TICK_NS  # tick 3, the one the node waits for
    node.receive("leg_state", serialize_message(foreign), clock.t)
    assert node.last_rejection == "leg_state: position[0] = nan is not finite"


def test_bytes_that_are_no_message_are_rejected_and_counted(nodes, monkeypatch) -> None:
    clock = FakeClock()
    node = nodes("valve_loop", "ValveLoopNode", clock)
    sent = _capture(node, "send_i", wire.VALVE_CURRENTS, monkeypatch)
    node.receive("torque_command", b"\x00\x01\x00\x00\x07", clock.t)  # a CDR header, then five bytes of nothing
    node.step()
    assert not sent and node.stats.rejected_messages == 1
    assert node.last_rejection.startswith("torque_command: cannot be deserialized")


def test_realtime_a_future_stamped_command_is_rejected_and_counted(nodes, monkeypatch) -> None:
    """A torque command stamped 1 s ahead of the graph's time (as the samples tell it) is not used: the
    valve loop answers the sample with the command it holds."""
    clock = FakeClock()
    node = nodes("valve_loop", "ValveLoopNode", clock)
    sent = _capture(node, "send_i", wire.VALVE_CURRENTS, monkeypatch)
    _feed(node, _inputs(0), ("actuator_state", "torque_command"), clock.t)
    node.step()
    clock.t += 1e-3
    node.receive("torque_command", _torque_command(1000, [30.0, 30.0]), clock.t)
    assert node.stats.rejected_messages == 1 and node.rejected_by_topic == {"torque_command": 1}
    assert node.last_rejection == "torque_command: stamped 999.0 ticks ahead of the graph's time"
    _feed(node, _sensors(1), ("actuator_state",), clock.t)
    node.step()
    loop = ValveLoop(SCENARIO.valve_loop)
    loop.step(np.array([-3.0, -6.0]), _sample(0))
    expected = loop.step(np.array([-3.0, -6.0]), _sample(1)).current_a  # tick 1: still tick 0's command
    np.testing.assert_allclose(np.array(sent[-1][2:4]), expected, rtol=1e-12)


def test_realtime_a_replayed_old_command_is_rejected_and_counted(nodes, monkeypatch) -> None:
    """The command of tick 0 sent again 20 ms later (older than its 10 ms timeout) is not used."""
    clock = FakeClock()
    node = nodes("controller", "ControllerNode", clock)
    _feed(node, _inputs(0), ("leg_state", "reference"), clock.t)
    node.step()
    clock.t += 0.020
    node.receive("leg_state", _sensors(20)["leg_state"], clock.t)  # the graph's time, as samples tell it
    node.receive("reference", _reference(0), clock.t)
    assert node.rejected_by_topic == {"reference": 1}
    assert node.last_rejection == "reference: stamped 20.0 ms before the graph's time (its timeout: 10 ms)"


def test_realtime_a_stopped_valve_loop_answers_none_of_its_backlog_beyond_the_timeout(nodes, monkeypatch) -> None:
    """A valve loop stopped (SIGSTOP) for 60 ms finds, when it runs again, the 60 samples the kernel held for
    it: it skips those more than the sample's 10 ms timeout behind the newest (their currents would come
    too late for the plant), answers the last ten with its safe state (its command is 60 ms old by now),
    counted; nothing of the backlog goes out as a normal answer."""
    clock = FakeClock()
    node = nodes("valve_loop", "ValveLoopNode", clock)
    sent = _capture(node, "send_i", wire.VALVE_CURRENTS, monkeypatch)
    start = clock.t
    _feed(node, _inputs(0), ("actuator_state", "torque_command"), start)
    node.step()
    clock.t = start + 0.060
    for tick in range(1, 61):
        node.receive("actuator_state", _sensors(tick)["actuator_state"], start + 1e-3 * tick)
    node.step()
    assert [_tick(v) for v in sent] == [0, *range(50, 60)] and node.runner.skipped == 49
    assert all(v[2:4] == (0.0, 0.0) for v in sent[1:])  # the safe state's: the command is stale


def test_lockstep_a_replayed_or_repeated_message_is_rejected_and_counted(nodes, monkeypatch) -> None:
    clock = FakeClock()
    node = nodes("valve_loop", "ValveLoopNode", clock, lockstep=True)
    sent = _capture(node, "send_i", wire.VALVE_CURRENTS, monkeypatch)
    _feed(node, _inputs(0), ("actuator_state", "torque_command"), clock.t)
    node.step()
    assert [_tick(v) for v in sent] == [0]
    node.receive("actuator_state", _sensors(0)["actuator_state"], clock.t)  # tick 0 again: already answered
    assert node.last_rejection == "actuator_state: for tick 0, already processed (the block is at tick 1)"
    node.receive("actuator_state", _sensors(1)["actuator_state"], clock.t)
    node.receive("actuator_state", _sensors(1)["actuator_state"], clock.t)  # a second one for tick 1
    assert node.last_rejection == "actuator_state: a second message for tick 1"
    assert node.rejected_by_topic == {"actuator_state": 2}


def test_plant_rejects_valve_currents_stamped_ahead_of_its_tick(nodes, monkeypatch) -> None:
    clock = FakeClock()
    node = nodes("plant", "PlantNode", clock)
    node.receive("valve_currents", wire.encode_valve_currents(5, [-0.004, -0.009], [False, False], TICK_NS), clock.t)
    assert node.latest_current_tick == -1 and node.rejected_by_topic == {"valve_currents": 1}
    assert node.last_rejection == "valve_currents: stamped 5.0 ticks ahead of the graph's time"
