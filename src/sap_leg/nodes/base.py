"""What every leg node shares: parameters, input checks, /diagnostics, the data thread, a clean exit.

Each node has two threads. Its data thread (the process's main thread, :meth:`LegNode.run_loop`) does the
1 kHz work: it waits on the node's raw data subscriptions (sap_leg.nodes.transport), takes every pending
message as bytes, decodes it (sap_leg.nodes.wire), checks it (sap_leg.core.validation), and runs the
block's ticks that are due; it publishes bytes. An EventsExecutor in a second thread serves the node's
parameter services and its 1 Hz /diagnostics timer. The same data path runs in both modes: the plant
paces it (lockstep: on the valve currents; realtime: on its wall-clock deadlines) and the other nodes run
on their inputs (:class:`SampleDrivenNode`, sap_leg.core.block_runner).

Every message received is judged by its sender first: only the graph's own publisher of each input is
heard (sap_leg.core.sources; others are dropped, counted and reported at ERROR while they publish). Then
it is checked: a rejected one is counted in /diagnostics and never stored, so it cannot reach an output. In realtime mode a watchdog (sap_leg.core.watchdog) puts the node in its
safe state while an input is older than its timeout.
"""

from __future__ import annotations

import json
import math
import os
import sys
import threading
import time
from collections.abc import Callable
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.serialization import deserialize_message

from sap_leg.core.block_runner import BlockRunner, Due
from sap_leg.core.config import ConfigError, GraphParams, SafetyParams, ScheduleParams
from sap_leg.core.schedule import Schedule
from sap_leg.core.signals import SensorSample
from sap_leg.core.sources import SourceFilter
from sap_leg.core.stamps import SampleClock
from sap_leg.core.stats import LoopStats
from sap_leg.core.validation import values_checks
from sap_leg.core.watchdog import Watchdog
from sap_leg.nodes import wire
from sap_leg.nodes.conversions import flat_values, message_problem
from sap_leg.nodes.params import declare_blocks, params_source
from sap_leg.core.wiring import inputs_of, watched_of
from sap_leg.nodes.topics import TOPICS, message_class, qos_for
from sap_leg.nodes.transport import TakeSubscriptions, raw_sender

__all__ = [
    "IDLE_WAIT_S",
    "UNKNOWN_NODE",
    "LegNode",
    "SampleDrivenNode",
    "raw_sender",
    "resting_sample",
    "run_node",
    "run_nodes",
]

IDLE_WAIT_S = 0.1
"""Longest wait of the data thread for a message (s): how soon it notices a stop with nothing arriving."""
OWNER_SILENT_REALTIME_S = 0.1
"""Realtime: an input's publisher not heard from for this long (s; ten times the inputs' 10 ms watchdog
timeout) may be replaced by a new writer of its node name. A restarted node sends its first message
0.5 s or more after the old one died, and now joins the graph 40-70 ms after its endpoints exist: with
1 s the valve loop ignored a restarted controller for up to a second while its law wound up beyond the
100 N m bound (a fresh-clone suite: the leg limp for the rest of the run). A name thief beside a live
owner (which publishes every 1-3 ms) would need it silent for 0.1 s."""
PRIME_PERIOD_S = 0.02
"""How often a node looks for its inputs' publishers in the graph until it knows each one (s)."""
SWITCH_INTERVAL_S = 5.0e-4
"""The interpreter's thread switch interval here (s, Python's default 5 ms): a /diagnostics callback
holding the GIL cannot keep the data thread from a message for longer."""


