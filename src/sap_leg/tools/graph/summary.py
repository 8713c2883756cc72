"""The one-screen summary of a graph run, from the ``summary NODE {json}`` lines the nodes print at exit:
``sapleg graph-summary LOG_DIR [--bag DIR] [--fail-on-overrun]``. Its last lines are the run's realtime
verdict (sap_leg.core.realtime), judged against the bounds of the run's own params files (RUN_DIR/params);
the table and the verdict go to RUN_DIR/summary.json too."""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path
from typing import Any

from sap_leg.core.config import ConfigError, RealtimeParams, block_from_mapping
from sap_leg.core.realtime import NodeTiming, Verdict, judge, not_judged
from sap_leg.core.wiring import LEG_GRAPH, ROBOT_GRAPH

__all__ = ["OVERRUN_STATUS", "SUMMARY_FILE", "main", "read_summaries", "run_verdict", "waiting_line", "written_verdict"]

OVERRUN_STATUS = 3
"""Exit status of ``--fail-on-overrun`` (launch_graph.sh's too) when a realtime run did not hold."""


SUMMARY_FILE = "summary.json"
"""RUN_DIR's file of the run's table and verdict (written by :func:`main`, at the end of launch_graph.sh)."""


def written_verdict(run_dir: Path) -> Verdict | None:
    """The realtime verdict the run in ``run_dir`` wrote into its :data:`SUMMARY_FILE` (None: no such file,
    a run that did not end or a revision before the verdict)."""
    path = run_dir / SUMMARY_FILE
    if not path.is_file():
        return None
    return Verdict.from_dict(json.loads(path.read_text(encoding="utf-8")))


def read_summaries(log_dir: Path) -> dict[str, dict]:
    """node -> its summary dict, from every ``*.log`` in ``log_dir``."""
    out = {}
    for log in sorted(log_dir.glob("*.log")):
        for line in log.read_text(encoding="utf-8", errors="replace").splitlines():
            if line.startswith("summary "):
                _, node, payload = line.split(" ", 2)
                out[node] = json.loads(payload)
    return out


def run_verdict(run_dir: Path, summaries: dict[str, dict[str, Any]], external: tuple[str, ...] = ()) -> Verdict:
    """The realtime verdict of the run in ``run_dir`` from its nodes' summaries, against the bounds and mode
    of its params files (``run_dir/params/plant.yaml``, as sapleg params wrote them). ``external``: nodes
    of yours (launch_graph.sh --external), which keep no counters of ours: judged by what the plant and
    their consumers saw of them.

    Raises:
        ConfigError: no readable params file, or bounds it refuses (one line).
    """
    from sap_leg.core.config import params_entry

    path = run_dir / "params" / "plant.yaml"
    _, values = params_entry(path, "/**")
    mode = values.get("mode")
    if mode != "realtime":
        return not_judged(f"{mode} run: graph time waits for every input, nothing to hold")
    fields = [f.name for f in dataclasses.fields(RealtimeParams)]
    bounds = block_from_mapping(RealtimeParams, {k: values[k] for k in fields if k in values}, f"{path} (realtime)")
    table = ROBOT_GRAPH if values.get("robot") == "quadruped" else LEG_GRAPH
    timings = [NodeTiming.from_dict({**summaries[n]["timing"], "node": n}) for n in table.nodes if _timed(summaries, n)]
    return judge(timings, bounds, missing=[n for n in table.nodes if not _timed(summaries, n) and n not in external])


def waiting_line(summaries: dict[str, dict[str, Any]], order: tuple[str, ...]) -> str:
    """One line: how long each process of the run waited for a CPU while runnable (its nodes' summaries'
    ``cpu_wait_s`` over ``running_s``, both from the node's first tick or inputs on); the nodes of one
    process (one pid) together. Empty when no summary has the figure (a revision before it, a node that
    never ran, no /proc schedstat)."""
    groups: dict[object, list[str]] = {}
    for node in order:
        s = summaries.get(node)
        if s is not None and isinstance(s.get("cpu_wait_s"), (int, float)) and s.get("running_s"):
            groups.setdefault(s.get("pid", node), []).append(node)
    parts = []
    for nodes in groups.values():
        s = summaries[nodes[0]]
        wait, running = float(s["cpu_wait_s"]), float(s["running_s"])
        parts.append(f"{'+'.join(nodes)} {wait:.2f} s in {running:.1f} s ({wait / running:.2f} s/s)")
    if not parts:
        return ""
    return "waiting for a CPU while runnable (the scheduler's, from each node's first tick): " + ", ".join(parts)


