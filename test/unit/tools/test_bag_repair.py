"""A recorder killed outright: its bag (the recorder's own SplitWriter, killed with SIGKILL in a child
process) is read up to the last flush by bag info and analyze, which say it was not closed, and
``sapleg bag reindex`` rewrites it closed."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from bagfactory import TOPIC_TYPES

HERE = Path(__file__).resolve().parent
KILLED_WRITER = """
import os, signal, sys
from pathlib import Path
sys.path.insert(0, {here!r})
from bagfactory import TOPIC_TYPES, reference_messages
from rosbags.rosbag2 import StoragePlugin
from sap_leg.tools.bag.record import SplitWriter
from sap_leg.tools.bag.schemas import typestore

_, messages = reference_messages(1.0)
writer = SplitWriter(Path({bag!r}), StoragePlugin.{storage}, None, {{"scenario": "stage12", "mode": "lockstep"}},
                     flush_period_s=1.0e9)
store = typestore()
for name, kind in TOPIC_TYPES.items():
    writer.add_topic("/sap/leg/" + name, kind, store)
for name, tick, data in messages:
    if tick in {flush_after} and name == "valve_currents":
        writer.write("/sap/leg/" + name, 10**12 + tick * 10**6, data)
        writer.flush()
        continue
    writer.write("/sap/leg/" + name, 10**12 + tick * 10**6, data)
