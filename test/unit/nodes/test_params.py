"""Node parameters: declared from the config dataclasses with descriptors, loaded from a params file
written by `sapleg params`, validated with the same one-line errors; the gains marked live writable (each
set validated as at start, applied from the node's next run), every other parameter read-only."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from rclpy.parameter import Parameter

from sap_leg.core.config import ConfigError, ControllerParams, load_scenario


def test_params_files_hold_every_field_and_no_sim_time(params_dir: Path) -> None:
    """Every node computes from its inputs' stamps (graph time), none from /clock: use_sim_time is false
    for all (a node on sim time would run a /clock callback per tick)."""
    import yaml

    controller = yaml.safe_load((params_dir / "controller.yaml").read_text())["/**"]["ros__parameters"]
    plant = yaml.safe_load((params_dir / "plant.yaml").read_text())["/**"]["ros__parameters"]
    assert controller["use_sim_time"] is False and plant["use_sim_time"] is False
    assert controller["theta_hat_0"] == [0.0, 0.5, 0.0, 0.5] and controller["mode"] == "lockstep"
    assert plant["ground_height_m"] == -0.48 and "theta_hat_0" not in plant  # the plant's truth stays in the plant


def _subscribed(node) -> set[str]:
    """The topics the ROS graph sees ``node`` subscribe to (its data subscriptions are taken by its data
    thread, outside rclpy's executor bookkeeping: the graph is what tools see)."""
    return {name for name, _ in node.get_subscriber_names_and_types_by_node(node.get_name(), node.get_namespace())}


def test_controller_node_declares_and_loads_its_parameters(ros, params_dir: Path) -> None:
    ros("-r", "__ns:=/sap/leg", "--params-file", str(params_dir / "controller.yaml"))
    from sap_leg.nodes.controller import ControllerNode

    node = ControllerNode()
    try:
        assert node.params == load_scenario("stage12").controller
        d = node.describe_parameter("target_stiffness_n_per_m")
        assert "N/m" in d.description and "list of 2 numbers" in d.additional_constraints
        link = node.describe_parameter("gravity_m_s2")  # read-only: rclpy checks its range too
        assert link.floating_point_range[0].from_value == 0.0 and link.floating_point_range[0].to_value == 20.0
        gamma = node.describe_parameter("gamma_mass")  # live: the block's validator checks it
        assert not gamma.floating_point_range and "a number in [0, 1000]" in gamma.additional_constraints
        topics = {p.topic_name for p in node.publishers}
        assert {"/sap/leg/torque_command", "/sap/leg/parameter_estimate", "/diagnostics"} <= topics
        assert _subscribed(node) == {"/sap/leg/leg_state", "/sap/leg/reference"}
    finally:
        node.destroy_node()


def test_only_the_live_gains_are_writable_and_a_set_is_validated_as_at_start(ros, params_dir: Path) -> None:
    """The descriptors: the gains a user tunes (M, B, K, Gamma, A) writable, every other parameter
    read-only with the reason. A bad value is refused with the start-up validator's line and changes
    nothing; a good one is held until the next tick the block runs, then applied to the core."""
    from sap_leg.core.config import live_fields

    ros("--params-file", str(params_dir / "controller.yaml"))
    from sap_leg.nodes.controller import ControllerNode

    node = ControllerNode()
    try:
        names = [f.name for f in dataclasses.fields(node.params)]
        writable = [name for name in names if not node.describe_parameter(name).read_only]
        assert (
            writable
            == list(live_fields(ControllerParams))
            == [
                "target_inertia_kg",
                "target_damping_n_s_per_m",
                "target_stiffness_n_per_m",
                "gamma_inertia",
                "gamma_mass",
                "sliding_gain_per_s",
            ]
        )
        assert "read only: a belief or the structure" in node.describe_parameter("theta_hat_0").description
        assert "read only: it shapes the graph" in node.describe_parameter("control_period_ticks").description
        for parameter, reason in (
            (
                Parameter("gamma_mass", Parameter.Type.DOUBLE, -1.0),
                "key 'gamma_mass': value -1.0 is not allowed; expected a number in [0, 1000] (kg s^2/m^2)",
            ),
            (
                Parameter("target_inertia_kg", Parameter.Type.DOUBLE_ARRAY, [0.0, 1.0]),
                "key 'target_inertia_kg': value [0.0, 1.0] is not allowed; expected a list of 2 numbers in (0, 1000]",
            ),
            (Parameter("theta_hat_0", Parameter.Type.DOUBLE_ARRAY, [0.0] * 4), "read-only parameter: theta_hat_0"),
        ):
            result = node.set_parameters([parameter])[0]
            assert not result.successful and reason in result.reason, result.reason
        assert node.get_parameter("gamma_mass").value == 2.0 and node.params.gamma_mass == 2.0
        np.testing.assert_array_equal(node.get_parameter("target_inertia_kg").value, node.params.target_inertia_kg)
        vector = node.core.vector.copy()
        assert node.set_parameters([Parameter("gamma_mass", Parameter.Type.DOUBLE, 4.0)])[0].successful
        assert node.params.gamma_mass == 2.0 and np.array_equal(node.core.vector, vector)  # held for the next tick
        node.apply_retune(node.next_tick())
        assert node.params.gamma_mass == 4.0 and node.core.params.gamma_mass == 4.0 and node.gain_changes == 1
        assert node.get_parameter("gamma_mass").value == 4.0
    finally:
        node.destroy_node()


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (
            lambda text: text.replace("gamma_mass: 2.0", "gamma_mass: -2.0"),
            r"key 'gamma_mass': value -2.0 is not allowed; expected a number in \[0, 1000\]",
        ),
        (
            lambda text: text.replace("gamma_mass: 2.0", "gamma_mass: 2"),
            r"key 'gamma_mass': value 2 is not allowed.*written with a dot",
        ),
        (
            lambda text: "\n".join(line for line in text.splitlines() if "sliding_gain_per_s" not in line),
            r"missing key 'sliding_gain_per_s'",
        ),
    ],
    ids=["out_of_range", "integer_for_a_float", "missing"],
)
def test_a_bad_params_file_is_reported_against_the_file(ros, params_dir: Path, edit, message: str) -> None:
    path = params_dir / "controller.yaml"
    path.write_text(edit(path.read_text()))
    ros("--params-file", str(path))
    from sap_leg.nodes.controller import ControllerNode

    with pytest.raises(ConfigError, match=rf"{path}: {message}"):
        ControllerNode()


