"""Live gains on a running graph: ``sapleg param set`` of a controller gain is validated as at start,
applied from the controller's next control tick (the tick stamped on its /parameter_events message),
recorded, marked by ``analyze`` and applied at the same tick by ``replay`` (lockstep: exactly). Every wait
is on a line or a process's end."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from bagread import raw_by_stamp, stamps_ns, topic_messages
from conftest import background, default_sigint, fresh_domain, graph_env, launch_command, live_verdict, require_held

from sap_leg.tools.bag.trace import parameter_changes
from sap_leg.tools.graph.launch_output import read_until_connected

NS = "/sap/leg"
STIFFNESS = "target_stiffness_n_per_m"


def sapleg(env: dict[str, str], *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "sap_leg.tools.cli", *args], capture_output=True, text=True, env=env, timeout=120
    )


def _run_with_a_change(tmp_path: Path, mode: str, duration: str) -> dict:
    """A recorded stage12 graph in ``mode``; once it runs: a bad K_r (refused), a good one, a get."""
    env = graph_env(fresh_domain())
    bag = tmp_path / "bag"
    cmd = launch_command(tmp_path / "run", "--scenario", "stage12", "--mode", mode, "--duration", duration, bag=bag)
    with background(cmd, env, preexec_fn=default_sigint) as graph:
        read_until_connected(graph.stdout)
        bad = sapleg(env, "param", "set", f"{NS}/controller", STIFFNESS, "[-5.0, 1000.0]")
        t0 = time.time_ns()
        good = sapleg(env, "param", "set", f"{NS}/controller", STIFFNESS, "[2000.0, 1500.0]")
        t1 = time.time_ns()
        got = sapleg(env, "param", "get", f"{NS}/controller", STIFFNESS)
        _, err = graph.communicate(timeout=300)
    assert graph.returncode == 0, err
    return {
        "env": env,
        "bag": bag,
        "bad": bad,
        "good": good,
        "got": got,
        "set_window_ns": (t0, t1),
        "run_dir": tmp_path / "run",
    }


def _checked_set(run: dict) -> int:
    """The refusal, the success and the get as ros2 prints them; the one recorded change: its tick."""
    assert run["bad"].returncode == 1
    assert run["bad"].stdout.strip() == (
        f"Setting parameter failed: param set on {NS}/controller: key '{STIFFNESS}': value [-5.0, 1000.0] is not "
        "allowed; expected a list of 2 numbers in [0, 1e+06] (N/m); nothing changed"
    )
    assert run["good"].returncode == 0 and run["good"].stdout.strip() == "Set parameter successful"
    assert run["got"].stdout.strip() == "Double values are: [2000.0, 1500.0]"
    changes = parameter_changes(run["bag"], NS, 1_000_000, AssertionError)
    assert [(node, values) for _, node, values in changes] == [(f"{NS}/controller", [(STIFFNESS, [2000.0, 1500.0])])]
    tick = changes[0][0]
    assert tick % 3 == 0  # a control tick (h = 3 ms)
    return tick


def test_a_lockstep_change_applies_at_its_stamped_tick_and_replays_exactly(tmp_path: Path, lockstep_run) -> None:
    """Lockstep 12 s: up to the stamped tick K every torque command equals the unchanged run's, byte for
    byte; the command of tick K itself is the first to differ (K_r enters tau_d at once). The replay of the
    controller applies the recorded change at K and reproduces every output exactly; analyze lists and marks
    it."""
    run = _run_with_a_change(tmp_path, "lockstep", "12")
    tick = _checked_set(run)
    changed = raw_by_stamp(run["bag"], f"{NS}/torque_command")
    plain = dict(raw_by_stamp(lockstep_run.bag, f"{NS}/torque_command"))  # stage12 8 s, no change
    assert 0 < tick < 8000, tick
    first_differing = next(stamp for stamp, data in changed if plain.get(stamp) != data)
    assert first_differing == tick * 1_000_000
    replayed = sapleg(run["env"], "replay", str(run["bag"]), "--node", "controller", "--out", str(tmp_path / "replay"))
    assert replayed.returncode == 0, replayed.stdout + replayed.stderr
    report = json.loads((tmp_path / "replay" / "replay.json").read_text())
    assert report["agree"] and report["gain_changes"] == [{"tick": tick, "parameters": {STIFFNESS: [2000.0, 1500.0]}}]
    assert report["topics"]["torque_command"]["matched"] == report["topics"]["torque_command"]["expected"] == 4000
    analysed = sapleg(run["env"], "analyze", str(run["bag"]), "--out", str(tmp_path / "analysis"))
    assert analysed.returncode == 0, analysed.stderr
    metrics = json.loads((tmp_path / "analysis" / "metrics.json").read_text())
    assert metrics["gain_changes"] == [
        {"t_s": tick / 1000, "tick": tick, "node": f"{NS}/controller", "parameters": {STIFFNESS: [2000.0, 1500.0]}}
    ]


@pytest.mark.realtime
def test_a_realtime_change_applies_from_the_next_control_tick(tmp_path: Path) -> None:
    """Realtime 8 s at normal priority: the change's tick is the controller's next control tick after the
    set: no earlier than the newest sample the recorder had when the set started, no later than one
    control period (and the samples in flight, 10 ticks) after the newest when it returned."""
    run = _run_with_a_change(tmp_path, "realtime", "8")
    tick = _checked_set(run)
    samples = topic_messages(run["bag"], f"{NS}/joint_states")
    received = np.array([t for t, _ in samples], dtype=np.int64)
    ticks = stamps_ns(samples) // 1_000_000
    t0, t1 = run["set_window_ns"]
    newest_at = lambda t: int(ticks[received <= t].max())  # noqa: E731
    assert tick >= newest_at(t0), (newest_at(t0), tick)  # never before the set: whatever the machine
    # how soon after the set: the samples in flight, where the machine held realtime (the run's verdict)
    require_held(live_verdict(run["run_dir"]), "the run")
    assert tick <= newest_at(t1) + 3 + 10, (newest_at(t0), tick, newest_at(t1))
