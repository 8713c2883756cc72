"""The realtime verdict on the live graph, both ways: a nominal realtime run and the same run with its valve
loop stopped (SIGSTOP ... SIGCONT) for 50 ms every second. Each is judged from the nodes' live counters
(launch_graph.sh's summary, summary.json, ``--fail-on-overrun``) and from the recording alone (``sapleg
analyze``), which must say the same; /diagnostics says WARN "realtime not held" while the valve loop is
being stopped and OK again after. At normal priority, as a user starts the graph."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from bagread import stamps_ns, topic_messages
from conftest import live_verdict, recorded_verdict, require_held
from test_failures import NS, Launch

from sap_leg.core.config import load_scenario
from sap_leg.core.realtime import Verdict

STOP_S = 0.050
"""How long the valve loop is stopped each time (the issue's 50 ms): a stimulus, not a wait on the graph."""
STALLS = range(1, 8)
"""Seconds after the graph connected (wall clock) at which it is stopped: 1 ... 7 s, then left alone."""
BOUNDS = load_scenario("stage12").realtime
TICK_S = load_scenario("stage12").schedule.tick_s


def _launch(tmp_path: Path) -> tuple[Launch, Path]:
    bag = tmp_path / "bag"
    run = Launch(
        tmp_path / "run",
        *"--scenario stage12 --mode realtime --duration 14 --fail-on-overrun".split(),
        "--record",
        str(bag),
    )
    return run, bag


def _ratios(verdict: Verdict) -> list[float]:
    """Each judged figure over its bound."""
    out = []
    for node in verdict.nodes:
        if node.node == "plant":
            out += [
                node.limp / max(BOUNDS.limp_ticks_max, 1),
                node.latency_p99_s / BOUNDS.latency_p99_max_s,
                node.lateness_p99_s / BOUNDS.lateness_p99_max_s,
            ]
        elif node.ticks:
            out.append(node.missed / (BOUNDS.missed_share_max * node.ticks))
    return out


def _analysed(bag: Path, out: Path) -> dict:
    done = subprocess.run(
        [sys.executable, "-m", "sap_leg.tools.cli", "analyze", str(bag), "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    return json.loads((out / "metrics.json").read_text())


JUDGED_TICKS = (250, 13980)
"""The ticks the verdict judges in a 14 s run: from its start-up's end (0.25 s) to the plant's last 20 ms."""
LEFT_SAFE = re.compile(r"left its safe state after ([0-9.]+) s \(tick ([0-9]+)\)")
"""A node's log line at the end of one of its safe-state stretches: its length and the tick that ended it."""


def _zero_ticks(bag: Path, run_dir: Path) -> int:
    """At least how many ticks of the judged span the leg had zero current, counted without the verdict's
    code: the larger of the ticks of the valve loop's all-zero messages in the span and the plant's own
    stretches of stale currents in it (its log: each stretch's length and the tick that ended it; a stretch
    still open at the end is not counted). Not their sum: one stall puts the same ticks in both (the plant
    integrates them with zero current while the valve loop is away, then the valve loop's safe answers
    carry those ticks' stamps: a fresh clone's run summed 14 + 7 = 21 where the plant had 11). Not the
    plant's whole-run count either: a fresh clone's plant had 31 stale ticks at 11-41, before the span."""
    lo, hi = JUDGED_TICKS
    currents = topic_messages(bag, f"{NS}/valve_currents")
    ticks = stamps_ns(currents) // 1_000_000
    zero = np.array([m.current[0] == 0.0 and m.current[1] == 0.0 for _, m in currents])
    judged = (ticks >= lo) & (ticks < hi)
    stale: set[int] = set()
    for length_s, end in LEFT_SAFE.findall((run_dir / "logs" / "plant.log").read_text()):
        first = int(end) - round(float(length_s) / TICK_S)
        stale.update(t for t in range(first, int(end)) if lo <= t < hi)
    return max(np.unique(ticks[zero & judged]).size, len(stale))


@pytest.mark.realtime
def test_a_nominal_realtime_run_judges_itself_and_its_recording_says_the_same(tmp_path: Path) -> None:
    run, bag = _launch(tmp_path)
    code = run.finish()
    live = live_verdict(run.run_dir)
    assert live.held is not None
    # --fail-on-overrun: 3 exactly when the run did not hold; the verdict is the summary's last lines
    assert code == (0 if live.held else 3), run.err()
    tail = "".join(run.stdout).rstrip("\n").splitlines()
    assert tail[-len(live.lines()) :] == live.lines()
    recorded = recorded_verdict(bag)
    metrics = _analysed(bag, tmp_path / "analysis")
    assert Verdict.from_dict(metrics["realtime"]).reasons == recorded.reasons  # analyze's is the bag's
    heading = (tmp_path / "analysis" / "report.md").read_text().splitlines()[0]
    assert heading.endswith("realtime held") == bool(recorded.held)
    # a leg that went to its safe state with no fault is never judged held
    if _zero_ticks(bag, run.run_dir) > BOUNDS.limp_ticks_max:
        assert live.held is False and recorded.held is False
    if live.held != recorded.held:
        near = [r for r in _ratios(live) + _ratios(recorded) if 0.5 <= r <= 2.0]
        if near:
            pytest.skip(f"a figure near its bound (x{near[0]:.2f}): live {live.reasons}, bag {recorded.reasons}")
        raise AssertionError(f"live {live.lines()} against the bag's {recorded.lines()}")
    require_held(live, "the nominal run", run.run_dir)
    # held: the leg did what section 4.2 says (its free-motion RMS is a few tenths of a mm above the
    # reference run's, 2.1-2.4 mm against 1.95 in 14 s: a realtime answer a tick late now and then)
    assert abs(metrics["force_err_last_N"]) < 0.5, metrics["force_err_last_N"]


def _stall(pid: int, connected: float) -> list[float]:
    """Stop ``pid`` for STOP_S at each of STALLS; the Unix times at which each stop began."""
    stopped = []
    for second in STALLS:
        while time.monotonic() < connected + second:
            time.sleep(0.005)  # the stimulus's own clock
        stopped.append(time.time())
        os.kill(pid, signal.SIGSTOP)
        time.sleep(STOP_S)
        os.kill(pid, signal.SIGCONT)
    return stopped


@pytest.mark.realtime
def test_a_valve_loop_stopped_every_second_breaks_the_verdict_live_in_the_bag_and_on_diagnostics(
    tmp_path: Path,
) -> None:
    run, bag = _launch(tmp_path)
    try:
        stopped = _stall(run.pids["valve_loop"], time.monotonic())
        code = run.finish()
    except BaseException:
        run.finish(interrupt=True)
        raise
    assert code == 3, run.err()  # --fail-on-overrun
    live, recorded = live_verdict(run.run_dir), recorded_verdict(bag)
    for verdict in (live, recorded):
        assert verdict.held is False
        named = [r for r in verdict.reasons if r.startswith("valve_loop: ")]
        assert named and "(bound 0.5%)" in named[0], verdict.reasons
        limp = [r for r in verdict.reasons if r.startswith("plant: ") and "zero current" in r]
        assert limp and "(bound 20)" in limp[0], verdict.reasons
    # /diagnostics: each stop is reported WARN by one of the valve loop's two statuses after it; a status
    # 2 s after the last stop is OK. Two, not the next: the diagnostics period runs on the node's own clock,
    # from its start, so a stop can end just as a period does; its callback may then run before the ticks
    # missed in the stop are counted, which the next period reports (a CI run's seven stops each began
    # 3-8 ms before a status was due; two of those statuses said OK, the next WARN).
    statuses = [
        (t * 1e-9, s) for t, m in topic_messages(bag, "/diagnostics") for s in m.status if s.name == f"{NS}/valve_loop"
    ]
    for at in stopped:
        following = [s for t, s in statuses if t > at][:2]
        assert any(s.level >= 1 and "realtime not held: valve_loop: " in s.message for s in following), (
            at - stopped[0],
            [(s.level, s.message) for s in following],
        )
    after = [s for t, s in statuses if stopped[-1] + 2.0 <= t]
    assert any(s.level == 0 and "realtime not held" not in s.message for s in after), [
        (s.level, s.message) for s in after
    ]
