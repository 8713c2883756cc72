"""Node parameters: declared from the config dataclasses with descriptors, loaded from a params file
written by `sapleg params`, validated with the same one-line errors, read-only (every set at run time refused)."""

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
        gamma = node.describe_parameter("gamma_mass")
        assert gamma.floating_point_range[0].from_value == 0.0 and gamma.floating_point_range[0].to_value == 1000.0
        topics = {p.topic_name for p in node.publishers}
        assert {"/sap/leg/torque_command", "/sap/leg/parameter_estimate", "/diagnostics"} <= topics
        assert _subscribed(node) >= {"/sap/leg/joint_states", "/sap/leg/foot_wrench", "/sap/leg/reference"}
    finally:
        node.destroy_node()


def test_every_parameter_is_read_only_and_every_set_is_refused(ros, params_dir: Path) -> None:
    """The nodes read their parameters once at start: the descriptors say read-only, and rclpy refuses
    a set at run time whatever the value (in range, out of range, an array)."""
    ros("--params-file", str(params_dir / "controller.yaml"))
    from sap_leg.nodes.controller import ControllerNode

    node = ControllerNode()
    try:
        names = [f.name for f in dataclasses.fields(node.params)]
        assert names and all(node.describe_parameter(name).read_only for name in names)
        for parameter in (
            Parameter("gamma_mass", Parameter.Type.DOUBLE, -1.0),
            Parameter("gamma_mass", Parameter.Type.DOUBLE, 1.0),
            Parameter("target_inertia_kg", Parameter.Type.DOUBLE_ARRAY, [0.0, 1.0]),
        ):
            result = node.set_parameters([parameter])[0]
            assert not result.successful and result.reason == f"Trying to set a read-only parameter: {parameter.name}."
        assert node.get_parameter("gamma_mass").value == 2.0 and node.params.gamma_mass == 2.0
        np.testing.assert_array_equal(node.get_parameter("target_inertia_kg").value, node.params.target_inertia_kg)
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
        ("plant", "PlantNode", {"joint_states", "foot_wrench", "actuator_state", "contact"}, {"valve_currents"}),
        ("coordinator", "CoordinatorNode", {"reference", "ground_estimate"}, {"joint_states", "foot_wrench"}),
        ("valve_loop", "ValveLoopNode", {"valve_currents"}, {"joint_states", "actuator_state", "torque_command"}),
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
        assert {f"/sap/leg/{t}" for t in subscribes} <= _subscribed(node)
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
