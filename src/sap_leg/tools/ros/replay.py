"""``sapleg replay``: one node of the graph alone, fed the inputs a recording holds, tick by tick, its
outputs compared with the recorded ones field by field.

The node (controller, valve_loop or coordinator) runs as its own process (scripts/start_node.sh) in lockstep
mode with the scenario's parameters (the bag's, unless given; ``--set block.key=VALUE`` changes them), in a
namespace of its own (``/sapleg_replay_<pid>``, with its /clock and /diagnostics inside) so that a graph
running on the same domain neither hears it nor is heard. The replay process plays the node's upstream publishers
under their own names (``plant``, ``coordinator``, ``controller``: the node hears only the graph's own
publisher of each input, sap_leg.core.sources) and, as the lockstep plant does, waits for the node's
outputs of each tick before it sends the next tick's inputs: nothing depends on timing.

Live gain changes of the node in the recording (its /parameter_events, stamped with the tick each applied
from: sap_leg.nodes.base) are set on the replayed node, through its parameter services, before it is fed
that tick: the replay applies them at the same ticks as the graph did.

The node runs from the first tick the recording holds an output of it for (a lockstep graph's: tick 0; a
realtime controller's first run may be later) to the last sample. Per run tick it is sent exactly the
inputs the schedule names for it (sap_leg.core.schedule), the
recorded messages' own bytes. A recording that lacks one (a realtime run: lost or never published) gets
the freshest earlier message of that topic restamped to the tick, as a realtime node would have used the
freshest value held; those are counted per topic in ``replay.json``.

Writes ``DIR/replay.json`` (per output topic: messages expected (recorded in the replayed ticks),
replayed, matched (every field within the tolerance); per field: max |difference| and the first tick
where it exceeds the tolerance) and ``DIR/replay.png`` (recorded vs replayed outputs and their
difference), and what the node published as ``DIR/replayed_bag`` (rosbag2 MCAP, the recording's topic
names). ``agree`` is true when every recorded output of the replayed ticks is matched.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import struct
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sap_leg.core.schedule import BLOCKS
from sap_leg.tools.bag.trace import parameter_changes
from sap_leg.resources import checkout_root

__all__ = ["REPLAYABLE", "NodeFailure", "ReplayError", "ReplayResult", "feed_plan", "replay"]


REPLAYABLE = BLOCKS
"""The nodes a replay can run: the schedule's blocks (the plant runs on their outputs, not replayed)."""
START_TIMEOUT_S = 60.0
"""Wall time (s) the node may take to start and match the replay's endpoints."""
ANSWER_TIMEOUT_S = 30.0
"""Wall time (s) the node may take to answer one tick (it answers in well under a millisecond)."""
WAIT_SLICE_S = 0.2
"""Longest single wait for an output (s): how often the node's process is checked for life."""


class ReplayError(Exception):
    """Bad input (one line)."""


class NodeFailure(ReplayError):
    """The node did not start, answer or stay alive (one line)."""


@dataclass
class ReplayResult:
    """What the replay found (also written as replay.json)."""

    report: dict[str, Any]
    agree: bool
    out_dir: Path
    recorded: dict[str, dict[int, tuple[Any, ...]]] = field(default_factory=dict)
    replayed: dict[str, dict[int, tuple[Any, ...]]] = field(default_factory=dict)


def _read_bag(bag: Path, namespace: str, topics: list[str], tick_ns: int) -> dict[str, dict[int, bytes]]:
    """topic (relative) -> tick -> the first recorded message of that tick (bytes)."""
    from sap_leg.nodes import wire
    from sap_leg.tools.bag.trace import open_bag, read_error

    names = {f"{namespace.rstrip('/')}/{t}": t for t in topics}
    out: dict[str, dict[int, bytes]] = {t: {} for t in topics}
    try:
        with contextlib.closing(open_bag(bag, ReplayError)) as reader:  # opened already
            present = {c.topic for c in reader.connections}
            missing = [name for name in names if name not in present]
            if missing:
                raise ReplayError(
                    f"{bag}: the bag has no {', '.join(missing)}; the node's inputs and outputs must be recorded"
                )
            connections = [c for c in reader.connections if c.topic in names]
            for connection, _, raw in reader.messages(connections=connections):
                if len(raw) < 12 or raw[1] != 1:
                    raise ReplayError(
                        f"{bag}: {connection.topic}: a message that is not little-endian CDR with a header"
                    )
                out[names[connection.topic]].setdefault(wire.tick_of_bytes(raw, tick_ns), raw)
    except ReplayError:
        raise
    except Exception as exc:  # rosbags raises several reader errors for damaged files
        raise read_error(bag, exc, ReplayError) from None
    return out


