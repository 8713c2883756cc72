"""``sapleg conform``: your node in our graph, run and scored against ours.

    sapleg conform --node controller [--scenario S] [--mode lockstep|realtime] [--duration S] [--out DIR]
                   [--params-file FILE]... -- CMD...

Starts ``scripts/launch_graph.sh --external NODE`` (recorded), runs ``CMD`` as that node once the launch
says how (``CMD --ros-args -r __ns:=... -r __node:=... --params-file RUN_DIR/params/NODE.yaml``, as
docs/your-node.md says), and writes into DIR (default ``out/conform/NODE-SCENARIO-MODE``):

- ``report.md`` and ``report.json``: a row per check with the node's figure, ours, the tolerance and
  PASS/FAIL (sap_leg.core.conformance; the tolerances are ``config/conform.yaml``):
  the paper's section-4 metrics of the run beside our node's run of the same scenario (the reference run,
  which the lockstep graph equals bit for bit); the node's outputs against ours replayed on the same
  recorded inputs (``sapleg replay``); the contract (joined the graph, lived to the end, stamps on its
  ticks, every tick answered, values finite and within the actuator's range) and in realtime the run's
  verdict;
- ``bag/`` (the recording), ``run/`` (the launch's run directory and logs), ``launch.log``, ``node.log``
  (what CMD printed), ``analysis/`` (``sapleg analyze`` of the bag), ``replay/``.

Exit 0: every judged row PASS; 1: a row FAIL; 2: bad input (unknown node or scenario, no CMD, a CMD that
cannot start, DIR not empty); 3: realtime did not hold, so the run's metrics are not judged (the
machine's timing, not the node: run it again in a quieter moment).
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import shutil
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sap_leg.core.conformance import (
    FAIL,
    NOT_JUDGED,
    PASS,
    ConformTolerances,
    OutputStamps,
    Row,
    metric_rows,
    output_rows,
    replay_rows,
    verdict_of,
)
from sap_leg.tools.graph.contract import start_line

__all__ = ["main", "load_tolerances"]

NODES = ("controller", "valve_loop", "coordinator")
"""The nodes a user's node can stand in for (the plant is the hardware)."""
STOP_WAIT_S = 15.0
"""Wall time (s) the node is given to end after SIGINT once the graph is done, before SIGKILL."""
_ACTUATED = {
    # output topic -> (its actuating field, the block and key of its limit, unit)
    "torque_command": ("torque", ("controller", "torque_limit_n_m"), "N m"),
    "valve_currents": ("current", ("valve_loop", "current_limit_a"), "A"),
}


class ConformError(Exception):
    """Bad input: exit 2 with this one line."""


def load_tolerances(path: Path | None = None) -> ConformTolerances:
    """``config/conform.yaml`` (or ``path``) as :class:`ConformTolerances`.

    Raises:
        ConfigError: a missing, unknown or out-of-range key, named.
    """
    from sap_leg.core.config.loading import config_dir, read_yaml_mapping
    from sap_leg.core.config.schema import block_from_mapping

    where = path or config_dir() / "conform.yaml"
    return block_from_mapping(ConformTolerances, read_yaml_mapping(where), str(where))


@dataclass
class _External:
    """The user's node: its process, when it started and when it ended (monotonic s)."""

    proc: subprocess.Popen[bytes]
    started: float
    ended: float | None = None
    stopped_by_us: bool = False
    watcher: threading.Thread = field(init=False)

    def __post_init__(self) -> None:
        def watch() -> None:
            code = self.proc.wait()
            self.ended = time.monotonic()
            if not self.stopped_by_us:  # told at once, as launch_graph.sh tells the death of a node of ours
                print(f"sapleg conform: your node (pid {self.proc.pid}) died: {_describe(code)}", file=sys.stderr)

        self.watcher = threading.Thread(target=watch, daemon=True)
        self.watcher.start()


