"""``sapleg foxglove``: the live realtime graph and a bag on the Foxglove WebSocket protocol, read by a
client of our own (foxglove_ws: websockets + mcap_ros2), not foxglove-sdk's."""

from __future__ import annotations

import re
import signal
import socket
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import ROOT, background, default_sigint, fresh_domain, graph_env, live_verdict, require_held
from foxglove_ws import collect

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "unit" / "tools"))
from bagfactory import write_reference_bag  # noqa: E402 - the unit tests' bag writer

from sap_leg.nodes.topics import TOPICS

SAPLEG = str(ROOT / ".venv" / "bin" / "sapleg")
SERVING = re.compile(r"serving (?:\S+ on )?ws://127\.0\.0\.1:(\d+)")


def _bridge(args: list[str], env: dict[str, str]) -> Any:
    """``sapleg foxglove`` on a free port, for a ``with`` block (sap_leg's conftest.background)."""
    return background([SAPLEG, "foxglove", "--port", "0", *args], env)


def _port(proc: subprocess.Popen[str]) -> int:
    """The port it serves on, once it says so."""
    assert proc.stdout is not None
    for line in proc.stdout:
        match = SERVING.search(line)
        if match:
            return int(match.group(1))
    raise AssertionError(f"sapleg foxglove did not serve: {proc.wait()} {proc.stderr.read() if proc.stderr else ''}")


def _stop(proc: subprocess.Popen[str]) -> tuple[int, str]:
    """Ctrl-C; its exit status and the rest of its stdout."""
    proc.send_signal(signal.SIGINT)
    out, _ = proc.communicate(timeout=30)
    return proc.returncode, out


def _decodes_an_instance_of_its_type(session, channel: dict) -> None:
    """The advertised schema decodes a message of the channel's type serialized by rclpy (a stamp and
    every field set) to the same field values: the schema is the type's, not only text that parses."""
    import importlib

    from rclpy.serialization import serialize_message

    package, _, name = channel["schemaName"].split("/")
    cls = getattr(importlib.import_module(f"{package}.msg"), name)
    msg = cls()
    stamp = msg.header.stamp if hasattr(msg, "header") else getattr(msg, "stamp", getattr(msg, "clock", None))
    if stamp is not None:
        stamp.sec, stamp.nanosec = 7, 123
    decoded = session.decoder(channel["topic"])(serialize_message(msg))
    for field in cls.get_fields_and_field_types():
        assert hasattr(decoded, field), (channel["topic"], field)
    if stamp is not None:
        got = (
            decoded.header.stamp
            if hasattr(msg, "header")
            else getattr(decoded, "stamp", getattr(decoded, "clock", None))
        )
        assert (got.sec, got.nanosec) == (7, 123), channel["topic"]


@pytest.mark.realtime
def test_the_live_realtime_graph_streams_every_topic_and_joint_states_at_1_khz(tmp_path: Path) -> None:
    env = graph_env(fresh_domain())
    launch_cmd = [
        "bash",
        str(ROOT / "scripts" / "launch_graph.sh"),
        "--scenario",
        "stage12",
        "--mode",
        "realtime",
        "--duration",
        "30",
        "--run-dir",
        str(tmp_path / "run"),
    ]
    # the bridge first, as a user opens it before the robot: its start (Python, rclpy, discovery) is not in
    # the realtime span the graph's verdict judges, only its subscriptions and the streaming are
    with _bridge([], env) as bridge:
        port = _port(bridge)
        with background(launch_cmd, env, preexec_fn=default_sigint) as graph:
            assert graph.stdout is not None
            for line in graph.stdout:
                if "graph connected" in line:
                    break
            else:
                raise AssertionError(f"the graph did not connect: {graph.wait()}")
            graph_topics = {
                s.name if s.name.startswith("/") else f"/sap/leg/{s.name}" for s in TOPICS if not s.lockstep_only
            } | {"/diagnostics"}
            watched = ["/sap/leg/joint_states", "/tf", "/robot_description"]
            session = collect(f"ws://127.0.0.1:{port}", watched, 5.0, advertised=graph_topics)
            code, out = _stop(bridge)
            graph.send_signal(signal.SIGINT)
            graph.communicate(timeout=60)
    assert session.server_info is not None and "time" in session.server_info["capabilities"]
    # no status from the server but its refusal of a channel it had just advertised (foxglove_ws says why)
    assert len(session.statuses) == len(session.refused) <= len(watched), (session.statuses, session.refused)
    for channel in session.channels.values():  # every schema parses with an independent ROS 2 decoder
        assert channel["encoding"] == "cdr" and channel["schemaEncoding"] == "ros2msg", channel["topic"]
        _decodes_an_instance_of_its_type(session, channel)
    frames = session.frames["/sap/leg/joint_states"]
    decode = session.decoder("/sap/leg/joint_states")
    stamps = []
    for _, payload in frames:
        msg = decode(payload)
        assert list(msg.name) == ["hip", "knee"] and len(msg.position) == 2
        stamps.append(msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec)
    steps = np.diff(np.array(stamps))
    assert np.all(steps > 0) and np.median(steps) == 1_000_000  # in order, one tick (1 ms) apart
    # every sample the plant published while the client listened reached it: judged by the stamps (ticks
    # from the first frame to the last), not by how many the wall clock's 5 s held on a busy machine, where
    # the graph held realtime (its verdict: a graph that lost its own messages loses the bridge's too)
    require_held(live_verdict(tmp_path / "run"), "the graph the client watched", tmp_path / "run")
    span_ticks = (stamps[-1] - stamps[0]) // 1_000_000 + 1
    assert span_ticks > 1000 and len(frames) >= 0.999 * span_ticks, (len(frames), span_ticks)
    assert len(session.times) > 0  # server time (the wall clock: a realtime graph has no /clock)
    assert code == 0 and "[foxglove] stopped" in out
    _the_legs_picture_came_too(session, stamps)


