"""The contract launch_graph.sh prints for an external node: its start line carries the graph's discovery
variables (the launch's, as scripts/discovery.sh set them) and start_line reads them and the ROS arguments
back, as sapleg conform and a script do."""

from __future__ import annotations

from pathlib import Path

import pytest

from sap_leg.tools.graph.contract import DISCOVERY_VARIABLES, contract, start_line

PARAMS = "/**:\n  ros__parameters:\n    mode: realtime\n    qos_depth: 1000\n"
LOOPBACK = {
    "FASTRTPS_DEFAULT_PROFILES_FILE": "/x/config/fastdds_loopback.xml",
    "ROS_AUTOMATIC_DISCOVERY_RANGE": "SYSTEM_DEFAULT",
}


def _params(tmp_path: Path) -> Path:
    path = tmp_path / "controller.yaml"
    path.write_text(PARAMS, encoding="utf-8")
    return path


def _start(text: str) -> str:
    (line,) = [line for line in text.splitlines() if "start it:" in line]
    return line


def test_the_start_line_sets_the_launchs_discovery_and_reads_back(tmp_path: Path) -> None:
    params = _params(tmp_path)
    line = _start(contract("leg", "controller", "/sap/leg/controller", params, {**LOOPBACK, "HOME": "/root"}))
    assert line == (
        "  start it: FASTRTPS_DEFAULT_PROFILES_FILE=/x/config/fastdds_loopback.xml "
        "ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT YOUR_COMMAND --ros-args -r __ns:=/sap/leg "
        f"-r __node:=controller --params-file {params}"
    )
    env, ros_args = start_line(line) or ({}, [])
    assert env == LOOPBACK  # only the discovery variables, not the rest of the launch's environment
    assert ros_args == ["--ros-args", "-r", "__ns:=/sap/leg", "-r", "__node:=controller", "--params-file", str(params)]


def test_a_path_with_a_space_is_quoted_and_read_back_whole(tmp_path: Path) -> None:
    params = _params(tmp_path)
    given = {**LOOPBACK, "FASTRTPS_DEFAULT_PROFILES_FILE": "/my checkout/config/fastdds.xml"}
    env, _ = start_line(_start(contract("leg", "controller", "/sap/leg/controller", params, given))) or ({}, [])
    assert env["FASTRTPS_DEFAULT_PROFILES_FILE"] == "/my checkout/config/fastdds.xml"


@pytest.mark.parametrize("missing", DISCOVERY_VARIABLES)
def test_a_variable_the_launch_has_not_is_not_set(tmp_path: Path, missing: str) -> None:
    given = {k: v for k, v in LOOPBACK.items() if k != missing}
    env, _ = start_line(_start(contract("leg", "controller", "/sap/leg/controller", _params(tmp_path), given))) or (
        {"none": ""},
        [],
    )
    assert env == given


def test_a_line_that_is_not_the_start_line_is_none() -> None:
    assert start_line("  QoS: writers reliable and volatile") is None
    assert start_line("  start it: YOURCOMMAND --ros-args") is None