def _parser(prog: str | None) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog=prog, description=__doc__.split("\n\n")[0])
    parser.add_argument("--node", required=True, help=f"the node yours stands in for: {', '.join(NODES)}")
    parser.add_argument("--scenario", default="stage12", help="the scenario (config/scenarios/; default stage12)")
    parser.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep")
    parser.add_argument("--duration", type=float, default=8.0, help="graph time to run (s, default 8)")
    parser.add_argument("--out", help="report directory (default out/conform/NODE-SCENARIO-MODE)")
    parser.add_argument(
        "--params-file",
        action="append",
        default=[],
        help="a ROS 2 params file for the graph's nodes, as launch_graph.sh takes it (repeatable)",
    )
    parser.add_argument("command", nargs=argparse.REMAINDER, help="-- then your node's command")
    return parser


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    """Run, judge, write the report; print its rows and the overall result."""
    who = prog or "sapleg conform"
    args = _parser(prog).parse_args(argv)
    try:
        plan = _checked(args)
    except ConformError as exc:
        print(f"{who}: error: {exc}", file=sys.stderr)
        return 2
    scenario, tol, command, out = plan
    print(f"{who}: {args.node} of '{scenario.name}' in {args.mode}, {args.duration:g} s, by: {shlex.join(command)}")
    try:
        launch, external, lines = _run(args, command, out)
    except ConformError as exc:
        print(f"{who}: error: {exc}", file=sys.stderr)
        return 2
    rows, held, reasons = _judge(args, scenario, tol, out, launch, external, lines)
    overall = verdict_of(rows)
    not_held = args.mode == "realtime" and held is not True and overall == PASS
    _write(out, args, scenario, command, rows, overall, held, reasons, not_held)
    for line in _table(rows):
        print(line)
    if not_held:
        print(f"{who}: NOT JUDGED: realtime did not hold ({'; '.join(reasons)}); report: {out}/report.md")
        return 3
    print(f"{who}: {overall}" + (f": {', '.join(r.what for r in rows if r.result == FAIL)}" if overall == FAIL else ""))
    print(f"{who}: report: {out}/report.md")
    return 0 if overall == PASS else 1


def _checked(args: argparse.Namespace) -> tuple[Any, ConformTolerances, list[str], Path]:
    """The scenario, the tolerances, the node's command and the report directory, or ConformError."""
    from sap_leg.core.config import ConfigError, load_scenario

    if args.node not in NODES:
        raise ConformError(f"--node {args.node}: expected one of {', '.join(NODES)} (the plant is the hardware)")
    command = list(args.command)
    if command[:1] == ["--"]:
        command = command[1:]
    if not command:
        raise ConformError("no command: give your node's command after --, e.g. -- python my_controller.py")
    if shutil.which(command[0]) is None:
        raise ConformError(f"{command[0]}: not an executable file nor a command on PATH")
    for extra in args.params_file:
        if not Path(extra).is_file():
            raise ConformError(f"--params-file {extra}: file not found")
    if not 0.1 <= args.duration <= 600.0:
        raise ConformError(f"--duration {args.duration:g}: expected a graph time in [0.1, 600] s")
    try:
        scenario = load_scenario(args.scenario)
        tol = load_tolerances()
    except ConfigError as exc:
        raise ConformError(str(exc)) from None
    if scenario.faults:
        raise ConformError(
            f"scenario '{scenario.name}' stops blocks in process (faults): conform runs nominal scenarios"
        )
    out = Path(args.out or f"out/conform/{args.node}-{scenario.name}-{args.mode}")
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise ConformError(f"--out {out}: exists and is not empty (a report of its own): give another directory")
    out.mkdir(parents=True, exist_ok=True)
    return scenario, tol, command, out


