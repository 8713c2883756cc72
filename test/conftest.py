"""Shared fixtures: the project's scenarios, loaded once per test session; params files and rclpy for
the in-process node tests. (One conftest per directory is imported as the module ``conftest``: the
integration tests import theirs by that name, so the unit tests keep their fixtures here.)"""

from __future__ import annotations

import os
import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from sap_leg.core.config import Scenario, load_scenario
from sap_leg.core.plant import plant_parameter_vector
from sap_leg.core.reference_run import simulate
from sap_leg.tools.graph.contract import DISCOVERY_VARIABLES
from sap_leg.tools.ros.params_files import write_params_files


def pytest_configure(config: pytest.Config) -> None:
    """Under pytest-xdist (scripts/test.sh), each worker's in-process nodes in a ROS domain of their own
    (224 + its index; the graphs of test/integration take 101-220, sap_leg's recorder error test 231)."""
    worker = os.environ.get("PYTEST_XDIST_WORKER", "")
    if worker.startswith("gw") and worker[2:].isdigit():
        os.environ["ROS_DOMAIN_ID"] = str(224 + int(worker[2:]) % 7)


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Mark the tests of test/unit ``unit`` (scripts/test.sh --quick: ``-m "unit or smoke"``)."""
    unit = Path(__file__).parent / "unit"
    for item in items:
        if unit in item.path.parents:
            item.add_marker(pytest.mark.unit)


DISCOVERY_ENVIRONMENT = (*DISCOVERY_VARIABLES, "ROS_DOMAIN_ID")
"""The variables that decide how a process started later discovers the graph (transport, range, domain)."""


@pytest.fixture(autouse=True)
def discovery_environment_unchanged() -> Iterator[None]:
    """Every test leaves this process's :data:`DISCOVERY_ENVIRONMENT` as it found it (after its monkeypatch
    undid its own changes): the graphs and tools later tests start copy this environment. test_live_gains's
    in-process client once left FASTRTPS_DEFAULT_PROFILES_FILE set (sap_leg.tools.cli.discovery writes
    os.environ, and monkeypatch.delenv of an unset variable undoes nothing), and every graph the realtime
    part started after it ran on rmw's own LOCALHOST with shared memory, not on the graph's loopback UDP."""
    before = {name: os.environ.get(name) for name in DISCOVERY_ENVIRONMENT}
    yield
    changed = {name: (was, now) for name, was in before.items() if (now := os.environ.get(name)) != was}
    if changed:
        pytest.fail(
            "the test changed this process's discovery environment and left it so: "
            + ", ".join(f"{name} {was!r} -> {now!r}" for name, (was, now) in changed.items())
        )


@pytest.fixture(scope="session")
def stage12() -> Scenario:
    return load_scenario("stage12")


@pytest.fixture(scope="session")
def plant_vector(stage12: Scenario) -> np.ndarray:
    return plant_parameter_vector(stage12.plant)


@pytest.fixture(scope="session")
def paper_runs() -> dict[str, dict]:
    """The four scenarios of section 4, 8 s each, with their metrics."""
    from sap_leg.core.metrics import scenario_metrics

    out = {}
    for name in ("exact", "fixed", "stage1", "stage12"):
        scenario = load_scenario(name)
        result = simulate(scenario=scenario, duration_s=8.0)
        out[name] = {
            "trace": result.trace,
            "metrics": scenario_metrics(result.trace, scenario, duration_s=8.0, wall_s=result.wall_s),
        }
    return out


@pytest.fixture
def params_dir(tmp_path: Path) -> Path:
    """Params files of stage12 in lockstep mode."""
    write_params_files(load_scenario("stage12"), tmp_path, {"mode": "lockstep", "duration_s": 1.0})
    return tmp_path


@pytest.fixture
def ros(monkeypatch: pytest.MonkeyPatch):
    """rclpy initialised with the given ros args (for the global context the nodes use)."""
    rclpy = pytest.importorskip("rclpy")  # the core maths tests run where ROS is not installed
    started = []

    def init(*ros_args: str) -> None:
        argv = ["test_node", "--ros-args", *ros_args]
        monkeypatch.setattr(sys, "argv", argv)
        rclpy.init(args=argv)
        started.append(True)

    yield init
    if started and rclpy.ok():
        rclpy.shutdown()


@pytest.fixture
def realtime_params_dir(tmp_path: Path) -> Path:
    """Params files of stage12 in realtime mode."""
    out = tmp_path / "realtime"
    write_params_files(load_scenario("stage12"), out, {"mode": "realtime", "duration_s": 1.0})
    return out
