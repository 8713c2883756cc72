"""What every leg node shares: parameters, input checks, /diagnostics, the data thread, a clean exit.

Each node has two threads. Its data thread (the process's main thread, :meth:`LegNode.run_loop`) does the
1 kHz work: it waits on the node's raw data subscriptions (sap_leg.nodes.transport), takes every pending
message as bytes, decodes it (sap_leg.nodes.wire), checks it (sap_leg.core.validation), and runs the
block's ticks that are due; it publishes bytes. An EventsExecutor in a second thread serves the node's
parameter services and its 1 Hz /diagnostics timer. The same data path runs in both modes: the plant
paces it (lockstep: on the valve currents; realtime: on its wall-clock deadlines) and the other nodes run
on their inputs (sap_leg.nodes.sample_driven). The process around them is sap_leg.nodes.runner.

Every message received is judged by its sender first: only the graph's own publisher of each input is
heard (sap_leg.core.sources; others are dropped, counted and reported at ERROR while they publish). Then
it is checked: a rejected one is counted in /diagnostics and never stored, so it cannot reach an output.
In realtime mode a watchdog (sap_leg.core.watchdog) puts the node in its safe state while an input is
older than its timeout.
"""

from __future__ import annotations

import abc
import json
import math
import os
import time
from collections.abc import Callable
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.serialization import deserialize_message

from sap_leg.core.config import ConfigError, GraphParams, RealtimeParams, SafetyParams, ScheduleParams
from sap_leg.core.realtime import TimingCounter, output_timeouts
from sap_leg.core.schedule import Schedule
from sap_leg.core.signals import SensorSample
from sap_leg.core.sources import SourceFilter
from sap_leg.core.stats import LoopStats
from sap_leg.core.validation import values_checks
from sap_leg.nodes import wire
from sap_leg.nodes.conversions import flat_values, message_problem
from sap_leg.procstat import WaitSince
from sap_leg.nodes.params import declare_blocks
from sap_leg.core.wiring import graph as wiring_graph
from sap_leg.nodes.topics import latched_qos, message_class, qos_for
from sap_leg.nodes.transport import TakeSubscriptions, raw_sender

__all__ = ["IDLE_WAIT_S", "UNKNOWN_NODE", "LegNode", "raw_sender", "resting_sample"]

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


