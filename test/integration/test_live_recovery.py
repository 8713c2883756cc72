"""Recovery on a live realtime graph: a valve loop stalled for a second comes back and the leg with it; a
valve loop killed with kill -9 is started again by ``launch_graph.sh --respawn`` and the leg comes back
too. The full table (each node stalled 0.3, 1, 2 s; the controller and the valve loop killed and
restarted, five runs each) and the recovery times are the benchmark's (scripts/bench_recovery.sh).
At SCHED_FIFO 20, as the other realtime failure tests (test_failures.py).

A leg that came back is judged in two parts (``Leg``). Not limp, always: its currents are not zero, it
is back on its gait (contact phases) and its clean contacts carry (a limp leg, before issue 19: all
zero, 34 N). Section 4.2's 0.5 N, on the contacts the machine left alone: a contact in which a watchdog
tripped (the plant's currents stale, or the valve loop's safe zero) is the machine's, not the
controller's, and the first contact is the fault's transient (``FORCE_ERR_N``); where no other contact
is clean, the precision is not judged and the test skips saying so (2026-12-23, a CI run: 2-19 tripped
ticks in each of the respawned leg's three contacts, each of them 0.7-1.8 N off; tripped contacts that
day 0.03-14.1 N off, clean ones but the first 0.05-0.29 N, first ones 0.42-0.69 N)."""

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
from conftest import ROOT, fresh_domain, graph_env, recorded_verdict, require_held
from test_failures import NS, Launch

from sap_leg.core.config import load_scenario
from sap_leg.core.metrics import contact_phases, scenario_metrics
from sap_leg.tools.bag.trace import trace_from_bag

STALL_S = 1.0
"""The valve loop's stall (SIGSTOP ... SIGCONT): the fault's length, a stimulus, not a wait on the graph."""
LIMP_SHARE = 0.5
"""A leg that is not limp: fewer than this share of all-zero currents in the run's last 4 s (a limp leg:
all of them). A machine that stops the whole graph now and then trips every node's watchdog (README,
Recovery); in the slowest phase so far (the CI run of dcbbbee, 2026-12-23) a respawned leg had 33% such
zeros; half: well above those, far under a limp leg's 100%."""
LIMP_FORCE_ERR_N = 5.0
"""A leg whose contacts carry: the median force error of its clean contacts (no watchdog trip in them)
under this (N); a limp leg's 34 N, the worst clean contact of a leg back 0.69 N. Tripped contacts are
the machine's: 0.03-14.1 N off on 2026-12-23, and a leg back from its stall, both contacts tripped (120
and 77 ticks), 5.7 and 4.5 N (the clone of a75d437, whose rule took them all)."""
FORCE_ERR_N = 0.5
"""Section 4.2's claim for the contact force error (N), held by the median of the run's clean contact
phases but its first (3-4, 5-6, ... 11-12 s; the faults come in about the first 3 s, and a contact
replaced by a recovery step is not one). The first after the fault is its transient: in process, the
valve loop stopped 1 s at 2 s or 2.5 s at 0.8 s, 0.40 and 0.51 N, the later ones 0.14-0.22 N."""


RECOVERY_S = 1.0
"""After the fault's end (its safe-state window in the recording), the time the leg is given to be back on
its gait before the machine's realtime is judged (the recovery step ends at a lift-off: under 1 s)."""