def _timed(summaries: dict[str, dict[str, Any]], node: str) -> bool:
    return isinstance(summaries.get(node, {}).get("timing"), dict)


def _ms(value: object) -> str:
    return f"{1e3 * float(value):8.3f}" if isinstance(value, (int, float)) else f"{'-':>8}"


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    """Print the summary table."""
    parser = argparse.ArgumentParser(prog=prog, description=__doc__)
    parser.add_argument("log_dir", type=Path)
    parser.add_argument("--bag")
    parser.add_argument(
        "--restarts", action="append", default=[], metavar="NODE=N", help="times launch_graph --respawn restarted NODE"
    )
    parser.add_argument(
        "--external", action="append", default=[], metavar="NODE", help="a node of yours (launch_graph.sh --external)"
    )
    parser.add_argument(
        "--fail-on-overrun",
        action="store_true",
        help=f"exit {OVERRUN_STATUS} when a realtime run did not hold its realtime bounds (config/realtime.yaml)",
    )
    args = parser.parse_args(argv)
    summaries = read_summaries(args.log_dir)
    restarts = dict(item.split("=", 1) for item in args.restarts if "=" in item)
    robot = any("/" in node for node in summaries)
    order = ROBOT_GRAPH.nodes if robot else ("plant", "valve_loop", "controller", "coordinator")
    width = max(len(node) for node in order) + 2
    print(
        f"{'node':<{width}}{'loops':>8}{'rate Hz':>10}{'per.err p50 ms':>15}{'p99 ms':>9}{'late %':>8}"
        f"{'overruns':>9}{'stale':>7}{'rejected':>9}{'lat p50 ms':>11}{'p99 ms':>9}"
        f"{'safe st.':>9}{'left':>6}{'recov.':>7}{'restarts':>9}"
    )
    for node in order:
        s = summaries.get(node)
        if s is None:
            note = "external: your node (its own figures are yours)" if node in args.external else ""
            print(f"{node:<{width}}  ({note or 'no summary: did it exit cleanly?'})")
            continue
        late = s.get("late_fraction")
        print(
            f"{node:<{width}}{s['loops']:>8}{(s['rate_hz'] or 0):>10.1f}"
            f"{_ms(s['period_err_p50_s']):>15}{_ms(s['period_err_p99_s']):>9}"
            f"{(100 * late if isinstance(late, (int, float)) else float('nan')):>8.2f}"
            f"{s['overruns']:>9}{s['stale_inputs']:>7}"
            f"{s['rejected_messages']:>9}{_ms(s['latency_p50_s']):>11}{_ms(s['latency_p99_s']):>9}"
            f"{s.get('safe_state_periods', 0):>9}{s.get('safe_state_exits', 0):>6}"
            f"{s.get('recovery_steps', s.get('reentries', 0)):>7}{restarts.get(node, '0'):>9}"
        )
    print(
        "safe st.: times the node entered its safe state; left: times it left it; recov.: recovery steps "
        "planned (coordinator), re-entries from the measured state (controller); restarts: by --respawn "
        "(the summary is the last process's)"
    )
    waited = waiting_line(summaries, order)
    if waited:
        print(waited)
    if args.bag:
        print(f"bag: {args.bag}")
    run_dir = Path(args.log_dir).resolve().parent
    try:
        verdict = run_verdict(run_dir, summaries, tuple(args.external))
    except ConfigError as exc:
        print(f"sapleg graph-summary: error: {exc}", file=sys.stderr)
        return 2
    (run_dir / SUMMARY_FILE).write_text(
        json.dumps({"nodes": summaries, "restarts": restarts, "bag": args.bag, **verdict.as_dict()}, indent=2) + "\n",
        encoding="utf-8",
    )
    for line in verdict.lines():
        print(line)
    if args.fail_on_overrun and verdict.held is False:
        return OVERRUN_STATUS
    return 0
