"""Benchmark of recovery on a live realtime graph: ``sapleg bench recovery [--cases ...] [--restart-runs N]``.

Each case is a realtime stage12 run of 18 s at normal priority, recorded by launch_graph.sh (with
``--keep-going``, or ``--respawn``), in which 5 s after "graph connected" one node is stopped:

- ``freeze``: SIGSTOP, then SIGCONT after S s (what a GC pause, swapping or a starved CPU does);
- ``restart``: kill -9, then after 0.5 s the ``start_node.sh`` line launch_graph prints;
- ``respawn``: kill -9, and launch_graph's own ``--respawn 0.5`` starts it again.

From the bag: the window in which the node was silent (the largest gap in the recorder's receive times
of its output topic, mapped to graph time by the samples received then), the all-zero (safe-state)
valve_currents stamped from 5 s after that window to the end, and ``sapleg analyze``'s metrics
(force_err_last, back_on_gait_s). A case recovers when there are none and force_err_last < 0.5 N. Then
the same fault (block, start, length, freeze or restart) in process, and the recovery time of both:
from the end of the silent window to the first tick back on the gait. Prints the table (the medians over
the runs, min-max where there are several), and whether realtime held from 5 s after the fault (the
recording's verdict over that window): a run that did not recover where it did not hold is the machine's,
and does not fail the benchmark.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import statistics
import subprocess
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sap_leg.resources import checkout_root
from sap_leg.tools.bench.common import graph_env, launch_graph_command, read_topic, start_graph

__all__ = ["CASES", "main"]

ROOT = checkout_root()
DURATION_S = 18.0
FAULT_AFTER_S = 5.0
"""Wall time after "graph connected" at which the node is stopped (s)."""
RESTART_DELAY_S = 0.5
SETTLED_S = 5.0
"""Safe-state currents count from this long after the fault's end (s of graph time)."""
FORCE_LIMIT_N = 0.5


@dataclass(frozen=True)
class Case:
    """One fault: the node, how (freeze, restart, respawn) and for how long it is stopped (s; freezes)."""

    node: str
    kind: str
    stop_s: float = 0.0

    @property
    def name(self) -> str:
        return f"{self.node} {self.kind}" + (f" {self.stop_s:g} s" if self.kind == "freeze" else "")


CASES = tuple(
    [Case(node, "freeze", stop) for node in ("controller", "valve_loop", "coordinator") for stop in (0.3, 1.0, 2.0)]
    + [Case(node, kind) for kind in ("restart", "respawn") for node in ("controller", "valve_loop")]
)


def _launch(work: Path, env: dict[str, str], case: Case) -> tuple[subprocess.Popen[str], dict[str, int]]:
    extra = ["--respawn", str(RESTART_DELAY_S)] if case.kind == "respawn" else ["--keep-going"]
    return start_graph(
        launch_graph_command(ROOT, "realtime", DURATION_S, work / "run", bag=work / "bag", extra=extra), env
    )


def _run_graph(work: Path, env: dict[str, str], case: Case) -> None:
    """The graph run of ``case``, its bag in ``work / "bag"``."""
    proc, pids = _launch(work, env, case)
    assert proc.stderr is not None
    time.sleep(FAULT_AFTER_S)  # a benchmark: the fault comes at a wall time, as a real one does
    pid = pids[case.node]
    restarted: subprocess.Popen[bytes] | None = None
    if case.kind == "freeze":
        os.kill(pid, signal.SIGSTOP)
        time.sleep(case.stop_s)
        os.kill(pid, signal.SIGCONT)
    else:
        os.kill(pid, signal.SIGKILL)
        if case.kind == "restart":
            hint: list[str] = []
            for line in proc.stderr:
                if "restart it with " in line:
                    hint = line.split("restart it with ", 1)[1].split()
                    break
            if not hint:
                proc.kill()
                raise RuntimeError(f"launch_graph.sh printed no restart line; see {work / 'run' / 'logs'}")
            time.sleep(RESTART_DELAY_S)
            with (work / "restarted.log").open("w") as log:
                restarted = subprocess.Popen(
                    ["bash", str(ROOT / hint[0]), *hint[1:]],
                    stdout=log,
                    stderr=subprocess.STDOUT,
                    env=env,
                    start_new_session=True,
                )
    proc.communicate(timeout=DURATION_S + 120)
    if restarted is not None:
        os.killpg(restarted.pid, signal.SIGINT)
        restarted.wait(timeout=30)


