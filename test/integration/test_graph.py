"""The graph brought up from scripts/launch_graph.sh, asserted on what it recorded."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from bagread import raw_by_stamp, stamps_ns, topic_messages, topic_types
from conftest import ROOT, launch, live_verdict, require_held

from sap_leg.core.wiring import CONTROL_PERIOD, DIAGNOSTICS, ONCE, TICK, TOPICS, VIEWER_PERIOD
from sap_leg.tools.graph.launch_output import read_until_connected

NS = "/sap/leg"
DESIGN_TOPICS = {(t.name if t.name.startswith("/") else f"{NS}/{t.name}"): t.type_name for t in (*TOPICS, DIAGNOSTICS)}
EXPECTED_COUNT = {
    (t.name if t.name.startswith("/") else f"{NS}/{t.name}"): {
        TICK: 8000,
        CONTROL_PERIOD: 2667,
        VIEWER_PERIOD: 400,
        ONCE: 1,
    }[t.every]
    for t in TOPICS
}
"""Messages of each data topic in 8 s of the paper's schedule (1 ms tick, h = 3 ms; /tf every 20 ms)."""


def test_launch_reports_every_process_and_the_summary(lockstep_run) -> None:
    started = [line.split() for line in lockstep_run.stdout.splitlines() if line.startswith("started ")]
    assert [s[1] for s in started] == ["recorder", "coordinator", "controller", "valve_loop", "plant"]
    assert all(s[2] == "pid" and s[3].isdigit() for s in started)
    assert "graph connected (lockstep" in lockstep_run.stdout
    for node in ("plant", "valve_loop", "controller", "coordinator"):
        assert any(line.startswith(node) and "(no summary" not in line for line in lockstep_run.stdout.splitlines()), (
            node
        )
    # each node's wait for a CPU from its first tick on, in its own process (the pid launch_graph started),
    # over no more than its life; the summary prints them in one line, the four nodes in order
    nodes = json.loads((lockstep_run.run_dir / "summary.json").read_text())["nodes"]
    pids = {s[1]: int(s[3]) for s in started}
    for node in ("plant", "valve_loop", "controller", "coordinator"):
        summary = nodes[node]
        assert summary["pid"] == pids[node], node
        assert 0.0 <= summary["cpu_wait_s"] and 0.0 < summary["running_s"] <= summary["alive_s"], summary
    (line,) = [line for line in lockstep_run.stdout.splitlines() if line.startswith("waiting for a CPU while runnable")]
    assert [part.split()[0] for part in line.split(": ", 1)[1].split(", ")] == [
        "plant",
        "valve_loop",
        "controller",
        "coordinator",
    ]


def test_lockstep_run_equals_the_reference_run_at_every_tick(lockstep_run, reference_stage12) -> None:
    messages = topic_messages(lockstep_run.bag, f"{NS}/joint_states")
    assert len(messages) == 8000
    stamps = stamps_ns(messages)
    order = np.argsort(stamps)
    np.testing.assert_array_equal(stamps[order], np.arange(8000) * 1_000_000)
    q = np.array([m.position for _, m in messages])[order]
    assert np.max(np.abs(q - reference_stage12["q"])) <= 1e-9
    currents = topic_messages(lockstep_run.bag, f"{NS}/valve_currents")
    i = np.array([m.current for _, m in currents])[np.argsort(stamps_ns(currents))]
    assert np.max(np.abs(i - reference_stage12["i"])) <= 1e-12


