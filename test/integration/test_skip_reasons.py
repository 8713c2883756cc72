"""``require_held``, the realtime tests' skip: the verdict's reasons, and with the run's directory how long
its nodes waited for a CPU (their summaries' figures, as launch_graph.sh prints them). No graph: a run
directory written here."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from conftest import require_held, waited

from sap_leg.core.realtime import Verdict

NOT_HELD = Verdict(False, ("plant: 43 ticks integrated with zero current of 5176 (bound 20)",), ())


def _run_dir(tmp_path: Path, summaries: dict[str, dict]) -> Path:
    """A run directory whose node logs end with the summary lines the nodes print."""
    logs = tmp_path / "run" / "logs"
    logs.mkdir(parents=True)
    for node, summary in summaries.items():
        (logs / f"{node}.log").write_text(f"[{node}] done\nsummary {node} {json.dumps(summary)}\n")
    return tmp_path / "run"


def test_a_skip_gives_the_reasons_and_each_process_wait(tmp_path: Path) -> None:
    run_dir = _run_dir(
        tmp_path,
        {
            "plant": {"pid": 11, "cpu_wait_s": 3.0, "running_s": 14.0},
            "valve_loop": {"pid": 12, "cpu_wait_s": 1.4, "running_s": 14.0},
        },
    )
    with pytest.raises(pytest.skip.Exception) as skipped:
        require_held(NOT_HELD, "the run", run_dir)
    message = str(skipped.value)
    assert "realtime not held (the run): plant: 43 ticks integrated with zero current of 5176 (bound 20); " in message
    assert message.endswith("plant 3.00 s in 14.0 s (0.21 s/s), valve_loop 1.40 s in 14.0 s (0.10 s/s)")


def test_without_the_run_or_its_figures_the_skip_gives_the_reasons_alone(tmp_path: Path) -> None:
    for run_dir in (None, tmp_path / "missing", _run_dir(tmp_path, {"plant": {"pid": 11}})):
        with pytest.raises(pytest.skip.Exception) as skipped:
            require_held(NOT_HELD, "the run", run_dir)
        assert str(skipped.value).endswith("(bound 20)"), run_dir
        assert waited(run_dir) == ""


def test_a_run_that_held_is_not_skipped(tmp_path: Path) -> None:
    run_dir = _run_dir(tmp_path, {"plant": {"pid": 11, "cpu_wait_s": 3.0, "running_s": 14.0}})
    try:
        require_held(Verdict(True, (), ()), "the run", run_dir)  # returns: the test's assertions go on
    except pytest.skip.Exception as exc:  # a skip here would pass for a skipped test, not fail
        pytest.fail(f"a run that held was skipped: {exc}")
    assert waited(run_dir).startswith("; waiting for a CPU while runnable")
