"""The messaging floor (sap_leg.tools.bench.floor) is the graph of the wiring table: each layout runs every
node of the table once, each node takes and publishes what the table says, waits on what its block waits
on, and a layout or a role that the graph does not have is refused with one line."""

from __future__ import annotations

import subprocess
import sys

import pytest

from sap_leg.core.wiring import graph
from sap_leg.tools.bench.floor import LAYOUTS, RECORDER, layout_processes, roles_of, schedule_of


@pytest.mark.parametrize(("robot", "layout"), [(r, layout) for r, ls in LAYOUTS.items() for layout in ls])
def test_each_layout_runs_every_node_of_the_table_once_and_the_recorder_alone(robot: str, layout: str) -> None:
    table = graph(robot)
    processes = layout_processes(robot, layout)
    assert processes[-1] == [RECORDER]
    placed = [node for process in processes[:-1] for node in process]
    assert sorted(placed) == sorted(table.nodes) and len(placed) == len(table.nodes)
    expected = {"nodes": len(table.nodes), "composed": 1, "composed-legs": 2 + len(table.legs)}[layout]
    assert len(processes) - 1 == expected
    if layout == "composed-legs":  # a process per leg stack: that leg's controller and valve loop
        for leg in table.legs:
            assert [f"{leg}/controller", f"{leg}/valve_loop"] in processes


@pytest.mark.parametrize("robot", list(LAYOUTS))
def test_each_role_takes_and_publishes_what_the_table_says(robot: str) -> None:
    table = graph(robot)
    data = [t for t in table.topics if not t.lockstep_only and t.qos != "latched"]
    roles = roles_of(robot)
    for node in table.nodes:
        role = roles[node]
        assert role.namespace == table.node_namespace(node) and role.name == table.kind(node)
        assert [name for name, _ in role.inputs] == [table.local(node, t.name) for t in data if node in t.subscribers]
        assert [name for name, _, _ in role.outputs] == [table.local(node, t.name) for t in data if t.publisher == node]
        for name, type_name, period in role.outputs:
            spec = table.topic(table.global_name(node, name))
            assert type_name == spec.type_name
            assert period == {"tick": 1, "control period": 3, "viewer period": 20}[spec.every], name  # each at its rate
    recorder = roles[RECORDER]
    assert [name for name, _ in recorder.inputs] == [table.full_name(t.name) for t in data]
    assert "/tf" in [name for name, _ in recorder.inputs] and not recorder.outputs


@pytest.mark.parametrize("robot", list(LAYOUTS))
def test_each_role_waits_on_the_last_input_its_block_awaits_and_runs_at_its_rate(robot: str) -> None:
    """The trigger is the last of the inputs (the torque command aside: it comes from an earlier control
    tick) that the schedule has the block consume at a tick it runs, not a control tick for the valve loop."""
    table, schedule = graph(robot), schedule_of(robot)
    for node, role in roles_of(robot).items():
        if node in ("plant", RECORDER):
            assert role.trigger is None and role.every == 1
            continue
        kind = table.kind(node)
        tick = 1 if kind == "valve_loop" else schedule.control_period_ticks
        assert schedule.runs_at(kind, tick)
        names = tuple(table.local(node, t) for t in table.inputs_of(node))
        awaited = [name for name, _ in schedule.inputs_of(kind, names)(tick) if name != "torque_command"]
        assert role.trigger == awaited[-1], node
        assert role.every == (1 if kind == "valve_loop" else schedule.control_period_ticks), node


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--robot", "leg", "--layout", "composed-legs"], "no layout 'composed-legs' for --robot leg"),
        (["--robot", "quadruped", "--layout", "nodes", "--role", "xf/controller"], "xf/controller"),
        (["--robot", "quadruped", "--role", "plant"], "--role needs one --layout"),
    ],
)
def test_a_layout_or_role_the_graph_does_not_have_exits_2_with_one_line(args: list[str], message: str) -> None:
    result = subprocess.run(
        [sys.executable, "-m", "sap_leg.tools.bench.floor", *args], capture_output=True, text=True, timeout=60
    )
    assert result.returncode == 2 and result.stdout == ""
    last = result.stderr.strip().splitlines()[-1]
    assert message in last and "Traceback" not in result.stderr


def test_the_traffic_a_tick_is_the_tables_rates() -> None:
    """The leg by hand: the plant's actuator_state, joint_states, foot_wrench, contact and the valve loop's
    valve_currents every tick (5), leg_state, reference, ground_estimate, torque_command and parameter_estimate
    every third (5/3), /tf every 20th; its nodes take leg_state twice (controller, coordinator), reference and
    torque_command once a control period, actuator_state and valve_currents once a tick. The quadruped has four
    such legs, one /tf, the body's odometry every tick to the gait coordinator, and the body level's support
    every third, for the recorder."""
    from sap_leg.tools.bench.floor import traffic

    publishes, to_nodes, to_recorder = traffic("leg")
    assert publishes == pytest.approx(5 + 5 / 3 + 1 / 20) and to_recorder == publishes
    assert to_nodes == pytest.approx(2 + 4 / 3)
    publishes, to_nodes, to_recorder = traffic("quadruped")
    assert publishes == pytest.approx(4 * (5 + 5 / 3) + 1 / 20 + 1 + 1 / 3) and to_recorder == publishes
    assert to_nodes == pytest.approx(4 * (2 + 4 / 3) + 1)
