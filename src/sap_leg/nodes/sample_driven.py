"""The nodes that run on the plant's samples (coordinator, controller, valve loop): their ticks come from
sap_leg.core.block_runner in both modes (lockstep: each tick once all its inputs are in; realtime: with
late inputs substituted and the watchdog judging freshness). A subclass provides :meth:`process`,
:meth:`safe_output`, and :meth:`retune` when its block has live fields.

Live gains (the block's fields marked live, sap_leg.core.config.schema.spec) take a ROS parameter set: the
change is validated as at start (sap_leg.nodes.params.changed_block), held until the block's next tick and
applied at its start, never mid-tick (the data thread runs its ticks holding :attr:`tick_lock`). rclpy's
/parameter_events message of the change is stamped with the graph time of that tick: the node's ROS clock
is set to it while the change is taken (the node reads that clock for nothing else), so a recording tells
the tick each change applied from and ``sapleg replay`` applies it there."""

from __future__ import annotations

import abc
import threading
import time
from typing import Any

from sap_leg.core.block_runner import BlockRunner, Due
from sap_leg.core.config import ConfigError, live_fields
from sap_leg.core.stamps import SampleClock
from sap_leg.core.watchdog import Watchdog, older_than
from sap_leg.nodes import wire
from sap_leg.nodes.base import IDLE_WAIT_S, PRIME_PERIOD_S, LegNode
from sap_leg.nodes.params import changed_block

__all__ = ["SampleDrivenNode"]