def _restamped(data: bytes, tick: int, tick_ns: int) -> bytes:
    """``data`` (little-endian CDR, header first) with its stamp set to ``tick``'s graph time."""
    from sap_leg.nodes import wire

    sec, nanosec = wire.stamp_of(tick, tick_ns)
    return data[:4] + struct.pack("<iI", sec, nanosec) + data[12:]


def feed_plan(
    schedule: Any, node: str, run_ticks: list[int], recorded: dict[str, dict[int, bytes]], tick_ns: int
) -> tuple[list[tuple[int, list[tuple[str, bytes]]]], dict[str, int]]:
    """What to send the node before each of its run ticks: [(tick, [(topic, bytes), ...])], every input
    the schedule names for the tick (sap_leg.core.schedule), in its order, each (topic, tick) once (the
    ticks of a topic's needs only grow: a valve loop needs one torque command for several ticks); and
    the number of inputs the recording lacked per topic, sent as the freshest earlier message of their
    topic restamped (the first one, before any).

    Raises:
        ReplayError: a topic the node needs with no message at all in the recording.
    """
    last: dict[str, int] = {}
    held: dict[str, bytes] = {}
    substituted: dict[str, int] = {}
    plan = []
    for tick in run_ticks:
        messages = []
        for topic, needed in schedule.inputs(node, tick):
            if needed <= last.get(topic, -1):
                continue
            data = recorded[topic].get(needed)
            if data is None:
                base = held.get(topic) or _first(recorded[topic])
                if base is None:
                    raise ReplayError(f"the bag has no {topic} message at all: the {node} cannot run")
                data = _restamped(base, needed, tick_ns)
                substituted[topic] = substituted.get(topic, 0) + 1
            else:
                held[topic] = data
            messages.append((topic, data))
            last[topic] = needed
        plan.append((tick, messages))
    return plan, substituted


def _decoded(type_name: str, data: bytes) -> tuple[Any, ...]:
    from sap_leg.nodes import wire

    values = wire.LAYOUTS[type_name].decode(data)
    if values is None:
        raise ReplayError(f"a {type_name} message of a layout other than the graph's own")
    return values


def replay(
    bag: Path,
    node: str,
    scenario: Any,
    out_dir: Path,
    *,
    namespace: str = "/sap/leg",
    tolerance: float = 0.0,
    settings: list[str] | None = None,
    recorded_mode: str = "",
    progress: bool = True,
) -> ReplayResult:
    """Replay ``bag``'s inputs of ``node`` into the node run with ``scenario``; compare and report.

    Raises:
        ReplayError: a bag without the node's topics (NodeFailure: a node that did not start or answer).
    """
    from sap_leg.core.schedule import Schedule, sample_topic
    from sap_leg.core.wiring import signals_of
    from sap_leg.nodes.topics import TOPICS

    if node not in REPLAYABLE:
        raise ReplayError(f"unknown node '{node}'; expected one of {', '.join(REPLAYABLE)}")
    schedule = Schedule.from_params(scenario.schedule)
    tick_ns = int(round(schedule.tick_s * 1e9))
    specs = {s.name: s for s in TOPICS}
    outputs = list(signals_of(node))
    inputs = [s.name for s in TOPICS if node in s.subscribers]
    recorded = _read_bag(bag, namespace, inputs + outputs, tick_ns)
    sample = sample_topic(node)
    samples = sorted(recorded[sample])
    if not samples:
        raise ReplayError(f"{bag}: no {namespace.rstrip('/')}/{sample} message: nothing to replay")
    answered = [min(recorded[t]) for t in outputs if recorded[t]]
    if not answered:
        raise ReplayError(f"{bag}: the bag has no output of the {node} ({', '.join(outputs)}): nothing to compare with")
    run_ticks = [
        k for k in range(min(answered), samples[-1] + 1) if schedule.runs_at(node, k)
    ]  # from its first answer on
    plan, substituted = feed_plan(schedule, node, run_ticks, recorded, tick_ns)
    full = f"{namespace.rstrip('/')}/{node}"
    changes = [
        (tick, values) for tick, who, values in parameter_changes(bag, namespace, tick_ns, ReplayError) if who == full
    ]
    out_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="sapleg-replay-") as tmp:
        replayed, wall_s, log = _drive(
            node, scenario, Path(tmp), out_dir, tick_ns, inputs, outputs, specs, plan, progress, changes
        )
    report, agree, rec_values, rep_values = _compare(outputs, specs, recorded, replayed, run_ticks, tolerance)
    report = {
        "bag": str(bag),
        "node": node,
        "scenario": scenario.name,
        "recorded_mode": recorded_mode,
        "settings": list(settings or []),
        "tolerance": tolerance,
        "agree": agree,
        "ticks": {"first": run_ticks[0], "last": run_ticks[-1], "runs": len(run_ticks)},
        "substituted_inputs": substituted,
        "gain_changes": [{"tick": tick, "parameters": dict(values)} for tick, values in changes],
        "wall_s": round(wall_s, 3),
        "node_log": str(log),
        **report,
    }
    report["replayed_bag"] = str(
        _write_outputs(out_dir / "replayed_bag", namespace, outputs, specs, replayed, scenario.name, node)
    )
    (out_dir / "replay.json").write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
    _figure(out_dir / "replay.png", node, outputs, specs, rec_values, rep_values, schedule.tick_s, tolerance)
    return ReplayResult(report=report, agree=agree, out_dir=out_dir, recorded=rec_values, replayed=rep_values)


