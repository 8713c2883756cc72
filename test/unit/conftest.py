"""Fixtures of the in-process node tests: params files of a scenario, rclpy initialised with ros args."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
import rclpy

from sap_leg.core.config import load_scenario
from sap_leg.tools.params_files import write_params_files


@pytest.fixture
def params_dir(tmp_path: Path) -> Path:
    """Params files of stage12 in lockstep mode."""
    write_params_files(load_scenario("stage12"), tmp_path, {"mode": "lockstep", "duration_s": 1.0})
    return tmp_path


@pytest.fixture
def ros(monkeypatch: pytest.MonkeyPatch):
    """rclpy initialised with the given ros args (for the global context the nodes use)."""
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
