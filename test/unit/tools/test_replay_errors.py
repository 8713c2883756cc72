"""``sapleg replay``'s bad input: each exits 2 with one line naming what is wrong, before a node starts;
and ``--set`` (sap_leg.core.config.with_settings) validated as a scenario file's overrides are."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from bagfactory import write_reference_bag

from sap_leg.core.config import ConfigError, load_scenario, with_settings


def replay(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "sap_leg.tools.cli", "replay", *args],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )


def _one_error_line(result: subprocess.CompletedProcess[str]) -> str:
    assert result.returncode == 2, (result.stdout, result.stderr)
    lines = [line for line in result.stderr.splitlines() if "discovery" not in line]
    assert len(lines) == 1, result.stderr
    return lines[0]


@pytest.fixture(scope="module")
def bag_without_reference(tmp_path_factory: pytest.TempPathFactory) -> Path:
    bag = tmp_path_factory.mktemp("replay") / "bag"
    write_reference_bag(bag, seconds=0.05, leave_out=("reference",))
    return bag


def test_missing_directory(tmp_path: Path) -> None:
    assert "no such bag directory" in _one_error_line(replay(str(tmp_path / "nope"), "--node", "controller"))


def test_a_directory_that_is_not_a_bag(tmp_path: Path) -> None:
    assert "not a rosbag2 directory" in _one_error_line(replay(str(tmp_path), "--node", "controller"))


def test_an_unknown_node(bag_without_reference: Path) -> None:
    line = _one_error_line(replay(str(bag_without_reference), "--node", "plant"))
    assert line == "sapleg replay: error: --node plant: expected one of coordinator, controller, valve_loop"


def test_a_bag_without_the_nodes_inputs(bag_without_reference: Path, tmp_path: Path) -> None:
    line = _one_error_line(replay(str(bag_without_reference), "--node", "controller", "--out", str(tmp_path)))
    assert "the bag has no /sap/leg/reference" in line


def test_a_bag_that_does_not_name_its_scenario(tmp_path: Path) -> None:
    from rosbags.rosbag2 import Writer

    with Writer(tmp_path / "bag", version=9):
        pass
    assert "does not name its scenario; give --scenario" in _one_error_line(
        replay(str(tmp_path / "bag"), "--node", "valve_loop")
    )


@pytest.mark.parametrize(
    ("setting", "expected"),
    [
        ("controller.gamma_mass", "expected block.key=VALUE"),
        ("gamma_mass=4", "expected block.key=VALUE"),
        ("pilot.gamma_mass=4", "unknown block 'pilot'"),
        ("controller.gamma=4", "unknown key 'controller.gamma'"),
        ("controller.gamma_mass=-4", "--set (controller): key 'gamma_mass': value -4 is not allowed"),
    ],
)
def test_a_bad_setting(bag_without_reference: Path, setting: str, expected: str) -> None:
    assert expected in _one_error_line(replay(str(bag_without_reference), "--node", "controller", "--set", setting))


def test_a_negative_tolerance(bag_without_reference: Path) -> None:
    assert "--tolerance -1.0 is not allowed" in _one_error_line(
        replay(str(bag_without_reference), "--node", "controller", "--tolerance", "-1")
    )


def test_settings_change_only_their_keys() -> None:
    base = load_scenario("stage12")
    changed = with_settings(
        base, ["controller.gamma_mass=4.0", "coordinator.gamma_e=[20, 20]", "plant.ground_height_m=-0.45"]
    )
    assert changed.controller.gamma_mass == 4.0 and changed.coordinator.gamma_e == (20.0, 20.0)
    assert changed.plant.ground_height_m == -0.45
    assert changed.controller.gamma_inertia == base.controller.gamma_inertia and changed.valve_loop == base.valve_loop
    assert with_settings(base, []) == base
    with pytest.raises(ConfigError, match=r"key 'gamma_e': value \[1, 2, 3\] is not allowed; expected a list of 2 "):
        with_settings(base, ["coordinator.gamma_e=[1, 2, 3]"])
