"""config/foxglove/sap_leg.json: every plotted path names a field the graph's messages (or the layout's
user scripts) have, and the scripts' constants are the stage12 plant's."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from sap_leg.core.config import load_scenario
from sap_leg.nodes.topics import TOPICS
from sap_leg.tools.bag.schemas import typestore

LAYOUT = Path(__file__).resolve().parents[3] / "config" / "foxglove" / "sap_leg.json"


def _layout() -> dict:
    return json.loads(LAYOUT.read_text(encoding="utf-8"))


def _scripts() -> dict[str, tuple[list[str], str]]:
    """output topic -> (its Output fields, source)."""
    out = {}
    for script in _layout()["userNodes"].values():
        source = script["sourceCode"]
        topic = re.search(r'export const output = "([^"]+)"', source).group(1)  # type: ignore[union-attr]
        fields = re.findall(r"(\w+): number", re.search(r"type Output = \{([^}]*)\}", source).group(1))  # type: ignore[union-attr]
        out[topic] = (fields, source)
    return out


def _field_exists(store, msgtype: str, path: str) -> bool:
    """Does ``path`` (``a.b[1].c``) name a field of ``msgtype``?"""
    current = msgtype
    for part in path.split("."):
        name, index = re.fullmatch(r"(\w+)(?:\[(\d+)\])?", part).groups()  # type: ignore[union-attr]
        fields = dict(store.fielddefs[current][1])
        if name not in fields:
            return False
        kind, sub = fields[name]
        if index is not None:
            if kind.name not in ("ARRAY", "SEQUENCE"):
                return False
            element, length = sub
            if kind.name == "ARRAY" and int(index) >= length:
                return False
            kind, sub = element
        current = sub if kind.name == "NAME" else None
    return True


def _paths() -> list[str]:
    return [p["value"] for cfg in _layout()["configById"].values() for p in cfg.get("paths", [])]


def test_every_plotted_path_is_a_field_of_its_topic() -> None:
    store = typestore()
    types = {f"/sap/leg/{s.name}": s.type_name for s in TOPICS}
    scripts = _scripts()
    paths = _paths()
    assert len(paths) >= 12
    for path in paths:
        topic, _, field = path.partition(".")
        if topic in scripts:
            assert field in scripts[topic][0], path
        else:
            assert topic in types, path
            assert _field_exists(store, types[topic], field), path


def test_the_panels_a_reader_of_the_paper_wants_are_there() -> None:
    paths = set(_paths())
    assert {"/studio_script/force.F_ey", "/sap/leg/reference.force[1]"} <= paths  # F_ey vs F_dy
    assert {
        "/studio_script/foot.x",
        "/studio_script/foot.y",
        "/sap/leg/reference.position[0]",
        "/sap/leg/reference.position[1]",
    } <= paths
    assert {"/sap/leg/valve_currents.current[0]", "/sap/leg/valve_currents.current[1]"} <= paths
    assert {"/sap/leg/ground_estimate.height", "/studio_script/foot.y_e_true"} <= paths
    assert {f"/sap/leg/parameter_estimate.theta_hat[{i}]" for i in range(4)} <= paths
    assert any(key.startswith("DiagnosticSummary!") for key in _layout()["configById"])


def _constant(source: str, name: str) -> float:
    return float(re.search(rf"const {name} = (-?[0-9.]+);", source).group(1))  # type: ignore[union-attr]


def test_the_scripts_constants_are_the_stage12_plants() -> None:
    plant = load_scenario("stage12").plant
    scripts = _scripts()
    foot = scripts["/studio_script/foot"][1]
    assert (_constant(foot, "L1"), _constant(foot, "L2")) == pytest.approx(tuple(plant.link_lengths_m))
    assert _constant(foot, "Y_E_TRUE") == pytest.approx(plant.ground_height_m)
    force = scripts["/studio_script/force"][1]
    assert _constant(force, "PAD_MASS_KG") == pytest.approx(plant.pad_mass_kg)
    assert _constant(force, "GRAVITY_M_S2") == pytest.approx(plant.gravity_m_s2)


def test_the_scripts_formulas_are_the_cores() -> None:
    """The foot script's G(q) is fk_scalar's, the force script's tare is tare_wrench's (as text: the
    scripts run in Foxglove, not here)."""
    scripts = _scripts()
    foot = scripts["/studio_script/foot"][1]
    assert (
        "x: L1 * Math.cos(q1) + L2 * Math.cos(q1 + q2)" in foot
        and "y: L1 * Math.sin(q1) + L2 * Math.sin(q1 + q2)" in foot
    )
    import numpy as np

    from sap_leg.core.impedance import tare_wrench
    from sap_leg.core.leg import fk_scalar

    q1, q2 = -1.2, 0.7
    assert fk_scalar(q1, q2, 0.3, 0.3) == pytest.approx(
        (0.3 * np.cos(q1) + 0.3 * np.cos(q1 + q2), 0.3 * np.sin(q1) + 0.3 * np.sin(q1 + q2))
    )
    force = scripts["/studio_script/force"][1]
    assert "F_ey: event.message.wrench.force.y + PAD_MASS_KG * GRAVITY_M_S2" in force
    assert tare_wrench(np.array([0.0, -2.0]), 0.25, 9.81)[1] == pytest.approx(-2.0 + 0.25 * 9.81)


def test_the_3d_panel_draws_the_published_urdf_over_the_belt() -> None:
    """The 3D panel's robot is the URDF the plant publishes (/robot_description) in the frames of /tf,
    followed from the root frame; its grid lies at the stage12 plant's belt (REP 103: z up)."""
    from sap_leg.core.robot_description import ROOT_FRAME

    panel = _layout()["configById"]["3D!leg"]
    layers = {layer["layerId"]: layer for layer in panel["layers"].values()}
    urdf, grid = layers["foxglove.Urdf"], layers["foxglove.Grid"]
    assert (urdf["sourceType"], urdf["topic"]) == ("topic", "/robot_description")
    assert "/robot_description" in {s.name for s in TOPICS}
    assert panel["followTf"] == grid["frameId"] == ROOT_FRAME
    assert grid["position"] == [0, 0, pytest.approx(load_scenario("stage12").plant.ground_height_m)]
    assert "3D!leg" in json.dumps(_layout()["layout"])


