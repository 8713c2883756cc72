"""The wiring table: what the schedule, the messages and the nodes take from it agree with the paper's
graph (Fig. 6) and with core."""

from __future__ import annotations

import re

import pytest

from sap_leg.core.config import load_scenario
from sap_leg.core.schedule import BLOCKS, Schedule
from sap_leg.core.signals import Phase
from sap_leg.core.wiring import (
    DIAGNOSTICS,
    LEG_GRAPH,
    NODES,
    ROBOT_GRAPH,
    ROBOT_LEGS,
    ROBOT_TOPICS,
    TOPICS,
    graph,
    inputs_of,
    published_by,
    topic,
    watched_of,
)
from sap_leg.resources import msg_dir


def test_the_message_constants_of_the_phases_are_cores() -> None:
    text = (msg_dir() / "Reference.msg").read_text()
    constants = {name: int(value) for name, value in re.findall(r"^uint8 PHASE_(\w+)=(\d+)", text, flags=re.M)}
    assert constants == {
        "INITIAL": Phase.INITIAL,
        "SWING": Phase.SWING,
        "CONTACT": Phase.CONTACT,
        "RECOVERY": Phase.RECOVERY,
    }


def test_every_type_of_ours_has_its_msg_file() -> None:
    ours = {
        t.type_name.split("/")[-1]
        for t in (*TOPICS, *ROBOT_GRAPH.topics)
        if t.type_name.startswith("sap_leg_interfaces/")
    }
    assert ours == {p.stem for p in msg_dir().glob("*.msg")}


def test_rates_on_the_papers_schedule() -> None:
    s = load_scenario("stage12")
    viewer = round(s.graph.tf_period_s / s.schedule.tick_s)
    rates = {
        t.name: t.rate_hz(s.schedule.tick_s, s.schedule.control_period_ticks, s.graph.diagnostics_period_s, viewer)
        for t in (*TOPICS, DIAGNOSTICS)
    }
    for sensor in ("joint_states", "foot_wrench", "actuator_state", "contact", "valve_currents"):
        assert rates[sensor] == pytest.approx(1000.0), sensor  # the hardware's 1 kHz
    for control in ("leg_state", "reference", "torque_command", "ground_estimate", "parameter_estimate"):
        assert rates[control] == pytest.approx(1000.0 / 3), control  # h = 3 ms
    assert rates["/tf"] == pytest.approx(50.0) and rates["/diagnostics"] == pytest.approx(1.0)
    assert topic("/tf").period_ticks(3, viewer) == 20 and topic("/diagnostics").period_ticks(3, viewer) is None


def test_each_node_receives_what_it_uses_at_the_rate_it_uses_it() -> None:
    """DESIGN.md section 3's message budget: the control blocks read their tick's joints and foot force in
    one leg_state at the control rate, the valve loop its pressures and joint velocities in one
    actuator_state a tick; the 1 kHz standard types go to no node (the recorder, the tools, viewers)."""
    assert inputs_of("coordinator") == ("leg_state",)
    assert inputs_of("controller") == ("leg_state", "reference")
    assert inputs_of("valve_loop") == ("actuator_state", "torque_command")
    assert inputs_of("plant") == ("valve_currents",)
    for name in ("joint_states", "foot_wrench", "contact", "/tf"):
        assert topic(name).subscribers == (), name
    deliveries = sum(len(t.subscribers) / (3 if t.every == "control period" else 1) for t in TOPICS)
    assert deliveries == pytest.approx(1 + 2 / 3 + 1 + 1 / 3 + 1 / 3)  # per tick between nodes: 3.33, was 7.67
    for node in NODES:
        assert set(watched_of(node)) == set(inputs_of(node))
    assert watched_of("valve_loop")["torque_command"] == "torque_command_timeout_s"
    assert published_by("controller") == ("torque_command", "parameter_estimate")


def test_production_order_puts_every_input_before_its_consumers_output() -> None:
    order = [t.name for t in TOPICS]
    for t in TOPICS:
        for node in t.subscribers:
            for output in published_by(node):
                if node != "plant":  # the plant closes the tick: its currents come last
                    assert order.index(t.name) < order.index(output), (t.name, output)


@pytest.mark.parametrize("block", BLOCKS)
def test_the_schedule_takes_its_inputs_from_the_table(block: str) -> None:
    schedule = Schedule(1e-3, 3, 2)
    assert [name for name, _ in schedule.inputs(block, 30)] == list(inputs_of(block))
    assert [name for name, _ in schedule.inputs(block, 0)] == [n for n in inputs_of(block) if n != "torque_command"]


def test_an_unknown_topic_is_named() -> None:
    with pytest.raises(
        KeyError,
        match="no topic 'joint_state' in the wiring table of the leg graph; expected one of /clock, leg_state, "
        "actuator_state, joint_states",
    ):
        topic("joint_state")


# --- the quadruped: the same rows, one namespace a leg -------------------------------------------------


def test_each_robot_leg_has_the_single_legs_topics_and_types_in_its_namespace() -> None:
    single = {t.name: t.type_name for t in TOPICS if not t.name.startswith("/")}
    for leg in ROBOT_LEGS:
        own = {
            ROBOT_GRAPH.local(f"{leg}/controller", t.name): t.type_name
            for t in ROBOT_TOPICS
            if t.name.startswith(f"{leg}/")
        }
        assert own == single, leg
        assert ROBOT_GRAPH.full_name(f"{leg}/joint_states") == f"/sap/{leg}/joint_states"
        assert ROBOT_GRAPH.full_name(f"{leg}/leg_state") == f"/sap/{leg}/leg_state"