def _drive(
    node: str,
    scenario: Any,
    tmp: Path,
    out_dir: Path,
    tick_ns: int,
    inputs: list[str],
    outputs: list[str],
    specs: dict[str, Any],
    plan: list[tuple[int, list[tuple[str, bytes]]]],
    progress: bool,
    changes: list[tuple[int, list[tuple[str, Any]]]] | None = None,
) -> tuple[dict[str, dict[int, bytes]], float, Path]:
    """Start the node (scripts/start_node.sh), send it each tick's inputs of ``plan`` and wait for that
    tick's outputs; before the first tick at or after a change's, set the change on the node (its
    parameter services). Returns (outputs by topic and tick, wall time of the feeding, the node's log)."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from sap_leg.nodes.base import raw_sender
    from sap_leg.nodes.topics import qos_for
    from sap_leg.nodes.transport import TakeSubscriptions
    from sap_leg.tools.ros.params_files import write_params_files
    from sap_leg.tools.ros.topic import message_class

    namespace = f"/sapleg_replay_{os.getpid()}"  # outside /sap/leg: its /clock and /diagnostics are in it too
    write_params_files(scenario, tmp / "params", {"mode": "lockstep", "duration_s": 0.0, "expected_recorders": 0})
    log = out_dir / f"{node}.log"
    cmd = [
        "bash",
        str(checkout_root() / "scripts" / "start_node.sh"),
        node,
        "--namespace",
        namespace,
        "--params-dir",
        str(tmp / "params"),
    ]
    depth = scenario.graph.qos_depth
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    got: dict[str, dict[int, bytes]] = {t: {} for t in outputs}
    with log.open("w", encoding="utf-8") as log_file:
        proc = subprocess.Popen(cmd, stdout=log_file, stderr=subprocess.STDOUT, start_new_session=True)
        nodes: list[Any] = []
        io = None
        try:
            publishers: dict[str, Any] = {}
            for name in sorted({specs[t].publisher for t in inputs}):
                upstream = rclpy.create_node(name, namespace=namespace, start_parameter_services=False)
                nodes.append(upstream)
                for topic in inputs:
                    if specs[topic].publisher == name:
                        publishers[topic] = upstream.create_publisher(
                            message_class(specs[topic].type_name), topic, qos_for("lockstep", depth)
                        )
            observer = rclpy.create_node("sapleg_replay", namespace=namespace, start_parameter_services=False)
            nodes.append(observer)
            io = TakeSubscriptions(
                observer,
                {t: message_class(specs[t].type_name) for t in outputs},
                qos_for("lockstep", depth, reader=True),
            )
            resolved = {t: observer.resolve_topic_name(t) for t in outputs}
            deadline = time.monotonic() + START_TIMEOUT_S
            while not (
                all(p.get_subscription_count() > 0 for p in publishers.values())
                and all(observer.count_publishers(resolved[t]) > 0 for t in outputs)
            ):
                _alive(proc, log)
                if time.monotonic() > deadline:
                    raise NodeFailure(
                        f"the {node} node did not match the replay's endpoints within {START_TIMEOUT_S:g} s; log: {log}"
                    )
                io.wait(outputs, 0.05)
            send = {t: raw_sender(p) for t, p in publishers.items()}
            setter = _ParameterSetter(namespace, node, proc, log) if changes else None
            if setter is not None:
                nodes.append(setter.node)
            pending = list(changes or [])
            started = time.monotonic()
            shown = started
            for i, (tick, messages) in enumerate(plan):
                while pending and pending[0][0] <= tick:
                    assert setter is not None
                    setter.set(pending.pop(0)[1])
                for topic, data in messages:
                    send[topic](data)
                _await(io, got, outputs, tick, tick_ns, proc, log, node)
                now = time.monotonic()
                if progress and now - shown >= 1.0:
                    shown = now
                    print(f"[replay] tick {tick} ({i + 1}/{len(plan)} runs)", file=sys.stderr, flush=True)
            wall_s = time.monotonic() - started
        finally:
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
                try:
                    proc.wait(timeout=15)
                except subprocess.TimeoutExpired:
                    os.killpg(proc.pid, signal.SIGKILL)
                    proc.wait()
            if io is not None:
                io.destroy()
            for n in nodes:
                n.destroy_node()
            rclpy.try_shutdown()
    return got, wall_s, log


class _ParameterSetter:
    """Sets recorded live changes on the replayed node, through its parameter services."""

    def __init__(self, namespace: str, node: str, proc: subprocess.Popen[bytes], log: Path) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.parameter_client import AsyncParameterClient

        self.node = rclpy.create_node("sapleg_replay_params", namespace=namespace, start_parameter_services=False)
        self.target = f"{namespace}/{node}"
        self.client = AsyncParameterClient(self.node, self.target)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.proc, self.log = proc, log
        if not self.client.wait_for_services(timeout_sec=START_TIMEOUT_S):
            raise NodeFailure(f"the replayed node's parameter services did not appear; log: {self.log}")

    def set(self, values: list[tuple[str, Any]]) -> None:
        from sap_leg.tools.ros.param import parameter_msg

        future = self.client.set_parameters([parameter_msg(name, value) for name, value in values])
        self.executor.spin_until_future_complete(future, timeout_sec=ANSWER_TIMEOUT_S)
        _alive(self.proc, self.log)
        if not future.done():
            raise NodeFailure(f"the replayed node did not answer a parameter set within {ANSWER_TIMEOUT_S:g} s")
        refused = [r.reason for r in future.result().results if not r.successful]
        if refused:
            raise ReplayError(f"the replayed node refused a recorded change: {refused[0]}")


def _write_outputs(
    bag: Path,
    namespace: str,
    outputs: list[str],
    specs: dict[str, Any],
    replayed: dict[str, dict[int, bytes]],
    scenario: str,
    node: str,
) -> Path:
    """What the node published, as a rosbag2 MCAP bag under the recording's topic names (log time: the
    message's graph time), replacing an earlier one."""
    import shutil

    from rosbags.rosbag2 import StoragePlugin, Writer

    from sap_leg.nodes import wire
    from sap_leg.tools.bag.schemas import typestore

    if bag.exists():
        shutil.rmtree(bag)
    store = typestore()
    writer = Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    try:
        for key, value in (("scenario", scenario), ("mode", "replay"), ("namespace", namespace), ("node", node)):
            writer.set_custom_data(key, value)
        connections = {
            t: writer.add_connection(f"{namespace.rstrip('/')}/{t}", specs[t].type_name, typestore=store)
            for t in outputs
        }
        messages = sorted((wire.stamp_ns(data), t, data) for t in outputs for data in replayed[t].values())
        for stamp, topic, data in messages:
            writer.write(connections[topic], stamp, data)
    finally:
        writer.close()
    return bag


