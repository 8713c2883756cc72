"""When things go wrong on a live graph: a node killed in realtime (safe states, launch_graph's notice,
a restarted controller rejoining), a recorder killed, two graphs side by side, bad parameters at start.

Realtime runs use SCHED_FIFO priority 20 as the robot's control processes would (without permission
launch_graph warns and runs at normal priority, where a busy 2-core machine trips the 10 ms watchdogs).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from bagread import stamps_ns, topic_messages
from conftest import (
    ROOT,
    default_sigint,
    fresh_domain,
    graph_env,
    graph_time_at,
    launch,
    orphans,
    recorded_verdict,
    require_held,
    wait_for_log,
)

from sap_leg.core.config import load_scenario
from sap_leg.nodes import wire
from sap_leg.tools.graph.launch_output import read_until_connected

NS = "/sap/leg"
SAPLEG = [sys.executable, "-m", "sap_leg.tools.cli"]
CONTROL_TICKS = load_scenario("stage12").schedule.control_period_ticks
"""The control period h in plant ticks (3)."""


class Launch:
    """scripts/launch_graph.sh running in its own process group; stderr lines kept with arrival times."""

    def __init__(
        self, run_dir: Path, *args: str, domain: int | None = None, discovery: str | None = "LOCALHOST"
    ) -> None:
        self.run_dir = run_dir
        self.domain = fresh_domain() if domain is None else domain
        self.env = graph_env(self.domain, discovery)
        self.proc = subprocess.Popen(
            ["bash", str(ROOT / "scripts" / "launch_graph.sh"), *args, "--run-dir", str(run_dir)],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=self.env,
            start_new_session=True,
            preexec_fn=default_sigint,
        )
        self.stdout: list[str] = []
        self.stderr: list[tuple[float, str]] = []
        self.pids = read_until_connected(self.proc.stdout, self.stdout)
        self._threads = [
            threading.Thread(target=self._drain, args=(self.proc.stdout, False), daemon=True),
            threading.Thread(target=self._drain, args=(self.proc.stderr, True), daemon=True),
        ]
        for t in self._threads:
            t.start()

    def _drain(self, stream, is_err: bool) -> None:
        for line in stream:
            if is_err:
                self.stderr.append((time.monotonic(), line))
            else:
                self.stdout.append(line)

    def wait_for_stderr(self, text: str, timeout: float = 30.0) -> float:
        """Monotonic time at which a stderr line containing ``text`` arrived (waits on the pipe)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            for at, line in list(self.stderr):
                if text in line:
                    return at
            if self.proc.poll() is not None and not self._threads[1].is_alive():
                break
            time.sleep(0.01)  # polling the reader thread's list, not a synchronisation on the graph
        raise AssertionError(f"no stderr line with {text!r}: {self.err()}")

    def wait_for_log(self, node: str, text: str, timeout: float = 30.0) -> None:
        """Wait until ``node``'s log holds ``text`` (polling the file, bounded)."""
        wait_for_log(self.run_dir, node, text, timeout)

    def controlling(self) -> None:
        """Wait until controller, valve loop and coordinator run on their inputs (each logs its first
        complete inputs once)."""
        for node in ("controller", "valve_loop", "coordinator"):
            self.wait_for_log(node, "first inputs at")

    def finish(self, interrupt: bool = False, timeout: float = 120.0) -> int:
        try:
            if interrupt:
                os.kill(self.proc.pid, signal.SIGINT)
            self.proc.wait(timeout=timeout)
        finally:
            if self.proc.poll() is None:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()
            for t in self._threads:
                t.join(timeout=10)
        left = orphans(self.run_dir)
        for line in left:
            os.kill(int(line.split()[0]), signal.SIGKILL)
        assert not left, f"processes left behind: {left}"
        return self.proc.returncode

    def bag_holds(self, bag: Path, size: int, timeout: float = 30.0) -> None:
        """Wait until the bag's storage files hold ``size`` bytes (the recorder has flushed that much)."""
        from sap_leg.tools.bag.repair import storage_files

        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if sum(p.stat().st_size for p in storage_files(bag)) >= size:
                return
            time.sleep(0.05)
        raise AssertionError(f"{bag} did not reach {size} bytes within {timeout} s")

    def err(self) -> str:
        return "".join(line for _, line in self.stderr)

    def log(self, node: str) -> str:
        return (self.run_dir / "logs" / f"{node}.log").read_text()