class LegNode(Node):
    """Base of the four nodes.

    Args:
        name: node name (the namespace comes from ``--ros-args -r __ns:=...``).
        block_classes: the node's own parameter dataclasses (schedule, graph and safety are added).
        period_ticks: ticks between two runs of the node's block (1, or h in ticks).
        inputs: the node's data topics (relative name -> message class), taken by the data thread.
        watched: realtime inputs -> name of their timeout in the safety block (the watchdog's inputs).
        cli_args: the node's own ROS arguments (``--ros-args --params-file F``) when several nodes share a
            process (sap_leg.nodes.composed); None: the process's.
    """

    def __init__(
        self, name: str, block_classes: list[type[Any]], period_ticks: int | None, cli_args: list[str] | None = None
    ) -> None:
        """Node ``name`` of the wiring table (sap_leg.core.wiring): its inputs and watchdogs come from there."""
        super().__init__(name, cli_args=cli_args)
        inputs = {topic: message_class(topic) for topic in inputs_of(name)}
        watched = watched_of(name)
        self._created = time.monotonic()
        self.clock_s: Callable[[], float] = time.monotonic
        """Monotonic clock (s) of the watchdogs and statistics (a test may replace it)."""
        blocks = declare_blocks(self, [*block_classes, ScheduleParams, GraphParams, SafetyParams], cli_args)
        self.blocks = blocks[:-3]
        schedule_params, self.graph, self.safety = blocks[-3], blocks[-2], blocks[-1]
        self.schedule = Schedule.from_params(schedule_params)
        self.tick_ns = int(round(self.schedule.tick_s * 1e9))
        self.lockstep = self.graph.mode == "lockstep"
        self.qos = qos_for(self.graph.mode, self.graph.qos_depth)
        self.watchdog_timeouts = {topic: getattr(self.safety, key) for topic, key in watched.items()}
        self.rejected_by_topic: dict[str, int] = {}
        self.last_rejection = ""
        self.output_faults = 0
        self.stats = LoopStats(period_s=(period_ticks or 1) * self.schedule.tick_s)
        self.graph_tick = 0
        """The newest tick the node has handled (its diagnostics are stamped with its graph time)."""
        self.exit_code: int | None = None
        self.exit_message = ""
        self.fault = ""
        """A fault that ends the run (reported as ERROR until the node exits)."""
        self.status_message = "starting"
        self._in_safe_state = False
        self._shut_down = False
        self.defer_tool_outputs = False
        """Hold the outputs only tools read until :meth:`flush_tool_outputs` (sap_leg.nodes.composed sends
        them after the whole control chain of a tick); False: they go out at once."""
        self._tool_outputs: list[tuple[Any, bytes]] = []
        self.context.on_shutdown(self._on_shutdown)
        self._layouts = {topic: wire.LAYOUTS[_type_name(cls)] for topic, cls in inputs.items()}
        checks = values_checks(self.safety)
        self._checks = {topic: checks[topic] for topic in inputs}
        self._classes = dict(inputs)
        self.io = TakeSubscriptions(self, inputs, qos_for(self.graph.mode, self.graph.qos_depth, reader=True))
        self._resolved = {topic: self.resolve_topic_name(topic) for topic in inputs}
        publisher = {spec.name: spec.publisher for spec in TOPICS}
        self.sources = SourceFilter(
            {topic: _full_name(self.get_namespace(), publisher[topic]) for topic in inputs},
            self._writers,
            hold=self.lockstep,
            owner_silent_s=1.0 if self.lockstep else OWNER_SILENT_REALTIME_S,
        )
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self._last_diag = (time.monotonic(), 0, 0)
        self.create_timer(self.graph.diagnostics_period_s, self._publish_diagnostics, clock=self.steady)
        _warm_up_statistics()
        # rclpy's logger finds its caller with inspect, which reads the source files of the stack the first
        # time: 43 ms here, holding the GIL. Log once now, not first in a safe-state transition at 1 kHz.
        self.get_logger().info(f"parameters loaded; {self.graph.mode} mode")

    # --- inputs --------------------------------------------------------------------------------
    def take_inputs(self) -> list[tuple[str, bytes, float, bytes]]:
        """Every pending message of the graph's own publishers (topic, bytes, arrival s, gid), in order."""
        return self.sources.sort(self.io.drain(), self.clock_s())

    def _writers(self, topic: str) -> list[tuple[bytes, str | None]]:
        """The writers the graph lists on ``topic``: (gid, node's full name; None while unknown)."""
        return [
            (
                bytes(info.endpoint_gid),
                None if info.node_name == UNKNOWN_NODE else _full_name(info.node_namespace, info.node_name),
            )
            for info in self.get_publishers_info_by_topic(self._resolved[topic])
        ]

    def accept(self, topic: str, data: bytes) -> tuple[Any, ...] | None:
        """Decode and check a received message; its values, or None (counted and remembered) when it
        must not be used. A message of a layout other than the graph's own is deserialized by rclpy."""
        values = self._layouts[topic].decode(data)
        if values is not None:
            problem = self._checks[topic](values)
        else:
            try:
                msg = deserialize_message(data, self._classes[topic])
            except Exception as exc:  # noqa: BLE001 - whatever rclpy raises for bytes it cannot read
                problem = f"cannot be deserialized: {exc}"
            else:
                problem = message_problem(topic, msg, self.safety)
                if problem is None:
                    values = flat_values(topic, msg)
        if problem is None:
            return values
        self.reject(topic, problem)
        return None

    def reject(self, topic: str, problem: str) -> None:
        """Count a message of ``topic`` that must not be used, and remember why."""
        self.stats.rejected_messages += 1
        self.rejected_by_topic[topic] = self.rejected_by_topic.get(topic, 0) + 1
        self.last_rejection = f"{topic}: {problem}"

    def tick_of(self, values: tuple[Any, ...]) -> int:
        """The tick of decoded values (their stamp, nearest tick)."""
        return wire.tick_of_ns(values[0] * 1_000_000_000 + values[1], self.tick_ns)

    def publish_for_tools(self, send: Callable[[bytes], None], data: bytes) -> None:
        """Send (``send``: a :func:`raw_sender`) an output no block of the graph consumes (estimates,
        ground truth): at once, or after the tick's control chain when :attr:`defer_tool_outputs`."""
        if self.defer_tool_outputs:
            self._tool_outputs.append((send, data))
        else:
            send(data)

    def flush_tool_outputs(self) -> None:
        """Send the held outputs for the tools."""
        held, self._tool_outputs = self._tool_outputs, []
        for send, data in held:
            send(data)

    def finite_or_zero(self, values: list[float]) -> list[float]:
        """An output about to be published: itself if finite, else zeros (counted as an output fault)."""
        if all(math.isfinite(v) for v in values):
            return values
        self.output_faults += 1
        return [0.0] * len(values)

    # --- the safe state ------------------------------------------------------------------------
    def note_stale(self, stale: dict[str, float]) -> bool:
        """Count a period with a stale input and log the moves into and out of the safe state;
        True when the node has just entered it."""
        entered = False
        if stale:
            self.stats.stale_inputs += 1
            if not self._in_safe_state:
                self.get_logger().error(f"stale input: {self.watchdog_state()[1]}; safe state: {self.safe_state()}")
                entered = True
        elif self._in_safe_state:
            self.get_logger().info("inputs fresh again: resuming")
        self._in_safe_state = bool(stale)
        return entered

    def safe_state(self) -> str:
        """What the node does while an input is stale (for logs and /diagnostics)."""
        raise NotImplementedError

    def watchdog_state(self) -> tuple[dict[str, float], str]:
        """The stale inputs of the last check and their description."""
        raise NotImplementedError

    # --- the data thread -----------------------------------------------------------------------
    def run_loop(self) -> None:
        """The data thread: runs until the node finishes or rclpy shuts down."""
        raise NotImplementedError

    def running(self) -> bool:
        """Should the data thread go on? (Not after the node finished or rclpy shut down.)"""
        return self.exit_code is None and not self._shut_down

    def request_stop(self) -> None:
        """Make the data thread stop (SIGINT/SIGTERM, rclpy shut down); it notices within its wait."""
        self._shut_down = True

    def _on_shutdown(self) -> None:
        self.request_stop()

    # --- lifecycle -----------------------------------------------------------------------------
    def finish(self, code: int, message: str = "") -> None:
        """Stop the data thread; the process exits with ``code`` after flushing publishers."""
        if self.exit_code is None:
            self.exit_code = code
            self.exit_message = message

    def flush(self, timeout_s: float = 2.0) -> None:
        """Wait (bounded) until every reliable subscriber acknowledged what we published."""
        from rclpy.duration import Duration

        deadline = time.monotonic() + timeout_s
        for pub in list(self.publishers):
            left = deadline - time.monotonic()
            if left <= 0:
                break
            pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9)))

    def summary_line(self) -> str:
        """One line for launch_graph's summary: JSON of the node's loop statistics."""
        s: dict[str, Any] = dict(self.stats.summary())
        s["cpu_s"] = time.process_time()
        s["output_faults"] = self.output_faults
        s["alive_s"] = time.monotonic() - self._created
        s["intruder_messages"] = self.sources.dropped
        s["unnamed_messages"] = self.sources.unnamed
        s["provisional_messages"] = self.sources.provisional
        s["intruders"] = [
            {"topic": i.topic, "publisher": i.name, "dropped": i.count} for i in self.sources.intrusions.values()
        ]
        s.update(self.extra_summary())
        return f"summary {self.get_name()} " + json.dumps(
            {k: (None if isinstance(v, float) and v != v else v) for k, v in s.items()}
        )

    def extra_summary(self) -> dict[str, Any]:
        """Node-specific additions to the summary."""
        return {}

    def destroy_node(self) -> None:
        self.io.destroy()
        super().destroy_node()

    # --- /diagnostics ----------------------------------------------------------------------------
    def diagnostic_state(self, rejected_since: int) -> tuple[bytes, str]:
        """Level and message: ERROR on a fault or a stale input (safe state), WARN when messages were
        rejected since the last report, OK otherwise."""
        if self.fault:
            return DiagnosticStatus.ERROR, self.fault
        stale, describe = self.watchdog_state()
        if stale:
            return DiagnosticStatus.ERROR, f"stale input: {describe}; safe state: {self.safe_state()}"
        intruders = self.sources.intruders(self.clock_s(), self.graph.diagnostics_period_s)
        if intruders:
            return DiagnosticStatus.ERROR, "intruder: " + "; ".join(
                f"{i.name} publishes on {i.topic} ({i.count} messages dropped)" for i in intruders
            )
        if rejected_since:
            return DiagnosticStatus.WARN, f"rejected {rejected_since} messages; last: {self.last_rejection}"
        return DiagnosticStatus.OK, self.status_message

    def _publish_diagnostics(self) -> None:
        now = time.monotonic()
        last_time, last_loops, last_rejected = self._last_diag
        rate = (self.stats.loops - last_loops) / (now - last_time) if now > last_time else 0.0
        rejected_since = self.stats.rejected_messages - last_rejected
        self._last_diag = (now, self.stats.loops, self.stats.rejected_messages)
        if rejected_since:
            self.get_logger().warning(
                f"rejected {rejected_since} messages in the last {now - last_time:.1f} s; last: {self.last_rejection}"
            )
        s = self.stats.summary(recent=max(1, self.stats.loops - last_loops))  # this period's samples only
        values = {
            "loop_rate_hz": f"{rate:.1f}",
            "loops": str(self.stats.loops),
            "overruns": str(self.stats.overruns),
            "stale_inputs": str(self.stats.stale_inputs),
            "rejected_messages": str(self.stats.rejected_messages),
            "output_faults": str(self.output_faults),
            "mode": self.graph.mode,
        }
        values.update({f"rejected_{topic}": str(n) for topic, n in sorted(self.rejected_by_topic.items())})
        values["intruder_messages"] = str(self.sources.dropped)
        values.update({f"intruder_{topic}": str(n) for topic, n in sorted(self.sources.dropped_by_topic().items())})
        if self.last_rejection:
            values["last_rejection"] = self.last_rejection
        if s["latency_p50_s"] == s["latency_p50_s"]:
            values["latency_p50_ms"] = f"{1e3 * s['latency_p50_s']:.3f}"
            values["latency_p99_ms"] = f"{1e3 * s['latency_p99_s']:.3f}"
        values.update(self.extra_diagnostics())
        level, message = self.diagnostic_state(rejected_since)
        status = DiagnosticStatus(
            level=level,
            name=self.get_fully_qualified_name(),
            message=message,
            hardware_id="sap_leg",
            values=[KeyValue(key=k, value=v) for k, v in values.items()],
        )
        array = DiagnosticArray(status=[status])
        sec, nanosec = wire.stamp_of(self.graph_tick, self.tick_ns)
        array.header.stamp.sec, array.header.stamp.nanosec = sec, nanosec
        self._diag_pub.publish(array)

    def extra_diagnostics(self) -> dict[str, str]:
        """Node-specific key/values of /diagnostics."""
        return {}