# --- config/foxglove/sap_quadruped.json: the robot's layout ---------------------------------------------

ROBOT_LAYOUT = LAYOUT.with_name("sap_quadruped.json")


def _robot_layout() -> dict:
    return json.loads(ROBOT_LAYOUT.read_text(encoding="utf-8"))


def test_every_plotted_path_of_the_robots_layout_is_a_field_of_its_topic() -> None:
    from sap_leg.core.wiring import ROBOT_GRAPH

    store = typestore()
    types = {ROBOT_GRAPH.full_name(t.name): t.type_name for t in ROBOT_GRAPH.topics}
    layout = _robot_layout()
    scripts = {}
    for script in layout["userNodes"].values():
        source = script["sourceCode"]
        topic = re.search(r'export const output = "([^"]+)"', source).group(1)  # type: ignore[union-attr]
        fields = re.findall(r"(\w+): number", re.search(r"type Output = \{([^}]*)\}", source).group(1))  # type: ignore[union-attr]
        inputs = re.findall(r'"(/[^"]+)"', re.search(r"export const inputs = \[([^\]]*)\]", source).group(1))  # type: ignore[union-attr]
        assert set(inputs) <= set(types), inputs
        scripts[topic] = fields
    paths = [p["value"] for cfg in layout["configById"].values() for p in cfg.get("paths", [])]
    for path in paths:
        topic, _, field = path.partition(".")
        if topic in scripts:
            assert field in scripts[topic], path
        else:
            assert topic in types and _field_exists(store, types[topic], field), path
    for leg in ("lf", "rf", "lh", "rh"):  # each leg's F_ey against its F_dy, its ground estimate
        assert {f"/sap/{leg}/foot_wrench.wrench.force.y", f"/sap/{leg}/reference.force[1]"} <= set(paths), leg
        assert f"/sap/{leg}/ground_estimate.height" in paths
    assert {"/sap/body/odometry.pose.pose.position.z", "/studio_script/trunk.pitch_deg"} <= set(paths)
    assert any(key.startswith("DiagnosticSummary!") for key in layout["configById"])
    for key in layout["configById"]:
        assert key in json.dumps(layout["layout"]), key  # every panel is placed


def test_the_robots_3d_panel_draws_its_urdf_in_odom_over_the_belt() -> None:
    from sap_leg.core.robot_description import ODOM_FRAME

    panel = _robot_layout()["configById"]["3D!robot"]
    layers = {layer["layerId"]: layer for layer in panel["layers"].values()}
    urdf, grid = layers["foxglove.Urdf"], layers["foxglove.Grid"]
    assert (urdf["sourceType"], urdf["topic"]) == ("topic", "/robot_description")
    assert panel["followTf"] == grid["frameId"] == ODOM_FRAME and grid["position"] == [0, 0, 0]  # the belt


def test_the_robots_pitch_script_is_the_cores_quaternion_inverse() -> None:
    import math

    from sap_leg.core.plant_quadruped import pitch_of_quaternion, pitch_quaternion

    (script,) = _robot_layout()["userNodes"].values()
    assert "pitch_deg: (-2 * Math.atan2(q.y, q.w) * 180) / Math.PI" in script["sourceCode"]
    y, w = pitch_quaternion(0.1)
    assert (-2 * math.atan2(y, w) * 180) / math.pi == pytest.approx(math.degrees(pitch_of_quaternion(y, w)))
    assert pitch_of_quaternion(y, w) == pytest.approx(0.1)


@pytest.mark.parametrize(
    ("topic", "namespace", "served"),
    [
        ("/sap/lf/joint_states", "/sap", True),
        ("/sap/body/odometry", "/sap", True),
        ("/tf", "/sap", True),  # the robot's picture is global, as the single leg's
        ("/robot_description", "/sap/leg", True),
        ("/sap/lf/joint_states", "/sap/leg", False),
        ("/tf", "/bench2", False),  # a graph in its own namespace has its picture inside it
        ("/bench2/tf", "/bench2", True),
    ],
)
def test_the_bridge_serves_a_graphs_own_topics_and_its_global_picture(topic: str, namespace: str, served: bool) -> None:
    from sap_leg.tools.ros.foxglove import _in_namespace

    assert _in_namespace(topic, namespace) is served