def _run(
    args: argparse.Namespace, command: list[str], out: Path
) -> tuple[subprocess.CompletedProcess[str], _External | None, list[str]]:
    """The launch with ``--external``, the user's node started when the launch prints its line; both ended."""
    from sap_leg.resources import checkout_root

    launch_cmd = [
        "bash",
        str(checkout_root() / "scripts" / "launch_graph.sh"),
        *("--scenario", args.scenario, "--mode", args.mode, "--duration", f"{args.duration:g}"),
        *("--run-dir", str(out / "run"), "--record", str(out / "bag"), "--external", args.node),
        *(arg for extra in args.params_file for arg in ("--params-file", str(Path(extra).resolve()))),
    ]
    lines: list[str] = []
    launch = subprocess.Popen(
        launch_cmd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        preexec_fn=_default_sigint,
    )
    assert launch.stdout is not None and launch.stderr is not None
    stderr: list[str] = []
    drain = threading.Thread(target=lambda: stderr.extend(launch.stderr), daemon=True)  # type: ignore[arg-type]
    drain.start()
    external: _External | None = None
    try:
        for line in launch.stdout:
            lines.append(line)
            start = start_line(line)
            if start and external is None:
                log = (out / "node.log").open("wb")
                try:
                    proc = subprocess.Popen(
                        [*command, *start[1]],
                        env={**os.environ, **start[0]},  # the graph's discovery, as the launch gives its nodes
                        stdout=log,
                        stderr=subprocess.STDOUT,
                        start_new_session=True,
                        preexec_fn=_default_sigint,
                    )
                except OSError as exc:
                    raise ConformError(f"{command[0]}: cannot start: {exc.strerror}") from None
                finally:
                    log.close()
                external = _External(proc, time.monotonic())
        launch.wait()
    except BaseException:
        os.killpg(launch.pid, signal.SIGINT)
        launch.wait()
        raise
    finally:
        if external is not None:
            _stop(external)
        drain.join()
    (out / "launch.log").write_text("".join(lines) + "".join(stderr), encoding="utf-8")
    return subprocess.CompletedProcess(launch_cmd, launch.returncode, "".join(lines), "".join(stderr)), external, lines


def _default_sigint() -> None:
    """SIGINT back to its default in a child: started from a script in the background (``cmd &``), this
    process has SIGINT ignored, and its children would inherit that and never stop on Ctrl-C."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _stop(external: _External) -> None:
    """SIGINT to the node's process group if it still runs, SIGKILL after STOP_WAIT_S (Fast DDS 2.14's
    teardown may hang: eProsima/Fast-DDS#6502)."""
    if external.proc.poll() is None:
        external.stopped_by_us = True
        os.killpg(external.proc.pid, signal.SIGINT)
        try:
            external.proc.wait(timeout=STOP_WAIT_S)
        except subprocess.TimeoutExpired:
            os.killpg(external.proc.pid, signal.SIGKILL)
            external.proc.wait()
    external.watcher.join()


def _describe(code: int) -> str:
    if code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit code {code}"


def _judge(
    args: argparse.Namespace,
    scenario: Any,
    tol: ConformTolerances,
    out: Path,
    launch: subprocess.CompletedProcess[str],
    external: _External | None,
    lines: list[str],
) -> tuple[list[Row], bool | None, list[str]]:
    """Every row of the report; the realtime verdict (None in lockstep) and its reasons."""
    rows: list[Row] = []
    connected = any(line.startswith("graph connected") for line in lines)
    said = [line for line in launch.stderr.splitlines() if line.startswith("launch_graph.sh:")]
    joined_why = "; ".join(said) if not connected else ""
    rows.append(
        Row(
            "joined the graph",
            "yes" if connected else "no",
            "yes",
            "within graph.connect_timeout_s",
            PASS if connected else FAIL,
            joined_why if external is not None else f"the launch never asked for it: {joined_why}",
        )
    )
    if external is not None and not external.stopped_by_us:
        code = external.proc.returncode
        lived = external.ended - external.started if external.ended is not None else float("nan")
        rows.append(
            Row(
                "lived to the end of the run",
                f"died {lived:.2f} s after its start: {_describe(code)}",
                "alive",
                "alive until the graph stops it",
                FAIL,
                f"{args.node} (pid {external.proc.pid}) died: {_describe(code)}; log: {out}/node.log"
                + (f"; the graph: {said[0]}" if said else ""),
            )
        )
    elif external is not None:
        rows.append(Row("lived to the end of the run", "alive", "alive", "alive until the graph stops it", PASS))
    if not connected:
        return rows, None, []
    ran_to_end = launch.returncode in (0, 3)
    if not ran_to_end:
        # the launch's account: "NAME (pid P) died: ..." and the log's last lines below it
        account = [t for t in map(str.strip, launch.stderr.splitlines()) if t.startswith(("launch_graph.sh:", "["))]
        rows.append(
            Row(
                "the graph ran to its end", f"launch exit {launch.returncode}", "exit 0", "-", FAIL, " / ".join(account)
            )
        )
    mine, held, reasons = _analysis(out, rows) if ran_to_end else (None, None, [])
    rows += _output_rows(args, scenario, out, held)
    if mine is not None:
        from sap_leg.core.metrics import scenario_metrics
        from sap_leg.core.reference_run import simulate

        duration = float(mine["duration_s"])
        ran = simulate(scenario=scenario, duration_s=duration)
        ours = scenario_metrics(ran.trace, scenario, duration_s=duration, wall_s=ran.wall_s)
        (out / "ours_metrics.json").write_text(json.dumps(ours, indent=2, default=float) + "\n", encoding="utf-8")
        rows += metric_rows(mine, ours, tol, args.mode, held)
    rows += _replay_rows(args, scenario, tol, out)
    if args.mode == "realtime":
        rows.append(
            Row(
                "realtime held",
                "true" if held else "false",
                "true",
                "config/realtime.yaml",
                PASS if held else NOT_JUDGED,
                "; ".join(reasons),
            )
        )
    return rows, held, reasons


