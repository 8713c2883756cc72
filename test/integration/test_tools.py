"""The ros2-like tools against a live graph and its recording, and the recorder's bags read by the
independent mcap + mcap-ros2-support readers."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from bagread import topic_messages
from conftest import ROOT, default_sigint, fresh_domain, graph_env, orphans
from test_graph import DESIGN_TOPICS, NS

from sap_leg.tools.graph.launch_output import read_until_connected

REALTIME_TOPICS = {topic: msgtype for topic, msgtype in DESIGN_TOPICS.items() if topic != "/clock"}
"""A realtime graph's topics: /clock is the lockstep plant's (in realtime the wall clock is the clock)."""


def sapleg(env: dict[str, str], *args: str, timeout: float = 60.0) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "sap_leg.tools.cli", *args],
        capture_output=True,
        text=True,
        env=env,
        timeout=timeout,
        check=False,
    )


@pytest.fixture(scope="module")
def live_graph(tmp_path_factory: pytest.TempPathFactory):
    """A realtime stage12 graph at normal priority, recorded, running while the tools (also at normal
    priority) query it; stopped at the end."""
    tmp = tmp_path_factory.mktemp("live")
    domain = fresh_domain()
    env = graph_env(domain)
    run_dir, bag = tmp / "run", tmp / "bag"
    proc = subprocess.Popen(
        [
            "bash",
            str(ROOT / "scripts" / "launch_graph.sh"),
            "--scenario",
            "stage12",
            "--mode",
            "realtime",
            "--duration",
            "60",
            "--record",
            str(bag),
            "--run-dir",
            str(run_dir),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        start_new_session=True,
        preexec_fn=default_sigint,
    )
    read_until_connected(proc.stdout)
    yield {"env": env, "bag": bag, "proc": proc}
    if proc.poll() is None:
        os.kill(proc.pid, signal.SIGINT)
        try:
            proc.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert not orphans(run_dir)


def test_topic_list_shows_every_topic_with_its_type(live_graph) -> None:
    result = sapleg(live_graph["env"], "topic", "list", "-t")
    assert result.returncode == 0, result.stderr
    lines = set(result.stdout.splitlines())
    for topic, msgtype in REALTIME_TOPICS.items():
        assert f"{topic} [{msgtype}]" in lines, topic
    assert not any(line.startswith("/clock ") for line in lines)


def test_topic_info_counts_publishers_and_subscribers(live_graph) -> None:
    result = sapleg(live_graph["env"], "topic", "info", f"{NS}/leg_state")
    assert result.returncode == 0, result.stderr
    assert result.stdout.splitlines()[0] == "Type: sap_leg_interfaces/msg/LegState"
    assert "Publisher count: 1" in result.stdout
    subscribers = int(result.stdout.split("Subscription count: ")[1].split()[0])
    assert subscribers >= 3  # coordinator, controller, recorder (+ CLI nodes of earlier tests DDS has not dropped yet)


def test_topic_hz_reports_the_rate_the_recorder_saw(live_graph, tmp_path: Path) -> None:
    """``topic hz`` against an independent observer of the same arrivals: a ``bag record`` of the topic
    running beside it. Each figure hz prints (the last 2000 arrivals by the middleware's receive time) must
    be the rate of the 2000 arrivals the bag holds up to the moment the line was read. The graph's own
    pace is not the claim (a loaded machine made the plant fall behind its 1 kHz grid to 934 Hz for 3 s
    in a CI run, and hz rightly said so); the rate itself is the benchmark's (scripts/bench_tools.sh)."""
    from rosbags.rosbag2 import Reader

    topic, window = f"{NS}/joint_states", 2000
    bag = tmp_path / "hz"
    cli = [sys.executable, "-m", "sap_leg.tools.cli"]
    recorder = subprocess.Popen(
        [*cli, "bag", "record", topic, "-o", str(bag)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=live_graph["env"],
        preexec_fn=default_sigint,
    )
    hz = subprocess.Popen(
        [*cli, "topic", "hz", topic, "--duration", "8", "--window", str(window)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=live_graph["env"],
    )
    assert hz.stdout is not None
    printed: list[tuple[int, float, int]] = []  # (wall time the line was read, ns; rate, Hz; window)
    rate = None
    for line in hz.stdout:
        if line.startswith("average rate:"):
            rate, read_ns = float(line.split(":")[1]), time.time_ns()
        elif "window:" in line and rate is not None:
            printed.append((read_ns, rate, int(line.split("window:")[1])))
    assert hz.wait(timeout=60) == 0, hz.stderr.read() if hz.stderr else ""
    os.kill(recorder.pid, signal.SIGINT)
    _, err = recorder.communicate(timeout=60)
    assert recorder.returncode == 0, err
    with Reader(bag) as reader:
        received = np.array([t for _, t, _ in reader.messages()], dtype=np.int64)
    compared = 0
    for read_ns, rate, n in printed:
        # hz prints right after a drain, and the line reaches us within a pipe's latency (<= 50 ms here
        # under load): its window ends at an arrival of the bag between read_ns - 50 ms and read_ns
        ends = np.flatnonzero((received > read_ns - 50_000_000) & (received <= read_ns))
        ends = ends[ends >= window]
        if n < window or not ends.size:  # hz's window not full yet, or the bag began within it
            continue
        bag_rates = window / ((received[ends] - received[ends - window]) * 1e-9)
        assert bag_rates.min() * 0.995 <= rate <= bag_rates.max() * 1.005, (rate, bag_rates.min(), bag_rates.max())
        compared += 1
    assert compared >= 3, (printed, received[0], received[-1])  # of the 8 lines, the 3rd on have full windows


def test_bag_record_duration_records_that_many_seconds_of_data(live_graph, tmp_path: Path) -> None:
    """``bag record -a --duration 4`` beside the realtime graph: 4.0 +- 0.1 s of data by receive time
    (the closing drain used to go on writing while the graph published: 6.45 s), every topic in it."""
    from rosbags.rosbag2 import Reader

    bag = tmp_path / "four"
    result = sapleg(live_graph["env"], "bag", "record", "-a", "--duration", "4", "-o", str(bag))
    assert result.returncode == 0, result.stderr
    assert live_graph["proc"].poll() is None, "the live graph ended before this test (the echo test ends it)"
    with Reader(bag) as reader:
        times = np.array([t for _, t, _ in reader.messages()], dtype=np.int64)
        topics = {c.topic for c in reader.connections}
        conns = [c for c in reader.connections if c.topic == f"{NS}/joint_states"]
        samples = np.array([t for _, t, _ in reader.messages(connections=conns)], dtype=np.int64)
    assert times.size > 0, result.stdout + result.stderr
    span_s = (times.max() - times.min()) / 1e9
    assert 3.9 <= span_s <= 4.0, span_s
    # every topic recorded from the same start, whatever discovery took: 4 s of joint_states too (3.65 s
    # before issue 31: the clock ran from the first message of any topic, joint_states's reader matched later)
    samples_s = (samples.max() - samples.min()) / 1e9
    assert 3.9 <= samples_s <= 4.0, (samples_s, result.stdout)
    assert set(REALTIME_TOPICS) <= topics
    assert "received after the stop were not written" in result.stdout  # the graph went on publishing


def test_topic_echo_prints_what_the_bag_holds(live_graph) -> None:
    once = sapleg(live_graph["env"], "topic", "echo", f"{NS}/reference", "--once")
    field = sapleg(live_graph["env"], "topic", "echo", f"{NS}/joint_states", "--field", "position", "--count", "3")
    stamped = sapleg(
        live_graph["env"], "topic", "echo", f"{NS}/joint_states", "--field", "header.stamp", "--csv", "--count", "3"
    )
    assert once.returncode == field.returncode == stamped.returncode == 0
    os.kill(live_graph["proc"].pid, signal.SIGINT)  # stop and close the bag, then compare
    live_graph["proc"].communicate(timeout=60)
    text = once.stdout.split("---")[0]
    sec = int(text.split("sec: ")[1].split()[0])
    nanosec = int(text.split("nanosec: ")[1].split()[0])
    recorded = {
        m.header.stamp.sec * 10**9 + m.header.stamp.nanosec: m
        for _, m in topic_messages(live_graph["bag"], f"{NS}/reference")
    }
    msg = recorded[sec * 10**9 + nanosec]
    assert f"phase: {msg.phase}" in text and f"step_index: {msg.step_index}" in text
    for value in (*msg.position, *msg.force):
        assert f"- {float(value)!r}" in text
    js = {
        m.header.stamp.sec * 10**9 + m.header.stamp.nanosec: m
        for _, m in topic_messages(live_graph["bag"], f"{NS}/joint_states")
    }
    positions = {tuple(float(v) for v in m.position) for m in js.values()}
    assert len(field.stdout.splitlines()) == 3 and len(stamped.stdout.splitlines()) == 3  # --count 3: three lines
    for line in field.stdout.splitlines():
        assert tuple(float(v) for v in line.strip("[]").split(",")) in positions
    for line in stamped.stdout.splitlines():
        s, ns = (int(v) for v in line.split(","))
        assert s * 10**9 + ns in js


def test_topic_echo_times_out_on_a_silent_topic(live_graph) -> None:
    result = sapleg(live_graph["env"], "topic", "echo", "/no/such/topic", "--timeout", "1")
    assert result.returncode == 1 and "no publisher on /no/such/topic within 1 s" in result.stderr


def test_recorded_mcap_decodes_with_the_independent_readers(tmp_path: Path) -> None:
    """Every message of a recorded bag, custom types included, decodes with mcap-ros2-support to the
    same values rosbags reads."""
    from conftest import launch
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    run = launch(tmp_path, "--scenario", "stage12", "--mode", "lockstep", "--duration", "1")
    assert run.returncode == 0, run.stderr
    (mcap_file,) = run.bag.glob("*.mcap")
    decoded: dict[str, list] = {}
    with mcap_file.open("rb") as stream:
        for schema, channel, _message, ros_msg in make_reader(
            stream, decoder_factories=[DecoderFactory()]
        ).iter_decoded_messages():
            decoded.setdefault(channel.topic, []).append((schema.name, ros_msg))
    assert decoded[f"{NS}/valve_currents"][0][0] == "sap_leg_interfaces/msg/ValveCurrents"
    for topic in (f"{NS}/valve_currents", f"{NS}/reference", f"{NS}/joint_states", f"{NS}/ground_estimate"):
        theirs = sorted(decoded[topic], key=lambda x: x[1].header.stamp.sec * 10**9 + x[1].header.stamp.nanosec)
        ours = [
            m
            for _, m in sorted(
                topic_messages(run.bag, topic), key=lambda x: x[1].header.stamp.sec * 10**9 + x[1].header.stamp.nanosec
            )
        ]
        # 1 s of lockstep: one sample a tick (1000), one reference and estimate a control tick (334)
        assert len(theirs) == len(ours) == (1000 if topic.endswith(("valve_currents", "joint_states")) else 334)
        for (_, a), b in zip(theirs, ours):
            for name in ("current", "position", "force", "stiffness", "height", "velocity"):
                if hasattr(b, name):
                    np.testing.assert_array_equal(
                        np.asarray(getattr(a, name), dtype=float), np.asarray(getattr(b, name), dtype=float)
                    )


def test_sqlite3_recording_analyses_like_mcap(tmp_path: Path) -> None:
    """The recorder writes sqlite3 too; a lockstep bag in either storage analyses to the same metrics."""
    import json

    env = graph_env(fresh_domain())
    results = {}
    for storage in ("mcap", "sqlite3"):
        bag = tmp_path / f"bag-{storage}"
        recorder = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "sap_leg.tools.cli",
                "bag",
                "record",
                "-o",
                str(bag),
                "-e",
                f"^{NS}/|^/clock$",
                "-s",
                storage,
                "--custom",
                "scenario=stage12",
            ],
            env=env,
            stdout=subprocess.PIPE,
            text=True,
        )
        try:
            from conftest import launch

            run = launch(
                tmp_path / storage,
                "--scenario",
                "stage12",
                "--mode",
                "lockstep",
                "--duration",
                "4",
                "--wait-for-recorders",
                "1",
                record=False,
                domain=int(env["ROS_DOMAIN_ID"]),
            )
            assert run.returncode == 0, run.stderr
        finally:
            recorder.send_signal(signal.SIGINT)
            recorder.communicate(timeout=60)
        out = tmp_path / f"analysis-{storage}"
        result = sapleg(env, "analyze", str(bag), "--out", str(out), timeout=300)
        assert result.returncode == 0, result.stderr
        results[storage] = json.loads((out / "metrics.json").read_text())
    for key in ("pos_rms_free_m", "force_err_contact_N", "slip_fraction", "theta_hat_final", "ground_hat_final"):
        assert results["mcap"][key] == results["sqlite3"][key], key


@pytest.mark.realtime
def test_a_realtime_stage12_run_analyses_close_to_the_reference(tmp_path: Path) -> None:
    """12 s realtime, recorded, analysed: the last contact's force error stays under 1.5 N. The graph runs
    composed (its four nodes in one process, still a realtime recording over DDS): what this tests is the
    analysis of a realtime recording; four processes at 1 kHz on this 2-core machine trip their watchdogs
    whenever it is slow (2026-12-17: 3 of 5 runs lost a contact or ended 4.5-5 N off, the graph's latency
    p50 3.2 ms), which the recovery tests and bench_graph's figures report."""
    import json

    from conftest import launch, live_verdict, require_held

    run = launch(tmp_path, *"--scenario stage12 --mode realtime --duration 12 --rt-priority 20 --composed".split())
    assert run.returncode == 0, run.stderr
    out = tmp_path / "analysis"
    result = sapleg(graph_env(fresh_domain()), "analyze", str(run.bag), "--out", str(out), timeout=300)
    assert result.returncode == 0, result.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    # the leg's figures are a realtime run's where the machine held realtime (the run's verdict); otherwise
    # the test skips with its reasons, as every realtime test
    require_held(live_verdict(run.run_dir), "the run", run.run_dir)
    assert len(metrics["force_err_contact_N"]) == 5
    # section 4.2's claim on the realtime graph; the one run in nine that failed it (32.8 N, a leg left limp
    # after a watchdog trip) is what issue 19's recovery mends: a trip now costs a few ticks, not the run
    assert metrics["force_err_last_N"] < 1.5
    assert metrics["ground_hat_final"]["y_e"] == pytest.approx(-0.48, abs=2e-3)


def test_a_split_recording_is_one_bag_whose_metadata_counts_what_its_files_hold(tmp_path: Path) -> None:
    """bag record -d 1 over a 3 s lockstep run: several MCAP files in one rosbag2 directory; the
    metadata's per-topic counts equal what the files hold (independent mcap reader); the bag analyses
    to the reference run's metrics."""
    import json

    import yaml
    from conftest import launch
    from mcap.reader import make_reader

    env = graph_env(fresh_domain())
    bag = tmp_path / "bag"
    recorder = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "sap_leg.tools.cli",
            "bag",
            "record",
            "-o",
            str(bag),
            "-e",
            f"^{NS}/|^/clock$",
            "-d",
            "1",
            "--custom",
            "scenario=stage12",
        ],
        env=env,
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert recorder.stdout.readline().startswith("[record] recording into")
        run = launch(
            tmp_path / "graph",
            "--scenario",
            "stage12",
            "--mode",
            "lockstep",
            "--duration",
            "3",
            "--wait-for-recorders",
            "1",
            record=False,
            domain=int(env["ROS_DOMAIN_ID"]),
        )
        assert run.returncode == 0, run.stderr
    finally:
        recorder.send_signal(signal.SIGINT)
        report, _ = recorder.communicate(timeout=60)
    assert "/sap/leg/joint_states: 3000" in report
    files = sorted(bag.glob("*.mcap"))
    assert len(files) >= 2 and not (bag / ".parts").exists()
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["relative_file_paths"] == [f.name for f in sorted(files, key=lambda f: int(f.stem.rsplit("_", 1)[1]))]
    held: dict[str, int] = {}
    for f in files:
        with f.open("rb") as stream:
            for _, channel, _ in make_reader(stream).iter_messages():
                held[channel.topic] = held.get(channel.topic, 0) + 1
    assert {t["topic_metadata"]["name"]: t["message_count"] for t in info["topics_with_message_count"]} == held
    assert info["message_count"] == sum(held.values())
    assert held[f"{NS}/joint_states"] == 3000
    out = tmp_path / "analysis"
    assert sapleg(env, "analyze", str(bag), "--out", str(out), timeout=300).returncode == 0
    from sap_leg.core.config import load_scenario
    from sap_leg.core.metrics import scenario_metrics
    from sap_leg.core.reference_run import simulate

    reference = scenario_metrics(
        simulate(scenario=load_scenario("stage12"), duration_s=3.0).trace,
        load_scenario("stage12"),
        duration_s=3.0,
        wall_s=1.0,
    )
    analysed = json.loads((out / "metrics.json").read_text())
    assert analysed["pos_rms_free_m"] == pytest.approx(reference["pos_rms_free_m"], abs=1e-12)
    assert analysed["theta_hat_final"] == reference["theta_hat_final"]
    info_out = sapleg(env, "bag", "info", str(bag))
    assert info_out.returncode == 0 and "Count: 3000" in info_out.stdout and files[1].name in info_out.stdout
