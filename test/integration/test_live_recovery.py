"""Recovery on a live realtime graph: a valve loop stalled for a second comes back and the leg with it; a
valve loop killed with kill -9 is started again by ``launch_graph.sh --respawn`` and the leg comes back
too. The full table (each node stalled 0.3, 1, 2 s; the controller and the valve loop killed and
restarted, five runs each) and the recovery times are the benchmark's (scripts/bench_recovery.sh).
At SCHED_FIFO 20, as the other realtime failure tests (test_failures.py).

A leg that came back is judged as a working leg is (``Leg.not_back``), and the same launch without a
fault is held to that judgement first (``nominal``, once for the module): where the machine cannot run
even that graph in realtime (its messaging so slow that the nodes' inputs go stale: the CI run of dcbbbee
on 2026-12-23, where test_closed_graph's realtime run, no node faulted, had the plant's input stale in 48%
of its ticks), no fault can be judged, and the tests skip, saying so with the nominal run's figures,
rather than pass or fail on the machine's phase."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from bagread import stamps_ns, topic_messages
from conftest import ROOT, fresh_domain, graph_env
from test_failures import NS, Launch

from sap_leg.core.config import load_scenario
from sap_leg.core.metrics import scenario_metrics
from sap_leg.tools.bag.trace import trace_from_bag

STALL_S = 1.0
"""The valve loop's stall (SIGSTOP ... SIGCONT): the fault's length, a stimulus, not a wait on the graph."""
LIMP_SHARE = 0.1
"""A leg back under control: fewer than this share of zero (safe-state) currents in the run's last 4 s (a
limp leg: all of them). A loaded machine stops the whole graph now and then for 10-40 ms, which every
node's watchdog sees (README, Recovery: 1-140 zero currents after the fault in 8 of 29 runs of one round of
bench_recovery); in a slow phase (2026-12-17, the graph's latency p50 3.2 ms against 0.5-1 ms) 1.2-2.7% of
these 4 s were such zeros in a leg whose force error was back under 0.5 N. 10%: well above those, far under
a limp leg's 100%."""


FORCE_ERR_N = 0.5
"""Section 4.2's claim for the contact force error (N), held by the median of the run's contact phases
(3-4, 5-6, ... 11-12 s; the faults come in about the first 3 s, and a contact replaced by a recovery
step is not one): a limp leg misses it in every contact (34 N); one contact spoiled by a whole-graph
stall of the machine (the CI run of dcbbbee: a stall of 1 s recovered, contacts 0.49, 0.23, 0.18 N, then
12.4 N in the last one, under zero-current stretches at 11.36-11.87 s that every node's watchdog saw)
does not move the median."""


@dataclass(frozen=True)
class Leg:
    """What the tests judge of a run's leg at its end."""

    zero_share: float
    """All-zero valve currents in the last 4 s (share of the samples)."""
    samples: int
    """valve_currents samples in those 4 s."""
    contact_err_N: list[float]
    """Signed force error of each contact phase (N)."""

    def not_back(self) -> list[str]:
        """Why the leg is not a working leg (empty: it is)."""
        median = float(np.median(np.abs(self.contact_err_N))) if self.contact_err_N else float("nan")
        problems = []
        if self.samples <= 3900:
            problems.append(f"{self.samples} valve_currents in the last 4 s")
        if not self.zero_share < LIMP_SHARE:
            problems.append(f"{100 * self.zero_share:.1f}% zero currents in the last 4 s")
        if not median < FORCE_ERR_N:
            problems.append(f"median contact force error {median:.2f} N (contacts {self.contact_err_N})")
        return problems


def _leg(bag: Path) -> Leg:
    share, samples = _zero_share_at_the_end(bag)
    return Leg(share, samples, [float(e) for e in _metrics(bag)["force_err_contact_N"]])


@pytest.fixture(scope="module")
def nominal(tmp_path_factory: pytest.TempPathFactory) -> Leg:
    """The tests' launch with no fault, judged as they judge a leg that came back: skip them where it
    fails (the machine cannot run the realtime graph now)."""
    run, bag = _launch(tmp_path_factory.mktemp("nominal"))
    try:
        run.controlling()
        code = run.finish()
    except BaseException:
        run.finish(interrupt=True)
        raise
    assert code == 0, run.err()
    return _leg(bag)


def _machine_holds_realtime(nominal: Leg) -> None:
    problems = nominal.not_back()
    if problems:
        pytest.skip(
            "this machine does not run the realtime graph now: the same launch without a fault ended with "
            + "; ".join(problems)
        )


def _metrics(bag: Path) -> dict:
    scenario = load_scenario("stage12")
    trace = trace_from_bag(bag, scenario).trace
    return scenario_metrics(trace, scenario, duration_s=float(trace["t"][-1]), wall_s=0.0)


def _zero_share_at_the_end(bag: Path, last_s: float = 4.0) -> tuple[float, int]:
    msgs = topic_messages(bag, f"{NS}/valve_currents")
    stamps = stamps_ns(msgs) / 1e9
    current = np.array([m.current for _, m in msgs], dtype=float)
    end = stamps.max()
    window = stamps > end - last_s
    return float(np.mean(np.all(current[window] == 0.0, axis=1))), int(window.sum())


def _launch(tmp_path: Path, *extra: str) -> tuple[Launch, Path]:
    bag = tmp_path / "bag"
    run = Launch(
        tmp_path / "run",
        "--scenario",
        "stage12",
        "--mode",
        "realtime",
        "--duration",
        "12",
        "--rt-priority",
        "20",
        "--record",
        str(bag),
        *extra,
    )
    return run, bag


def test_a_valve_loop_stalled_for_a_second_comes_back_and_the_leg_with_it(tmp_path: Path, nominal: Leg) -> None:
    _machine_holds_realtime(nominal)
    run, bag = _launch(tmp_path, "--keep-going")
    try:
        run.controlling()
        run.bag_holds(bag, 2_500_000)  # ~3.5 s recorded: the stall comes in the gait, not in its start
        os.kill(run.pids["valve_loop"], signal.SIGSTOP)
        time.sleep(STALL_S)
        os.kill(run.pids["valve_loop"], signal.SIGCONT)
        code = run.finish()
    except BaseException:
        os.kill(run.pids["valve_loop"], signal.SIGCONT)
        run.finish(interrupt=True)
        raise
    assert code == 0, run.err()  # no node died
    metrics = _metrics(bag)
    stalls = [
        (start, end) for kind, start, end in metrics["fault_windows"] if kind == "safe_state" and end - start > 0.5
    ]
    assert len(stalls) == 1 and abs(stalls[0][1] - stalls[0][0] - STALL_S) < 0.15, metrics["fault_windows"]
    assert _leg(bag).not_back() == []  # before this issue: limp to the end (34 N, all zero)
    assert "inputs fresh again" in run.log("plant")  # the plant left its safe state


def test_launch_graph_respawns_a_killed_valve_loop_and_the_leg_comes_back(tmp_path: Path, nominal: Leg) -> None:
    _machine_holds_realtime(nominal)
    run, bag = _launch(tmp_path, "--respawn", "0.3")
    try:
        run.controlling()
        run.bag_holds(bag, 700_000)  # ~1 s recorded
        victim = run.pids["valve_loop"]
        os.kill(victim, signal.SIGKILL)
        run.wait_for_stderr(f"valve_loop (pid {victim}) died: killed by signal KILL")
        run.wait_for_stderr("--respawn: valve_loop started again after 0.3 s")
        code = run.finish()
    except BaseException:
        run.finish(interrupt=True)
        raise
    assert code == 0, run.err()  # a respawned node's death is reported, not a failed run
    restarted = (tmp_path / "run" / "logs" / "valve_loop.restart1.log").read_text()
    assert "first inputs at" in restarted and "summary valve_loop" in restarted
    row = next(line for line in run.stdout if line.startswith("valve_loop "))
    assert row.split()[-1] == "1"  # the summary's restarts column
    assert _leg(bag).not_back() == []


def test_respawn_takes_a_delay_in_seconds(tmp_path: Path) -> None:
    result = subprocess.run(
        [
            "bash",
            str(ROOT / "scripts" / "launch_graph.sh"),
            "--scenario",
            "stage12",
            "--duration",
            "1",
            "--respawn",
            "soon",
        ],
        capture_output=True,
        text=True,
        env=graph_env(fresh_domain()),
        timeout=60,
        check=False,
    )
    assert result.returncode == 2
    assert result.stderr.strip() == "launch_graph.sh: --respawn takes a delay in seconds >= 0, got 'soon'"
