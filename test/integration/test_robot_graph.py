"""The quadruped as a graph (issue 21): the robot's plant and gait coordinator in /sap, the bench's
controller and valve loop in each leg's namespace, started by launch_graph.sh --robot quadruped; in
lockstep the recording is the in-process run (sap_leg.core.quadruped.simulate_quadruped) to the bit."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest
from bagread import stamps_ns, topic_messages, topic_types
from conftest import ROOT, fresh_domain, graph_env, launch

from sap_leg.core.config.robot import LEGS
from sap_leg.core.wiring import LEG_GRAPH, ROBOT_GRAPH

DURATION_S = 2.5
"""Graph time of the recorded run (s): the four legs stand 1 s, then trot through lift-offs and touchdowns."""


@pytest.fixture(scope="module")
def robot_run(tmp_path_factory: pytest.TempPathFactory):
    run = launch(
        tmp_path_factory.mktemp("robot"),
        "--robot",
        "quadruped",
        "--scenario",
        "quadruped_trot",
        "--mode",
        "lockstep",
        "--duration",
        str(DURATION_S),
    )
    assert run.returncode == 0, run.stderr
    return run


@pytest.fixture(scope="module")
def robot_reference():
    from sap_leg.core.config.robot import load_robot_scenario
    from sap_leg.core.quadruped import simulate_quadruped

    scenario = load_robot_scenario("quadruped_trot")
    return scenario, simulate_quadruped(scenario, DURATION_S)


def _by_stamp(bag: Path, topic: str) -> list:
    messages = topic_messages(bag, topic)
    return [messages[i][1] for i in np.argsort(stamps_ns(messages), kind="stable")]


def test_ten_processes_start_one_per_node_and_the_summary_names_each(robot_run) -> None:
    legs = [f"{leg}/{kind}" for leg in LEGS for kind in ("controller", "valve_loop")]
    started = [line.split()[1] for line in robot_run.stdout.splitlines() if line.startswith("started ")]
    assert started == ["recorder", "coordinator", *legs, "plant"]
    rows = [line.split() for line in robot_run.stdout.splitlines()]
    table = [row[0] for row in rows if row and row[0] in ROBOT_GRAPH.nodes]
    assert table == list(ROBOT_GRAPH.nodes) == ["plant", "coordinator", *legs]
    ticks = int(round(DURATION_S * 1000))
    loops = {row[0]: int(row[1]) for row in rows if row and row[0] in ROBOT_GRAPH.nodes}
    assert loops == {node: ticks if node.endswith(("plant", "valve_loop")) else -(-ticks // 3) for node in table}


def test_every_legs_signals_equal_the_in_process_robot_at_every_tick(robot_run, robot_reference) -> None:
    """Each leg's joint_states, foot_wrench and valve_currents, from the bag, against the compiled in-process
    robot's trace: max difference 0, every tick once."""
    _, reference = robot_reference
    ticks = int(round(DURATION_S * 1000))
    for leg in LEGS:
        joints = topic_messages(robot_run.bag, f"/sap/{leg}/joint_states")
        np.testing.assert_array_equal(np.sort(stamps_ns(joints)), np.arange(ticks) * 1_000_000)
        trace = reference.legs[leg]
        q = np.array([m.position for m in _by_stamp(robot_run.bag, f"/sap/{leg}/joint_states")])
        assert np.max(np.abs(q - trace["q"])) == 0.0, leg
        fy = np.array([m.wrench.force.y for m in _by_stamp(robot_run.bag, f"/sap/{leg}/foot_wrench")])
        assert np.max(np.abs(fy - trace["F_raw"][:, 1])) == 0.0, leg
        i = np.array([m.current for m in _by_stamp(robot_run.bag, f"/sap/{leg}/valve_currents")])
        assert np.max(np.abs(i - trace["i"])) == 0.0, leg
        assert np.any(trace["contact"]) and not np.all(trace["contact"]), leg  # touchdowns and lift-offs compared
        assert np.max(np.abs(i)) > 1e-3, leg