class SampleDrivenNode(LegNode):
    """A node whose block runs on the plant's samples: coordinator, controller, valve loop.

    Subclasses set ``block`` (a block of sap_leg.core.schedule) and implement ``process(tick, values)``
    (compute and publish the outputs of ``tick``; ``values``: topic -> decoded values, sap_leg.nodes.wire)
    and ``safe_output(tick)`` (what to publish while an input is stale).
    """

    block = ""
    optional: tuple[str, ...] = ()

    def __init__(self, name: str, block_classes: list[type[Any]], cli_args: list[str] | None = None) -> None:
        period = 1 if self.block == "valve_loop" else None
        super().__init__(name, block_classes, period, cli_args)
        if period is None:
            self.stats.period_s = self.schedule.control_period_s
        self.runner = BlockRunner(
            self.schedule,
            self.block,
            realtime=not self.lockstep,
            watchdog=Watchdog(self.watchdog_timeouts),
            optional=self.optional,
        )
        self.arrival: dict[int, float] = {}
        """tick -> arrival (monotonic s) of the joint_states of pending ticks (latency statistics)."""
        self._primed = False
        self.sample_clock = SampleClock(self.schedule.tick_s)
        """Realtime: the graph's time as the samples tell it (stamp checks, sap_leg.core.stamps)."""

    def process(self, tick: int, values: dict[str, Any]) -> None:
        """Compute and publish the outputs of ``tick`` from the decoded ``values``."""
        raise NotImplementedError

    def safe_output(self, tick: int) -> None:
        """Publish the safe state's output for ``tick`` (realtime, an input stale)."""
        raise NotImplementedError

    def watchdog_state(self) -> tuple[dict[str, float], str]:
        return self.runner.watchdog.stale, self.runner.watchdog.describe()

    def receive(self, topic: str, data: bytes, arrival_s: float) -> None:
        """One message of ``topic`` (CDR bytes) that arrived at ``arrival_s`` (monotonic s). Its stamp is
        checked first (sap_leg.core.stamps); a message no tick of the block will consume (a sample
        between control ticks, an old one) is not decoded."""
        stamp_readable = len(data) >= 12 and data[1] == 1  # little-endian CDR with a stamp at bytes 4..12
        if stamp_readable:
            tick = wire.tick_of_bytes(data, self.tick_ns)
            if not self._stamp_ok(topic, tick, arrival_s) or not self.runner.wants(topic, tick):
                return
        values = self.accept(topic, data)
        if values is None:
            return
        tick = self.tick_of(values)
        if not stamp_readable and (not self._stamp_ok(topic, tick, arrival_s) or not self.runner.wants(topic, tick)):
            return
        if topic == "joint_states":
            self.arrival[tick] = arrival_s
        self.runner.put(topic, tick, values, arrival_s)

    def _stamp_ok(self, topic: str, tick: int, arrival_s: float) -> bool:
        """May a message of ``topic`` stamped ``tick`` be used? (Rejected and counted if not.)"""
        if self.lockstep:
            problem = self.runner.lockstep_stamp_problem(topic, tick)
        else:
            if topic == "joint_states":
                self.sample_clock.note(tick, arrival_s)  # every sample of the plant (sap_leg.core.stamps)
            problem = self.sample_clock.problem(tick, arrival_s, self.watchdog_timeouts.get(topic))
        if problem is None:
            return True
        self.reject(topic, problem)
        return False

    def step(self, now_s: float | None = None) -> None:
        """Run every tick that is due; in realtime, enter the safe state when an input stopped."""
        now = self.clock_s() if now_s is None else now_s
        ran = False
        for due in self.runner.due(now):
            ran = True
            self._run(due, now)
        if not ran and not self.lockstep:
            stale = self.runner.check(now)
            if self.note_stale(stale) and self.runner.pending is not None:
                self.safe_output(self.runner.pending)  # the safe answer of the tick it would run next

    def _run(self, due: Due, now: float) -> None:
        if self.stats.loops == 0:
            print(
                f"[{self.get_name()}] first inputs at {time.time():.6f} (unix time, s) for tick {due.tick}; running",
                flush=True,
            )
        self.stats.loop(now)
        self.graph_tick = due.tick
        self.note_stale(due.stale)
        if due.stale:
            self.safe_output(due.tick)
        else:
            self.process(due.tick, due.values)
        if self.stats.loops == 1:
            print(
                f"[{self.get_name()}] first outputs at {time.time():.6f} (unix time, s) for tick {due.tick}", flush=True
            )
        arrived = self.arrival.pop(due.tick, None)
        if arrived is not None:
            self.stats.latency(self.clock_s() - arrived)  # sample in -> outputs out, in this node
        if len(self.arrival) > 16:  # samples of ticks run with a substitute, or skipped
            for tick in [t for t in self.arrival if t < due.tick]:
                del self.arrival[tick]

    def pump(self) -> None:
        """Take what has arrived and run what is due, without waiting (sap_leg.nodes.composed)."""
        if not self._primed:
            self._primed = self.sources.prime(self.clock_s())
        for topic, data, arrival, _ in self.take_inputs():
            self.receive(topic, data, arrival)
        self.step()

    def run_loop(self) -> None:
        runner, io, sources = self.runner, self.io, self.sources
        while self.running():
            now = self.clock_s()
            timeout = runner.next_check_s(now, IDLE_WAIT_S)
            if not self._primed:  # learn the inputs' publishers before their data comes (names lag endpoints)
                self._primed = sources.prime(now)
                timeout = min(timeout, PRIME_PERIOD_S)
            io.wait(runner.wait_topics(), min(timeout, sources.refresh_s) if sources.held() else timeout)
            for topic, data, arrival, _ in self.take_inputs():
                self.receive(topic, data, arrival)
            self.step()

    def extra_summary(self) -> dict[str, Any]:
        return {
            "watchdog_trips": self.runner.watchdog.trips,
            "substituted_ticks": self.runner.substituted,
            "skipped_ticks": self.runner.skipped,
        }

    def extra_diagnostics(self) -> dict[str, str]:
        return {
            "watchdog_trips": str(self.runner.watchdog.trips),
            "substituted_ticks": str(self.runner.substituted),
            "skipped_ticks": str(self.runner.skipped),
        }