os.kill(os.getpid(), signal.SIGKILL)  # the user's kill -9: nothing closes
"""


def _killed_bag(tmp_path: Path, flush_after: tuple[int, ...], storage: str = "MCAP") -> Path:
    bag = tmp_path / "bag"
    script = KILLED_WRITER.format(here=str(HERE), bag=str(bag), storage=storage, flush_after=set(flush_after))
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=False, timeout=300)
    assert result.returncode == -9, result.stderr
    assert not (bag / "metadata.yaml").exists()
    return bag


def sapleg(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "sap_leg.tools.cli", *args], capture_output=True, text=True, check=False, timeout=300
    )


def _joint_state_ticks(bag: Path) -> list[int]:
    from rosbags.rosbag2 import Reader

    with Reader(bag) as reader:
        conns = [c for c in reader.connections if c.topic == "/sap/leg/joint_states"]
        return sorted((t - 10**12) // 10**6 for _, t, _ in reader.messages(connections=conns))


@pytest.mark.parametrize("storage", ["MCAP", "SQLITE3"])
def test_bag_info_reads_a_killed_recorders_bag_up_to_its_last_flush(tmp_path: Path, storage: str) -> None:
    bag = _killed_bag(tmp_path, flush_after=(299, 599), storage=storage)
    result = sapleg("bag", "info", str(bag))
    assert result.returncode == 0, result.stderr
    assert "Closed:            no" in result.stdout and "not closed" in result.stderr
    # 600 ticks were flushed: joint_states etc. 600 each, the 333 Hz topics 200 each
    assert "Topic: /sap/leg/joint_states | Type: sensor_msgs/msg/JointState | Count: 600 |" in result.stdout
    assert "Topic: /sap/leg/torque_command | Type: sap_leg_interfaces/msg/TorqueCommand | Count: 200 |" in result.stdout


def test_a_torn_last_chunk_is_dropped_and_the_rest_read(tmp_path: Path) -> None:
    from sap_leg.tools.bag.repair import recover, storage_files

    bag = _killed_bag(tmp_path, flush_after=(299, 599))
    (mcap,) = storage_files(bag)
    data = mcap.read_bytes()
    chunks, pos = [], 8
    while pos < len(data):  # MCAP records: opcode (1 byte), length (8 bytes), body
        length = int.from_bytes(data[pos + 1 : pos + 9], "little")
        if data[pos] == 0x06:
            chunks.append((pos, length))
        pos += 9 + length
    assert len(chunks) == 2
    start, length = chunks[1]
    with mcap.open("r+b") as f:
        f.truncate(start + 9 + length // 2)  # the second chunk torn, as a kill in the middle of its write would
    found = recover(bag, tmp_path / "copy")
    assert found.counts["/sap/leg/joint_states"] == 300 and found.dropped_bytes > 0
    assert _joint_state_ticks(tmp_path / "copy") == list(range(300))


def test_analyze_reads_an_unclosed_bag_and_says_so(tmp_path: Path) -> None:
    import json

    from bagfactory import reference_messages

    from sap_leg.core.config import load_scenario
    from sap_leg.core.metrics import scenario_metrics

    bag = _killed_bag(tmp_path, flush_after=(599,))
    result = sapleg("analyze", str(bag), "--out", str(tmp_path / "out"))
    assert result.returncode == 0, result.stderr
    assert f"{bag}: the bag was not closed" in result.stderr and f"sapleg bag reindex {bag}" in result.stderr
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    trace, _ = reference_messages(0.6)
    expected = scenario_metrics(trace, load_scenario("stage12"), duration_s=0.6, wall_s=1.0)
    assert metrics["samples"] == 600 == expected["samples"]
    assert metrics["pos_rms_free_m"] == pytest.approx(expected["pos_rms_free_m"], abs=1e-12)


def test_reindex_rewrites_the_bag_closed_and_keeps_every_flushed_message(tmp_path: Path) -> None:
    from sap_leg.tools.bag.repair import MARKER

    bag = _killed_bag(tmp_path, flush_after=(499,))
    result = sapleg("bag", "reindex", str(bag))
    assert result.returncode == 0, result.stderr
    assert f"{bag}: rewritten closed: " in result.stdout
    assert (bag / "metadata.yaml").is_file() and not (bag / MARKER).exists() and not (bag / ".parts").exists()
    assert _joint_state_ticks(bag) == list(range(500))
    info = sapleg("bag", "info", str(bag))
    assert info.returncode == 0 and "Closed:" not in info.stdout and info.stderr == ""
    from sap_leg.tools.bag.trace import bag_custom_data

    assert bag_custom_data(bag) == {"scenario": "stage12", "mode": "lockstep"}
    assert {t for t in TOPIC_TYPES} <= {
        line.split("/sap/leg/")[1].split(" ")[0] for line in info.stdout.splitlines() if "/sap/leg/" in line
    }


def test_reindex_refuses_a_closed_bag(tmp_path: Path) -> None:
    from bagfactory import write_reference_bag

    bag = tmp_path / "bag"
    write_reference_bag(bag, seconds=0.05)
    result = sapleg("bag", "reindex", str(bag))
    assert result.returncode == 2
    assert result.stderr.strip().splitlines() == [
        f"sapleg bag reindex: error: {bag}: the bag is closed (it has metadata.yaml); nothing to repair"
    ]


def test_reindex_of_a_directory_without_storage_files(tmp_path: Path) -> None:
    (tmp_path / "empty").mkdir()
    (tmp_path / "empty" / ".sapleg-recording.yaml").write_text("custom_data: {}\n")
    result = sapleg("bag", "reindex", str(tmp_path / "empty"))
    assert result.returncode == 2 and "no .mcap or .db3 file to recover" in result.stderr


def test_recovered_messages_are_the_ones_written(tmp_path: Path) -> None:
    """Every message of ticks 0..99 (flushed) comes back, with its time and its values (CDR padding
    bytes differ between serializations, so values are compared decoded)."""
    from bagfactory import reference_messages
    from rosbags.rosbag2 import Reader

    from sap_leg.tools.bag.repair import recover
    from sap_leg.tools.bag.schemas import typestore

    bag = _killed_bag(tmp_path, flush_after=(99,))
    recover(bag, tmp_path / "copy")
    trace, messages = reference_messages(1.0)
    written = sorted((f"/sap/leg/{n}", 10**12 + t * 10**6) for n, t, _ in messages if t <= 99)
    store = typestore()
    with Reader(tmp_path / "copy") as reader:
        read = [(c.topic, t, store.deserialize_cdr(d, c.msgtype)) for c, t, d in reader.messages()]
    assert sorted((topic, t) for topic, t, _ in read) == written
    q = np.array([m.position for topic, _, m in sorted(read, key=lambda r: r[1]) if topic == "/sap/leg/joint_states"])
    np.testing.assert_array_equal(q, trace["q"][:100])


def test_a_directory_with_bags_below_it_is_not_itself_a_bag(tmp_path: Path) -> None:
    """Only the directory's own storage files and the recorder's open parts (.parts/NAME_I/) count: a
    directory that holds bags deeper down (``/``, ``out/``) is not taken for an unclosed bag."""
    from sap_leg.tools.bag.repair import is_unclosed, storage_files

    (tmp_path / "runs" / "a").mkdir(parents=True)
    (tmp_path / "runs" / "a" / "a_0.mcap").write_bytes(b"\x89MCAP0\r\n")
    assert storage_files(tmp_path) == [] and not is_unclosed(tmp_path)
    (tmp_path / ".parts" / "x_0").mkdir(parents=True)
    (tmp_path / ".parts" / "x_0" / "x_0.mcap").write_bytes(b"\x89MCAP0\r\n")
    assert storage_files(tmp_path) == [tmp_path / ".parts" / "x_0" / "x_0.mcap"] and is_unclosed(tmp_path)
    result = subprocess.run(
        [sys.executable, "-m", "sap_leg.tools.cli", "bag", "info", str(tmp_path / "runs")],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert result.returncode == 2 and "not a rosbag2 directory (no metadata.yaml)" in result.stderr