def test_the_odometry_is_the_trunks_state_at_every_tick(robot_run, robot_reference) -> None:
    """body/odometry (odom -> base_link): the trunk's height exactly, and its pitch as the body level reads
    it (through the quaternion: sap_leg.core.plant_quadruped.measured_pitch of the true one)."""
    from sap_leg.core.plant_quadruped import measured_body, pitch_of_quaternion

    _, reference = robot_reference
    odometry = _by_stamp(robot_run.bag, "/sap/body/odometry")
    assert len(odometry) == int(round(DURATION_S * 1000))
    assert {(m.header.frame_id, m.child_frame_id) for m in odometry} == {("odom", "base_link")}
    z = np.array([m.pose.pose.position.z for m in odometry])
    assert np.max(np.abs(z - reference.body["height"])) == 0.0
    pitch = np.array([pitch_of_quaternion(m.pose.pose.orientation.y, m.pose.pose.orientation.w) for m in odometry])
    read = np.array([measured_body(0.0, p, 0.0, 0.0)[1] for p in reference.body["pitch"]])
    assert np.max(np.abs(pitch - read)) == 0.0 and np.max(np.abs(pitch)) > 1e-4


def test_each_leg_has_the_single_legs_topics_and_types_in_its_namespace(robot_run) -> None:
    types = topic_types(robot_run.bag)
    single = {t.name: t.type_name for t in LEG_GRAPH.topics if not t.name.startswith("/")}
    for leg in LEGS:
        assert {
            name[len(f"/sap/{leg}/") :]: t for name, t in types.items() if name.startswith(f"/sap/{leg}/")
        } == single
    assert types["/sap/body/odometry"] == "nav_msgs/msg/Odometry"
    assert types["/sap/body/support"] == "sap_leg_interfaces/msg/BodySupport"
    assert {name for name in types if not name.startswith(("/sap/lf/", "/sap/rf/", "/sap/lh/", "/sap/rh/"))} == {
        "/sap/body/odometry",
        "/sap/body/support",
        "/clock",
        "/tf",
        "/robot_description",
        "/diagnostics",
        "/parameter_events",
    }


def test_the_bag_holds_the_robots_urdf_and_its_frames_at_the_viewers_rate(robot_run, robot_reference) -> None:
    """/robot_description: the robot's URDF, once; /tf: every frame of the trunk and the legs every 20th tick
    (graph.tf_period_s), exactly sap_leg.core.robot_description's at the recorded joint angles and the
    trunk's true state."""
    from sap_leg.core.robot_description import robot_transforms, robot_urdf

    scenario, reference = robot_reference
    ((_, description),) = topic_messages(robot_run.bag, "/robot_description")
    assert description.data == robot_urdf(scenario.leg.plant, scenario.robot)
    messages = topic_messages(robot_run.bag, "/tf")
    stamps = [
        m.transforms[0].header.stamp.sec * 1_000_000_000 + m.transforms[0].header.stamp.nanosec for _, m in messages
    ]
    frames = [messages[i][1] for i in np.argsort(stamps, kind="stable")]
    ticks = list(range(0, int(round(DURATION_S * 1000)), 20))
    assert sorted(stamps) == [k * 1_000_000 for k in ticks]
    for i in range(0, len(frames), 5):
        k = ticks[i]
        q = [tuple(reference.legs[leg]["q"][k]) for leg in LEGS]
        want = robot_transforms(
            scenario.leg.plant, scenario.robot, reference.body["height"][k], reference.body["pitch"][k], q
        )
        got = frames[i].transforms
        assert [(t.header.frame_id, t.child_frame_id) for t in got] == [(w.parent, w.child) for w in want], k
        for t, w in zip(got, want):
            tr, rot = t.transform.translation, t.transform.rotation
            assert ((tr.x, tr.y, tr.z), (rot.x, rot.y, rot.z, rot.w)) == (w.translation_m, w.rotation), (k, w.child)


