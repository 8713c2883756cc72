"""When a block of the graph runs, in both modes: on the inputs of its next tick, as the schedule names them.

A node asks :meth:`BlockRunner.wants` whether a message (topic, tick of its stamp) can be consumed at all
(a controller never consumes the samples of the two ticks between control ticks: it does not even decode
them), hands every accepted one to :meth:`BlockRunner.put` with its arrival time, and asks
:meth:`BlockRunner.due` what to run now. The block's next tick runs once every input the schedule names
for it has arrived (sap_leg.core.schedule), in tick order, each tick once: that is all of lockstep mode,
and it makes lockstep runs equal the reference run.

Realtime mode (the plant ticks on the wall clock) adds two things on the same path:

- A late input does not hold the block past the next sample: once a sample newer than the pending tick's
  has been seen, the pending tick runs with the freshest value held of each input still missing (counted
  in ``substituted``). A tick whose own sample never came (rejected, lost), or whose required input was
  never received at all, is skipped (counted in ``skipped``). So every sample is answered once, in
  order, and no answer waits for one that would come too late to matter; and a pending tick more than
  its sample's watchdog timeout behind the newest sample is skipped with those between (a stopped
  process's backlog: its answers would come too late to be used).
- The watchdog (sap_leg.core.watchdog) judges the watched inputs by the arrival times of their accepted
  messages and by their stamps against the newest sample's (a torque command of a sample older than
  its timeout is stale even if it arrived just now): a tick run while one is stale carries it in
  :attr:`Due.stale` (the node publishes its safe output instead), and :meth:`next_check_s` tells the
  node when to look again if no message wakes it.

:meth:`wait_topics` tells the node which subscriptions can complete the pending tick: the last missing
input in the order of production (its arrival implies the earlier ones', which the node takes in the same
drain), and in realtime the sample topic too while a tick waits for a later input, so that a newer sample
is noticed. A controller is therefore woken once per control tick, by its reference, not per sample.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, NamedTuple

from sap_leg.core.schedule import Schedule, TickInbox, sample_topic
from sap_leg.core.watchdog import Watchdog

__all__ = ["BlockRunner", "Due"]

MIN_CHECK_S = 2.0e-4
"""Realtime: the earliest the node is asked to look at its watchdog again (s), so that a wait never spins."""


class Due(NamedTuple):
    """One tick to run now.

    Attributes:
        tick: the tick (its outputs are stamped with it).
        values: topic -> value received for this tick, or the freshest held (see ``substituted``); None
            for an optional input never received.
        stale: realtime: watched inputs stale at this run (name -> age, s): run the safe output instead.
        substituted: realtime: inputs whose own value for this tick had not arrived in time.
    """

    tick: int
    values: dict[str, Any]
    stale: dict[str, float]
    substituted: tuple[str, ...]


@dataclass
class BlockRunner:
    """The pending tick of one block and the inputs received for it.

    Args:
        schedule: the run's schedule.
        block: ``coordinator``, ``controller`` or ``valve_loop``.
        realtime: realtime mode (substitution of late inputs, watchdog); lockstep otherwise.
        watchdog: realtime: timeouts of the watched inputs.
        optional: inputs the block can run without (realtime, before the first one arrives).
        inputs: the block's subscriptions in production order (None: the single leg's node of the block's
            name); the first is the sample that marks each tick.
    """

    schedule: Schedule
    block: str
    realtime: bool
    watchdog: Watchdog = field(default_factory=lambda: Watchdog({}))
    optional: tuple[str, ...] = ()
    inputs: tuple[str, ...] | None = None
    pending: int | None = None
    inbox: TickInbox = field(default_factory=TickInbox)
    latest: dict[str, tuple[int, Any]] = field(default_factory=dict)
    """topic -> (tick, value) of its newest accepted message."""
    arrival_s: dict[str, float] = field(default_factory=dict)
    """topic -> arrival time (s) of its newest accepted message."""
    newest_sample_tick: int | None = None
    """The tick of the newest sample seen (consumed or not; None: none yet)."""
    runs: int = 0
    substituted: int = 0
    skipped: int = 0

    def __post_init__(self) -> None:
        # both modes start at the first sample seen: in a lockstep graph that is tick 0 (the plant
        # publishes nothing before every node is matched, and waits for each tick's answers); a replay
        # (sap_leg.tools.ros.replay) starts a node at the first tick its recording answered
        self._every_tick = self.block == "valve_loop"
        self._step = 1 if self._every_tick else self.schedule.control_period_ticks
        self._inputs = self.schedule.inputs_of(self.block, self.inputs)
        self.sample_topic = sample_topic(self.block) if self.inputs is None else self.inputs[0]
        """The input that marks each tick (the block's first: the valve loop's actuator_state, the control
        blocks' leg_state; the robot's gait coordinator: its first leg's)."""

    # --- input ---------------------------------------------------------------------------------
    def wants(self, topic: str, tick: int) -> bool:
        """Can a run at or after the pending tick consume ``topic`` of ``tick``? (Notes a sample's tick;
        the first sample seen sets the first tick to run.)"""
        if topic == self.sample_topic and (self.newest_sample_tick is None or tick > self.newest_sample_tick):
            self.newest_sample_tick = tick
            if self.pending is None:
                self.pending = self.schedule.next_run_tick(self.block, tick)
                self._prune()
        if topic == "torque_command":
            return self.pending is None or tick >= self.schedule.oldest_tick_needed(topic, self.pending)
        if not (self._every_tick or tick % self._step == 0):
            return False
        return self.pending is None or tick >= self.pending

    def lockstep_stamp_problem(self, topic: str, tick: int) -> str | None:
        """Lockstep: why a message of ``topic`` stamped ``tick`` must not be used (a tick the block has
        already processed, or a second message for a tick it holds one for), or None."""
        if topic in self.inbox.values and tick in self.inbox.values[topic]:
            return f"a second message for tick {tick}"
        consumed = topic == "torque_command" or self._every_tick or tick % self._step == 0
        if consumed and self.pending is not None and tick < self.schedule.oldest_tick_needed(topic, self.pending):
            return f"for tick {tick}, already processed (the block is at tick {self.pending})"
        return None

    def put(self, topic: str, tick: int, value: Any, arrival_s: float) -> None:
        """An accepted message of ``topic`` for ``tick``, which :meth:`wants`, arrived at ``arrival_s``."""
        held = self.latest.get(topic)
        if held is None or tick >= held[0]:
            self.latest[topic] = (tick, value)
            self.arrival_s[topic] = arrival_s
        self.inbox.put(topic, tick, value)

    # --- what to run ---------------------------------------------------------------------------
    def due(self, now_s: float) -> list[Due]:
        """The ticks to run now, in order (the pending tick moves past each)."""
        out: list[Due] = []
        self._catch_up()
        while self.pending is not None:
            needed = self._inputs(self.pending)
            missing = self.inbox.missing(needed)
            substituted: tuple[str, ...] = ()
            if not missing:
                values = self.inbox.take(needed)
            elif self.realtime and self.newest_sample_tick is not None and self.newest_sample_tick > self.pending:
                if (self.sample_topic, self.pending) in missing:  # this tick's sample never came: nothing to answer
                    self.skipped += 1
                    self._advance()
                    continue
                fresh, substituted = self._freshest(needed, missing)
                if fresh is None:
                    self.skipped += 1
                    self._advance()
                    continue
                values = fresh
                self.substituted += 1
            else:
                break
            stale = self.check(now_s, arm=True) if self.realtime else {}
            out.append(Due(self.pending, values, stale, substituted))
            self.runs += 1
            self._advance()
        return out

    def _catch_up(self) -> None:
        """Realtime: a pending tick further behind the newest sample than the sample's timeout is one no answer
        can still serve (the plant refuses currents that old; a stopped process finds a second of samples
        the kernel held for it): go on from the oldest run tick within the timeout, the ticks before skipped."""
        timeout_s = self.watchdog.timeouts_s.get(self.sample_topic)
        if not self.realtime or timeout_s is None or self.pending is None or self.newest_sample_tick is None:
            return
        oldest = self.newest_sample_tick - int(timeout_s / self.schedule.tick_s + 1e-9)
        if self.pending >= oldest:
            return
        resume = self.schedule.next_run_tick(self.block, oldest)
        self.skipped += len(range(self.pending, resume, self._step))
        self.pending = resume
        self._prune()

    def _freshest(
        self, needed: list[tuple[str, int]], missing: list[tuple[str, int]]
    ) -> tuple[dict[str, Any] | None, tuple[str, ...]]:
        """Values of ``needed``: those received, the freshest held for ``missing`` (None: cannot run)."""
        values = self.inbox.take([key for key in needed if key not in missing])
        for topic, _ in missing:
            held = self.latest.get(topic)
            if held is None and topic not in self.optional:
                return None, ()
            values[topic] = None if held is None else held[1]
        return values, tuple(topic for topic, _ in missing)

    def _advance(self) -> None:
        assert self.pending is not None
        self.pending += self._step
        self._prune()

    def _prune(self) -> None:
        """Forget inputs older than the pending tick or any later one can consume."""
        assert self.pending is not None
        for topic in self.inbox.values:
            self.inbox.prune(topic, self.schedule.oldest_tick_needed(topic, self.pending))

    # --- waiting -------------------------------------------------------------------------------
    def wait_topics(self) -> tuple[str, ...]:
        """The topics whose next message can make the pending tick due (see the module's docstring)."""
        sample = self.sample_topic
        if self.pending is None:
            return (sample,)
        missing = self.inbox.missing(self._inputs(self.pending))
        if not missing:
            return (sample,)
        last = missing[-1][0]
        if self.realtime and last != sample and (sample, self.pending) not in missing:
            return (last, sample)  # the sample is in, a later input is awaited: a newer sample ends the wait
        return (last,)

    def check(self, now_s: float, *, arm: bool = False) -> dict[str, float]:
        """Realtime: the watched inputs stale at ``now_s`` (name -> age, s). Before the first run it
        gives {} unless ``arm`` (a run arms the watchdog)."""
        if not self.realtime or (self.watchdog.armed_s is None and not arm):
            return {}
        newest = self.newest_sample_tick
        stamp_ages = (
            {}
            if newest is None
            else {
                topic: (newest - self.latest[topic][0]) * self.schedule.tick_s
                for topic in self.watchdog.timeouts_s
                if topic in self.latest
            }
        )
        return self.watchdog.check(now_s, self.arrival_s, stamp_ages)

    def next_check_s(self, now_s: float, idle_s: float) -> float:
        """Realtime: how long (s) the node may wait for a message before it looks at the watchdog again:
        until the first watched input would turn stale, or ``idle_s`` while one is stale or none armed."""
        armed = self.watchdog.armed_s
        if not self.realtime or armed is None or self.watchdog.stale:
            return idle_s
        first = min(self.arrival_s.get(topic, armed) + timeout for topic, timeout in self.watchdog.timeouts_s.items())
        return min(idle_s, max(MIN_CHECK_S, first - now_s + MIN_CHECK_S))
