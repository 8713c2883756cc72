"""``sapleg replay``: each node alone, fed the lockstep stage12 recording's inputs tick by tick,
reproduces every recorded output exactly; a changed adaptation gain is reported field by field."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pytest
from conftest import ROOT, GraphRun, fresh_domain, graph_env

SAPLEG = str(ROOT / ".venv" / "bin" / "sapleg")
OUTPUTS = {
    "controller": ("torque_command", "parameter_estimate"),
    "valve_loop": ("valve_currents",),
    "coordinator": ("reference", "ground_estimate"),
}
RUNS = {"controller": 2667, "valve_loop": 8000, "coordinator": 2667}
"""Runs of each block in 8 s: every 3rd of 8000 ticks (h = 3 ms), or every tick."""


def _replay(bag: Path, out: Path, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [SAPLEG, "replay", str(bag), "--out", str(out), *args],
        capture_output=True,
        text=True,
        env=graph_env(fresh_domain()),
        timeout=300,
        check=False,
    )


@pytest.mark.parametrize("node", ["controller", "valve_loop", "coordinator"])
def test_each_node_reproduces_its_lockstep_outputs_exactly(lockstep_run: GraphRun, tmp_path: Path, node: str) -> None:
    assert lockstep_run.bag is not None
    result = _replay(lockstep_run.bag, tmp_path, "--node", node)
    assert result.returncode == 0, result.stdout + result.stderr
    report = json.loads((tmp_path / "replay.json").read_text())
    assert report["agree"] is True and report["substituted_inputs"] == {}
    assert report["ticks"] == {"first": 0, "last": 7998 if RUNS[node] == 2667 else 7999, "runs": RUNS[node]}
    assert set(report["topics"]) == set(OUTPUTS[node])
    for topic, entry in report["topics"].items():
        assert entry["expected"] == entry["replayed"] == entry["matched"] == RUNS[node], topic
        assert all(field["max_abs_diff"] == 0.0 for field in entry["fields"].values()), (topic, entry["fields"])
    assert (tmp_path / "replay.png").stat().st_size > 20_000
    from rosbags.rosbag2 import Reader

    with (
        Reader(tmp_path / "replayed_bag") as replayed,
        Reader(lockstep_run.bag) as recorded,
    ):  # what it published, byte for byte
        names = {f"/sap/leg/{t}" for t in OUTPUTS[node]}
        ours = sorted((c.topic, raw) for c, _, raw in replayed.messages() if c.topic in names)
        theirs = sorted((c.topic, raw) for c, _, raw in recorded.messages() if c.topic in names)
    assert ours == theirs and len(ours) == RUNS[node] * len(OUTPUTS[node])


def test_a_changed_mass_gain_moves_the_mass_estimates_and_torques_only(lockstep_run: GraphRun, tmp_path: Path) -> None:
    """gamma_mass 2 -> 4 (gamma_2 = gamma_4 of law (30)): the mass estimates m1, m2 (theta_hat[1], [3])
    and the torques differ from the first adaptation on; the impedance error s (a function of the recorded
    inputs alone) stays exactly as recorded. The inertias (their own gain gamma_inertia) stay so too until
    the replayed torques are more than the anti-windup's mismatch bound (3 N m) from the torques the
    recording measured: an open-loop replay's actuators do not deliver the new commands, and stage I
    pauses there (with the bound out of reach they stay exactly as recorded to the end)."""
    assert lockstep_run.bag is not None
    result = _replay(lockstep_run.bag, tmp_path, "--node", "controller", "--set", "controller.gamma_mass=4.0")
    assert result.returncode == 1, result.stdout + result.stderr
    assert "DIFFER" in result.stdout
    report = json.loads((tmp_path / "replay.json").read_text())
    assert report["agree"] is False and report["settings"] == ["controller.gamma_mass=4.0"]
    theta = report["topics"]["parameter_estimate"]["fields"]
    for name in ("theta_hat1", "theta_hat3"):
        # kg; tick 0's estimate is one step of (30) from theta_hat_0 with a still leg: the gain shows from
        # the first or second update after it
        assert theta[name]["max_abs_diff"] > 0.1 and 0 < theta[name]["first_differing_tick"] <= 6
    for name in ("impedance_error0", "impedance_error1", "sec", "nanosec"):
        assert theta[name]["max_abs_diff"] == 0.0 and theta[name]["first_differing_tick"] is None, name
    for name in ("theta_hat0", "theta_hat2"):  # kg m^2: a pause of stage I late in the run, no drift
        assert theta[name]["first_differing_tick"] > 1000 and theta[name]["max_abs_diff"] < 1e-4, name
    tau = report["topics"]["torque_command"]
    assert tau["fields"]["torque0"]["max_abs_diff"] > 3.0 and tau["matched"] < tau["expected"] == 2667
    unbounded = _replay(
        lockstep_run.bag,
        tmp_path / "unbounded",
        "--node",
        "controller",
        "--set",
        "controller.gamma_mass=4.0",
        "--set",
        "controller.adaptation_torque_mismatch_max_n_m=1000.0",
    )
    assert unbounded.returncode == 1
    fields = json.loads((tmp_path / "unbounded" / "replay.json").read_text())["topics"]["parameter_estimate"]["fields"]
    for name in ("theta_hat0", "theta_hat2"):
        assert fields[name]["max_abs_diff"] == 0.0 and fields[name]["first_differing_tick"] is None, name


def test_a_tolerance_accepts_differences_below_it(lockstep_run: GraphRun, tmp_path: Path) -> None:
    """With --set, the differences are finite: a tolerance above the largest one agrees (exit 0)."""
    assert lockstep_run.bag is not None
    changed = _replay(
        lockstep_run.bag, tmp_path / "a", "--node", "coordinator", "--set", "coordinator.gamma_e=[20.0, 20.0]"
    )
    assert changed.returncode == 1, changed.stdout + changed.stderr
    report = json.loads((tmp_path / "a" / "replay.json").read_text())
    worst = max(f["max_abs_diff"] for t in report["topics"].values() for f in t["fields"].values())
    assert worst > 0
    tolerant = _replay(
        lockstep_run.bag,
        tmp_path / "b",
        "--node",
        "coordinator",
        "--set",
        "coordinator.gamma_e=[20.0, 20.0]",
        "--tolerance",
        repr(worst * 1.01),
    )
    assert tolerant.returncode == 0, tolerant.stdout + tolerant.stderr
