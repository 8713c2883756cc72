"""Graph fixtures: every launch gets its own ROS_DOMAIN_ID and LOCALHOST discovery, runs in its own
process group, and is torn down (whole group killed) whatever happens; no orphan may remain."""

from __future__ import annotations

import contextlib
import itertools
import os
import signal
import subprocess
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from sap_leg.tools.graph.contract import DISCOVERY_VARIABLES

ROOT = Path(__file__).resolve().parents[2]
_domains = itertools.count(0)


def fresh_domain() -> int:
    """A domain id no other graph of this test session uses (Fast DDS allows 0..232): 15 a worker, in turn;
    with pytest-xdist (scripts/test.sh runs two workers) each worker (gw0, gw1, ...) has its own 15."""
    worker = os.environ.get("PYTEST_XDIST_WORKER", "")
    slot = int(worker[2:]) if worker.startswith("gw") and worker[2:].isdigit() else os.getpid()
    return 101 + (slot % 8) * 15 + next(_domains) % 15


def default_sigint() -> None:
    """``preexec_fn`` of every launch: SIGINT back to its default in the child. A suite started in the
    background (``cmd &`` in a script) inherits SIGINT ignored, and a non-interactive bash cannot trap a
    signal ignored on entry: launch_graph would never see the tests' Ctrl-C."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def graph_env(domain: int, discovery: str | None = "LOCALHOST") -> dict[str, str]:
    """The environment of a test's graph: its own domain; ``discovery`` (None: the variable unset); no Fast
    DDS profile of the caller's (the graph's own, as a user who brings none gets it: scripts/discovery.sh)."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain)
    for name in DISCOVERY_VARIABLES:
        env.pop(name, None)
    if discovery is not None:
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = discovery
    return env


@contextlib.contextmanager
def background(cmd: list[str], env: dict[str, str] | None = None, **popen: object) -> Iterator[subprocess.Popen[str]]:
    """``cmd`` running in its own process group (stdout and stderr as text pipes unless given) for the
    ``with`` block; whatever ends the block, a group still running is killed."""
    popen.setdefault("stdout", subprocess.PIPE)
    popen.setdefault("stderr", subprocess.PIPE)
    proc = subprocess.Popen(cmd, text=True, env=env, start_new_session=True, **popen)  # type: ignore[call-overload]
    try:
        yield proc
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


@dataclass
class GraphRun:
    returncode: int
    stdout: str
    stderr: str
    run_dir: Path
    bag: Path | None


def wait_for_log(
    run_dir: Path, node: str, text: str, timeout: float = 30.0, proc: subprocess.Popen[str] | None = None
) -> None:
    """Wait until ``node``'s log in ``run_dir`` holds ``text`` (polling the file, bounded); fail at once
    if ``proc`` (the graph's launch) ended first."""
    path = run_dir / "logs" / f"{node}.log"
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if path.is_file() and text in path.read_text():
            return
        if proc is not None and proc.poll() is not None:
            raise AssertionError(f"the launch ended (status {proc.returncode}) before {node}'s log held {text!r}")
        time.sleep(0.02)  # polling the log file, not a synchronisation on the graph
    raise AssertionError(f"{node}'s log has no {text!r} within {timeout} s")


def orphans(run_dir: Path) -> list[str]:
    """Processes still alive whose command line names this run's directory."""
    out = subprocess.run(["pgrep", "-af", str(run_dir)], capture_output=True, text=True, check=False).stdout
    return [line for line in out.splitlines() if "pgrep" not in line]


def launch_command(run_dir: Path, *args: str, bag: Path | None = None) -> list[str]:
    """scripts/launch_graph.sh with ``args``, its logs in ``run_dir``, recording ``bag`` when given."""
    cmd = ["bash", str(ROOT / "scripts" / "launch_graph.sh"), *args, "--run-dir", str(run_dir)]
    return cmd if bag is None else [*cmd, "--record", str(bag)]


def launch(
    tmp_path: Path, *args: str, record: bool = True, domain: int | None = None, timeout: float = 240.0
) -> GraphRun:
    """Run scripts/launch_graph.sh to completion; kill its process group on any failure."""
    run_dir = tmp_path / "run"
    bag = tmp_path / "bag" if record else None
    proc = subprocess.Popen(
        launch_command(run_dir, *args, bag=bag),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=graph_env(fresh_domain() if domain is None else domain),
        start_new_session=True,
        preexec_fn=default_sigint,
    )
    try:
        stdout, stderr = proc.communicate(timeout=timeout)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    left = orphans(run_dir)
    for line in left:
        os.kill(int(line.split()[0]), signal.SIGKILL)
    assert not left, f"processes left behind: {left}"
    return GraphRun(proc.returncode, stdout, stderr, run_dir, bag)


