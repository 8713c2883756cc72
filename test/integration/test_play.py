"""``sapleg bag play``: a realtime recording played at its rates (1x, 0.5x) as ``sapleg topic hz`` counts
them, /clock with the bag's time for a node on use_sim_time, and a bag of plain rclpy talker (not ours)
played to a plain rclpy listener with every message. Each process in its own domain; no sleeps: every
wait is on an output line or a process's end."""

from __future__ import annotations

import math
import re
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import ROOT, GraphRun, background, fresh_domain, graph_env, launch

SAPLEG = str(ROOT / ".venv" / "bin" / "sapleg")
PY = str(ROOT / ".venv" / "bin" / "python")

TALKER = r"""
import sys, rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy, DurabilityPolicy
from std_msgs.msg import String
n = int(sys.argv[1])
rclpy.init()
node = rclpy.create_node("talker")
qos = QoSProfile(depth=n, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
pub = node.create_publisher(String, "/chatter", qos)
while pub.get_subscription_count() == 0:  # the recorder
    rclpy.spin_once(node, timeout_sec=0.05)
for i in range(n):
    pub.publish(String(data=f"hello {i}"))
    rclpy.spin_once(node, timeout_sec=0.005)
from rclpy.duration import Duration
pub.wait_for_all_acked(Duration(seconds=10))
print("sent", n, flush=True)
"""

LISTENER = r"""
import sys, rclpy
from std_msgs.msg import String
n = int(sys.argv[1])
rclpy.init()
node = rclpy.create_node("listener")
got = []
node.create_subscription(String, "/chatter", lambda m: got.append(m.data), 1000)
print("listening", flush=True)
while len(got) < n:
    rclpy.spin_once(node, timeout_sec=0.5)
print("\n".join(got), flush=True)
"""

LISTENER_OF = r"""
import importlib, sys, rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
topic, type_name, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
package, _, name = type_name.split("/")
cls = getattr(importlib.import_module(package + ".msg"), name)
rclpy.init()
node = rclpy.create_node("listener")
got = []
def on(m):
    got.append(f"{m.header.stamp.sec}.{m.header.stamp.nanosec:09d}" if hasattr(m, "header") else m.data)
node.create_subscription(cls, topic, on, QoSProfile(depth=n, reliability=ReliabilityPolicy.RELIABLE))
print("listening", flush=True)
import select
while len(got) < n:  # until every message came, or the test closed stdin (the player acked and exited)
    rclpy.spin_once(node, timeout_sec=0.1)
    if select.select([sys.stdin], [], [], 0)[0] and sys.stdin.read() == "":
        for _ in range(n - len(got)):  # what the player's acked sends left in the reader
            rclpy.spin_once(node, timeout_sec=0.05)
        break
print("\n".join(got), flush=True)
"""

SIM_TIME = r"""
import rclpy
from rclpy.parameter import Parameter
rclpy.init()
node = rclpy.create_node("sim_time_reader", parameter_overrides=[Parameter("use_sim_time", Parameter.Type.BOOL, True)])
while node.get_clock().now().nanoseconds == 0:
    rclpy.spin_once(node, timeout_sec=0.05)
print("now", node.get_clock().now().nanoseconds, flush=True)
"""


def _env(domain: int) -> dict[str, str]:
    return graph_env(domain)


def _on_graph_profile(env: dict[str, str]) -> dict[str, str]:
    """``env`` for a listener on the graph's discovery profile (as scripts/discovery.sh runs a node): it
    announces itself every second, so the player's 1.5 s wait has discovered it (Fast DDS's default
    profile announces every 3 s: bag play's --wait-for-matching-timeout says so)."""
    profile = str(ROOT / "config" / "fastdds_loopback.xml")
    return {**env, "FASTRTPS_DEFAULT_PROFILES_FILE": profile, "ROS_AUTOMATIC_DISCOVERY_RANGE": "SYSTEM_DEFAULT"}


@pytest.fixture(scope="module")
def realtime_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    run = launch(tmp_path_factory.mktemp("play_rt"), "--scenario", "stage12", "--mode", "realtime", "--duration", "6")
    assert run.returncode == 0, run.stderr
    assert run.bag is not None
    return run.bag