def _warm_up_statistics() -> None:
    """Compute a summary once before the graph starts: numpy loads its percentile machinery on first use
    (17 ms here), in the /diagnostics callback, holding the GIL: the data thread stalled that long at
    the start of every run."""
    probe = LoopStats(period_s=1.0)
    for t in (0.0, 1.0, 2.0):
        probe.loop(t)
        probe.latency(t)
    probe.summary(recent=2)


UNKNOWN_NODE = "_NODE_NAME_UNKNOWN_"
"""rmw's node name of a writer whose participant has not told its nodes yet."""


def _full_name(namespace: str, name: str) -> str:
    """``/ns/name`` of a node."""
    return f"{namespace.rstrip('/')}/{name}"


def _type_name(msg_class: Any) -> str:
    """``pkg/msg/Name`` of a generated message class."""
    module = msg_class.__module__.split(".")
    return f"{module[0]}/msg/{msg_class.__name__}"


def resting_sample(q_rad: Any, tick: int = 0) -> SensorSample:
    """A still, airborne sample at ``q_rad``: the input that warms a block's kernels up at start."""
    import numpy as np

    return SensorSample(
        tick=tick,
        q_rad=np.asarray(q_rad, dtype=np.float64),
        qd_rad_s=np.zeros(2),
        tau_n_m=np.zeros(2),
        pressure_pa=np.zeros(2),
        wrench_raw_n=np.zeros(2),
        in_contact=False,
        slipping=False,
        belt_position_m=0.0,
    )