@pytest.fixture(scope="session")
def reference_stage12():
    from sap_leg.core.config import load_scenario
    from sap_leg.core.reference_run import simulate

    return simulate(scenario=load_scenario("stage12"), duration_s=8.0).trace


@pytest.fixture(scope="session")
def lockstep_run(tmp_path_factory: pytest.TempPathFactory) -> GraphRun:
    """One recorded 8 s lockstep stage12 run shared by the tests that read it."""
    run = launch(tmp_path_factory.mktemp("lockstep"), "--scenario", "stage12", "--mode", "lockstep", "--duration", "8")
    assert run.returncode == 0, run.stderr
    return run


def live_verdict(run_dir: Path):
    """The realtime verdict launch_graph.sh's summary wrote for the run in ``run_dir`` (summary.json)."""
    from sap_leg.tools.graph.summary import written_verdict

    verdict = written_verdict(run_dir)
    assert verdict is not None, f"{run_dir}: no summary.json (the launch did not end)"
    return verdict


def recorded_verdict(
    bag: Path, *, from_s: float | None = None, to_s: float | None = None, scenario: str = "stage12", robot: str = "leg"
):
    """The realtime verdict of a recording, from the bag alone, over the graph time [from_s, to_s) (None: the
    run's judged span)."""
    from sap_leg.core.config import load_scenario
    from sap_leg.core.wiring import graph
    from sap_leg.tools.bag.timing import bag_verdict

    return bag_verdict(bag, graph(robot), load_scenario(scenario), from_s=from_s, to_s=to_s)


def require_held(verdict, what: str, run_dir: Path | None = None) -> None:
    """Skip the rest of a test where the machine did not hold realtime (``what``: the run or window judged),
    with the verdict's reasons: those assertions judge what only a run that held realtime can show. With the
    run's ``run_dir``, the skip also says how long its nodes waited for a CPU (their summaries' line): a skip
    whose nodes queued for the two cores reads differently from one where a node stalled alone."""
    if verdict.held is False:
        test = os.environ.get("PYTEST_CURRENT_TEST", "").rsplit(" ", 1)[0]  # -ra names the skip's line, not the test
        pytest.skip(f"{test}: realtime not held ({what}): " + "; ".join(verdict.reasons) + waited(run_dir))


def waited(run_dir: Path | None) -> str:
    """The run's line of its nodes' waits for a CPU (launch_graph.sh's summary prints the same) after a
    semicolon, to end a skip's reasons; empty without a run directory or the figure."""
    from sap_leg.tools.graph.summary import read_summaries, waiting_line

    if run_dir is None or not (run_dir / "logs").is_dir():
        return ""
    line = waiting_line(read_summaries(run_dir / "logs"), ("plant", "valve_loop", "controller", "coordinator"))
    return f"; {line}" if line else ""


def graph_time_at(bag: Path, unix_ns: int) -> float:
    """The graph time (s) of the newest sample the recorder had received by the wall-clock time ``unix_ns``
    (the moment of a fault a test caused, on the graph's clock)."""
    from bagread import stamps_ns, topic_messages

    samples = topic_messages(bag, "/sap/leg/joint_states")
    received = np.array([t for t, _ in samples], dtype=np.int64)
    stamps = stamps_ns(samples)
    before = stamps[received <= unix_ns]
    return float(before.max()) * 1e-9 if before.size else 0.0


REALTIME_FIXTURES = ("live_graph", "realtime_bag")
"""Fixtures that bring up a realtime graph: the tests that use one are realtime tests too."""
SMOKE = (
    "test_launch_reports_every_process_and_the_summary",
    "test_lockstep_run_equals_the_reference_run_at_every_tick",
    "test_lockstep_bag_analyses_to_the_reference_metrics",
    "test_bag_holds_every_topic_of_the_design_with_its_type",
    "test_each_node_reproduces_its_lockstep_outputs_exactly",
)
"""The graph's tests scripts/test.sh --quick runs beside the unit tests: one lockstep launch (the session's
lockstep_run), equal to the reference run at every tick, analysed, every topic in its bag, each node replayed."""


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Mark every test that runs a realtime graph ``realtime`` (scripts/test.sh runs them alone, after the
    others; --quick leaves them out), each test of test_install.py (a fresh venv) ``install``, and the
    lockstep tests of :data:`SMOKE` ``smoke``."""
    for item in items:
        if any(name in getattr(item, "fixturenames", ()) for name in REALTIME_FIXTURES):
            item.add_marker(pytest.mark.realtime)
        if item.path.name == "test_install.py":
            item.add_marker(pytest.mark.install)
        if getattr(item, "originalname", item.name) in SMOKE:
            item.add_marker(pytest.mark.smoke)
