"""Your node in our graph (launch_graph.sh --external NODE, docs/your-node.md): the graph starts without that
node and waits for one of that name; our own controller started by hand takes its place in lockstep. The
example controller of examples/minimal_controller (no sap_leg import) in the loop, scored: test_conform.py."""

from __future__ import annotations

import os
import signal
import subprocess
from pathlib import Path

import numpy as np
import pytest
from bagread import stamps_ns, topic_messages
from conftest import ROOT, default_sigint, fresh_domain, graph_env, launch, launch_command, orphans

from sap_leg.tools.graph.contract import start_line

EXAMPLES = ROOT / "examples" / "minimal_controller"
DURATION_S = 8.0


def _with_external(tmp_path: Path, scenario: str, command: list[str]) -> tuple[subprocess.CompletedProcess, str]:
    """A lockstep run of ``scenario`` with ``--external controller`` recorded, ``command`` (the external
    node, its ROS arguments appended as the launch prints them) started once the launch says how;
    (the launch's result, the external's output)."""
    run_dir, bag = tmp_path / "run", tmp_path / "bag"
    env = graph_env(fresh_domain())
    cmd = launch_command(
        run_dir, "--scenario", scenario, "--mode", "lockstep", "--duration", str(DURATION_S), "--external", "controller"
    )
    launch_proc = subprocess.Popen(
        [*cmd, "--record", str(bag)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        start_new_session=True,
        preexec_fn=default_sigint,
    )
    external = None
    try:
        lines = []
        for line in launch_proc.stdout:  # type: ignore[union-attr]
            lines.append(line)
            start = start_line(line)
            if start:
                external = subprocess.Popen(
                    [*command, *start[1]],
                    stdout=subprocess.PIPE,
                    stderr=subprocess.STDOUT,
                    text=True,
                    env={**env, **start[0]},
                    start_new_session=True,
                )
                break
        assert external is not None, "".join(lines) + launch_proc.stderr.read()  # type: ignore[union-attr]
        out, err = launch_proc.communicate(timeout=240)
    finally:
        for proc in (launch_proc, external):
            if proc is not None and proc.poll() is None:
                os.killpg(proc.pid, signal.SIGINT if proc is external else signal.SIGKILL)
        if external is not None:
            try:
                external.wait(timeout=30)
            except subprocess.TimeoutExpired:  # Fast DDS 2.14's teardown deadlock (test_closed_graph.py)
                os.killpg(external.pid, signal.SIGKILL)
        launch_proc.wait()
    said = external.stdout.read() if external is not None and external.stdout else ""  # type: ignore[union-attr]
    assert not orphans(run_dir)
    return subprocess.CompletedProcess(cmd, launch_proc.returncode, "".join(lines) + out, err), said


def test_our_own_controller_started_by_hand_costs_nothing(tmp_path: Path, reference_stage12) -> None:
    """The contract is ours too: our controller, started as the external node with the launch's params file,
    gives the lockstep recording of the normal run, equal to the reference run at every tick."""
    by_hand = [
        "bash",
        str(ROOT / "scripts" / "start_node.sh"),
        "controller",
        "--params-dir",
        str(tmp_path / "run" / "params"),
    ]
    # start_node.sh gives it the launch's params directory; the launch's --ros-args follow its "--"
    run, said = _with_external(tmp_path, "stage12", [*by_hand, "--"])
    assert run.returncode == 0, run.stderr + said
    joints = topic_messages(tmp_path / "bag", "/sap/leg/joint_states")
    order = np.argsort(stamps_ns(joints), kind="stable")
    q = np.array([joints[i][1].position for i in order])
    np.testing.assert_array_equal(np.sort(stamps_ns(joints)), np.arange(8000) * 1_000_000)
    assert np.max(np.abs(q - reference_stage12["q"])) == 0.0


def test_an_external_node_that_never_comes_exits_2_naming_the_topics_nobody_answered(tmp_path: Path) -> None:
    wait = tmp_path / "wait.yaml"
    wait.write_text("/**:\n  ros__parameters:\n    connect_timeout_s: 3.0\n")
    run = launch(
        tmp_path,
        "--scenario",
        "stage12",
        "--duration",
        "2",
        "--external",
        "controller",
        "--params-file",
        str(wait),
        record=False,
    )
    assert run.returncode == 2, run.stderr
    (line,) = [text for text in run.stderr.splitlines() if "--external controller" in text]
    assert "not in the graph within graph.connect_timeout_s (3.0 s)" in line
    assert "/sap/leg/torque_command (0 publishers" in line and "/sap/leg/parameter_estimate (0 publishers" in line
    assert "started controller" not in run.stdout


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--external", "plant"], "expected nodes of this layout's graph other than the plant"),
        (["--external", "planner"], "expected nodes of this layout's graph other than the plant"),
        (["--external", "controller", "--composed"], "--external needs the layout of one process per node"),
    ],
)
def test_a_bad_external_exits_2_with_one_line(tmp_path: Path, args: list[str], message: str) -> None:
    run = launch(tmp_path, "--scenario", "stage12", "--duration", "1", *args, record=False)
    assert run.returncode == 2 and message in run.stderr, run.stderr
    assert "started" not in run.stdout
