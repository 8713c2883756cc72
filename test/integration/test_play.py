"""``sapleg bag play``: a realtime recording played at its rates (1x, 0.5x) as ``sapleg topic hz`` counts
them, /clock with the bag's time for a node on use_sim_time, and a bag of plain rclpy talker (not ours)
played to a plain rclpy listener with every message. Each process in its own domain; no sleeps: every
wait is on an output line or a process's end."""

from __future__ import annotations

import re
import signal
import subprocess
import sys
from pathlib import Path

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


def _average_rate(text: str) -> float:
    rates = re.findall(r"average rate: ([0-9.]+)", text)
    assert rates, text
    return float(rates[-1])


@pytest.mark.parametrize("rate", [1.0, 0.5])
def test_play_of_a_realtime_recording_keeps_its_rate(realtime_bag: Path, rate: float) -> None:
    """All ten topics of a realtime recording played; joint_states arrives at 1 kHz x rate (+-2%)."""
    measured, player = _play_while(
        realtime_bag,
        fresh_domain(),
        ["-r", str(rate)],
        [SAPLEG, "topic", "hz", "/sap/leg/joint_states", "--duration", "4"],
    )
    assert player.returncode == 130, player.stderr
    assert "interrupted: played" in player.stdout and "on 10 topics" in player.stdout
    # the rate is the behaviour: measured from a listener's receive times (topic hz); the player sends at the
    # recorded times scaled, on absolute deadlines (a late wake-up does not shift the rest): the mean over the
    # window is off by 2% only if its last message is ~80 ms late (measured p99 lateness 3.1 ms, max 33 ms)
    assert _average_rate(measured) == pytest.approx(1000.0 * rate, rel=0.02)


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
    to a plain rclpy listener: every message, in order, with its text."""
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
    with background([PY, "-c", LISTENER, str(n)], env) as listener:
        assert listener.stdout is not None
        assert listener.stdout.readline().strip() == "listening"
        played = subprocess.run(
            [SAPLEG, "bag", "play", str(bag), "--wait-for-subscribers"],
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


if __name__ == "__main__":
    sys.exit(pytest.main([__file__, "-q"]))