class SampleDrivenNode(LegNode):
    """A node whose block runs on the plant's samples: coordinator, controller, valve loop.

    Subclasses set ``block`` (a block of sap_leg.core.schedule) and implement ``process(tick, values)``
    (compute and publish the outputs of ``tick``; ``values``: topic -> decoded values, sap_leg.nodes.wire)
    and ``safe_output(tick)`` (what to publish while an input is stale).
    """

    block = ""
    optional: tuple[str, ...] = ()
    safe_publishes = True
    """Does :meth:`safe_output` publish (an output the realtime verdict counts as answered, not normal)?"""

    def __init__(
        self,
        name: str,
        block_classes: list[type[Any]],
        cli_args: list[str] | None = None,
        prefixes: dict[type[Any], str] | None = None,
    ) -> None:
        period = 1 if self.block == "valve_loop" else None
        super().__init__(name, block_classes, period, cli_args, prefixes)
        if period is None:
            self.stats.period_s = self.schedule.control_period_s
        self.runner = BlockRunner(
            self.schedule,
            self.block,
            realtime=not self.lockstep,
            watchdog=Watchdog(self.watchdog_timeouts),
            optional=self.optional,
            inputs=tuple(self.local(t) for t in self.table.inputs_of(self.role)),
        )
        self.arrival: dict[int, float] = {}
        """tick -> arrival (monotonic s) of the joint_states of pending ticks (latency statistics)."""
        self._primed = False
        self.sample_clock = SampleClock(self.schedule.tick_s)
        """Realtime: the graph's time as the samples tell it (stamp checks, sap_leg.core.stamps)."""
        self.tick_lock = threading.Lock()
        """Held by the data thread while it runs ticks and by a parameter set while it decides its tick."""
        self._retuned: tuple[int, Any] | None = None
        """A live change accepted but not applied yet: (the first tick it applies at, the new block)."""
        self.gain_changes = 0
        """Live changes applied so far."""
        self.live = live_fields(type(self.blocks[0]))
        """The block's parameters a user may change while the node runs."""
        if self.live:
            self._clock._set_ros_time_is_active(True)  # graph time: see the module's docstring
            self.add_on_set_parameters_callback(self._on_set_parameters)

    @abc.abstractmethod
    def process(self, tick: int, values: dict[str, Any]) -> None:
        """Compute and publish the outputs of ``tick`` from the decoded ``values``."""

    @abc.abstractmethod
    def safe_output(self, tick: int) -> None:
        """Publish the safe state's output for ``tick`` (realtime, an input stale)."""

    def retune(self, block: Any) -> None:
        """Run on with the node's block changed by a live parameter set (the core block's ``retune``);
        every node whose block has live fields overrides it."""
        raise NotImplementedError

    # --- live gains ------------------------------------------------------------------------------
    def next_tick(self) -> int:
        """The block's next tick to run (0 before its first sample: a change applies at the first run)."""
        return 0 if self.runner.pending is None else self.runner.pending

    def _on_set_parameters(self, parameters: list[Any]) -> Any:
        """rclpy's on-set callback (the executor thread). It never raises: an exception here would end
        the node's parameter services."""
        from rcl_interfaces.msg import SetParametersResult

        try:
            reason = self._take_change(parameters)
        except Exception as exc:  # noqa: BLE001 - reported to the caller, the services go on
            reason = f"internal error: {exc!r}; nothing changed"
        return SetParametersResult(successful=not reason, reason=reason)

    def _take_change(self, parameters: list[Any]) -> str:
        """Hold a validated live change for the next tick and stamp its event; why not ("" when taken)."""
        from rclpy.time import Time

        changes = {}
        for parameter in parameters:
            if parameter.name in self.live:
                changes[parameter.name] = parameter.value
            elif self.get_parameter(parameter.name).value != parameter.value:  # rclpy's own: use_sim_time
                return f"'{parameter.name}' cannot change at run time"  # (rclpy refused our read-only ones)
        if not changes:
            return ""  # its own values again (a param dump loaded back): nothing changes
        with self.tick_lock:
            block = self._retuned[1] if self._retuned is not None else self.blocks[0]
            try:
                changed = changed_block(block, changes, f"param set on {self.get_fully_qualified_name()}")
            except ConfigError as exc:
                return f"{exc}; nothing changed"
            tick = self.next_tick()
            self._retuned = (tick, changed)
            self._clock.set_ros_time_override(Time(nanoseconds=tick * self.tick_ns))
        shown = ", ".join(f"{name} = {getattr(changed, name)!r}" for name in changes)
        print(f"[{self.get_name()}] set {shown}: applies from tick {tick}", flush=True)
        return ""

    def apply_retune(self, tick: int) -> None:
        """Before running ``tick`` (the data thread, holding :attr:`tick_lock`): take a live change due."""
        if self._retuned is None or tick < self._retuned[0]:
            return
        _, block = self._retuned
        self._retuned = None
        self.blocks[0] = block
        self.retune(block)
        self.gain_changes += 1

    def watchdog_state(self) -> tuple[dict[str, float], str]:
        return self.runner.watchdog.stale, self.runner.watchdog.describe()

    def receive(self, topic: str, data: bytes, arrival_s: float) -> None:
        """One message of ``topic`` (CDR bytes) that arrived at ``arrival_s`` (monotonic s). Its stamp is
        checked first (sap_leg.core.stamps); a message no tick of the block will consume (a sample
        between control ticks, an old one) is not decoded."""
        stamp_readable = len(data) >= 12 and data[1] == 1  # little-endian CDR with a stamp at bytes 4..12
        if stamp_readable:
            tick = wire.tick_of_bytes(data, self.tick_ns)
            if self.timing is not None and topic == self.runner.sample_topic:
                self.timing.seen(tick)
            if not self._stamp_ok(topic, tick, arrival_s) or not self.runner.wants(topic, tick):
                return
        values = self.accept(topic, data)
        if values is None:
            return
        tick = self.tick_of(values)
        if not stamp_readable and (not self._stamp_ok(topic, tick, arrival_s) or not self.runner.wants(topic, tick)):
            return
        if topic == self.runner.sample_topic:
            self.arrival[tick] = arrival_s
        self.runner.put(topic, tick, values, arrival_s)

    def _stamp_ok(self, topic: str, tick: int, arrival_s: float) -> bool:
        """May a message of ``topic`` stamped ``tick`` be used? (Rejected and counted if not.)"""
        if self.lockstep:
            problem = self.runner.lockstep_stamp_problem(topic, tick)
        else:
            if topic == self.runner.sample_topic:
                self.sample_clock.note(tick, arrival_s)  # every sample of the plant (sap_leg.core.stamps)
            problem = self.sample_clock.problem(tick, arrival_s, self.watchdog_timeouts.get(topic))
        if problem is None:
            return True
        self.reject(topic, problem)
        return False

    def step(self, now_s: float | None = None) -> None:
        """Run every tick that is due; in realtime, enter the safe state when an input stopped. A live
        parameter change waits for the ticks in progress (:attr:`tick_lock`) and applies from the next."""
        with self.tick_lock:
            self._step(now_s)

    def _step(self, now_s: float | None) -> None:
        now = self.clock_s() if now_s is None else now_s
        ran = False
        for due in self.runner.due(now):
            ran = True
            self._run(due, now)
        if not ran and not self.lockstep:
            stale = self.runner.check(now)
            if self.note_stale(stale) and self.runner.pending is not None:
                self.safe_output(self.runner.pending)  # the safe answer of the tick it would run next
                self._counted(self.runner.pending, safe=True)

    def _run(self, due: Due, now: float) -> None:
        if self.stats.loops == 0:
            self.cpu_waits.mark()
            print(
                f"[{self.get_name()}] first inputs at {time.time():.6f} (unix time, s) for tick {due.tick}; running",
                flush=True,
            )
        self.stats.loop(now)
        self.apply_retune(due.tick)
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
        # late: past the watchdog of its consumers since the tick's deadline on the plant's grid (the arrival
        # of a sample a stopped process takes later is the time it took it, not when it came)
        deadline_s = self.sample_clock.origin_s + due.tick * self.schedule.tick_s
        self._counted(
            due.tick, safe=bool(due.stale), late=older_than(self.clock_s() - deadline_s, self.answer_timeout_s)
        )
        if len(self.arrival) > 16:  # samples of ticks run with a substitute, or skipped
            for tick in [t for t in self.arrival if t < due.tick]:
                del self.arrival[tick]

    def _counted(self, tick: int, *, safe: bool, late: bool = False) -> None:
        """Realtime: the verdict's count of an output for ``tick`` (sap_leg.core.realtime)."""
        if self.timing is not None and (not safe or self.safe_publishes):
            self.timing.output(tick, safe=safe, late=late)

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
            "gain_changes": self.gain_changes,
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
