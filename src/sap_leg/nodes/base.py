"""What every leg node shares: parameters, QoS, the lockstep inbox, /diagnostics, a clean exit.

A node subclass declares its blocks, its subscriptions and publishers, and implements ``inputs(tick)``
(lockstep: which (topic, tick) it waits for, from the schedule) and ``process(tick, values)``; in
realtime mode it calls ``realtime_step()`` from a wall-clock timer and implements ``safe_output`` (what
it publishes while an input is stale). Callbacks only convert messages and call core.

Every message received is checked first (sap_leg.core.validation): a rejected one is counted in
/diagnostics and never stored, so it cannot reach an output. In realtime mode a watchdog
(sap_leg.core.watchdog) puts the node in its safe state while an input is older than its timeout.
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from sap_leg.core.config import ConfigError, GraphParams, SafetyParams, ScheduleParams
from sap_leg.core.schedule import Schedule, TickInbox, WallSchedule
from sap_leg.core.signals import SensorSample
from sap_leg.core.stats import LoopStats
from sap_leg.core.watchdog import Watchdog
from sap_leg.nodes.conversions import message_problem, tick_of_stamp
from sap_leg.nodes.params import declare_blocks, params_source
from sap_leg.nodes.topics import qos_for

__all__ = ["WAKES_PER_PERIOD", "LegNode", "resting_sample", "run_node"]

WAKES_PER_PERIOD = 4
"""Realtime: timer wakes per loop period (see LegNode.start_realtime_loop)."""


class LegNode(Node):
    """Base of the four nodes.

    Args:
        name: node name (the namespace comes from ``--ros-args -r __ns:=...``).
        block_classes: the node's own parameter dataclasses (schedule, graph and safety are added).
        loop_every: "tick" (1 kHz blocks) or "control" (every h = control_period_ticks ticks).
        watched: realtime inputs -> name of their timeout in the safety block (the watchdog's inputs).
    """

    def __init__(self, name: str, block_classes: list[type[Any]], loop_every: str, watched: dict[str, str]) -> None:
        super().__init__(name)
        self._created = time.monotonic()
        self.clock_s: Callable[[], float] = time.monotonic
        """Wall clock (s) of arrivals and watchdogs (a test may replace it)."""
        blocks = declare_blocks(self, [*block_classes, ScheduleParams, GraphParams, SafetyParams])
        self.blocks = blocks[:-3]
        schedule_params, self.graph, self.safety = blocks[-3], blocks[-2], blocks[-1]
        self.watchdog = Watchdog({topic: getattr(self.safety, key) for topic, key in watched.items()})
        self.rejected_by_topic: dict[str, int] = {}
        self.last_rejection = ""
        self.output_faults = 0
        self.schedule = Schedule.from_params(schedule_params)
        self.tick_ns = int(round(self.schedule.tick_s * 1e9))
        self.lockstep = self.graph.mode == "lockstep"
        self.qos = qos_for(self.graph.mode, self.graph.qos_depth)
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.loop_period_ticks = 1 if loop_every == "tick" else self.schedule.control_period_ticks
        self.stats = LoopStats(period_s=self.loop_period_ticks * self.schedule.tick_s)
        self.inbox = TickInbox()
        self.latest: dict[str, Any] = {}
        self.arrival: dict[tuple[str, int], float] = {}
        self.next_tick = 0
        self.exit_code: int | None = None
        self.exit_message = ""
        self.done = rclpy.task.Future()
        self.fault = ""
        """A fault that ends the run (reported as ERROR until the node exits)."""
        self.status_message = "starting"
        self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self._last_diag = (time.monotonic(), 0, 0)
        self.create_timer(self.graph.diagnostics_period_s, self._publish_diagnostics, clock=self.steady)

    # --- lockstep -----------------------------------------------------------------------------
    def inputs(self, tick: int) -> list[tuple[str, int]]:
        """The (topic, tick) pairs this node consumes at ``tick`` (lockstep)."""
        raise NotImplementedError

    def process(self, tick: int, values: dict[str, Any]) -> None:
        """Compute and publish the outputs of ``tick`` from the received ``values`` (messages)."""
        raise NotImplementedError

    def lockstep_receiver(self, topic: str) -> Callable[[Any], None]:
        """Subscription callback: store the message under its tick, then run every tick now complete."""

        def receive(msg: Any) -> None:
            if not self.accept(topic, msg):
                return
            tick = tick_of_stamp(msg.header.stamp, self.tick_ns)
            if tick < self.schedule.oldest_tick_needed(topic, self.next_tick):
                return  # already consumed (a transient-local history replayed to a late reader)
            self.arrival[(topic, tick)] = self.clock_s()
            self.inbox.put(topic, tick, msg)
            self.run_ready_ticks()

        return receive

    def latest_receiver(self, topic: str) -> Callable[[Any], None]:
        """Subscription callback of realtime mode: keep the newest message of ``topic``."""

        def keep(msg: Any) -> None:
            if not self.accept(topic, msg):
                return
            self.latest[topic] = msg
            self.arrival[(topic, -1)] = self.clock_s()

        return keep

    def accept(self, topic: str, msg: Any) -> bool:
        """Check a received message (sap_leg.core.validation); count and remember a rejected one."""
        problem = message_problem(topic, msg, self.safety)
        if problem is None:
            return True
        self.stats.rejected_messages += 1
        self.rejected_by_topic[topic] = self.rejected_by_topic.get(topic, 0) + 1
        self.last_rejection = f"{topic}: {problem}"
        return False

    def finite_or_zero(self, values: np.ndarray) -> np.ndarray:
        """An output about to be published: itself if finite, else zeros (counted as an output fault)."""
        values = np.asarray(values, dtype=np.float64)
        if all(math.isfinite(v) for v in values.tolist()):  # plain floats: cheaper than numpy on 2 values
            return values
        self.output_faults += 1
        return np.zeros_like(values)

    def start_realtime_loop(self, period_s: float, step: Callable[[], None]) -> None:
        """Run ``step`` once per ``period_s`` of wall time, on the node's own fixed schedule.

        The timer wakes ``WAKES_PER_PERIOD`` times per period and runs ``step`` at the first wake of each
        new period of a :class:`WallSchedule`, so a late callback does not shift the schedule; a period
        with no wake at all counts as an overrun.
        """
        grid = WallSchedule(period_s, time.monotonic())

        def wake() -> None:
            first = grid.done < 0
            begun = grid.advance(time.monotonic())
            if begun == 0:
                return
            if not first:
                self.stats.overruns += begun - 1
            step()

        self.create_timer(period_s / WAKES_PER_PERIOD, wake, clock=self.steady)

    def realtime_step(self, required: tuple[str, ...], optional: tuple[str, ...] = ()) -> None:
        """One wall-clock timer period: ``process`` the freshest inputs, stamped with the sample's tick.

        Before every required input has arrived nothing runs. Then the watchdog judges every watched
        input by its age: while one is stale the node publishes ``safe_output`` instead (and does not
        run its core on old data); it resumes as soon as all are fresh.
        """
        values = {t: self.latest.get(t) for t in required}
        if any(v is None for v in values.values()):
            return
        values.update({t: self.latest[t] for t in optional if t in self.latest})
        tick = tick_of_stamp(values[required[0]].header.stamp, self.tick_ns)
        now = self.clock_s()
        if self.watchdog.armed_s is None:
            print(f"[{self.get_name()}] first inputs at {time.time():.6f} (unix time, s); running", flush=True)
        stale = self.stale_inputs(now)
        self.stats.loop(now)
        if stale:
            self.safe_output(tick, values)
            return
        self.process(tick, values)

    def stale_inputs(self, now_s: float) -> dict[str, float]:
        """The watched inputs stale at ``now_s`` (name -> age, s); counts a stale period and logs the
        moves into and out of the safe state (realtime)."""
        was_stale = bool(self.watchdog.stale)
        stale = self.watchdog.check(now_s, {t: self.arrival.get((t, -1)) for t in self.watchdog.timeouts_s})
        if stale:
            self.stats.stale_inputs += 1
            if not was_stale:
                self.get_logger().error(f"stale input: {self.watchdog.describe()}; safe state: {self.safe_state()}")
        elif was_stale:
            self.get_logger().info("inputs fresh again: resuming")
        return stale

    def safe_state(self) -> str:
        """What the node does while an input is stale (for logs and /diagnostics)."""
        raise NotImplementedError

    def safe_output(self, tick: int, values: dict[str, Any]) -> None:
        """Publish the safe state's output for ``tick`` (realtime, an input stale)."""
        raise NotImplementedError

    def receiver(self, topic: str) -> Callable[[Any], None]:
        """The subscription callback of ``topic`` for this node's mode."""
        return self.lockstep_receiver(topic) if self.lockstep else self.latest_receiver(topic)

    def run_ready_ticks(self) -> None:
        """Process every tick whose inputs have all arrived, in order."""
        while True:
            needed = self.inputs(self.next_tick)
            if self.inbox.missing(needed):
                return
            values = self.inbox.take(needed)
            self.stats.loop(time.monotonic())
            self.process(self.next_tick, values)
            self.next_tick += self.loop_period_ticks
            self.prune(self.next_tick)

    def prune(self, next_tick: int) -> None:
        """Forget inputs older than any future tick can need."""
        for topic in {t for t, _ in self.inbox.values}:
            self.inbox.prune(topic, self.schedule.oldest_tick_needed(topic, next_tick))
        for key in [k for k in self.arrival if 0 <= k[1] < next_tick - 1]:
            del self.arrival[key]

    def arrived_at(self, topic: str, tick: int) -> float | None:
        """Wall time (monotonic s) at which ``topic`` of ``tick`` arrived (realtime: its latest message)."""
        return self.arrival.get((topic, tick if self.lockstep else -1))

    # --- lifecycle ----------------------------------------------------------------------------
    def finish(self, code: int, message: str = "") -> None:
        """Stop spinning and exit with ``code`` after flushing publishers."""
        if self.exit_code is None:
            self.exit_code = code
            self.exit_message = message
            if not self.done.done():
                self.done.set_result(code)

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
        s = self.stats.summary()
        s["cpu_s"] = time.process_time()
        s["watchdog_trips"] = self.watchdog.trips
        s["output_faults"] = self.output_faults
        s["alive_s"] = time.monotonic() - self._created
        s.update(self.extra_summary())
        return f"summary {self.get_name()} " + json.dumps({k: (None if isinstance(v, float) and v != v else v) for k, v in s.items()})

    def extra_summary(self) -> dict[str, Any]:
        """Node-specific additions to the summary."""
        return {}

    def diagnostic_state(self, rejected_since: int) -> tuple[bytes, str]:
        """Level and message: ERROR on a fault or a stale input (safe state), WARN when messages were
        rejected since the last report, OK otherwise."""
        if self.fault:
            return DiagnosticStatus.ERROR, self.fault
        if self.watchdog.stale:
            return DiagnosticStatus.ERROR, f"stale input: {self.watchdog.describe()}; safe state: {self.safe_state()}"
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
            self.get_logger().warning(f"rejected {rejected_since} messages in the last {now - last_time:.1f} s; last: {self.last_rejection}")
        s = self.stats.summary(recent=max(1, self.stats.loops - last_loops))  # this period's samples only
        values = {
            "loop_rate_hz": f"{rate:.1f}",
            "loops": str(self.stats.loops),
            "overruns": str(self.stats.overruns),
            "stale_inputs": str(self.stats.stale_inputs),
            "watchdog_trips": str(self.watchdog.trips),
            "rejected_messages": str(self.stats.rejected_messages),
            "output_faults": str(self.output_faults),
            "mode": self.graph.mode,
        }
        values.update({f"rejected_{topic}": str(n) for topic, n in sorted(self.rejected_by_topic.items())})
        if self.last_rejection:
            values["last_rejection"] = self.last_rejection
        if s["latency_p50_s"] == s["latency_p50_s"]:
            values["latency_p50_ms"] = f"{1e3 * s['latency_p50_s']:.3f}"
            values["latency_p99_ms"] = f"{1e3 * s['latency_p99_s']:.3f}"
        values.update(self.extra_diagnostics())
        level, message = self.diagnostic_state(rejected_since)
        status = DiagnosticStatus(
            level=level, name=self.get_fully_qualified_name(), message=message, hardware_id="sap_leg",
            values=[KeyValue(key=k, value=v) for k, v in values.items()],
        )
        array = DiagnosticArray(status=[status])
        array.header.stamp = self.get_clock().now().to_msg()
        self._diag_pub.publish(array)

    def extra_diagnostics(self) -> dict[str, str]:
        """Node-specific key/values of /diagnostics."""
        return {}


def resting_sample(q_rad: np.ndarray, tick: int = 0) -> SensorSample:
    """A still, airborne sample at ``q_rad``: the input that warms a block's kernels up at start."""
    return SensorSample(
        tick=tick, q_rad=np.asarray(q_rad, dtype=np.float64), qd_rad_s=np.zeros(2), tau_n_m=np.zeros(2),
        pressure_pa=np.zeros(2), wrench_raw_n=np.zeros(2), in_contact=False, slipping=False, belt_position_m=0.0,
    )


def _quiet_garbage_collector() -> None:
    """Move everything built at start-up out of the collector's view and collect young objects
    less often: a full collection pass stalls a 1 kHz loop for milliseconds."""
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


def run_node(factory: Callable[[], LegNode], argv: list[str] | None = None) -> int:
    """Init rclpy, build the node (a bad parameter exits 2 with one line), spin with the
    EventsExecutor until the node finishes or SIGINT/SIGTERM arrives, flush, and return the exit code."""
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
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
        print(f"{prog}: error: {params_source(args)}: {str(exc).splitlines()[0].split(', at /')[0]}", file=sys.stderr, flush=True)
        return 2
    node = None
    try:
        try:
            node = factory()
        except ConfigError as exc:
            print(f"{prog}: error: {exc}", file=sys.stderr, flush=True)
            return 2
        print(f"[{node.get_name()}] endpoints up at {time.time():.6f} (unix time, s)", flush=True)
        executor = EventsExecutor() if os.environ.get("SAPLEG_EXECUTOR", "events") == "events" else SingleThreadedExecutor()
        executor.add_node(node)
        _quiet_garbage_collector()
        try:
            # bounded slices: in rclpy 7.1.6 EventsExecutor.spin_until_future_complete without a
            # timeout never runs a callback (measured here); with one it behaves
            while not node.done.done() and rclpy.ok():
                executor.spin_until_future_complete(node.done, timeout_sec=0.5)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        except Exception:
            # SIGINT/SIGTERM invalidates the context while a callback may still publish: that is a
            # normal stop; anything raised while the context is alive is a real error
            if rclpy.ok():
                raise
        if rclpy.ok():
            node.flush()
        code = node.exit_code if node.exit_code is not None else 0
        if node.exit_message:
            print(f"[{node.get_name()}] {node.exit_message}", file=sys.stderr if code else sys.stdout, flush=True)
        print(node.summary_line(), flush=True)
        return code
    finally:
        if node is not None:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