def _sapleg(*args: str, timeout: float = 300.0) -> subprocess.CompletedProcess[str]:
    """``sapleg ARGS`` on a domain of its own."""
    import sys

    return subprocess.run(
        [sys.executable, "-m", "sap_leg.tools.cli", *args],
        capture_output=True,
        text=True,
        env=graph_env(fresh_domain()),
        timeout=timeout,
        check=False,
    )


def _launch_exit(tmp_path: Path, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        ["bash", str(ROOT / "scripts" / "launch_graph.sh"), *args, "--run-dir", str(tmp_path / "run")],
        capture_output=True,
        text=True,
        env=graph_env(fresh_domain()),
        timeout=120,
        check=False,
    )


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (
            ("--scenario", "quadruped_trot", "--duration", "1"),
            "sapleg params: error: scenario 'quadruped_trot' is a robot scenario (config/robot/): run it with "
            "--robot quadruped",
        ),
        (
            ("--robot", "quadruped", "--scenario", "stage12", "--duration", "1"),
            "sapleg params: error: scenario 'stage12' is a bench scenario of one leg: run it with --robot leg "
            "(the quadruped's are in config/robot/)",
        ),
        (
            ("--robot", "biped", "--scenario", "stage12", "--duration", "1"),
            "launch_graph.sh: --robot must be leg or quadruped, got 'biped'",
        ),
        (
            ("--robot", "quadruped", "--scenario", "quadruped_trot", "--duration", "1", "--namespace", "/robot"),
            "launch_graph.sh: the quadruped runs in /sap (its legs in /sap/lf ...), not --namespace /robot",
        ),
    ],
    ids=["robot_scenario_on_the_leg", "bench_scenario_on_the_robot", "unknown_robot", "robot_elsewhere"],
)
def test_a_scenario_for_the_other_graph_exits_2_with_one_line(tmp_path: Path, args, message: str) -> None:
    result = _launch_exit(tmp_path, *args)
    assert result.returncode == 2, result.stderr
    assert result.stderr.strip().splitlines() == [message]


@pytest.mark.parametrize(
    ("node", "namespace"), [("controller", "/sap/xf"), ("plant", "/sap/lf"), ("valve_loop", "/sap")]
)
def test_start_node_refuses_a_robot_node_outside_its_place(tmp_path: Path, node: str, namespace: str) -> None:
    result = subprocess.run(
        [
            "bash",
            str(ROOT / "scripts" / "start_node.sh"),
            node,
            "--scenario",
            "quadruped_trot",
            "--namespace",
            namespace,
        ],
        capture_output=True,
        text=True,
        env=graph_env(fresh_domain()),
        timeout=60,
        check=False,
    )
    assert result.returncode == 2, result.stderr
    assert result.stderr.strip().splitlines() == [
        f"start_node.sh: the quadruped has no {node} in {namespace} (plant and coordinator in /sap; controller and "
        "valve_loop in /sap/lf, /sap/rf, /sap/lh, /sap/rh; graph: the whole robot in /sap, one leg's stack in its "
        "namespace)"
    ]


@pytest.mark.parametrize(
    ("layout", "processes"),
    [
        ("--composed", ["graph"]),  # it records itself: no recorder process
        ("--composed-legs", ["recorder", "coordinator", "lf/stack", "rf/stack", "lh/stack", "rh/stack", "plant"]),
    ],
)
def test_each_process_layout_equals_the_in_process_robot(tmp_path: Path, robot_reference, layout, processes) -> None:
    """The whole robot in one process, and one process per leg stack: the same nodes on the same schedule,
    every leg's joint_states and valve_currents the in-process robot's to the bit."""
    _, reference = robot_reference
    run = launch(
        tmp_path, "--robot", "quadruped", "--scenario", "quadruped_trot", "--duration", str(DURATION_S), layout
    )
    assert run.returncode == 0, run.stderr
    assert [line.split()[1] for line in run.stdout.splitlines() if line.startswith("started ")] == processes
    for leg in LEGS:
        q = np.array([m.position for m in _by_stamp(run.bag, f"/sap/{leg}/joint_states")])
        i = np.array([m.current for m in _by_stamp(run.bag, f"/sap/{leg}/valve_currents")])
        assert q.shape == reference.legs[leg]["q"].shape and np.max(np.abs(q - reference.legs[leg]["q"])) == 0.0, leg
        assert np.max(np.abs(i - reference.legs[leg]["i"])) == 0.0, leg