def _quiet_garbage_collector() -> None:
    """Move everything built at start-up out of the collector's view and collect young objects
    less often: a full collection pass stalls a 1 kHz loop for milliseconds. ``SAPLEG_GC=default``
    keeps Python's defaults (to measure the difference)."""
    import gc

    if os.environ.get("SAPLEG_GC") == "default":
        return
    gc.collect()
    gc.freeze()
    gc.set_threshold(50_000, 50, 1000)


def params_file_problem(argv: list[str]) -> str | None:
    """Why a ``--params-file`` of the command line cannot be read (one line), or None."""
    import yaml

    for i, arg in enumerate(argv[:-1]):
        if arg != "--params-file":
            continue
        path = argv[i + 1]
        if not os.path.isfile(path):
            return f"{path}: params file not found"
        try:
            with open(path, encoding="utf-8") as stream:
                data = yaml.safe_load(stream)
        except (OSError, yaml.YAMLError) as exc:
            mark = getattr(exc, "problem_mark", None)
            return f"{path}: not a readable YAML params file{f' (line {mark.line + 1})' if mark else ''}: {getattr(exc, 'problem', exc)}"
        if not isinstance(data, dict) or not all(isinstance(v, dict) and "ros__parameters" in v for v in data.values()):
            return f"{path}: not a ROS 2 params file (expected '<node or /**>: ros__parameters: {{...}}')"
    return None