def _play_while(
    bag: Path, domain: int, play_args: list[str], measure: list[str]
) -> tuple[str, subprocess.CompletedProcess[str]]:
    """Run ``bag play --loop`` in the background while ``measure`` runs to its end; then Ctrl-C the
    player (it must stop cleanly, 130). Returns the measurement's output and the player's result."""
    env = _env(domain)
    with background([SAPLEG, "bag", "play", str(bag), "--loop", *play_args], env) as player:
        measured = subprocess.run(measure, capture_output=True, text=True, env=env, timeout=120, check=False)
        player.send_signal(signal.SIGINT)
        out, err = player.communicate(timeout=30)
    return measured.stdout + measured.stderr, subprocess.CompletedProcess(player.args, player.returncode, out, err)


def _start_ns(bag: Path) -> int:
    """The bag's first receive time (ns)."""
    from rosbags.rosbag2 import Reader

    with Reader(bag) as reader:
        return int(reader.start_time)


def _average_rate(text: str) -> float:
    rates = re.findall(r"average rate: ([0-9.]+)", text)
    assert rates, text
    return float(rates[-1])


@pytest.mark.parametrize("rate", [1.0, 0.5])
def test_play_of_a_realtime_recording_keeps_its_rate(realtime_bag: Path, rate: float) -> None:
    """Every topic of a realtime recording played (the leg's ten, /diagnostics, /parameter_events, /tf and
    /robot_description); joint_states arrives at the recorded rate x rate (+-2%): 1 kHz x rate when the
    recorded graph kept its rate."""
    from bagread import topic_messages, topic_types

    topics = topic_types(realtime_bag)
    assert len(topics) == 14 and {"/parameter_events", "/tf", "/robot_description"} <= set(topics)
    # the bag opens with the nodes' start-up (their /parameter_events, the plant waiting for the graph):
    # 1.9 s before the first joint_states in a slow phase of the machine, 3.8 s of wall time at -r 0.5,
    # which a fixed 5 s listen did not get past. The listen is that lead-in at the rate, plus 5 s.
    recorded = np.array([t for t, _ in topic_messages(realtime_bag, "/sap/leg/joint_states")], dtype=np.int64)
    lead_in_s = (recorded[0] - _start_ns(realtime_bag)) * 1e-9
    listen_s = 5 + math.ceil(lead_in_s / rate)
    window = int(3000 * rate)
    measured, player = _play_while(
        realtime_bag,
        fresh_domain(),
        ["-r", str(rate)],
        # the rate over the last 3 s of the listen: steady state, past the listener's join (1 in ~8 sessions
        # the first 4 s read 512-517 Hz at -r 0.5: ~0.1 s of messages late around the join, then caught up;
        # the README's notes)
        [
            SAPLEG,
            "topic",
            "hz",
            "/sap/leg/joint_states",
            "--duration",
            str(listen_s),
            "--window",
            str(window),
        ],
    )
    assert player.returncode == 130, player.stderr
    assert "interrupted: played" in player.stdout and "on 14 topics" in player.stdout
    # the rate is the behaviour: measured from a listener's receive times (topic hz); the player sends at the
    # recorded times scaled, on absolute deadlines (a late wake-up does not shift the rest): the mean over the
    # window is off by 2% only if its last message is ~80 ms late (measured p99 lateness 3.1 ms, max 33 ms).
    # What it keeps is the recording's own rate: topic hz's figure (window / span of the last window + 1
    # messages) over each such run of the recording, x rate; a graph that kept 1 kHz recorded 1000 Hz in
    # each, one that fell behind and caught up under load (2026-12-23: 1070 Hz in one) recorded that
    spans_s = (recorded[window:] - recorded[:-window]) * 1e-9
    assert spans_s.size, "the recording is shorter than the window"
    slowest, fastest = float(window / spans_s.max()), float(window / spans_s.min())
    assert slowest * rate * 0.98 <= _average_rate(measured) <= fastest * rate * 1.02, (slowest, fastest)