@pytest.mark.parametrize("leg", ROBOT_LEGS)
@pytest.mark.parametrize("kind", ["controller", "valve_loop"])
def test_a_robot_legs_nodes_see_the_single_legs_inputs_outputs_and_watchdogs(leg: str, kind: str) -> None:
    node = f"{leg}/{kind}"
    local = lambda names: tuple(ROBOT_GRAPH.local(node, name) for name in names)  # noqa: E731
    assert local(ROBOT_GRAPH.inputs_of(node)) == inputs_of(kind)
    assert local(ROBOT_GRAPH.published_by(node)) == published_by(kind)
    assert {ROBOT_GRAPH.local(node, t): key for t, key in ROBOT_GRAPH.watched_of(node).items()} == watched_of(kind)
    assert ROBOT_GRAPH.kind(node) == kind and ROBOT_GRAPH.node_namespace(node) == f"/sap/{leg}"


def test_the_robots_plant_and_gait_coordinator_serve_every_leg() -> None:
    legs = ROBOT_LEGS
    assert ROBOT_GRAPH.inputs_of("coordinator") == (*(f"{leg}/leg_state" for leg in legs), "body/odometry")
    assert ROBOT_GRAPH.published_by("coordinator") == (
        *(f"{leg}/{name}" for leg in legs for name in ("reference", "ground_estimate")),
        "body/support",
    )
    assert ROBOT_GRAPH.inputs_of("plant") == tuple(f"{leg}/valve_currents" for leg in legs)
    samples = ("leg_state", "actuator_state", "joint_states", "foot_wrench", "contact")
    assert ROBOT_GRAPH.published_by("plant") == (
        "/clock",
        *(f"{leg}/{name}" for leg in legs for name in samples),
        "body/odometry",
        "/tf",
        "/robot_description",
    )
    assert ROBOT_GRAPH.topic("body/odometry").type_name == "nav_msgs/msg/Odometry"
    assert ROBOT_GRAPH.watched_of("coordinator")["body/odometry"] == "sensor_timeout_s"
    assert len(ROBOT_GRAPH.nodes) == 10 and ROBOT_GRAPH.viewer_topics() == LEG_GRAPH.viewer_topics()


@pytest.mark.parametrize("table", [LEG_GRAPH, ROBOT_GRAPH], ids=["leg", "quadruped"])
def test_every_publisher_and_subscriber_is_a_node_and_inputs_come_before_outputs(table) -> None:
    order = [t.name for t in table.topics]
    for t in table.topics:
        assert t.publisher in table.nodes, t.name
        for node in t.subscribers:
            assert node in table.nodes, (t.name, node)
            if node != "plant":  # the plant closes the tick: its currents come last
                for output in table.published_by(node):
                    assert order.index(t.name) < order.index(output), (t.name, output)
    assert len(set(order)) == len(order)


def test_the_single_leg_is_the_one_leg_case_of_the_table() -> None:
    assert graph("leg") is LEG_GRAPH and LEG_GRAPH.topics == TOPICS and LEG_GRAPH.nodes == NODES
    assert LEG_GRAPH.full_name("joint_states") == "/sap/leg/joint_states" and LEG_GRAPH.full_name("/tf") == "/tf"
    for node in NODES:
        assert LEG_GRAPH.local(node, "joint_states") == "joint_states" and LEG_GRAPH.leg_of(node) == ""
        assert LEG_GRAPH.node_of("/sap/leg", node) == node


def test_a_node_is_found_by_its_namespace_and_name() -> None:
    assert ROBOT_GRAPH.node_of("/sap/lf", "controller") == "lf/controller"
    assert ROBOT_GRAPH.node_of("/sap", "coordinator") == "coordinator"
    assert ROBOT_GRAPH.node_of("/sap/rh/", "valve_loop") == "rh/valve_loop"


@pytest.mark.parametrize(
    ("namespace", "name", "message"),
    [
        ("/sap/xf", "controller", "no node 'controller' in the quadruped graph; expected one of plant, coordinator"),
        ("/sap/lf", "plant", "no node 'lf/plant' in the quadruped graph"),
        ("/sap", "controller", "no node 'controller' in the quadruped graph"),
    ],
)
def test_a_node_the_robot_does_not_have_is_named(namespace: str, name: str, message: str) -> None:
    with pytest.raises(KeyError, match=message):
        ROBOT_GRAPH.node_of(namespace, name)


def test_an_unknown_robot_is_named() -> None:
    with pytest.raises(ValueError, match="unknown robot 'biped'; expected one of leg, quadruped"):
        graph("biped")


def test_the_viewers_period_is_tf_period_s_in_whole_ticks_at_least_one() -> None:
    from sap_leg.core.wiring import viewer_period_ticks

    assert viewer_period_ticks(0.02, 0.001) == 20  # the graph's 50 Hz
    assert viewer_period_ticks(0.0204, 0.001) == 20 and viewer_period_ticks(0.0206, 0.001) == 21
    assert viewer_period_ticks(0.0001, 0.001) == 1  # faster than a tick: every tick