class LegNode(Node, abc.ABC):
    """Base of the four nodes.

    Args:
        name: node name (the namespace comes from ``--ros-args -r __ns:=...``).
        block_classes: the node's own parameter dataclasses (schedule, graph and safety are added).
        period_ticks: ticks between two runs of the node's block (1, or h in ticks).
        inputs: the node's data topics (relative name -> message class), taken by the data thread.
        watched: realtime inputs -> name of their timeout in the safety block (the watchdog's inputs).
        cli_args: the node's own ROS arguments (``--ros-args --params-file F``) when several nodes share a
            process (sap_leg.nodes.composed); None: the process's.
        prefixes: blocks whose parameters are named under a prefix (sap_leg.nodes.params.declare_blocks).
    """

    def __init__(
        self,
        name: str,
        block_classes: list[type[Any]],
        period_ticks: int | None,
        cli_args: list[str] | None = None,
        prefixes: dict[type[Any], str] | None = None,
    ) -> None:
        """Node ``name`` of the wiring table (sap_leg.core.wiring): its inputs and watchdogs come from there."""
        super().__init__(name, cli_args=cli_args)
        self._created = time.monotonic()
        self.cpu_waits = WaitSince(os.getpid())
        """The process's wait for a CPU, from the node's first tick (:meth:`WaitSince.mark`) to its summary."""
        self.clock_s: Callable[[], float] = time.monotonic
        """Monotonic clock (s) of the watchdogs and statistics (a test may replace it)."""
        blocks = declare_blocks(
            self,
            [*block_classes, ScheduleParams, GraphParams, SafetyParams, RealtimeParams],
            cli_args,
            dict(prefixes or {}),
        )
        self.blocks = blocks[:-4]
        schedule_params, self.graph, self.safety, self.realtime_bounds = blocks[-4:]
        self.table = wiring_graph(self.graph.robot)
        """The graph of the wiring table this node is in (graph.robot: the single leg or the quadruped)."""
        try:
            self.role = self.table.node_of(self.get_namespace(), name)
            """The node's name in the wiring table (sap_leg.core.wiring): ``lf/controller`` for the robot's."""
        except KeyError as exc:
            raise ConfigError(
                f"{name} in {self.get_namespace()} is not a node of the {self.graph.robot} graph: {exc.args[0]}"
            ) from None
        self.graph_namespace = self.table.graph_namespace(self.role, self.get_namespace())
        """The namespace of the graph's own nodes (the plant's): /sap/leg, or /sap for the robot's legs."""
        inputs = {self.local(t): message_class(t, self.table) for t in self.table.inputs_of(self.role)}
        watched = {self.local(t): key for t, key in self.table.watched_of(self.role).items()}
        self.schedule = Schedule.from_params(schedule_params)
        self.tick_ns = int(round(self.schedule.tick_s * 1e9))
        self.lockstep = self.graph.mode == "lockstep"
        self.qos = qos_for(self.graph.mode, self.graph.qos_depth)
        self.watchdog_timeouts = {topic: getattr(self.safety, key) for topic, key in watched.items()}
        self.rejected_by_topic: dict[str, int] = {}
        self.last_rejection = ""
        self.output_faults = 0
        self.stats = LoopStats(period_s=(period_ticks or 1) * self.schedule.tick_s)
        total_ticks = self.schedule.ticks_for(self.graph.duration_s) if self.graph.duration_s > 0 else None
        self.answer_timeout_s = output_timeouts(self.table, self.safety).get(self.table.kind(self.role), 0.0)
        """The watchdog timeout of the consumers of this node's output (s; the plant: 0): an answer later than
        that after its tick's deadline is late (the realtime verdict, sap_leg.core.realtime)."""
        self.timing: TimingCounter | None = (
            None
            if self.lockstep
            else TimingCounter(
                self.role,
                period_ticks or self.schedule.control_period_ticks,
                self.realtime_bounds,
                self.schedule.tick_s,
                total_ticks,
                settle_ticks=int(round(self.answer_timeout_s / self.schedule.tick_s)),
            )
        )
        """Realtime: the node's figures for the realtime verdict (sap_leg.core.realtime); None in lockstep."""
        self.graph_tick = 0
        """The newest tick the node has handled (its diagnostics are stamped with its graph time)."""
        self.exit_code: int | None = None
        self.exit_message = ""
        self.fault = ""
        """A fault that ends the run (reported as ERROR until the node exits)."""
        self.status_message = "starting"
        self._in_safe_state = False
        self._safe_since_s = 0.0
        self.safe_state_periods = 0
        """Times the node entered its safe state (an input stale)."""
        self.safe_state_exits = 0
        """Times it left it (every input fresh again)."""
        self._recovery_note = ""
        """The last safe-state exit, shown as RECOVERING in the next /diagnostics."""
        self._shut_down = False
        self.defer_tool_outputs = False
        """Hold the outputs only tools read until :meth:`flush_tool_outputs` (sap_leg.nodes.composed sends
        them after the whole control chain of a tick); False: they go out at once."""
        self._tool_outputs: list[tuple[Any, bytes]] = []
        self.tap: Callable[[str, bytes], None] | None = None
        """Sees (full topic name, bytes) of every message the node sends through :meth:`sender` (None: none)."""
        self.context.on_shutdown(self._on_shutdown)
        types = {self.local(t): self.table.topic(t).type_name for t in self.table.inputs_of(self.role)}
        self._types = types
        """Input (as this node names it) -> its message type in the wiring table."""
        self._layouts = {topic: wire.LAYOUTS[type_name] for topic, type_name in types.items()}
        checks = values_checks(self.safety)
        self._checks = {topic: checks[type_name] for topic, type_name in types.items()}
        self._classes = dict(inputs)
        self.io = TakeSubscriptions(self, inputs, qos_for(self.graph.mode, self.graph.qos_depth, reader=True))
        self._resolved = {topic: self.resolve_topic_name(topic) for topic in inputs}
        self.sources = SourceFilter(
            {
                topic: _full_name(
                    self.graph_namespace, self.table.topic(self.table.global_name(self.role, topic)).publisher
                )
                for topic in inputs
            },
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
    def advertise(self, topic: str) -> Any:
        """The publisher of ``topic``, one of this node's outputs in the wiring table (its type and QoS from there).

        Raises:
            ValueError: a topic the table does not give this node to publish.
        """
        name = self.table.global_name(self.role, topic)
        if name not in self.table.published_by(self.role):
            raise ValueError(
                f"{self.role} does not publish '{topic}' (sap_leg.core.wiring); it publishes "
                f"{tuple(self.local(t) for t in self.table.published_by(self.role))}"
            )
        qos = latched_qos() if self.table.topic(name).qos == "latched" else self.qos
        return self.create_publisher(message_class(name, self.table), topic, qos)

    def sender(self, publisher: Any) -> Callable[[bytes], None]:
        """``publisher``'s send of serialized bytes (:func:`raw_sender`), and of each message sent, a copy to
        :attr:`tap` when one is set (an in-process recorder: sap_leg.tools.bag.inprocess)."""
        send, topic = raw_sender(publisher), publisher.topic_name

        def send_and_tap(data: bytes) -> None:
            send(data)
            if self.tap is not None:
                self.tap(topic, data)

        return send_and_tap

    def local(self, name: str) -> str:
        """Topic ``name`` of the wiring table as this node names it (relative to its namespace)."""
        return self.table.local(self.role, name)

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
                problem = message_problem(self._types[topic], msg, self.safety)
                if problem is None:
                    values = flat_values(self._types[topic], msg)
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
                self.safe_state_periods += 1
                self._safe_since_s = self.clock_s()
        elif self._in_safe_state:
            self.safe_state_exits += 1
            self._recovery_note = (
                f"left its safe state after {self.clock_s() - self._safe_since_s:.3f} s (tick {self.graph_tick})"
            )
            self.get_logger().info(f"inputs fresh again: resuming; {self._recovery_note}")
        self._in_safe_state = bool(stale)
        return entered

    def recovering(self) -> str:
        """What the node is recovering from, while it is not yet back on the gait ("" when it is); the
        base: nothing beyond the safe-state exit itself (a stateless block is back at its next tick)."""
        return ""

    @abc.abstractmethod
    def safe_state(self) -> str:
        """What the node does while an input is stale (for logs and /diagnostics)."""

    @abc.abstractmethod
    def watchdog_state(self) -> tuple[dict[str, float], str]:
        """The stale inputs of the last check and their description."""

    # --- the data thread -----------------------------------------------------------------------
    @abc.abstractmethod
    def run_loop(self) -> None:
        """The data thread: runs until the node finishes or rclpy shuts down."""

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
        s["pid"] = os.getpid()
        s["cpu_wait_s"], s["running_s"] = self.cpu_waits.since()  # in one process, several nodes: one pid
        s["intruder_messages"] = self.sources.dropped
        s["unnamed_messages"] = self.sources.unnamed
        s["provisional_messages"] = self.sources.provisional
        s["safe_state_periods"] = self.safe_state_periods
        s["safe_state_exits"] = self.safe_state_exits
        s["intruders"] = [
            {"topic": i.topic, "publisher": i.name, "dropped": i.count} for i in self.sources.intrusions.values()
        ]
        s.update(self.extra_summary())
        if self.timing is not None:
            s["timing"] = self.timing.total().as_dict()
        return f"summary {self.role} " + json.dumps(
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
        """Level and message: ERROR on a fault or a stale input (safe state), WARN "RECOVERING" between a
        safe state and the first tick back on the gait (and in the period it left the safe state), WARN
        when messages were rejected since the last report, OK otherwise."""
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
        recovering = self.recovering() or self._recovery_note
        self._recovery_note = ""
        if recovering:
            return DiagnosticStatus.WARN, f"RECOVERING: {recovering}"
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
            "safe_state_periods": str(self.safe_state_periods),
            "safe_state_exits": str(self.safe_state_exits),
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
        if self.timing is not None:
            level, message = self._realtime_state(level, message, values)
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

    def _realtime_state(self, level: bytes, message: str, values: dict[str, str]) -> tuple[bytes, str]:
        """Realtime: judge the period just ended against the run's bounds (sap_leg.core.realtime): WARN
        "realtime not held: ..." while a bound breaks (a fault's ERROR stays), OK again once it holds; the
        run's own judgement so far in ``values``."""
        assert self.timing is not None
        broken = self.timing.period().problems(self.realtime_bounds)
        run = self.timing.total(percentiles=False).problems(
            self.realtime_bounds
        )  # the counts; percentiles: the period's
        values["realtime_held_period"] = "false" if broken else "true"
        values["realtime_held_run"] = "false" if run else "true"
        if run:
            values["realtime_run_reasons"] = "; ".join(run)
        if not broken:
            return level, message
        text = "realtime not held: " + "; ".join(broken)
        if level == DiagnosticStatus.OK:
            return DiagnosticStatus.WARN, text
        return level, f"{message}; {text}"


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
