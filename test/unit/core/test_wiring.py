"""The wiring table: what the schedule, the messages and the nodes take from it agree with the paper's
graph (Fig. 6) and with core."""

from __future__ import annotations

import re

import pytest

from sap_leg.core.config import load_scenario
from sap_leg.core.schedule import BLOCKS, Schedule
from sap_leg.core.signals import Phase
from sap_leg.core.wiring import DIAGNOSTICS, NODES, TOPICS, inputs_of, published_by, topic, watched_of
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
    ours = {t.type_name.split("/")[-1] for t in TOPICS if t.type_name.startswith("sap_leg_interfaces/")}
    assert ours == {p.stem for p in msg_dir().glob("*.msg")}


def test_rates_on_the_papers_schedule() -> None:
    s = load_scenario("stage12")
    rates = {
        t.name: t.rate_hz(s.schedule.tick_s, s.schedule.control_period_ticks, s.graph.diagnostics_period_s)
        for t in (*TOPICS, DIAGNOSTICS)
    }
    assert rates["joint_states"] == pytest.approx(1000.0) and rates["valve_currents"] == pytest.approx(1000.0)
    assert rates["reference"] == pytest.approx(1000.0 / 3) and rates["torque_command"] == pytest.approx(1000.0 / 3)
    assert rates["/diagnostics"] == pytest.approx(1.0)


def test_each_node_consumes_what_fig6_wires_to_it_and_watches_every_input() -> None:
    assert inputs_of("coordinator") == ("joint_states", "foot_wrench")
    assert inputs_of("controller") == ("joint_states", "foot_wrench", "reference")
    assert inputs_of("valve_loop") == ("joint_states", "actuator_state", "torque_command")
    assert inputs_of("plant") == ("valve_currents",)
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
        KeyError, match="no topic 'joint_state' in the wiring table; expected one of /clock, joint_states"
    ):
        topic("joint_state")
