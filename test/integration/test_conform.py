"""``sapleg conform``: a node of yours (examples/minimal_controller, no sap_leg import) run in our graph as
the external controller and scored against ours. The example implements the paper's fixed law (eqs 14,
16): it PASSes; each broken variant FAILs naming what broke, and nothing else of the graph is harmed."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import ROOT, default_sigint, fresh_domain, graph_env, waited

EXAMPLES = ROOT / "examples" / "minimal_controller"
EXAMPLE = [sys.executable, str(EXAMPLES / "minimal_controller.py")]
BROKEN = [sys.executable, str(EXAMPLES / "broken_controller.py"), "--fault"]


def _conform(tmp_path: Path, command: list[str], *args: str) -> tuple[subprocess.CompletedProcess[str], dict]:
    """``sapleg conform --node controller --scenario fixed`` of ``command``: the process and its report.json."""
    out = tmp_path / "conform"
    run = subprocess.run(
        [sys.executable, "-m", "sap_leg.tools.cli", "conform", "--node", "controller", "--scenario", "fixed"]
        + ["--out", str(out), *args, "--", *command],
        capture_output=True,
        text=True,
        env=graph_env(fresh_domain()),
        timeout=600,
        preexec_fn=default_sigint,
    )
    report = out / "report.json"
    assert report.is_file(), run.stdout + run.stderr
    return run, json.loads(report.read_text())


def _short_wait(tmp_path: Path, seconds: float) -> Path:
    """A params file that gives the graph ``seconds`` to connect (and its first tick as long to be answered)."""
    wait = tmp_path / "wait.yaml"
    wait.write_text(f"/**:\n  ros__parameters:\n    connect_timeout_s: {seconds}\n")
    return wait


def _rows(report: dict, result: str) -> set[str]:
    return {r["what"] for r in report["rows"] if r["result"] == result}


def _row(report: dict, what: str) -> dict:
    (row,) = [r for r in report["rows"] if r["what"] == what]
    return row


def test_the_example_controller_passes_as_our_fixed_law(tmp_path: Path) -> None:
    """The same equations: the section-4 metrics equal ours within config/conform.yaml's tolerances, its
    torques are ours replayed on its inputs to rounding, every control tick answered once, on its tick."""
    run, report = _conform(tmp_path, EXAMPLE)
    assert run.returncode == 0, run.stdout + run.stderr
    assert report["result"] == "PASS" and _rows(report, "FAIL") == set()
    judged = _rows(report, "PASS")
    assert {"pos_rms_free", "force_err_last", "slip fraction", "peak valve current"} <= judged
    assert {"torque_command: stamps on its ticks", "torque_command: its ticks answered"} <= judged
    assert _row(report, "torque_command: its ticks answered")["mine"] == "2667 of 2667"
    assert _row(report, "pos_rms_free")["mine"] == _row(report, "pos_rms_free")["ours"]  # to 1e-7 mm
    assert "2667 of 2667 recorded ticks matched" in _row(report, "torque_command against ours replayed")["detail"]
    assert "sapleg conform: PASS" in run.stdout
    assert (tmp_path / "conform" / "report.md").read_text().startswith("# controller of 'fixed', lockstep, 8 s: PASS")


def test_the_broken_example_fails_naming_the_rows_that_broke(tmp_path: Path) -> None:
    """The force feedback's sign flipped: in contact the valves saturate (20 mA) and the foot slips; its
    torques differ from ours from the first control tick; its contract (stamps, ticks) still holds."""
    run, report = _conform(tmp_path, [*BROKEN, "sign"])
    assert run.returncode == 1, run.stdout + run.stderr
    failed = _rows(report, "FAIL")
    assert {"slip fraction", "peak valve current", "torque_command against ours replayed"} <= failed
    assert _row(report, "peak valve current")["mine"] == "20.0000 mA"
    assert "torque0 from tick 3" in _row(report, "torque_command against ours replayed")["detail"]
    assert {"joined the graph", "lived to the end of the run", "torque_command: stamps on its ticks"} <= _rows(
        report, "PASS"
    )
    assert "sapleg conform: FAIL: " in run.stdout and "peak valve current" in run.stdout.splitlines()[-2]


def test_outputs_stamped_a_tick_late_are_named_and_the_graph_stops_cleanly(tmp_path: Path) -> None:
    """Lockstep waits for the tick's command: the plant stops after its lockstep timeout naming what it
    waited for; the report names the stamps; no node of ours died."""
    run, report = _conform(tmp_path, [*BROKEN, "stamp"], "--params-file", str(_short_wait(tmp_path, 10.0)))
    assert run.returncode == 1, run.stdout + run.stderr
    stamps = _row(report, "torque_command: stamps on its ticks")
    assert stamps["result"] == "FAIL" and "first 0.001000 s; its ticks are every 3 ticks" in stamps["detail"]
    graph = _row(report, "the graph ran to its end")
    assert "[plant] lockstep stopped: no valve_currents for tick 0 (t = 0.000 s) within 10 s" in graph["detail"]
    launch_log = (tmp_path / "conform" / "launch.log").read_text()
    died = [line for line in launch_log.splitlines() if " died: " in line]
    assert len(died) == 1 and died[0].startswith("launch_graph.sh: plant "), died  # the plant's timeout only
    assert "lived to the end of the run" in _rows(report, "PASS")


def test_a_wrong_type_is_named_and_the_graph_never_starts(tmp_path: Path) -> None:
    run, report = _conform(tmp_path, [*BROKEN, "type"], "--params-file", str(_short_wait(tmp_path, 3.0)))
    assert run.returncode == 1, run.stdout + run.stderr
    joined = _row(report, "joined the graph")
    assert joined["result"] == "FAIL"
    assert (
        "/sap/leg/torque_command (0 publishers, 2/2 subscribers; controller publishes it as "
        "std_msgs/msg/Float64MultiArray, not sap_leg_interfaces/msg/TorqueCommand)" in joined["detail"]
    )
    assert not (tmp_path / "conform" / "analysis").exists()  # no run: nothing judged beyond the contract


def test_a_node_that_dies_mid_run_is_reported_as_our_nodes_are(tmp_path: Path) -> None:
    """It exits (code 3) at 2 s of graph time: told at once on stderr and in the report; the plant stops
    after its lockstep timeout; what it published before its death is ours replayed."""
    run, report = _conform(tmp_path, [*BROKEN, "die"])
    assert run.returncode == 1, run.stdout + run.stderr
    assert "sapleg conform: your node (pid " in run.stderr and ") died: exit code 3" in run.stderr
    lived = _row(report, "lived to the end of the run")
    assert lived["result"] == "FAIL" and "exit code 3" in lived["mine"]
    assert "no valve_currents for tick 2001" in _row(report, "the graph ran to its end")["detail"]
    answered = _row(report, "torque_command: its ticks answered")
    assert answered["result"] == "FAIL" and answered["mine"] == "667 of 668"
    assert _row(report, "torque_command against ours replayed")["result"] == "PASS"


@pytest.mark.realtime
def test_the_example_in_realtime_at_normal_priority(tmp_path: Path) -> None:
    """The example in the realtime loop: the report carries the run's verdict; where realtime held, every
    judged row PASSes (its metrics within the realtime tolerances of ours)."""
    run, report = _conform(tmp_path, EXAMPLE, "--mode", "realtime")
    verdict = report["realtime"]
    assert verdict is not None and "realtime held" in {r["what"] for r in report["rows"]}
    if verdict["realtime_held"] is not True:
        assert run.returncode == 3 and "NOT JUDGED: realtime did not hold" in run.stdout
        pytest.skip(
            "test_the_example_in_realtime: realtime not held: "
            + "; ".join(verdict["reasons"])
            + waited(tmp_path / "conform" / "run")
        )
    assert run.returncode == 0, run.stdout + run.stderr
    assert {"pos_rms_free", "force_err_last", "realtime held", "torque_command: its ticks answered"} <= _rows(
        report, "PASS"
    )


@pytest.mark.parametrize("node", ["valve_loop", "coordinator"])
def test_our_own_node_started_by_hand_passes_with_no_difference(tmp_path: Path, node: str) -> None:
    """Each role's contract is ours: our valve loop or coordinator, started by hand as the external node
    (start_node.sh with the launch's params directory), PASSes with its outputs equal to ours replayed."""
    params = tmp_path / "conform" / "run" / "params"
    by_hand = ["bash", str(ROOT / "scripts" / "start_node.sh"), node, "--params-dir", str(params), "--"]
    out = tmp_path / "conform"
    run = subprocess.run(
        [sys.executable, "-m", "sap_leg.tools.cli", "conform", "--node", node, "--scenario", "stage12"]
        + ["--out", str(out), "--", *by_hand],
        capture_output=True,
        text=True,
        env=graph_env(fresh_domain()),
        timeout=600,
        preexec_fn=default_sigint,
    )
    assert run.returncode == 0, run.stdout + run.stderr
    report = json.loads((out / "report.json").read_text())
    replayed = [r for r in report["rows"] if r["what"].endswith("against ours replayed") and r["result"] == "PASS"]
    assert replayed and all(r["mine"] == "max |diff| 0" for r in replayed), replayed
    assert all(r["mine"] == r["ours"] for r in report["rows"] if r["what"] in ("pos_rms_free", "force_err_last"))