def test_the_layouts_are_for_the_robot_and_one_at_a_time(tmp_path: Path) -> None:
    both = _launch_exit(
        tmp_path,
        "--robot",
        "quadruped",
        "--scenario",
        "quadruped_trot",
        "--duration",
        "1",
        "--composed",
        "--composed-legs",
    )
    assert both.returncode == 2 and both.stderr.strip().splitlines() == [
        "launch_graph.sh: --composed or --composed-legs, not both"
    ]
    legs = _launch_exit(tmp_path, "--scenario", "stage12", "--duration", "1", "--composed-legs")
    assert legs.returncode == 2 and legs.stderr.strip().splitlines() == [
        "launch_graph.sh: --composed-legs is the quadruped's layout (--robot quadruped); one leg: --composed"
    ]


def test_analyze_of_the_robots_bag_gives_the_in_process_robots_metrics(robot_run, tmp_path: Path) -> None:
    """``sapleg analyze`` of the recording: the robot's outputs, and every metric of the body and of each
    leg equal to the in-process run's written beside them (the pitch through the odometry's quaternion:
    to the last bits)."""
    import json

    out = tmp_path / "analysis"
    result = _sapleg("analyze", str(robot_run.bag), "--out", str(out))
    assert result.returncode == 0, result.stderr
    graph = json.loads((out / "metrics.json").read_text())
    in_process = json.loads((out / "in_process_metrics.json").read_text())
    assert graph["legs"] == in_process["legs"]
    for key, value in in_process["body"].items():
        assert graph["body"][key] == pytest.approx(value, rel=1e-12, abs=1e-15), key
    assert graph["duration_s"] == DURATION_S and {p.name for p in out.iterdir()} >= {
        "body.png",
        "report.html",
        "robot_bag",
        *LEGS,
    }


@pytest.mark.parametrize("node", ["lf/controller", "rh/valve_loop"])
def test_replay_of_one_legs_node_against_the_robots_recording_agrees(robot_run, tmp_path: Path, node: str) -> None:
    """``sapleg replay --node LEG/KIND``: the bench's node, fed that leg's recorded inputs, gives that leg's
    recorded outputs to the bit, at every run tick."""
    import json

    result = _sapleg("replay", str(robot_run.bag), "--node", node, "--out", str(tmp_path))
    assert result.returncode == 0, result.stdout + result.stderr
    report = json.loads((tmp_path / "replay.json").read_text())
    runs = int(round(DURATION_S * 1000)) // (3 if node.endswith("controller") else 1) + node.endswith("controller")
    assert report["agree"] and report["ticks"]["runs"] == runs
    for topic, entry in report["topics"].items():
        assert entry["matched"] == entry["expected"] == runs, topic


@pytest.mark.parametrize("node", ["xf/controller", "lf/plant", "coordinator"])
def test_replay_of_a_node_the_robot_cannot_replay_exits_2_with_one_line(robot_run, node: str) -> None:
    result = _sapleg("replay", str(robot_run.bag), "--node", node, timeout=120)
    assert result.returncode == 2
    assert [line for line in result.stderr.splitlines() if "discovery" not in line] == [
        f"sapleg replay: error: --node {node}: the quadruped's replayable nodes are a leg's controller or valve_loop "
        "(LEG/controller, LEG/valve_loop; LEG one of lf, rf, lh, rh)"
    ]