def _spin_services(executor: Any, nodes: list[LegNode]) -> None:
    """The second thread: parameter services and /diagnostics timers, until the data thread ends.

    The EventsExecutor catches SIGINT and SIGTERM itself (they surface here, not in the main thread):
    they stop the nodes' data thread."""
    from rclpy.executors import ExternalShutdownException

    try:
        while nodes[0].running():
            executor.spin_once(timeout_sec=0.2)
    except (ExternalShutdownException, KeyboardInterrupt):
        for node in nodes:
            node.request_stop()
    except Exception:
        for node in nodes:
            node.request_stop()
        if rclpy.ok():
            raise


def run_node(factory: Callable[[], LegNode], argv: list[str] | None = None) -> int:
    """Init rclpy, build the node (a bad parameter exits 2 with one line), run its data thread until
    the node finishes or SIGINT/SIGTERM arrives (services on an EventsExecutor in a second thread),
    flush, and return the exit code."""
    return run_nodes(lambda: [factory()], argv)


def run_nodes(build: Callable[[], list[LegNode]], argv: list[str] | None = None) -> int:
    """:func:`run_node` for the nodes ``build`` makes in one process; the first one's data thread drives
    the process (sap_leg.nodes.composed: the plant, which runs the other blocks after each sample). The
    exit code is the first non-zero one of the nodes."""
    from rclpy.executors import ExternalShutdownException
    from rclpy.experimental import EventsExecutor

    args = argv if argv is not None else sys.argv
    prog = os.path.splitext(os.path.basename(sys.argv[0]))[0]
    problem = params_file_problem(args)
    if problem:
        print(f"{prog}: error: {problem}", file=sys.stderr, flush=True)
        return 2
    try:
        rclpy.init(args=args)
    except RuntimeError as exc:  # rcl's own parse of the ROS arguments, e.g. a params file it cannot read
        print(
            f"{prog}: error: {params_source(args)}: {str(exc).splitlines()[0].split(', at /')[0]}",
            file=sys.stderr,
            flush=True,
        )
        return 2
    nodes: list[LegNode] = []
    try:
        try:
            nodes = build()
        except ConfigError as exc:
            print(f"{prog}: error: {exc}", file=sys.stderr, flush=True)
            return 2
        driver = nodes[0]
        for node in nodes:
            print(f"[{node.get_name()}] endpoints up at {time.time():.6f} (unix time, s)", flush=True)
        # rclpy 7.1.6's EventsExecutor runs callbacks only in bounded spins (spin() and
        # spin_until_future_complete without a timeout never run one, measured here)
        executor = EventsExecutor()
        for node in nodes:
            executor.add_node(node)
        services = threading.Thread(target=_spin_services, args=(executor, nodes), name="services", daemon=True)
        sys.setswitchinterval(SWITCH_INTERVAL_S)
        _quiet_garbage_collector()
        services.start()
        try:
            driver.run_loop()
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        except Exception:
            # SIGINT/SIGTERM invalidates the context while the data thread may still publish: that is a
            # normal stop; anything raised while the context is alive is a real error
            if rclpy.ok():
                raise
        for node in nodes:
            if node.exit_code is None:
                node.finish(0)
        services.join(timeout=2.0)
        codes = []
        for node in nodes:
            if rclpy.ok():
                node.flush()
            code = node.exit_code or 0
            codes.append(code)
            if node.exit_message:
                print(f"[{node.get_name()}] {node.exit_message}", file=sys.stderr if code else sys.stdout, flush=True)
            print(node.summary_line(), flush=True)
        return next((c for c in codes if c), 0)
    finally:
        for node in nodes:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
