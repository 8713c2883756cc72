"""Defects of issue 12 that are behaviour: launch_graph's default mode, analyze of a directory that is not
a bag, topic echo / hz ended by SIGTERM."""

from __future__ import annotations

import os
import signal
import subprocess
from pathlib import Path

import pytest
from conftest import ROOT, fresh_domain, graph_env, launch

SAPLEG = str(ROOT / ".venv" / "bin" / "sapleg")


def test_launch_graph_runs_lockstep_when_no_mode_is_given(tmp_path: Path) -> None:
    run = launch(tmp_path, "--scenario", "stage12", "--duration", "1", record=False)
    assert run.returncode == 0, run.stderr
    assert "graph connected (lockstep" in run.stdout


def test_analyze_of_a_directory_that_is_not_a_bag_says_so(tmp_path: Path) -> None:
    result = subprocess.run(
        [SAPLEG, "analyze", str(tmp_path), "--out", str(tmp_path / "out")],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert result.returncode == 2 and f"{tmp_path}: not a rosbag2 directory (no metadata.yaml)" in result.stderr
    assert "scenario" not in result.stderr


@pytest.mark.parametrize("command", [["topic", "echo", "/sapleg_nothing"], ["topic", "hz", "/sapleg_nothing"]])
def test_sigterm_ends_a_topic_command_cleanly(command: list[str]) -> None:
    """SIGTERM while it waits for a publisher: the user's stop, exit 0, no traceback (the timeout of the
    wait, not reached here, is status 1: test_tools.py)."""
    proc = subprocess.Popen(
        [SAPLEG, *command], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=graph_env(fresh_domain())
    )
    assert proc.stderr is not None
    for line in proc.stderr:  # running: it says it waits for the topic's publisher
        if "waiting for a publisher of /sapleg_nothing" in line:
            break
    assert proc.poll() is None
    os.kill(proc.pid, signal.SIGTERM)
    _, err = proc.communicate(timeout=30)
    assert "Traceback" not in err, err
    assert proc.returncode == 0, err