def test_lockstep_bag_analyses_to_the_reference_metrics(lockstep_run, tmp_path: Path) -> None:
    out = tmp_path / "analysis"
    result = subprocess.run(
        [sys.executable, "-m", "sap_leg.tools.cli", "analyze", str(lockstep_run.bag), "--out", str(out)],
        capture_output=True,
        text=True,
        check=False,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr
    from sap_leg.core.config import load_scenario
    from sap_leg.core.metrics import scenario_metrics
    from sap_leg.core.reference_run import simulate

    reference = scenario_metrics(
        simulate(scenario=load_scenario("stage12"), duration_s=8.0).trace,
        load_scenario("stage12"),
        duration_s=8.0,
        wall_s=1.0,
    )
    analysed = json.loads((out / "metrics.json").read_text())
    for key, value in reference.items():
        if key in ("wall_s", "real_time_factor"):
            continue
        if isinstance(value, float):
            assert analysed[key] == pytest.approx(value, abs=1e-9), key
        elif isinstance(value, list):
            np.testing.assert_allclose(analysed[key], value, atol=1e-9, err_msg=key)
        elif isinstance(value, dict):
            for k, v in value.items():
                assert analysed[key][k] == pytest.approx(v, abs=1e-9), (key, k)
        else:
            assert analysed[key] == value, key


def test_bag_holds_every_topic_of_the_design_with_its_type(lockstep_run) -> None:
    types = topic_types(lockstep_run.bag)
    for topic, msgtype in DESIGN_TOPICS.items():
        assert types.get(topic) == msgtype, topic
    for topic, count in EXPECTED_COUNT.items():
        assert len(topic_messages(lockstep_run.bag, topic)) == count, topic


def test_the_bag_holds_the_legs_urdf_once_and_its_frames_at_the_viewers_rate(lockstep_run) -> None:
    """/robot_description: the config's URDF, once. /tf: one message every 20th tick (graph.tf_period_s),
    stamped as that tick's joint_states, holding exactly sap_leg.core.robot_description's frames at its
    joint angles; and the
    recorded URDF (parsed by yourdfpy) at the recorded angles puts the pad at the paper's G(q), which
    REP 103 writes (g_x, 0, g_y) under base_link."""
    import io

    import yourdfpy

    from sap_leg.core.config import load_scenario
    from sap_leg.core.leg import forward_kinematics, geometry_from
    from sap_leg.core.robot_description import leg_transforms, leg_urdf

    plant = load_scenario("stage12").plant
    ((_, description),) = topic_messages(lockstep_run.bag, "/robot_description")
    assert description.data == leg_urdf(plant)
    frames = topic_messages(lockstep_run.bag, "/tf")
    joints = topic_messages(lockstep_run.bag, f"{NS}/joint_states")
    q_at = dict(zip(stamps_ns(joints).tolist(), (m.position for _, m in joints)))
    tf_at = {
        m.transforms[0].header.stamp.sec * 1_000_000_000 + m.transforms[0].header.stamp.nanosec: m for _, m in frames
    }
    assert len(frames) == 400 and sorted(tf_at) == [stamp for stamp in sorted(q_at) if stamp % 20_000_000 == 0]
    for stamp, msg in tf_at.items():
        q = q_at[stamp]
        want = [(t.parent, t.child, t.translation_m, t.rotation) for t in leg_transforms(plant, q[0], q[1])]
        got = [
            (
                t.header.frame_id,
                t.child_frame_id,
                (t.transform.translation.x, t.transform.translation.y, t.transform.translation.z),
                (t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z, t.transform.rotation.w),
            )
            for t in msg.transforms
        ]
        assert got == want and all(t.header.stamp == msg.transforms[0].header.stamp for t in msg.transforms), stamp
    urdf = yourdfpy.URDF.load(io.StringIO(description.data), build_scene_graph=True, load_meshes=False)
    geom = geometry_from(plant.link_lengths_m, plant.com_fraction, plant.gravity_m_s2)
    for stamp in sorted(q_at)[::100]:
        q = np.array(q_at[stamp])
        urdf.update_cfg({"hip": q[0], "knee": q[1]})
        gx, gy = forward_kinematics(q, geom)
        np.testing.assert_allclose(urdf.get_transform("pad", "base_link")[:3, 3], [gx, 0.0, gy], atol=1e-12)


def test_two_lockstep_runs_are_identical_even_under_load(lockstep_run, tmp_path: Path) -> None:
    """A second run while a CPU hog competes for both cores: every recorded data message is the same,
    byte for byte (serialized CDR), on every topic but /diagnostics (wall-clock statistics)."""
    hogs = [
        subprocess.Popen([sys.executable, "-c", "import time\nt=time.time()\nwhile time.time()-t<60: pass"])
        for _ in range(2)
    ]
    try:
        again = launch(tmp_path, "--scenario", "stage12", "--mode", "lockstep", "--duration", "8")
    finally:
        for hog in hogs:
            hog.kill()
            hog.wait()
    assert again.returncode == 0, again.stderr
    for topic in DESIGN_TOPICS:
        if topic == "/diagnostics":
            continue
        first, second = raw_by_stamp(lockstep_run.bag, topic), raw_by_stamp(again.bag, topic)
        assert len(first) == EXPECTED_COUNT[topic], topic
        assert first == second, topic


def _answers(bag: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Ticks of joint_states, ticks of valve_currents and whether each of those is all zero (safe state)."""
    js = stamps_ns(topic_messages(bag, f"{NS}/joint_states")) // 1_000_000
    currents = topic_messages(bag, f"{NS}/valve_currents")
    answered = stamps_ns(currents) // 1_000_000
    zero = np.array([m.current[0] == 0.0 and m.current[1] == 0.0 for _, m in currents])
    return js, answered, zero


ANSWERED_SHARE = 0.995
"""The share of samples (and control ticks) a realtime run must answer, from its first answer on: the
target of the realtime issues (>= 99.5%); measured 100.00% at normal priority (scripts/bench_graph.sh)."""


@pytest.mark.realtime
@pytest.mark.parametrize("composed", [False, True], ids=["one_process_per_node", "composed"])
def test_realtime_at_normal_priority_answers_every_sample_once(tmp_path: Path, composed: bool) -> None:
    """5 s realtime at normal priority: the plant publishes every tick on its own deadlines; the valve loop
    answers every sample once, with valve_currents stamped with the sample's tick (data-triggered: this
    holds whatever the machine's load; a tick answered twice may only be a safe-state repeat). Each control
    tick gets one torque command and one reference. Judged from the recording alone: at least
    ANSWERED_SHARE of the samples and control ticks from the first answer on are answered (the nodes'
    realtime readers are best effort: a process descheduled longer than its socket buffer holds loses
    samples, which it cannot answer). Rates and latency are the benchmark's (they depend on the machine),
    not asserted here."""
    run = launch(
        tmp_path,
        "--scenario",
        "stage12",
        "--mode",
        "realtime",
        "--duration",
        "5",
        *(["--composed"] if composed else []),
    )
    assert run.returncode == 0, run.stderr
    js, answered, zero = _answers(run.bag)
    np.testing.assert_array_equal(np.sort(js), np.arange(5000))  # every tick published, none twice
    ticks, counts = np.unique(answered, return_counts=True)
    repeated = ticks[counts > 1]
    assert all(zero[answered == t].any() for t in repeated), repeated[:10]  # a repeat is only the safe state's
    require_held(live_verdict(run.run_dir), "the run", run.run_dir)  # the shares below are what a run that held shows
    # from its first answer on (a reader Fast DDS matches a few ms after the plant's first samples misses
    # those: realtime does not replay), every sample answered, up to the last few the stop may cut off
    expected = set(range(int(ticks[0]), 4990))
    assert ticks[0] < 100 and len(expected & set(ticks.tolist())) >= ANSWERED_SHARE * len(expected)
    for topic, field in (("torque_command", "torque"), ("reference", None)):
        messages = topic_messages(run.bag, f"{NS}/{topic}")
        control = stamps_ns(messages) // 1_000_000
        assert np.all(control % 3 == 0) and control.min() < 100, topic
        expected = set(range(int(control.min()), 4980, 3))
        assert len(expected & set(control.tolist())) >= ANSWERED_SHARE * len(expected), topic
        ticks, counts = np.unique(control, return_counts=True)
        for tick in ticks[counts > 1]:  # once each, but for a safe-state repeat (the coordinator has none)
            assert field is not None and any(
                not np.any(getattr(m, field)) for (_, m), t in zip(messages, control) if t == tick
            ), (topic, tick)


def test_composed_lockstep_run_equals_the_reference_run_at_every_tick(tmp_path: Path, reference_stage12) -> None:
    """The four nodes in one process (--composed) run the same code on the same schedule: the same
    numbers as the reference run, to the bit, and every topic of the design in the bag, which that process
    recorded itself (no recorder process), each topic's messages as many as the separate recorder's."""
    run = launch(tmp_path, "--scenario", "stage12", "--mode", "lockstep", "--duration", "8", "--composed")
    assert run.returncode == 0, run.stderr
    assert [line.split()[1] for line in run.stdout.splitlines() if line.startswith("started ")] == ["graph"]
    for topic, count in EXPECTED_COUNT.items():
        assert len(topic_messages(run.bag, topic)) == count, topic
    messages = topic_messages(run.bag, f"{NS}/joint_states")
    order = np.argsort(stamps_ns(messages))
    np.testing.assert_array_equal(stamps_ns(messages)[order], np.arange(8000) * 1_000_000)
    assert np.max(np.abs(np.array([m.position for _, m in messages])[order] - reference_stage12["q"])) == 0.0
    currents = topic_messages(run.bag, f"{NS}/valve_currents")
    i = np.array([m.current for _, m in currents])[np.argsort(stamps_ns(currents))]
    assert np.max(np.abs(i - reference_stage12["i"])) == 0.0
    types = topic_types(run.bag)
    for topic, msgtype in DESIGN_TOPICS.items():
        assert types.get(topic) == msgtype, topic


def test_lockstep_run_on_the_mujoco_plant_equals_its_reference_run(tmp_path: Path) -> None:
    """plant.backend: mujoco in the plant node: the nodes and the tools do not know which backend runs,
    and the lockstep graph is the in-process run on the same backend, to the bit."""
    from sap_leg.core.config import load_scenario
    from sap_leg.core.reference_run import simulate

    reference = simulate(scenario=load_scenario("stage12_mujoco"), duration_s=3.0).trace
    run = launch(tmp_path, "--scenario", "stage12_mujoco", "--mode", "lockstep", "--duration", "3")
    assert run.returncode == 0, run.stderr
    messages = topic_messages(run.bag, f"{NS}/joint_states")
    order = np.argsort(stamps_ns(messages))
    np.testing.assert_array_equal(stamps_ns(messages)[order], np.arange(3000) * 1_000_000)
    q = np.array([m.position for _, m in messages])[order]
    assert np.max(np.abs(q - reference["q"])) == 0.0
    wrenches = topic_messages(run.bag, f"{NS}/foot_wrench")
    assert np.any(reference["contact"])  # the run reached the belt: contact forces are in what is compared
    fy = np.array([m.wrench.force.y for _, m in wrenches])[np.argsort(stamps_ns(wrenches))]
    assert fy.size == 3000 and np.max(fy) > 1.0
    assert np.max(np.abs(fy - reference["F_raw"][:, 1])) == 0.0  # the sensor's raw reading, as the plant's sample


def test_a_dead_node_is_named_and_the_rest_stopped(tmp_path: Path) -> None:
    """kill -9 of the controller in lockstep: launch_graph says which node died and how, stops the
    rest and exits non-zero."""
    import os
    import signal

    from conftest import orphans

    run_dir = tmp_path / "run"
    proc, pids = _start_launch(run_dir)
    try:
        os.kill(pids["controller"], signal.SIGKILL)
        _, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 1
    assert "controller" in stderr and "died: killed by signal KILL" in stderr
    assert not orphans(run_dir)


def test_bad_scenario_stops_launch_before_anything_starts(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("valve_loop:\n  current_limit_a: -0.02\n")
    started = time.monotonic()
    run = launch(tmp_path, "--scenario", str(bad), "--mode", "lockstep", "--duration", "1", record=False)
    assert run.returncode == 2
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and "current_limit_a" in lines[0] and "-0.02" in lines[0] and str(bad) in lines[0]
    assert "started" not in run.stdout
    assert time.monotonic() - started < 30


def _start_launch(run_dir: Path, *extra: str) -> tuple[subprocess.Popen, dict[str, int]]:
    """Start launch_graph.sh and read its output until the graph is connected."""
    from conftest import default_sigint, fresh_domain, graph_env

    proc = subprocess.Popen(
        [
            "bash",
            str(ROOT / "scripts" / "launch_graph.sh"),
            "--scenario",
            "stage12",
            "--mode",
            "lockstep",
            "--duration",
            "60",
            "--run-dir",
            str(run_dir),
            *extra,
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=graph_env(fresh_domain()),
        start_new_session=True,
        preexec_fn=default_sigint,
    )
    return proc, read_until_connected(proc.stdout)


def test_keep_going_leaves_the_others_up_and_the_plant_names_the_missing_input(tmp_path: Path) -> None:
    """--keep-going: the controller's death leaves the rest running; the plant, its clock stopped,
    exits after the bounded wait (2 s) with status 3 naming the missing input and the lost publisher."""
    import os
    import signal

    from conftest import orphans, wait_for_log

    run_dir = tmp_path / "run"
    proc, pids = _start_launch(run_dir, "--keep-going")
    try:
        # a death in the run, past its first tick (whose answer the plant allows graph.connect_timeout_s, as
        # part of connecting): the valve loop's currents of tick 0 are out
        wait_for_log(run_dir, "valve_loop", "first outputs", proc=proc)
        killed_at = time.monotonic()
        os.kill(pids["controller"], signal.SIGKILL)
        stderr = ""
        for line in proc.stderr:  # --keep-going keeps the rest up even without the plant: wait for its end
            stderr += line
            if "plant (pid" in line:
                break
        elapsed = time.monotonic() - killed_at
        os.kill(proc.pid, signal.SIGINT)  # the user's Ctrl-C
        _, rest = proc.communicate(timeout=60)
        stderr += rest
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 130
    assert (
        "controller (pid" in stderr
        and "killed by signal KILL" in stderr
        and "--keep-going: the others stay up" in stderr
    )
    assert "plant (pid" in stderr and "exit status 3" in stderr
    plant_log = (run_dir / "logs" / "plant.log").read_text()
    assert "lockstep stopped: no valve_currents for tick" in plant_log and "within 2 s" in plant_log
    # (the "no publisher on" hint appears only once DDS drops the dead participant, after its lease)
    assert 2.0 <= elapsed < 30.0
    assert not orphans(run_dir)


def test_ctrl_c_stops_the_graph_and_closes_the_bag(tmp_path: Path) -> None:
    import os
    import signal

    from conftest import orphans

    from sap_leg.tools.bag.repair import storage_files

    run_dir, bag = tmp_path / "run", tmp_path / "bag"
    proc, _ = _start_launch(run_dir, "--record", str(bag))
    try:
        deadline = time.monotonic() + 60.0
        # the user's Ctrl-C comes once the recorder has written ~200 ticks (about 1 kB a lockstep tick)
        while sum(p.stat().st_size for p in storage_files(bag)) < 200_000 and time.monotonic() < deadline:
            time.sleep(0.05)  # polling a file's size, bounded
        os.kill(proc.pid, signal.SIGINT)
        proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 130
    assert (bag / "metadata.yaml").is_file()  # the recorder closed the bag
    js = topic_messages(bag, f"{NS}/joint_states")
    assert len(js) > 100
    np.testing.assert_array_equal(np.sort(stamps_ns(js)), np.arange(len(js)) * 1_000_000)  # no gap up to the stop
    assert not orphans(run_dir)