def test_play_with_clock_gives_a_sim_time_node_the_bags_time(realtime_bag: Path) -> None:
    from rosbags.rosbag2 import Reader

    with Reader(realtime_bag) as reader:
        start, end = reader.start_time, reader.end_time
    measured, player = _play_while(
        realtime_bag, fresh_domain(), ["--clock", "100", "--topics", "/sap/leg/joint_states"], [PY, "-c", SIM_TIME]
    )
    assert player.returncode == 130, player.stderr
    now = int(re.search(r"now (\d+)", measured).group(1))  # type: ignore[union-attr]
    assert start <= now <= end, (start, now, end)


def test_a_bag_that_holds_clock_plays_its_recorded_clock_not_one_of_its_own(lockstep_run: GraphRun) -> None:
    """A lockstep recording holds the plant's /clock (graph time, 0..8 s); with --clock that one plays,
    and no /clock of the bag's receive times (~1.8e18 ns) is made beside it."""
    assert lockstep_run.bag is not None
    measured, player = _play_while(lockstep_run.bag, fresh_domain(), ["--clock", "100"], [PY, "-c", SIM_TIME])
    assert player.returncode == 130, player.stderr
    assert "the bag holds /clock: playing its recorded clock" in player.stderr
    now = int(re.search(r"now (\d+)", measured).group(1))  # type: ignore[union-attr]
    assert 0 < now <= 8_000_000_000 and now % 1_000_000 == 0, now  # a tick of graph time


def test_a_bag_of_a_plain_rclpy_talker_plays_every_message_to_a_plain_listener(tmp_path: Path) -> None:
    """std_msgs/String, recorded into sqlite3 by our recorder from a plain rclpy talker, played back
    to a plain rclpy listener started first: every message, in order, with its text (the player waits
    until its publisher has matched the listener; rosbag2's way lost the first ~70 ms)."""
    n = 300
    env = _env(fresh_domain())
    bag = tmp_path / "chatter"
    with background([SAPLEG, "bag", "record", "/chatter", "-o", str(bag), "-s", "sqlite3"], env) as recorder:
        talker = subprocess.run(
            [PY, "-c", TALKER, str(n)], capture_output=True, text=True, env=env, timeout=120, check=False
        )
        assert talker.returncode == 0, talker.stderr
        recorder.send_signal(signal.SIGINT)
        rec_out, rec_err = recorder.communicate(timeout=30)
    assert recorder.returncode == 0, rec_err
    assert f"/chatter: {n}" in rec_out
    with background([PY, "-c", LISTENER, str(n)], _on_graph_profile(env)) as listener:
        assert listener.stdout is not None
        assert listener.stdout.readline().strip() == "listening"
        played = subprocess.run(
            [SAPLEG, "bag", "play", str(bag)],  # no --wait-for-subscribers: the player waits for the matching
            capture_output=True,
            text=True,
            env=env,
            timeout=120,
            check=False,
        )
        out, _ = listener.communicate(timeout=60)
    assert played.returncode == 0, played.stderr
    assert f"played {n} messages on 1 topics" in played.stdout
    assert out.split("\n")[:n] == [f"hello {i}" for i in range(n)]


def _play_to_a_listener_started_first(bag: Path, topic: str, type_name: str, expected: list[str], *args: str) -> str:
    """Start a plain rclpy listener of ``topic``, then ``bag play`` (``args``) once it listens; the
    listener's messages (stamps, or the text of a String) in order, and the player's stderr."""
    env = _env(fresh_domain())
    with background(
        [PY, "-c", LISTENER_OF, topic, type_name, str(len(expected))], _on_graph_profile(env), stdin=subprocess.PIPE
    ) as listener:
        assert listener.stdout is not None
        assert listener.stdout.readline().strip() == "listening"
        played = subprocess.run(
            [SAPLEG, "bag", "play", str(bag), "--topics", topic, *args],
            capture_output=True,
            text=True,
            env=env,
            timeout=120,
            check=False,
        )
        assert played.returncode == 0, played.stderr
        out, _ = listener.communicate(timeout=60)  # closes its stdin: it stops once the reader is empty
    got = out.split("\n")[: len(expected)]
    assert got == expected, f"{len(got)} of {len(expected)} received, first {got[:1]}; player: {played.stderr[-400:]}"
    return played.stderr