def _sorted(bag: Path, topic: str, field: str) -> tuple[np.ndarray, np.ndarray]:
    msgs = topic_messages(bag, topic)
    stamps = stamps_ns(msgs) / 1e9
    values = np.array([getattr(m, field) for _, m in msgs], dtype=float)
    order = np.argsort(stamps, kind="stable")
    return stamps[order], values[order]


@pytest.mark.realtime
@pytest.mark.parametrize("victim", ["controller", "coordinator", "valve_loop", "plant"])
def test_realtime_kill_of_one_node_leaves_the_others_in_their_safe_states(tmp_path: Path, victim: str) -> None:
    bag = tmp_path / "bag"
    run = Launch(
        tmp_path / "run",
        "--scenario",
        "stage12",
        "--mode",
        "realtime",
        "--duration",
        "12",
        "--keep-going",
        "--rt-priority",
        "20",
        "--record",
        str(bag),
    )
    try:
        run.controlling()
        # kill in steady control, past the start (the first ticks' messages may arrive tens of ms late
        # together: a command delivered late is fresh by its arrival, which the watchdog judges)
        # ~3 s recorded and flushed: the span the verdict judges up to the kill, long enough that one of the
        # machine's ~10 ms stalls is what it is in a run (0.4% of the valve loop's ticks; of 1 s it was 0.8%)
        run.bag_holds(bag, 2_100_000)
        killed_at, killed_unix_ns = time.monotonic(), time.time_ns()
        os.kill(run.pids[victim], signal.SIGKILL)
        noticed = run.wait_for_stderr(f"{victim} (pid {run.pids[victim]}) died: killed by signal KILL") - killed_at
        # launch_graph waits in `wait -n` and reports a death as bash reaps it: 16-63 ms measured; 1 s is
        # 15x that, room for a loaded 2-core machine (measured by this test's own reading of its stderr)
        assert noticed < 1.0, noticed
        if victim == "plant":
            run.wait_for_stderr("without the plant the others stay in their safe states")
            for node in ("valve_loop", "controller", "coordinator"):  # each saw its sample grow old
                deadline = time.monotonic() + 10
                while "stale input" not in run.log(node) and time.monotonic() < deadline:
                    time.sleep(0.05)  # polling a log file for a line, bounded
            code = run.finish(interrupt=True)
            assert code == 130
        else:
            code = run.finish()  # the plant runs its 12 s to the end
            assert code == 1, run.err()
    except BaseException:
        run.finish(interrupt=True)
        raise
    assert (bag / "metadata.yaml").is_file()  # the bag was closed
    t_js, q = _sorted(bag, f"{NS}/joint_states", "position")
    assert np.all(np.isfinite(q))
    t_i, current = _sorted(bag, f"{NS}/valve_currents", "current")
    t_tau, tau = _sorted(bag, f"{NS}/torque_command", "torque")
    assert np.all(np.isfinite(current)) and np.all(np.isfinite(tau))
    if victim == "controller":
        last = t_tau[-1]
        after = t_i > last + 0.020
        assert after.sum() > 1000 and np.all(current[after] == 0.0)  # limp from 20 ms after the last command to the end
        first_zero = t_i[(t_i > last) & np.all(current == 0.0, axis=1)][0]
        assert (
            len(t_js) == 12000 and _sorted(bag, f"{NS}/reference", "force")[0][-1] > 11.9
        )  # plant, coordinator ran on
        assert "stale input: torque_command" in run.log("valve_loop")
        # by the recorder's receive times: the 10 ms watchdog, then the valve loop's next sample (1 ms), and
        # the recorder's own receive jitter at SCHED_FIFO 20 (measured 11.6-13.8 ms in all): the behaviour
        # is the watchdog's, so it is asserted, with 20 ms as the bound of the design, where the machine held
        # realtime up to the kill (the recording's verdict)
        require_held(recorded_verdict(bag, to_s=graph_time_at(bag, killed_unix_ns)), "up to the kill", run.run_dir)
        assert first_zero - last <= 0.020, first_zero - last
    if victim == "coordinator":
        last = _sorted(bag, f"{NS}/reference", "force")[0][-1]
        after = t_tau > last + 0.020
        assert after.sum() > 100 and np.all(tau[after] == 0.0)  # the controller commands zero torque
        assert t_i[-1] > 11.9 and len(t_js) == 12000
        assert "stale input: reference" in run.log("controller")
    if victim == "valve_loop":
        assert len(t_js) == 12000 and t_tau[-1] > 11.9  # plant and controller ran on
        assert "stale input: valve_currents" in run.log("plant") and "zero valve current applied" in run.log("plant")
    if victim == "plant":
        last = t_js[-1]
        assert np.all(current[t_i >= last][-1:] == 0.0) and np.all(tau[-1:] == 0.0)  # the last outputs: the safe ones
        for node in ("valve_loop", "controller", "coordinator"):
            assert "stale input" in run.log(node), node