def fault_window(bag: Path, node: str, namespace: str = "/sap/leg") -> tuple[float, float, list[float]]:
    """The node's silent window in graph time (s), from the largest gap in the receive times of its output,
    and the stamps (s) of the all-zero valve_currents from SETTLED_S after its end to the last sample (the
    valve loop's answer to the plant's stop at the end of the run is not counted)."""
    from sap_leg.core.wiring import published_by

    out_t, _, _ = read_topic(bag, f"{namespace}/{published_by(node)[0]}")  # its first output: what it drives
    js_t, js_stamp, _ = read_topic(bag, f"{namespace}/joint_states")
    _, i_stamp, currents = read_topic(bag, f"{namespace}/valve_currents")
    gap = int(np.argmax(np.diff(out_t)))

    def graph_time(wall: float) -> float:
        return float(js_stamp[max(0, int(np.searchsorted(js_t, wall, side="right")) - 1)])

    start, end = graph_time(out_t[gap]), graph_time(out_t[gap + 1])
    zero = np.array([all(float(v) == 0.0 for v in m.current) for m in currents])
    counted = zero & (i_stamp >= end + SETTLED_S) & (i_stamp <= js_stamp.max())
    return start, end, [float(v) for v in i_stamp[counted]]


def _metrics_of_bag(bag: Path) -> dict[str, Any]:
    from sap_leg.core.config import load_scenario
    from sap_leg.core.metrics import scenario_metrics
    from sap_leg.tools.bag.trace import trace_from_bag

    scenario = load_scenario("stage12")
    trace = trace_from_bag(bag, scenario).trace
    return scenario_metrics(trace, scenario, duration_s=float(trace["t"][-1]), wall_s=0.0)


def in_process(case: Case, start_s: float, end_s: float, duration_s: float) -> dict[str, Any]:
    """The reference run with the same fault: the node's block stopped from ``start_s`` to ``end_s``."""
    from sap_leg.core.config import load_scenario, with_settings
    from sap_leg.core.metrics import scenario_metrics
    from sap_leg.core.reference_run import simulate

    kind = "freeze" if case.kind == "freeze" else "restart"
    fault = f"faults=[{{block: {case.node}, from_s: {start_s:.3f}, for_s: {end_s - start_s:.3f}, kind: {kind}}}]"
    scenario = with_settings(load_scenario("stage12"), [fault])
    trace = simulate(scenario=scenario, duration_s=duration_s).trace
    return scenario_metrics(trace, scenario, duration_s=duration_s, wall_s=0.0)


def recovery_s(windows: list[list[Any]], start_s: float, end_s: float) -> float:
    """From the end of the fault (s) to the first tick back on the gait (sap_leg.core.metrics.recovery_end_s
    over metrics.json's ``fault_windows``; 0 when no recovery step was needed)."""
    from sap_leg.core.metrics import recovery_end_s

    return recovery_end_s([(kind, first, after) for kind, first, after in windows], start_s, end_s) - end_s


def run_case(case: Case, work: Path, env: dict[str, str]) -> dict[str, Any]:
    """One run of ``case``: the graph's figures and the same fault's in process."""
    _run_graph(work, env, case)
    bag = work / "bag"
    start, end, zeros = fault_window(bag, case.node)
    graph = _metrics_of_bag(bag)
    ref = in_process(case, start, end, float(graph["duration_s"]))
    force = graph["force_err_last_N"]
    after = _verdict_after(bag, end + SETTLED_S)
    return {
        "case": case.name,
        "fault_s": [start, end],
        "zero_currents_after": len(zeros),
        "zero_current_stamps_s": zeros,
        "force_err_last_N": force,
        "recovered": not zeros and force is not None and force < FORCE_LIMIT_N,
        "recovery_s": recovery_s(graph["fault_windows"], start, end),
        "in_process_recovery_s": recovery_s(ref["fault_windows"], start, end),
        "in_process_force_err_last_N": ref["force_err_last_N"],
        "recoveries": graph["recoveries"],
        "held_after": after.held,
        "held_after_reasons": list(after.reasons),
    }


def _verdict_after(bag: Path, from_s: float) -> Any:
    """The realtime verdict of the recording from ``from_s`` (graph time, s) on: whether the machine held
    realtime where the recovery is judged (a leg limp there with realtime not held is the machine's)."""
    from sap_leg.core.config import load_scenario
    from sap_leg.core.wiring import LEG_GRAPH
    from sap_leg.tools.bag.timing import bag_verdict

    return bag_verdict(bag, LEG_GRAPH, load_scenario("stage12"), from_s=from_s)