def _first(messages: dict[int, bytes]) -> bytes | None:
    return messages[min(messages)] if messages else None


def _alive(proc: subprocess.Popen[bytes], log: Path) -> None:
    if proc.poll() is not None:
        tail = log.read_text(encoding="utf-8", errors="replace").strip().splitlines()[-1:] if log.is_file() else []
        raise NodeFailure(f"the node exited with status {proc.returncode}{': ' + tail[0] if tail else ''}; log: {log}")


def _await(
    io: Any,
    got: dict[str, dict[int, bytes]],
    outputs: list[str],
    tick: int,
    tick_ns: int,
    proc: subprocess.Popen[bytes],
    log: Path,
    node: str,
) -> None:
    """Take the node's outputs until every output topic has tick ``tick``'s."""
    from sap_leg.nodes import wire

    deadline = time.monotonic() + ANSWER_TIMEOUT_S
    while True:
        missing = [t for t in outputs if tick not in got[t]]
        if not missing:
            return
        io.wait(missing, WAIT_SLICE_S)
        for topic, data, _, _ in io.drain():
            got[topic].setdefault(wire.tick_of_bytes(data, tick_ns), data)
        if any(tick not in got[t] for t in outputs):
            _alive(proc, log)
            if time.monotonic() > deadline:
                raise NodeFailure(
                    f"the {node} node did not answer tick {tick} within {ANSWER_TIMEOUT_S:g} s; log: {log}"
                )