def test_our_mcap_recording_plays_every_message_to_a_listener_started_first(lockstep_run: GraphRun) -> None:
    """The graph's own recording (MCAP): every /sap/leg/reference message of 8 s, played at 4x, reaches
    a listener that was there before the player, stamp for stamp."""
    from bagread import stamps_ns, topic_messages

    topic = "/sap/leg/reference"
    assert lockstep_run.bag is not None
    stamps = stamps_ns(topic_messages(lockstep_run.bag, topic))
    assert len(stamps) == 2667
    expected = [f"{s // 1_000_000_000}.{s % 1_000_000_000:09d}" for s in stamps]
    err = _play_to_a_listener_started_first(
        lockstep_run.bag, topic, "sap_leg_interfaces/msg/Reference", expected, "-r", "4"
    )
    assert "still unmatched" not in err


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_a_foreign_bag_plays_every_message_to_a_listener_started_first(tmp_path: Path, storage: str) -> None:
    """A bag no tool of ours wrote (the rosbags writer, std_msgs/String at 1 kHz, no QoS offers in its
    metadata), in MCAP and in sqlite3: every message, in order."""
    from rclpy.serialization import serialize_message
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore
    from std_msgs.msg import String

    n = 400
    bag = tmp_path / f"foreign-{storage}"
    writer = Writer(bag, version=8, storage_plugin=StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3)
    writer.open()
    connection = writer.add_connection("/chatter", "std_msgs/msg/String", typestore=get_typestore(Stores.ROS2_JAZZY))
    for i in range(n):
        writer.write(connection, 1_700_000_000_000_000_000 + i * 1_000_000, serialize_message(String(data=f"m{i}")))
    writer.close()
    _play_to_a_listener_started_first(bag, "/chatter", "std_msgs/msg/String", [f"m{i}" for i in range(n)])


def test_no_wait_for_matching_and_the_bound_are_options_of_bag_play(tmp_path: Path) -> None:
    """A subscription that can never match (a reliable reader, the topic played best effort): the player
    says after the bound which topic stayed unmatched and plays on; with --no-wait-for-matching it does
    not wait and says nothing."""
    from rclpy.serialization import serialize_message
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore
    from std_msgs.msg import String

    bag = tmp_path / "few"
    writer = Writer(bag, version=8, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    connection = writer.add_connection("/chatter", "std_msgs/msg/String", typestore=get_typestore(Stores.ROS2_JAZZY))
    for i in range(5):
        writer.write(connection, 1_700_000_000_000_000_000 + i * 1_000_000, serialize_message(String(data=f"m{i}")))
    writer.close()
    overrides = tmp_path / "qos.yaml"
    overrides.write_text("/chatter: {reliability: best_effort, depth: 10}\n")
    env = _env(fresh_domain())
    listener_cmd = [PY, "-c", LISTENER_OF, "/chatter", "std_msgs/msg/String", "5"]
    with background(listener_cmd, _on_graph_profile(env), stdin=subprocess.PIPE) as listener:
        assert listener.stdout is not None
        assert listener.stdout.readline().strip() == "listening"
        runs = [
            subprocess.run(
                [SAPLEG, "bag", "play", str(bag), "--qos-profile-overrides-path", str(overrides), *extra],
                capture_output=True,
                text=True,
                env=env,
                timeout=120,
                check=False,
            )
            for extra in (["--wait-for-matching-timeout", "3"], ["--no-wait-for-matching"])
        ]
        listener.kill()
    bounded, at_once = runs
    assert bounded.returncode == 0 and at_once.returncode == 0, bounded.stderr + at_once.stderr
    assert "after 3 s still unmatched (matched of the graph's subscriptions): /chatter (0 of 1)" in bounded.stderr
    assert "unmatched" not in at_once.stderr


if __name__ == "__main__":
    sys.exit(pytest.main([__file__, "-q"]))