def _longest_stretch_ms(stamps_s: list[float]) -> float:
    """The longest run of consecutive ticks (ms) among the stamps of zero currents (0: none)."""
    ticks = np.round(np.asarray(stamps_s) * 1e3).astype(np.int64)
    if ticks.size == 0:
        return 0.0
    breaks = np.flatnonzero(np.diff(ticks) != 1)
    runs = np.diff(np.concatenate(([0], breaks + 1, [ticks.size])))
    return float(runs.max())


def _spread(values: list[float], fmt: str) -> str:
    if len(values) == 1:
        return format(values[0], fmt)
    return f"{format(statistics.median(values), fmt)} ({format(min(values), fmt)}-{format(max(values), fmt)})"


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    """Run the cases and print the table."""
    parser = argparse.ArgumentParser(
        prog=prog, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--cases",
        nargs="+",
        default=None,
        metavar="NODE:KIND[:S]",
        help="only these cases, e.g. valve_loop:freeze:1 controller:restart (default: all 13)",
    )
    parser.add_argument("--freeze-runs", type=int, default=1, help="runs of each freeze case (default 1)")
    parser.add_argument("--restart-runs", type=int, default=5, help="runs of each restart/respawn case (default 5)")
    parser.add_argument("--domain", type=int, default=63)
    parser.add_argument("--json", type=Path, help="write every run's figures here")
    parser.add_argument("--keep", type=Path, help="keep every run's bag and logs under this directory")
    args = parser.parse_args(argv)
    cases = list(CASES)
    if args.cases:
        wanted = {tuple(c.split(":")) for c in args.cases}
        cases = [c for c in CASES if (c.node, c.kind, f"{c.stop_s:g}") in wanted or (c.node, c.kind) in wanted]
        if not cases:
            parser.error(f"no case matches {args.cases}; cases: {', '.join(c.name for c in CASES)}")
    env = graph_env(args.domain)
    rows: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory(prefix="sapleg-bench-recovery-") as scratch:
        tmp = args.keep or Path(scratch)
        tmp.mkdir(parents=True, exist_ok=True)
        for case in cases:
            for i in range(args.freeze_runs if case.kind == "freeze" else args.restart_runs):
                work = Path(tmp) / f"{case.node}-{case.kind}-{case.stop_s:g}-{i}"
                work.mkdir()
                row = run_case(case, work, env)
                rows.append(row)
                print(
                    f"{case.name} run {i + 1}: silent {row['fault_s'][0]:.3f}-{row['fault_s'][1]:.3f} s, "
                    f"zero currents after +{SETTLED_S:g} s {row['zero_currents_after']}, force_err_last "
                    f"{row['force_err_last_N']:.3f} N, back on the gait {row['recovery_s']:.2f} s after "
                    f"(in process {row['in_process_recovery_s']:.2f} s); realtime held from +{SETTLED_S:g} s: "
                    + ("yes" if row["held_after"] else f"no ({'; '.join(row['held_after_reasons'])})"),
                    flush=True,
                )
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))
    print(
        f"\n| fault (realtime stage12, {DURATION_S:g} s, normal priority, {os.cpu_count()} cores) | runs | recovered "
        f"| zero currents from +{SETTLED_S:g} s (longest stretch, ms) | force_err_last N | back on the gait after "
        f"the fault (s) | the same in process (s) | realtime held from +{SETTLED_S:g} s |"
    )
    print("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    for case in cases:
        mine = [r for r in rows if r["case"] == case.name]
        zeros = sum(r["zero_currents_after"] for r in mine)
        longest = max(_longest_stretch_ms(r["zero_current_stamps_s"]) for r in mine)
        cells = [
            case.name,
            str(len(mine)),
            f"{sum(r['recovered'] for r in mine)}/{len(mine)}",
            f"{zeros} ({longest:g})",
            _spread([r["force_err_last_N"] for r in mine], ".2f"),
            _spread([r["recovery_s"] for r in mine], ".2f"),
            _spread([r["in_process_recovery_s"] for r in mine], ".2f"),
            f"{sum(bool(r['held_after']) for r in mine)}/{len(mine)}",
        ]
        print("| " + " | ".join(cells) + " |")
    # a run that did not recover where the machine did not hold realtime is the machine's, not a failure
    return 0 if all(r["recovered"] or not r["held_after"] for r in rows) else 1