def _analysis(out: Path, rows: list[Row]) -> tuple[dict[str, Any] | None, bool | None, list[str]]:
    """``sapleg analyze`` of the bag: its metrics (with the realtime verdict from the bag alone)."""
    done = subprocess.run(
        [sys.executable, "-m", "sap_leg.tools.cli", "analyze", str(out / "bag"), "--out", str(out / "analysis")],
        capture_output=True,
        text=True,
    )
    if done.returncode != 0:
        rows.append(
            Row(
                "the recording analysed",
                "no",
                "yes",
                "-",
                FAIL,
                (done.stderr.strip().splitlines() or [f"exit {done.returncode}"])[-1],
            )
        )
        return None, None, []
    mine = json.loads((out / "analysis" / "metrics.json").read_text(encoding="utf-8"))
    verdict = mine.get("realtime", {})
    return mine, verdict.get("realtime_held"), list(verdict.get("reasons", []))


def _output_rows(args: argparse.Namespace, scenario: Any, out: Path, held: bool | None) -> list[Row]:
    """The contract checks of the node's outputs, from the recording: each message's stamp and values by
    the graph's own layout (sap_leg.nodes.wire, as the nodes and ``replay`` read them)."""
    from sap_leg.core.realtime import judged_ticks
    from sap_leg.core.schedule import Schedule
    from sap_leg.core.wiring import LEG_GRAPH, viewer_period_ticks
    from sap_leg.nodes import wire
    from sap_leg.tools.bag.trace import open_bag

    schedule = Schedule.from_params(scenario.schedule)
    tick_ns = int(round(schedule.tick_s * 1e9))
    viewer = viewer_period_ticks(scenario.graph.tf_period_s, schedule.tick_s)
    topics = {LEG_GRAPH.full_name(t): t for t in LEG_GRAPH.published_by(args.node)}
    sample = LEG_GRAPH.full_name("joint_states")
    found: dict[str, tuple[list[int], list[tuple[Any, ...] | None]]] = {t: ([], []) for t in topics.values()}
    last_sample = -1
    reader = open_bag(out / "bag")
    try:
        conns = [c for c in reader.connections if c.topic in topics or c.topic == sample]
        types = {c.topic: c.msgtype for c in conns}
        for conn, _, raw in reader.messages(connections=conns):
            if conn.topic == sample:
                last_sample = max(last_sample, wire.stamp_ns(raw) // tick_ns)
                continue
            name = topics[conn.topic]
            wanted = LEG_GRAPH.topic(name).type_name  # another type has other fields: no values of it (NaN)
            found[name][0].append(wire.stamp_ns(raw))
            found[name][1].append(wire.LAYOUTS[wanted].decode(raw) if conn.msgtype == wanted else None)
    finally:
        reader.close()
    rows: list[Row] = []
    outputs = []
    for full, name in topics.items():
        spec = LEG_GRAPH.topic(name)
        if full in types and types[full] != spec.type_name:
            rows.append(Row(f"{name}: type", types[full], spec.type_name, "the wiring table's", FAIL))
        limit, unit, field = None, "", None
        if name in _ACTUATED:
            field, (block, key), unit = _ACTUATED[name]
            limit = float(np.max(getattr(scenario.block(block), key)))
        stamps, decoded = found[name]
        outputs.append(
            OutputStamps(
                name,
                spec.period_ticks(schedule.control_period_ticks, viewer) or 1,
                np.array(stamps, dtype=np.int64),
                _values(wire.LAYOUTS[spec.type_name].names, decoded, field),
                limit,
                unit,
            )
        )
    first, last = judged_ticks(scenario.realtime, schedule.tick_s, last_sample + 1)
    rows += output_rows(
        outputs,
        tick_ns,
        last_sample,
        args.mode,
        scenario.realtime.missed_share_max,
        (first, (last or first + 1) - 1),
        held,
    )
    return rows


def _values(names: tuple[str, ...], decoded: list[tuple[Any, ...] | None], field: str | None) -> np.ndarray:
    """A row of each message's numbers: its actuating ``field`` (torque0, torque1 ...) when given, else every
    number but the stamp and the flags; a message of another type a row of NaN (not finite: out of range)."""
    wanted = [i for i, n in enumerate(names) if (n.startswith(field) if field else n not in ("sec", "nanosec"))]
    rows = []
    for values in decoded:
        if values is None:
            rows.append([float("nan")] * len(wanted))
        else:
            rows.append([float(values[i]) for i in wanted if not isinstance(values[i], bool)])
    return np.array(rows, dtype=np.float64).reshape(len(rows), -1 if rows else 0)


def _replay_rows(args: argparse.Namespace, scenario: Any, tol: ConformTolerances, out: Path) -> list[Row]:
    """Our node replayed on the recording's inputs (``sapleg replay``), its outputs against the node's."""
    from sap_leg.core.wiring import LEG_GRAPH

    done = subprocess.run(
        [sys.executable, "-m", "sap_leg.tools.cli", "replay", str(out / "bag"), "--node", args.node]
        + ["--scenario", scenario.name, "--out", str(out / "replay"), "--tolerance", repr(tol.replay_abs)],
        capture_output=True,
        text=True,
    )
    report_path = out / "replay" / "replay.json"
    if not report_path.is_file():
        return replay_rows(None, (), tol, (done.stderr.strip().splitlines() or ["replay did not run"])[-1])
    report = json.loads(report_path.read_text(encoding="utf-8"))
    judged = [t for t in LEG_GRAPH.published_by(args.node) if LEG_GRAPH.topic(t).subscribers]
    return replay_rows(report, judged, tol)


def _table(rows: list[Row]) -> list[str]:
    from tabulate import tabulate

    body = [(r.what, r.mine, r.ours, r.tolerance, r.result, r.detail) for r in rows]
    return tabulate(body, headers=("check", "yours", "ours", "tolerance", "result", "detail")).splitlines()


def _write(
    out: Path,
    args: argparse.Namespace,
    scenario: Any,
    command: list[str],
    rows: list[Row],
    overall: str,
    held: bool | None,
    reasons: list[str],
    not_held: bool,
) -> None:
    from tabulate import tabulate

    result = "NOT JUDGED (realtime did not hold)" if not_held else overall
    data = {
        "node": args.node,
        "scenario": scenario.name,
        "mode": args.mode,
        "duration_s": args.duration,
        "command": command,
        "result": result,
        "realtime": {"realtime_held": held, "reasons": reasons} if args.mode == "realtime" else None,
        "rows": [r.as_dict() for r in rows],
    }
    (out / "report.json").write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")
    body = [(r.what, r.mine, r.ours, r.tolerance, r.result, r.detail) for r in rows]
    text = [
        f"# {args.node} of '{scenario.name}', {args.mode}, {args.duration:g} s: {result}",
        "",
        f"Your node: `{shlex.join(command)}`. Ours: the reference run of the same scenario (the lockstep graph",
        "equals it bit for bit); its outputs replayed on your run's recorded inputs (`sapleg replay`).",
        "Tolerances: config/conform.yaml; realtime bounds: config/realtime.yaml.",
        "",
    ]
    if args.mode == "realtime":
        text += [f"Realtime held: {held}" + (f" ({'; '.join(reasons)})" if reasons else ""), ""]
    text += [tabulate(body, headers=("check", "yours", "ours", "tolerance", "result", "detail"), tablefmt="github"), ""]
    text += ["Files: bag/ (the recording), analysis/ (`sapleg analyze`), replay/, run/logs/, launch.log, node.log.", ""]
    (out / "report.md").write_text("\n".join(text), encoding="utf-8")


if __name__ == "__main__":
    sys.exit(main())