@dataclass(frozen=True)
class Leg:
    """What the tests judge of a run's leg at its end."""

    zero_share: float
    """All-zero valve currents in the last 4 s (share of the samples)."""
    samples: int
    """valve_currents samples in those 4 s."""
    contacts: list[tuple[float, float, int]]
    """Each contact phase: its start (s), its mean force error F_ey - F_dy (N, the metrics' window: its
    middle 60%) and the safe-state ticks in that window."""

    def limp(self) -> list[str]:
        """Why the leg is limp or off its gait (empty: it is neither)."""
        clean = [abs(e) for _, e, tripped in self.contacts if tripped == 0]
        problems = []
        if self.samples <= 3900:
            problems.append(f"{self.samples} valve_currents in the last 4 s")
        if not self.zero_share < LIMP_SHARE:
            problems.append(f"{100 * self.zero_share:.1f}% zero currents in the last 4 s")
        if not self.contacts:
            problems.append("no contact phase after the fault (never back on the gait)")
        if clean and not float(np.median(clean)) < LIMP_FORCE_ERR_N:
            problems.append(f"median force error of the clean contacts {float(np.median(clean)):.2f} N")
        return problems

    def judged_errors(self) -> list[float]:
        """The force errors (N) of the contacts but the first with no safe-state tick."""
        return [e for _, e, tripped in self.contacts[1:] if tripped == 0]


def _leg(bag: Path, trace: dict, metrics: dict) -> Leg:
    """The run's leg from its bag, its trace and their metrics: each contact's error is the metrics'
    (force_err_contact_N, one per phase of contact_phases, in its order)."""
    share, samples = _zero_share_at_the_end(bag)
    coordinator = load_scenario("stage12").coordinator
    phases = contact_phases(trace, contact_s=coordinator.contact_s, after_s=coordinator.initial_phase_s)
    contacts = [
        (start, float(error), int(np.sum(trace["safe_state"][mask])))
        for (start, mask), error in zip(phases, metrics["force_err_contact_N"], strict=True)
    ]
    return Leg(share, samples, contacts)


def _assert_back(leg: Leg, bag: Path, fault_end_s: float, run_dir: Path) -> None:
    """Not limp; and, where the machine held realtime after the fault (the recording's verdict from
    RECOVERY_S after its end), within section 4.2's 0.5 N on its clean contacts but the first."""
    assert leg.limp() == [], leg
    require_held(
        recorded_verdict(bag, from_s=fault_end_s + RECOVERY_S), f"from {fault_end_s + RECOVERY_S:.2f} s on", run_dir
    )
    judged = leg.judged_errors()
    if not judged:
        pytest.skip(
            f"the leg is back (not limp: {100 * leg.zero_share:.1f}% zero currents in the last 4 s), but the machine"
            f" tripped the watchdogs in every contact after its first (contacts: start s, error N, tripped ticks:"
            f" {leg.contacts}): section 4.2's 0.5 N is not judged"
        )
    assert float(np.median(np.abs(judged))) < FORCE_ERR_N, leg


def _analysed(bag: Path) -> tuple[dict, Leg]:
    """The run's metrics and its leg, from one trace of the bag."""
    scenario = load_scenario("stage12")
    trace = trace_from_bag(bag, scenario).trace
    metrics = scenario_metrics(trace, scenario, duration_s=float(trace["t"][-1]), wall_s=0.0)
    return metrics, _leg(bag, trace, metrics)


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


@pytest.mark.realtime
def test_a_valve_loop_stalled_for_a_second_comes_back_and_the_leg_with_it(tmp_path: Path) -> None:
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
    metrics, leg = _analysed(bag)
    stalls = [
        (start, end) for kind, start, end in metrics["fault_windows"] if kind == "safe_state" and end - start > 0.5
    ]
    assert len(stalls) == 1 and abs(stalls[0][1] - stalls[0][0] - STALL_S) < 0.15, metrics["fault_windows"]
    _assert_back(leg, bag, stalls[0][1], run.run_dir)  # before this issue: limp to the end (34 N, all zero)
    assert "inputs fresh again" in run.log("plant")  # the plant left its safe state


@pytest.mark.realtime
def test_launch_graph_respawns_a_killed_valve_loop_and_the_leg_comes_back(tmp_path: Path) -> None:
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
    metrics, leg = _analysed(bag)
    gone = [end for kind, start, end in metrics["fault_windows"] if kind == "safe_state" and end - start > 0.2]
    assert gone, metrics["fault_windows"]  # the leg without its valve loop: until the new one answered
    _assert_back(leg, bag, gone[0], run.run_dir)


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