def _the_legs_picture_came_too(session, js_stamps: list[int]) -> None:
    """/robot_description (latched: published long before the client subscribed) once, the config's URDF,
    which parses with every link and joint; /tf with every frame of the leg, at the viewers' rate: a message
    for every 20th tick the client listened (graph.tf_period_s), stamped as joint_states."""
    import io

    import yourdfpy

    from sap_leg.core.config import load_scenario
    from sap_leg.core.robot_description import LEG_FRAMES, ROOT_FRAME, leg_urdf

    ((_, payload),) = session.frames["/robot_description"]
    text = session.decoder("/robot_description")(payload).data
    assert text == leg_urdf(load_scenario("stage12").plant)
    urdf = yourdfpy.URDF.load(io.StringIO(text), build_scene_graph=True, load_meshes=False)
    assert set(urdf.link_map) == {ROOT_FRAME, *LEG_FRAMES} and urdf.actuated_joint_names == ["hip", "knee"]
    decode = session.decoder("/tf")
    stamps = []
    for _, payload in session.frames["/tf"]:
        msg = decode(payload)
        assert [t.child_frame_id for t in msg.transforms] == list(LEG_FRAMES)
        stamps.append(msg.transforms[0].header.stamp.sec * 1_000_000_000 + msg.transforms[0].header.stamp.nanosec)
    # no frame at all, in two fresh clones' suites (e255dd1, 876947c), joint_states' 1 kHz complete beside it:
    # the SDK had refused the subscription of the channel advertised last (foxglove_ws now subscribes again);
    # say so with what came, not with an IndexError
    assert stamps, f"no /tf frame; frames per topic: { {t: len(f) for t, f in session.frames.items()} }"
    frames = (stamps[-1] - stamps[0]) // 20_000_000 + 1
    assert frames > 50 and len(stamps) >= 0.99 * frames, (len(stamps), frames)
    assert np.median(np.diff(stamps)) == 20_000_000 and all(s % 20_000_000 == 0 for s in stamps)
    assert len(set(stamps) & set(js_stamps)) >= 0.99 * len(stamps)  # the same ticks as joint_states'


def test_a_bag_is_served_as_recorded_bytes_with_the_bags_time(tmp_path: Path) -> None:
    from rosbags.rosbag2 import Reader

    bag = tmp_path / "bag"
    write_reference_bag(bag, seconds=0.2)
    with Reader(bag) as reader:
        recorded = [(ts, raw) for c, ts, raw in reader.messages() if c.topic == "/sap/leg/valve_currents"]
        start, end = reader.start_time, reader.end_time
    with _bridge(["--bag", str(bag)], graph_env(fresh_domain())) as bridge:
        session = collect(f"ws://127.0.0.1:{_port(bridge)}", ["/sap/leg/valve_currents"], 3.0)
        code, out = _stop(bridge)
    assert code == 0, out
    assert session.frames["/sap/leg/valve_currents"] == recorded  # every message, its bytes, its recorded time
    assert session.times and all(start <= t <= end for t in session.times)
    assert "served" in out


def test_a_port_in_use_exits_2_with_one_line() -> None:
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        result = subprocess.run(
            [SAPLEG, "foxglove", "--port", str(port)],
            capture_output=True,
            text=True,
            timeout=60,
            env=graph_env(fresh_domain()),
            check=False,
        )
    assert result.returncode == 2
    lines = [line for line in result.stderr.splitlines() if "discovery" not in line]
    assert len(lines) == 1 and f"cannot serve on 127.0.0.1:{port}" in lines[0]


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["--rate", "2"], "--rate and --loop go with --bag"),
        (["--namespace", "sap"], "--namespace must start with /"),
        (["--port", "70000"], "port 70000 is not in 0..65535"),
        (["--bag", "/nonexistent/bag"], "no such bag directory"),
        (["--bag", "/"], "not a rosbag2 directory"),
    ],
)
def test_bad_input_exits_2_with_one_line(args: list[str], expected: str) -> None:
    result = subprocess.run(
        [SAPLEG, "foxglove", *args],
        capture_output=True,
        text=True,
        timeout=60,
        env=graph_env(fresh_domain()),
        check=False,
    )
    assert result.returncode == 2, result.stdout + result.stderr
    lines = [line for line in result.stderr.splitlines() if "discovery" not in line]
    assert len(lines) == 1 and expected in lines[0], result.stderr


if __name__ == "__main__":
    sys.exit(pytest.main([__file__, "-q"]))