@pytest.mark.parametrize(
    ("module", "cls", "publishes", "subscribes"),
    [
        (
            "plant",
            "PlantNode",
            {"leg_state", "joint_states", "foot_wrench", "actuator_state", "contact"},
            {"valve_currents"},
        ),
        ("coordinator", "CoordinatorNode", {"reference", "ground_estimate"}, {"leg_state"}),
        ("valve_loop", "ValveLoopNode", {"valve_currents"}, {"actuator_state", "torque_command"}),
    ],
)
def test_every_node_wires_the_topics_of_the_design(
    ros, params_dir: Path, module: str, cls: str, publishes: set, subscribes: set
) -> None:
    import importlib

    ros("-r", "__ns:=/sap/leg", "--params-file", str(params_dir / f"{module}.yaml"))
    node = getattr(importlib.import_module(f"sap_leg.nodes.{module}"), cls)()
    try:
        assert {f"/sap/leg/{t}" for t in publishes} <= {p.topic_name for p in node.publishers}
        assert {f"/sap/leg/{t}" for t in subscribes} == _subscribed(node)  # nothing it does not use
    finally:
        node.destroy_node()


def test_controller_params_match_the_dataclass_fields(ros, params_dir: Path) -> None:
    import dataclasses

    ros("--params-file", str(params_dir / "controller.yaml"))
    from sap_leg.nodes.controller import ControllerNode

    node = ControllerNode()
    try:
        declared = {name for name in node._parameters}
        assert {f.name for f in dataclasses.fields(ControllerParams)} <= declared
    finally:
        node.destroy_node()


def test_a_node_advertises_only_what_the_wiring_table_gives_it(ros, params_dir: Path) -> None:
    ros("--params-file", str(params_dir / "controller.yaml"))
    from sap_leg.nodes.controller import ControllerNode

    node = ControllerNode()
    try:
        with pytest.raises(ValueError, match=r"controller does not publish 'valve_currents' \(sap_leg.core.wiring\)"):
            node.advertise("valve_currents")
    finally:
        node.destroy_node()
