"""Live gains on a running graph: ``sapleg param set`` of a controller gain is validated as at start,
applied from the controller's next control tick (the tick stamped on its /parameter_events message),
recorded, marked by ``analyze`` and applied at the same tick by ``replay`` (lockstep: exactly). In
realtime the sets come from rclpy's parameter client in the test process (the services ``sapleg param``
calls), so that no tool's start-up runs beside the judged graph. Every wait is on a line or a process's end."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from bagread import raw_by_stamp, stamps_ns, topic_messages
from conftest import (
    background,
    default_sigint,
    fresh_domain,
    graph_env,
    launch_command,
    live_verdict,
    require_held,
    wait_for_log,
)

from sap_leg.tools.bag.trace import parameter_changes
from sap_leg.tools.graph.contract import DISCOVERY_VARIABLES
from sap_leg.tools.graph.launch_output import read_until_connected

NS = "/sap/leg"
STIFFNESS = "target_stiffness_n_per_m"


def sapleg(env: dict[str, str], *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "sap_leg.tools.cli", *args], capture_output=True, text=True, env=env, timeout=120
    )


def _run_with_a_change(tmp_path: Path) -> dict:
    """A recorded lockstep stage12 graph of 12 s; once it runs: a bad K_r (refused), a good one, a get, by
    ``sapleg param``."""
    env = graph_env(fresh_domain())
    bag = tmp_path / "bag"
    cmd = launch_command(tmp_path / "run", "--scenario", "stage12", "--mode", "lockstep", "--duration", "12", bag=bag)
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


class _InProcessClient:
    """The parameter services of the graph's controller from this process (rclpy's AsyncParameterClient in a
    context of its own, on the graph's domain and loopback profile, as ``sapleg param`` is), created before
    the graph starts: a realtime run's judged span then holds no tool's start-up (a Python process, rclpy
    and DDS discovery beside a 1 kHz graph on two cores: what made this test's runs miss realtime) and only
    the service calls themselves."""

    def __init__(self, env: dict[str, str], monkeypatch: pytest.MonkeyPatch) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.parameter_client import AsyncParameterClient

        from sap_leg.tools.cli import discovery

        # the tools' own set-up (sap_leg.tools.cli.discovery), on variables monkeypatch restores afterwards:
        # each one set first, so that its undo restores what discovery() writes (a delenv of an unset
        # variable records nothing to undo: the profile stayed set for the rest of the session)
        for name in DISCOVERY_VARIABLES:
            monkeypatch.setenv(name, "")
        monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", env["ROS_AUTOMATIC_DISCOVERY_RANGE"])
        monkeypatch.delenv("FASTRTPS_DEFAULT_PROFILES_FILE")
        assert discovery("test_live_gains", network=False) is None
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=int(env["ROS_DOMAIN_ID"]))
        self.node = rclpy.create_node("test_live_gains_client", context=self.context)
        self.client = AsyncParameterClient(self.node, f"{NS}/controller")
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def call(self, future):  # noqa: ANN001, ANN201 - rclpy's future and response
        self.executor.spin_until_future_complete(future, timeout_sec=30.0)
        assert future.done(), "the controller's parameter service did not answer in 30 s"
        return future.result()

    def set(self, values: list[float]):  # noqa: ANN201 - SetParameters.Response
        from sap_leg.tools.ros.param import parameter_msg

        return self.call(self.client.set_parameters([parameter_msg(STIFFNESS, values)]))

    def get(self):  # noqa: ANN201 - GetParameters.Response
        return self.call(self.client.get_parameters([STIFFNESS]))

    def close(self) -> None:
        import rclpy

        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def _run_with_an_in_process_change(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> dict:
    """A recorded realtime stage12 graph of 8 s; once it runs: a bad K_r (refused), a good one, a get, by
    :class:`_InProcessClient`."""
    env = graph_env(fresh_domain())
    bag = tmp_path / "bag"
    cmd = launch_command(tmp_path / "run", "--scenario", "stage12", "--mode", "realtime", "--duration", "8", bag=bag)
    client = _InProcessClient(env, monkeypatch)
    try:
        with background(cmd, env, preexec_fn=default_sigint) as graph:
            read_until_connected(graph.stdout)
            # the graph running: a set before the controller's first sample would apply at its first tick,
            # which the recorder's samples at the set cannot bound
            wait_for_log(tmp_path / "run", "controller", "first outputs", proc=graph)
            assert client.client.wait_for_services(timeout_sec=30.0)
            bad = client.set([-5.0, 1000.0])
            t0 = time.time_ns()
            good = client.set([2000.0, 1500.0])
            t1 = time.time_ns()
            got = client.get()
            _, err = graph.communicate(timeout=300)
    finally:
        client.close()
    assert graph.returncode == 0, err
    return {"bad": bad, "good": good, "got": got, "bag": bag, "set_window_ns": (t0, t1), "run_dir": tmp_path / "run"}


def _recorded_change(run: dict) -> int:
    """The one recorded change of the run: the good K_r, at a control tick; its tick."""
    changes = parameter_changes(run["bag"], NS, 1_000_000, AssertionError)
    assert [(node, values) for _, node, values in changes] == [(f"{NS}/controller", [(STIFFNESS, [2000.0, 1500.0])])]
    tick = changes[0][0]
    assert tick % 3 == 0  # a control tick (h = 3 ms)
    return tick


def _checked_set(run: dict) -> int:
    """The refusal, the success and the get as ros2 prints them; the one recorded change: its tick."""
    assert run["bad"].returncode == 1
    assert run["bad"].stdout.strip() == (
        f"Setting parameter failed: param set on {NS}/controller: key '{STIFFNESS}': value [-5.0, 1000.0] is not "
        "allowed; expected a list of 2 numbers in [0, 1e+06] (N/m); nothing changed"
    )
    assert run["good"].returncode == 0 and run["good"].stdout.strip() == "Set parameter successful"
    assert run["got"].stdout.strip() == "Double values are: [2000.0, 1500.0]"
    return _recorded_change(run)


def test_a_lockstep_change_applies_at_its_stamped_tick_and_replays_exactly(tmp_path: Path, lockstep_run) -> None:
    """Lockstep 12 s: up to the stamped tick K every torque command equals the unchanged run's, byte for
    byte; the command of tick K itself is the first to differ (K_r enters tau_d at once). The replay of the
    controller applies the recorded change at K and reproduces every output exactly; analyze lists and marks
    it."""
    run = _run_with_a_change(tmp_path)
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
def test_a_realtime_change_applies_from_the_next_control_tick(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Realtime 8 s at normal priority: the change's tick is the controller's next control tick after the
    set: later than the newest command the recorder had when the set started (a command out before the
    set cannot carry it), no later than one control period (and the samples in flight, 10 ticks) after the
    newest sample when it returned. The sets come
    over the controller's parameter services from a client started before the graph (the CLI's wording is
    the lockstep test's): the bad value refused with the validation's reason, the good one taken."""
    run = _run_with_an_in_process_change(tmp_path, monkeypatch)
    (bad,) = run["bad"].results
    assert not bad.successful and "value [-5.0, 1000.0] is not allowed; expected a list of 2 numbers" in bad.reason
    assert [r.successful for r in run["good"].results] == [True]
    assert list(run["got"].values[0].double_array_value) == [2000.0, 1500.0]
    tick = _recorded_change(run)
    samples = topic_messages(run["bag"], f"{NS}/joint_states")
    received = np.array([t for t, _ in samples], dtype=np.int64)
    ticks = stamps_ns(samples) // 1_000_000
    t0, t1 = run["set_window_ns"]
    newest_at = lambda t: int(ticks[received <= t].max())  # noqa: E731
    commands = topic_messages(run["bag"], f"{NS}/torque_command")
    command_ticks = stamps_ns(commands) // 1_000_000
    sent_before = command_ticks[np.array([t for t, _ in commands], dtype=np.int64) <= t0]
    # never before the set, whatever the machine (the controller may run a tick or two behind the samples the
    # recorder has: the newest sample at the set is no bound, the newest command is)
    assert sent_before.size and tick > int(sent_before.max()), (sent_before.max(initial=-1), tick)
    # how soon after the set: the samples in flight, where the machine held realtime (the run's verdict)
    require_held(live_verdict(run["run_dir"]), "the run", run["run_dir"])
    assert tick <= newest_at(t1) + 3 + 10, (newest_at(t0), tick, newest_at(t1))
