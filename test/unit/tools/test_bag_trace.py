"""``sapleg analyze`` and ``report`` offline: a bag written from the reference run analyses back to the
same trace; every bad bag exits 2 with one line saying which; the recorder's stamp-gap count."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from bagfactory import write_reference_bag

from sap_leg.tools.bag.record import stamp_gaps


def sapleg(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "sap_leg.tools.cli", *args], capture_output=True, text=True, timeout=300, check=False
    )


@pytest.fixture(scope="module")
def good_bag(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    path = tmp_path_factory.mktemp("bags") / "good"
    return path, write_reference_bag(path, seconds=3.6)


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_a_bag_of_the_reference_run_analyses_back_to_its_trace(tmp_path: Path, storage: str) -> None:
    bag = tmp_path / "bag"
    trace = write_reference_bag(bag, seconds=3.9, storage=storage)
    result = sapleg("analyze", str(bag), "--out", str(tmp_path / "out"))  # scenario from the bag's custom_data
    assert result.returncode == 0, result.stderr
    with np.load(tmp_path / "out" / "trace.npz") as analysed:
        for name in ("q", "x", "F_e", "i", "theta_hat", "ground_hat", "contact", "phase"):
            np.testing.assert_array_equal(analysed[name], trace[name], err_msg=name)
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert (
        metrics["samples"] == 3900 and len(metrics["force_err_contact_N"]) == 1
    )  # 3.2-3.8 s: the middle 60% of the first contact


def test_missing_bag_directory(tmp_path: Path) -> None:
    result = sapleg("analyze", str(tmp_path / "nope"), "--out", str(tmp_path / "out"))
    assert result.returncode == 2 and result.stderr.strip().splitlines() == [
        f"sapleg analyze: error: {tmp_path / 'nope'}: no such bag directory"
    ]


def test_a_directory_that_is_not_a_bag(tmp_path: Path) -> None:
    result = sapleg("analyze", str(tmp_path), "--scenario", "stage12", "--out", str(tmp_path / "out"))
    assert result.returncode == 2 and "not a rosbag2 directory (no metadata.yaml)" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def test_a_bag_without_a_topic_it_needs(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    write_reference_bag(bag, seconds=0.1, leave_out=("contact",))
    result = sapleg("analyze", str(bag), "--out", str(tmp_path / "out"))
    assert result.returncode == 2 and "the bag has no /sap/leg/contact" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def test_an_empty_storage_file(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    write_reference_bag(bag, seconds=0.1)
    (mcap,) = bag.glob("*.mcap")
    mcap.write_bytes(b"")
    result = sapleg("analyze", str(bag), "--out", str(tmp_path / "out"))
    assert result.returncode == 2 and f"{bag}: cannot read the bag" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def test_a_truncated_storage_file(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    write_reference_bag(bag, seconds=0.5)
    (mcap,) = bag.glob("*.mcap")
    data = mcap.read_bytes()
    mcap.write_bytes(data[: len(data) // 2])
    result = sapleg("analyze", str(bag), "--out", str(tmp_path / "out"))
    assert result.returncode == 2 and f"{bag}" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def test_a_bag_that_does_not_name_its_scenario(tmp_path: Path, good_bag: tuple[Path, dict]) -> None:
    import shutil

    bag = tmp_path / "bag"
    shutil.copytree(good_bag[0], bag)
    meta = bag / "metadata.yaml"
    meta.write_text(meta.read_text().replace("scenario: stage12", ""))
    result = sapleg("analyze", str(bag), "--out", str(tmp_path / "out"))
    assert result.returncode == 2 and "does not name its scenario; give --scenario" in result.stderr


def test_report_puts_runs_side_by_side(tmp_path: Path, good_bag: tuple[Path, dict]) -> None:
    for name in ("fixed", "stage12"):
        assert (
            sapleg("simulate", "--scenario", name, "--duration", "3.6", "--out", str(tmp_path / name)).returncode == 0
        )
    result = sapleg(
        "report",
        str(tmp_path / "fixed"),
        str(tmp_path / "stage12"),
        str(good_bag[0]),
        "--out",
        str(tmp_path / "report"),
    )
    assert result.returncode == 0, result.stderr
    page = (tmp_path / "report" / "report.html").read_text()
    assert page.count("<img") == 5 and "<th>fixed</th>" in page and "<th>good</th>" in page
    fixed = json.loads((tmp_path / "fixed" / "metrics.json").read_text())
    assert f"{1e3 * fixed['pos_rms_free_m']:.2f}" in page


def test_report_refuses_a_directory_that_is_no_run(tmp_path: Path) -> None:
    result = sapleg("report", str(tmp_path), "--out", str(tmp_path / "report"))
    assert result.returncode == 2 and "neither a bag nor a simulate/analyze output" in result.stderr


@pytest.mark.parametrize(
    ("stamps", "missing"),
    [
        (list(range(0, 1000)), 0),
        ([s for s in range(1000) if s not in (10, 11, 500)], 3),
        ([0, 3, 3, 6, 9, 12, 15, 18, 21, 24, 30], 1),
        ([1, 2, 5], 0),
    ],
)
def test_stamp_gaps_counts_missing_periods(stamps: list[int], missing: int) -> None:
    assert stamp_gaps(stamps) == missing


def test_parameter_changes_are_the_namespace_nodes_changed_parameters_at_their_stamped_ticks(tmp_path) -> None:
    """/parameter_events of a recording: a change of a leg node (stamped with the tick it applied from),
    a node's own start-up declarations (new, not changed) and another namespace's change; only the first
    is a live gain change. A bag without the topic has none."""
    import numpy as np
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    from sap_leg.tools.bag.trace import parameter_changes

    store = get_typestore(Stores.ROS2_JAZZY)  # its serializer writes what DDS delivers (rclpy's pads the end)
    t = store.types

    def event(node: str, tick: int, changed: bool) -> bytes:
        value = t["rcl_interfaces/msg/ParameterValue"](
            type=8,  # PARAMETER_DOUBLE_ARRAY
            bool_value=False,
            integer_value=0,
            double_value=0.0,
            string_value="",
            byte_array_value=np.zeros(0, np.uint8),
            bool_array_value=np.zeros(0, np.bool_),
            integer_array_value=np.zeros(0, np.int64),
            double_array_value=np.array([2000.0, 1500.0]),
            string_array_value=[],
        )
        parameters = [t["rcl_interfaces/msg/Parameter"](name="target_stiffness_n_per_m", value=value)]
        sec, nanosec = divmod(tick * 1_000_000, 1_000_000_000)
        msg = t["rcl_interfaces/msg/ParameterEvent"](
            stamp=t["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec),
            node=node,
            new_parameters=[] if changed else parameters,
            changed_parameters=parameters if changed else [],
            deleted_parameters=[],
        )
        return bytes(store.serialize_cdr(msg, "rcl_interfaces/msg/ParameterEvent"))

    bag = tmp_path / "events"
    writer = Writer(bag, version=8, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    events = writer.add_connection("/parameter_events", "rcl_interfaces/msg/ParameterEvent", typestore=store)
    for i, (node, tick, changed) in enumerate(
        [("/sap/leg/controller", 0, False), ("/sap/leg/controller", 4353, True), ("/other/controller", 99, True)]
    ):
        writer.write(events, i, event(node, tick, changed))
    writer.close()
    assert parameter_changes(bag, "/sap/leg", 1_000_000, ValueError) == [
        (4353, "/sap/leg/controller", [("target_stiffness_n_per_m", [2000.0, 1500.0])])
    ]
    empty = tmp_path / "none"
    writer = Writer(empty, version=8, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    writer.write(
        writer.add_connection("/chatter", "std_msgs/msg/String", typestore=store),
        0,
        b"\x00\x01\x00\x00\x01\x00\x00\x00\x00",
    )
    writer.close()
    assert parameter_changes(empty, "/sap/leg", 1_000_000, ValueError) == []