def _compare(
    outputs: list[str],
    specs: dict[str, Any],
    recorded: dict[str, dict[int, bytes]],
    replayed: dict[str, dict[int, bytes]],
    run_ticks: list[int],
    tolerance: float,
) -> tuple[dict[str, Any], bool, dict[str, dict[int, tuple[Any, ...]]], dict[str, dict[int, tuple[Any, ...]]]]:
    """Per output topic and field: messages expected / replayed / matched, max |difference|, first
    tick beyond the tolerance."""
    from sap_leg.nodes import wire

    ticks = set(run_ticks)
    topics: dict[str, Any] = {}
    agree = True
    rec_values: dict[str, dict[int, tuple[Any, ...]]] = {}
    rep_values: dict[str, dict[int, tuple[Any, ...]]] = {}
    for topic in outputs:
        type_name = specs[topic].type_name
        names = wire.LAYOUTS[type_name].names
        rec = {k: _decoded(type_name, d) for k, d in recorded[topic].items() if k in ticks}
        rep = {k: _decoded(type_name, d) for k, d in replayed[topic].items()}
        rec_values[topic], rep_values[topic] = rec, rep
        common = sorted(set(rec) & set(rep))
        fields: dict[str, Any] = {}
        bad_ticks: set[int] = set()
        for j, name in enumerate(names):
            diffs = np.array([abs(float(rep[k][j]) - float(rec[k][j])) for k in common], dtype=np.float64)
            over = np.flatnonzero(~(diffs <= tolerance)) if diffs.size else np.array([], dtype=np.int64)
            bad_ticks.update(common[i] for i in over)
            fields[name] = {
                "max_abs_diff": float(diffs.max()) if diffs.size else None,
                "first_differing_tick": int(common[over[0]]) if over.size else None,
            }
        matched = len(common) - len(bad_ticks)
        not_replayed = sorted(set(rec) - set(rep))
        topics[topic] = {
            "expected": len(rec),
            "replayed": len(rep),
            "matched": matched,
            "first_missing_tick": not_replayed[0] if not_replayed else None,
            "fields": fields,
        }
        agree = agree and matched == len(rec)
    return {"topics": topics}, agree, rec_values, rep_values


def _figure(
    path: Path,
    node: str,
    outputs: list[str],
    specs: dict[str, Any],
    rec: dict[str, dict[int, tuple[Any, ...]]],
    rep: dict[str, dict[int, tuple[Any, ...]]],
    tick_s: float,
    tolerance: float,
) -> None:
    """Recorded (solid) vs replayed (dashed) values of every output field but the stamp, and |difference|."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from sap_leg.nodes import wire

    rows = [
        (topic, j, name)
        for topic in outputs
        for j, name in enumerate(wire.LAYOUTS[specs[topic].type_name].names)
        if name not in ("sec", "nanosec")
    ]
    fig, axes = plt.subplots(len(rows), 2, figsize=(12, 1.9 * len(rows)), sharex=True, squeeze=False)
    for row, (topic, j, name) in enumerate(rows):
        r_ticks = sorted(rec[topic])
        p_ticks = sorted(rep[topic])
        ax, dx = axes[row]
        ax.plot(np.array(r_ticks) * tick_s, [float(rec[topic][k][j]) for k in r_ticks], lw=1.2, label="recorded")
        ax.plot(np.array(p_ticks) * tick_s, [float(rep[topic][k][j]) for k in p_ticks], "--", lw=1.0, label="replayed")
        ax.set_ylabel(f"{topic}\n{name}", fontsize=8)
        common = sorted(set(r_ticks) & set(p_ticks))
        diff = np.array([abs(float(rep[topic][k][j]) - float(rec[topic][k][j])) for k in common])
        dx.plot(np.array(common) * tick_s, diff, lw=1.0, color="C3")
        dx.set_ylabel("|replayed - recorded|", fontsize=8)
        if tolerance > 0:
            dx.axhline(tolerance, color="k", lw=0.6, ls=":")
        if row == 0:
            ax.legend(fontsize=8, loc="upper right")
    for ax in axes[-1]:
        ax.set_xlabel("graph time (s)")
    fig.suptitle(f"replay of the {node}: recorded vs replayed outputs")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
