"""``sapleg bag play``'s bad input: each exits 2 with one line naming what is wrong, before anything is
published; and the QoS a topic is played with, from its recorded offers."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from bagfactory import write_reference_bag


def play(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "sap_leg.tools.cli", "bag", "play", *args],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )


@pytest.fixture(scope="module")
def small_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    bag = tmp_path_factory.mktemp("play") / "bag"
    write_reference_bag(bag, seconds=0.05)
    return bag


def _one_error_line(result: subprocess.CompletedProcess[str]) -> str:
    assert result.returncode == 2, (result.stdout, result.stderr)
    lines = [line for line in result.stderr.splitlines() if "discovery" not in line]
    assert len(lines) == 1, result.stderr
    assert "error:" in lines[0]
    return lines[0]


def test_missing_directory(tmp_path: Path) -> None:
    assert "no such bag directory" in _one_error_line(play(str(tmp_path / "nope")))


def test_a_directory_that_is_not_a_bag(tmp_path: Path) -> None:
    assert "not a rosbag2 directory (no metadata.yaml)" in _one_error_line(play(str(tmp_path)))


def test_a_damaged_bag(tmp_path: Path) -> None:
    (tmp_path / "metadata.yaml").write_text("rosbag2_bagfile_information: [not, a, mapping\n")
    assert "cannot read the bag" in _one_error_line(play(str(tmp_path)))


def test_a_topic_the_bag_does_not_have(small_bag: Path) -> None:
    line = _one_error_line(play(str(small_bag), "--topics", "/nope"))
    assert "the bag has no topic /nope" in line and "/sap/leg/joint_states" in line


def test_an_exclude_that_leaves_nothing(small_bag: Path) -> None:
    assert "no topic left to play" in _one_error_line(play(str(small_bag), "-x", "."))


def test_an_exclude_that_is_not_a_regex(small_bag: Path) -> None:
    assert "is not a regular expression" in _one_error_line(play(str(small_bag), "-x", "(["))


@pytest.mark.parametrize("remap", ["chatter:=/talk", "/chatter=/talk", "/chatter:=talk"])
def test_a_malformed_remap(small_bag: Path, remap: str) -> None:
    assert "expected OLD:=NEW" in _one_error_line(play(str(small_bag), "--remap", remap))


@pytest.mark.parametrize(
    ("option", "value"),
    [
        ("-r", "0"),
        ("-r", "-1"),
        ("-r", "fast"),
        ("--clock", "0"),
        ("--start-offset", "-1"),
        ("--playback-duration", "0"),
        ("--delay", "nan"),
    ],
)
def test_bad_numbers(small_bag: Path, option: str, value: str) -> None:
    assert value in _one_error_line(play(str(small_bag), option, value))


def test_a_start_offset_past_the_end(small_bag: Path) -> None:
    assert "past the bag's end" in _one_error_line(play(str(small_bag), "--start-offset", "10"))


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        (
            "/sap/leg/joint_states: {reliability: sometimes}",
            "reliability 'sometimes' is not one of reliable, best_effort",
        ),
        ("/sap/leg/joint_states: {depth: 0}", "depth 0 is not an integer >= 1"),
        ("/sap/leg/joint_states: {deadline: {sec: 1, nsec: 0}}", "unsupported QoS setting 'deadline'"),
        ("joint_states: {depth: 5}", "'joint_states' is not an absolute topic name"),
        ("[1, 2]", "expected a mapping of topic names"),
        ("/a: [", "not a YAML file"),
    ],
)
def test_bad_qos_overrides(small_bag: Path, tmp_path: Path, text: str, expected: str) -> None:
    path = tmp_path / "qos.yaml"
    path.write_text(text)
    line = _one_error_line(play(str(small_bag), "--qos-profile-overrides-path", str(path)))
    assert expected in line and str(path) in line


def test_a_missing_qos_overrides_file(small_bag: Path, tmp_path: Path) -> None:
    assert "cannot read the QoS overrides file" in _one_error_line(
        play(str(small_bag), "--qos-profile-overrides-path", str(tmp_path / "no.yaml"))
    )


def test_a_bag_whose_types_are_not_installed(tmp_path: Path) -> None:
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore, get_types_from_msg

    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(get_types_from_msg("float64 x", "elsewhere_msgs/msg/Thing"))
    bag = tmp_path / "other"
    with Writer(bag, version=9) as writer:
        conn = writer.add_connection("/thing", "elsewhere_msgs/msg/Thing", typestore=store)
        writer.write(
            conn, 1, store.serialize_cdr(store.types["elsewhere_msgs/msg/Thing"](x=1.0), "elsewhere_msgs/msg/Thing")
        )
    result = play(str(bag))
    assert "[play] skipping /thing: type elsewhere_msgs/msg/Thing is not installed here" in result.stderr
    assert "none of the selected topics has a message type installed here" in result.stderr and result.returncode == 2


def test_recorded_offers_choose_reliability_durability_and_depth() -> None:
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

    from sap_leg.tools.bag.play import DEFAULT_DEPTH, recorded_qos

    def offer(reliability: QosReliability, durability: QosDurability, depth: int = 0) -> Qos:
        t = QosTime(0, 0)
        return Qos(QosHistory.KEEP_LAST, depth, reliability, durability, t, t, QosLiveliness.AUTOMATIC, t, False)

    agreed = recorded_qos([offer(QosReliability.BEST_EFFORT, QosDurability.TRANSIENT_LOCAL, 5000)] * 2)
    assert (agreed.reliability, agreed.durability, agreed.depth) == (
        ReliabilityPolicy.BEST_EFFORT,
        DurabilityPolicy.TRANSIENT_LOCAL,
        5000,
    )
    mixed = recorded_qos(
        [
            offer(QosReliability.BEST_EFFORT, QosDurability.VOLATILE),
            offer(QosReliability.RELIABLE, QosDurability.TRANSIENT_LOCAL),
        ]
    )
    assert (mixed.reliability, mixed.durability, mixed.depth) == (
        ReliabilityPolicy.RELIABLE,
        DurabilityPolicy.VOLATILE,
        DEFAULT_DEPTH,
    )
    none = recorded_qos([])
    assert (none.reliability, none.durability) == (ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE)