@pytest.mark.realtime
def test_launch_graph_stops_the_rest_when_a_realtime_node_dies(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    run = Launch(
        tmp_path / "run",
        "--scenario",
        "stage12",
        "--mode",
        "realtime",
        "--duration",
        "30",
        "--rt-priority",
        "20",
        "--record",
        str(bag),
    )
    try:
        run.controlling()
        killed_at = time.monotonic()
        os.kill(run.pids["valve_loop"], signal.SIGKILL)
        noticed = run.wait_for_stderr("valve_loop (pid") - killed_at
        code = run.finish(timeout=60)
    except BaseException:
        run.finish(interrupt=True)
        raise
    assert noticed < 1.0 and code == 1
    assert "died: killed by signal KILL" in run.err()
    info = subprocess.run([*SAPLEG, "bag", "info", str(bag)], capture_output=True, text=True, check=False, timeout=120)
    assert info.returncode == 0 and "Closed:" not in info.stdout and "/sap/leg/joint_states" in info.stdout


def _logged_time_and_tick(text: str, prefix: str) -> tuple[float, int]:
    """The unix time (s) and tick of a node's "first inputs at T (unix time, s) for tick K" line."""
    rest = text.split(prefix, 1)[1].splitlines()[0]
    return float(rest.split()[0]), int(rest.split(" for tick ", 1)[1].split(";")[0].split()[0])


def _ticks(messages: list) -> np.ndarray:
    """The 1 ms plant tick of each stamped message (nearest)."""
    return wire.tick_of_ns(stamps_ns(messages), 1_000_000)


@pytest.mark.realtime
def test_a_restarted_controller_rejoins_from_its_configured_estimates(tmp_path: Path) -> None:
    """--keep-going, kill -9 of the controller, scripts/start_node.sh controller again: the valve loop
    resumes; the new controller's first outputs answer its first complete inputs' tick and no older
    sample; its first estimate (its log) is theta_hat_0 after one adaptation step; the recorded one of the
    logged tick, if the recorder heard it, is the logged one, and so is the first one the bag holds from it
    where the recorder heard the new writer from its first periods. The recorder may discover a new writer
    late: in a slow phase 0.55 s (188 control periods, the estimates by then 0.49 kg off theta_hat_0: stage
    I adapts that fast at the start); then the log says it alone. How soon it answers (its own latency,
    Fast DDS's discovery before) is the benchmark's (scripts/bench_failures.sh)."""
    bag = tmp_path / "bag"
    run = Launch(
        tmp_path / "run",
        "--scenario",
        "stage12",
        "--mode",
        "realtime",
        "--duration",
        "20",
        "--keep-going",
        "--rt-priority",
        "20",
        "--record",
        str(bag),
    )
    restarted = None
    try:
        run.controlling()
        run.bag_holds(bag, 300_000)  # ~0.4 s recorded: the controller's estimates have moved off theta_hat_0
        os.kill(run.pids["controller"], signal.SIGKILL)
        run.wait_for_stderr("restart it with scripts/start_node.sh controller")  # raises if it never comes
        line = next(line for _, line in run.stderr if "restart it with" in line)
        command = line.split("restart it with ", 1)[1].split()
        log = tmp_path / "controller2.log"
        with log.open("w") as out:
            restarted = subprocess.Popen(
                ["bash", str(ROOT / command[0]), *command[1:]],
                stdout=out,
                stderr=subprocess.STDOUT,
                env=run.env,
                start_new_session=True,
                preexec_fn=default_sigint,
            )
        run.proc.wait(timeout=120)  # the plant runs its 20 s to the end; launch_graph stops what it started
    finally:
        if restarted is not None and restarted.poll() is None:
            os.killpg(restarted.pid, signal.SIGINT)  # the controller started by hand is the user's to stop
            restarted.wait(timeout=30)
        code = run.finish(interrupt=run.proc.poll() is None)
    assert code == 1  # a node died during the run
    text = log.read_text()
    _, first_tick = _logged_time_and_tick(text, "first inputs at ")
    _, outputs_tick = _logged_time_and_tick(text, "first outputs at ")
    assert outputs_tick == first_tick  # its first outputs answer its first complete inputs
    msgs = topic_messages(bag, f"{NS}/torque_command")
    received = np.array([t for t, _ in msgs]) / 1e9
    gap = int(np.argmax(np.diff(received)))
    assert received[gap + 1] - received[gap] > 0.5  # the controller's absence
    ticks = _ticks(msgs)
    assert ticks[gap + 1 :].min() >= first_tick  # it answered no sample older than its first inputs
    theta0 = np.array([0.0, 0.5, 0.0, 0.5])
    # its first estimate (of its first tick with fresh inputs: the first may be a safe-state one)
    line = text.split("first estimate for tick ", 1)[1].splitlines()[0]
    estimate_tick, first_estimate = int(line.split(":")[0]), np.array(json.loads(line.split("theta_hat ", 1)[1]))
    assert estimate_tick >= first_tick
    assert np.max(np.abs(first_estimate - theta0)) < 1e-3  # one step from the configured estimate
    estimates = topic_messages(bag, f"{NS}/parameter_estimate")
    estimate_ticks = _ticks(estimates)
    killed = [np.array(m.theta_hat) for (_, m), tick in zip(estimates, estimate_ticks) if tick < first_tick]
    # the killed controller's estimates had moved off theta_hat_0 (0.57 kg in 84 ticks, a fresh clone's kill
    # right after the first inputs): a restart that kept them fails the log's check above
    assert killed and np.max(np.abs(killed[-1] - theta0)) > 0.1, killed[-1:]
    theirs = [(tick, np.array(m.theta_hat)) for (_, m), tick in zip(estimates, estimate_ticks) if tick >= first_tick]
    assert theirs  # the recorder heard the new controller
    if theirs[0][0] <= estimate_tick + 2 * CONTROL_TICKS:  # heard from its first periods: a step or two from it
        assert np.max(np.abs(theirs[0][1] - theta0)) < 1e-2, theirs[:1]
    at_first = [np.array(m.theta_hat) for (_, m), tick in zip(estimates, estimate_ticks) if tick == estimate_tick]
    assert len(at_first) <= 1  # only the new controller publishes that tick (the killed one died seconds before)
    for recorded in at_first:
        np.testing.assert_array_equal(recorded, first_estimate)  # the log says what the topic carried
    t_i, current = _sorted(bag, f"{NS}/valve_currents", "current")
    resumed = t_i > stamps_ns(msgs[gap + 1 : gap + 2])[0] / 1e9 + 0.01
    assert np.any(current[resumed] != 0.0)  # the valve loop left its safe state
    assert "inputs fresh again" in run.log("valve_loop")


@pytest.mark.realtime
def test_a_killed_recorder_leaves_a_bag_that_info_and_analyze_read(tmp_path: Path) -> None:
    run_dir, bag = tmp_path / "run", tmp_path / "bag"
    run = Launch(
        run_dir,
        "--scenario",
        "stage12",
        "--mode",
        "realtime",
        "--duration",
        "20",
        "--rt-priority",
        "20",
        "--record",
        str(bag),
    )
    try:
        run.controlling()
        run.bag_holds(bag, 1_000_000)  # ~1.5 s recorded and flushed
        killed_wall = time.time()
        os.kill(run.pids["recorder"], signal.SIGKILL)
        run.wait_for_stderr("recorder (pid")
        code = run.finish(timeout=60)
    except BaseException:
        run.finish(interrupt=True)
        raise
    assert code == 1
    info = subprocess.run([*SAPLEG, "bag", "info", str(bag)], capture_output=True, text=True, check=False, timeout=120)
    assert info.returncode == 0, info.stderr
    assert "Closed:            no" in info.stdout and "the bag was not closed" in info.stderr
    end = next(line for line in info.stdout.splitlines() if line.startswith("End:"))
    last_written = float(end.split("(")[1].rstrip(")"))
    # the recorder writes its chunk out every 0.5 s (it runs at the nodes' SCHED_FIFO 20 here): what a kill
    # loses is at most that period plus the chunk being written; 1 s leaves 2x for a loaded machine
    assert killed_wall - last_written < 1.0, killed_wall - last_written
    analysis = subprocess.run(
        [*SAPLEG, "analyze", str(bag), "--out", str(tmp_path / "out")],
        capture_output=True,
        text=True,
        check=False,
        timeout=300,
    )
    assert analysis.returncode == 0, analysis.stderr
    assert "the bag was not closed" in analysis.stderr and (tmp_path / "out" / "metrics.json").is_file()


def test_two_graphs_side_by_side_never_exchange_a_message(tmp_path: Path, reference_stage12) -> None:
    """Lockstep graphs at once: stage12 (2 s) and fixed (3 s) in two namespaces of one domain, and fixed
    (2.5 s) on another domain. Each bag holds only its own graph's topics, its clock only its own ticks
    (a foreign clock would repeat ticks or pass its duration), its diagnostics only its own nodes, and its
    joint_states equal its reference run."""
    from bagread import topic_types

    from sap_leg.core.config import load_scenario
    from sap_leg.core.reference_run import simulate

    domain = fresh_domain()
    jobs = {
        "a": ("stage12", "/sap/leg", domain, 2.0),
        "b": ("fixed", "/robot2/leg", domain, 3.0),
        "c": ("fixed", "/sap/leg", fresh_domain(), 2.5),
    }
    procs = {}
    for key, (scenario, namespace, dom, duration) in jobs.items():
        cmd = [
            "bash",
            str(ROOT / "scripts" / "launch_graph.sh"),
            "--scenario",
            scenario,
            "--mode",
            "lockstep",
            "--duration",
            str(duration),
            "--namespace",
            namespace,
            "--run-dir",
            str(tmp_path / key / "run"),
            "--record",
            str(tmp_path / key / "bag"),
        ]
        procs[key] = subprocess.Popen(
            cmd,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=graph_env(dom),
            start_new_session=True,
            preexec_fn=default_sigint,
        )
    try:
        for key, proc in procs.items():
            _, err = proc.communicate(timeout=240)
            assert proc.returncode == 0, (key, err)
    finally:
        for proc in procs.values():
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
    fixed = simulate(scenario=load_scenario("fixed"), duration_s=3.0).trace
    for key, (scenario, namespace, _, duration) in jobs.items():
        bag = tmp_path / key / "bag"
        ticks = round(duration * 1000)
        topics = set(topic_types(bag))
        own = ("clock", "diagnostics", "tf", "robot_description")  # beside the namespace: in it, under another one
        shared = {f"/{t}" for t in own} if namespace == "/sap/leg" else {f"{namespace}/{t}" for t in own}
        allowed = shared | ({"/parameter_events"} if namespace == "/sap/leg" else set())  # live gain changes
        assert shared <= topics and all(t.startswith(namespace + "/") or t in allowed for t in topics), (key, topics)
        clock = topic_messages(bag, "/clock" if namespace == "/sap/leg" else f"{namespace}/clock")
        clock_ns = np.array([m.clock.sec * 1_000_000_000 + m.clock.nanosec for _, m in clock])
        np.testing.assert_array_equal(np.sort(clock_ns), np.arange(ticks) * 1_000_000, err_msg=key)
        frames = topic_messages(bag, "/tf" if namespace == "/sap/leg" else f"{namespace}/tf")
        tf_ns = np.array(
            [m.transforms[0].header.stamp.sec * 1_000_000_000 + m.transforms[0].header.stamp.nanosec for _, m in frames]
        )
        np.testing.assert_array_equal(np.sort(tf_ns), np.arange(0, ticks, 20) * 1_000_000, err_msg=key)  # its leg only
        js = topic_messages(bag, f"{namespace}/joint_states")
        q = np.array([m.position for _, m in js])[np.argsort(stamps_ns(js))]
        expected = (reference_stage12 if scenario == "stage12" else fixed)["q"][:ticks]
        assert len(js) == ticks and np.max(np.abs(q - expected)) <= 1e-9, key
        diagnostics = topic_messages(bag, "/diagnostics" if namespace == "/sap/leg" else f"{namespace}/diagnostics")
        names = {s.name for _, m in diagnostics for s in m.status}
        assert names and all(n.startswith(namespace + "/") for n in names), (key, names)


@pytest.mark.parametrize(
    ("node", "edit", "message"),
    [
        (
            "plant",
            ("ground_stiffness_n_per_m: 200000.0", "ground_stiffness_n_per_m: -200000.0"),
            "key 'ground_stiffness_n_per_m': value -200000.0 is not allowed",
        ),
        (
            "valve_loop",
            ("current_limit_a: 0.02", "current_limit_a: 0.0"),
            "key 'current_limit_a': value 0.0 is not allowed; expected a number in (0, 1] (A)",
        ),
        ("valve_loop", ("torque_gain_per_s: 300.0", "torque_gain_per_s: 3000.0"), "a gain below 2472 1/s"),
        ("controller", ("tick_s: 0.001", "tick_s: 0.0"), "key 'tick_s': value 0.0 is not allowed"),
        ("coordinator", ("swing_s: 1.0", "swing_s: one"), "key 'swing_s': value 'one' is not allowed"),
        ("controller", ("gamma_mass: 2.0", "gamma_mass: 2.0\n    gama_mass: 2.0"), "unknown parameter 'gama_mass'"),
    ],
    ids=[
        "plant_negative_stiffness",
        "valve_zero_current_limit",
        "valve_unstable_gain",
        "controller_zero_period",
        "coordinator_wrong_type",
        "controller_unknown_key",
    ],
)
def test_a_node_refuses_a_bad_params_file_with_one_line(
    tmp_path: Path, node: str, edit: tuple[str, str], message: str
) -> None:
    params = tmp_path / "params"
    subprocess.run(
        [*SAPLEG, "params", "--scenario", "stage12", "--out-dir", str(params)],
        check=True,
        capture_output=True,
        timeout=60,
    )
    path = params / f"{node}.yaml"
    text = path.read_text()
    assert edit[0] in text
    path.write_text(text.replace(edit[0], edit[1]))
    result = subprocess.run(
        ["bash", str(ROOT / "scripts" / "start_node.sh"), node, "--params-dir", str(params)],
        capture_output=True,
        text=True,
        env=graph_env(fresh_domain()),
        check=False,
        timeout=120,
    )
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and str(path) in lines[0] and message in lines[0], lines
    assert "endpoints up" not in result.stdout  # nothing started


def test_a_plant_alone_gives_up_after_the_configured_connect_timeout(tmp_path: Path) -> None:
    """graph.connect_timeout_s (one value, read by the plant and by launch_graph.sh): the plant with no
    other node exits with status 3 after it, naming the missing endpoints."""
    params = tmp_path / "params"
    subprocess.run(
        [*SAPLEG, "params", "--scenario", "stage12", "--out-dir", str(params)],
        check=True,
        capture_output=True,
        timeout=60,
    )
    path = params / "plant.yaml"
    text = path.read_text()
    assert "connect_timeout_s: 30.0" in text
    path.write_text(text.replace("connect_timeout_s: 30.0", "connect_timeout_s: 1.5"))
    result = subprocess.run(
        ["bash", str(ROOT / "scripts" / "start_node.sh"), "plant", "--params-dir", str(params)],
        capture_output=True,
        text=True,
        env=graph_env(fresh_domain()),
        check=False,
        timeout=120,
    )
    assert result.returncode == 3, result.stderr
    output = result.stdout + result.stderr
    assert "graph did not connect within 1.5 s (graph.connect_timeout_s); missing: " in output
    assert "/sap/leg/valve_currents (0 publishers" in output


def test_a_node_refuses_a_missing_params_file(tmp_path: Path) -> None:
    result = subprocess.run(
        [str(ROOT / ".venv" / "bin" / "sapleg-controller"), "--ros-args", "--params-file", str(tmp_path / "nope.yaml")],
        capture_output=True,
        text=True,
        env=graph_env(fresh_domain()),
        check=False,
        timeout=120,
    )
    assert result.returncode == 2
    assert result.stderr.strip().splitlines() == [
        f"sapleg-controller: error: {tmp_path / 'nope.yaml'}: params file not found"
    ]


def test_launch_graph_refuses_an_unstable_valve_gain_before_anything_starts(tmp_path: Path) -> None:
    bad = tmp_path / "unstable.yaml"
    bad.write_text("valve_loop:\n  torque_gain_per_s: 2500.0\n")
    run = launch(tmp_path, "--scenario", str(bad), "--mode", "realtime", "--duration", "1", record=False)
    assert run.returncode == 2 and "started" not in run.stdout
    lines = run.stderr.strip().splitlines()
    assert (
        len(lines) == 1
        and str(bad) in lines[0]
        and "torque_gain_per_s" in lines[0]
        and "2500.0" in lines[0]
        and "below 2472 1/s" in lines[0]
    )
    assert not (tmp_path / "run" / "logs").exists() or not any((tmp_path / "run" / "logs").iterdir())


def test_a_parameter_set_over_the_wire_is_validated_as_at_start(tmp_path: Path) -> None:
    """`sapleg param set` (rclpy's parameter client, what ros2 param set uses) on a running node: a live
    gain beyond its stability bound is refused with the start-up check's reason and changes nothing, a
    plausible one is taken, a read-only parameter is refused as such."""
    run = Launch(tmp_path / "run", "--scenario", "stage12", "--mode", "lockstep", "--duration", "120")
    try:

        def param(*args: str) -> subprocess.CompletedProcess:
            return subprocess.run(
                [*SAPLEG, "param", *args], capture_output=True, text=True, env=run.env, check=False, timeout=60
            )

        unstable = param("set", f"{NS}/valve_loop", "torque_gain_per_s", "3000.0")
        plausible = param("set", f"{NS}/valve_loop", "torque_gain_per_s", "800.0")
        negative = param("set", f"{NS}/plant", "ground_stiffness_n_per_m", "-1.0")
        after = param("get", f"{NS}/valve_loop", "torque_gain_per_s")
        described = param("describe", f"{NS}/valve_loop", "torque_gain_per_s")
        missing = param("get", "/no/such_node", "x")
    finally:
        code = run.finish(interrupt=True)
    assert code == 130
    assert unstable.returncode == 1
    assert unstable.stdout.strip() == (
        f"Setting parameter failed: param set on {NS}/valve_loop: key 'torque_gain_per_s': value 3000.0 is not "
        "allowed; expected a gain below 2472 1/s (the sampled torque loop at 1 ms is unstable above); nothing changed"
    )
    assert plausible.returncode == 0 and plausible.stdout.strip() == "Set parameter successful"
    assert negative.returncode == 1
    assert negative.stdout.strip() == (
        "Setting parameter failed: Trying to set a read-only parameter: ground_stiffness_n_per_m."
    )
    assert described.returncode == 0 and "Read only: true" not in described.stdout
    assert "live: a change applies from the node's next run" in described.stdout
    assert after.returncode == 0 and after.stdout.strip() == "Double value is: 800.0"
    assert missing.returncode == 1 and "node '/no/such_node' not found" in missing.stderr
