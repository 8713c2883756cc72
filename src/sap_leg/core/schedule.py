"""The tick schedule: which block runs on which plant tick, and which input of which tick it consumes.

One plant tick is ``tick_s`` (1 ms). At tick k (graph time t_k = k tick_s):

1. plant: publishes the sample of t_k (joint_states, foot_wrench, actuator_state, contact).
2. coordinator, on control ticks (k % control_period_ticks == 0): consumes sample k, publishes
   reference k and ground_estimate k.
3. controller, on control ticks: consumes sample k and reference k (same tick), publishes
   torque_command k and parameter_estimate k.
4. valve loop, every tick: consumes sample k and the torque command of tick
   ``torque_command_source(k)`` (the latest control tick at or before k - lag), publishes valve_currents k.
5. plant: consumes valve_currents k, integrates [t_k, t_k+1] with them held, and moves to tick k + 1.

Both the reference run and the graph's nodes follow this, so lockstep runs reproduce the reference run.
:meth:`Schedule.inputs` names, for each block, the (topic, tick) pairs it consumes at a tick: its
subscriptions in the wiring table (sap_leg.core.wiring), in the order the graph produces them within a
tick (the plant publishes joint_states, foot_wrench, actuator_state, contact in that order; references
and torque commands come later, from the samples): the nodes wait on exactly these, in both modes
(sap_leg.core.block_runner; :class:`TickInbox` joins them by stamp).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from sap_leg.core.config import ScheduleParams
from sap_leg.core.wiring import inputs_of

__all__ = ["BLOCKS", "Schedule", "TickInbox", "WallSchedule", "sample_topic"]

BLOCKS = ("coordinator", "controller", "valve_loop")
"""The blocks that run on the plant's samples (the plant runs on the valve currents)."""


def sample_topic(block: str) -> str:
    """The input that marks each of ``block``'s ticks: its first in the wiring table, the plant's sample of
    the tick in the form the block reads (the valve loop's actuator_state, the control blocks' leg_state)."""
    return inputs_of(block)[0]


@dataclass(frozen=True)
class Schedule:
    """Tick arithmetic of the schedule above."""

    tick_s: float
    control_period_ticks: int
    torque_command_lag_ticks: int

    @classmethod
    def from_params(cls, params: ScheduleParams) -> Schedule:
        """The schedule of a scenario's ``schedule`` block."""
        return cls(params.tick_s, params.control_period_ticks, params.torque_command_lag_ticks)

    @property
    def control_period_s(self) -> float:
        """h (s)."""
        return self.tick_s * self.control_period_ticks

    def is_control_tick(self, tick: int) -> bool:
        """Do the coordinator and controller run at ``tick``?"""
        return tick % self.control_period_ticks == 0

    def torque_command_source(self, tick: int) -> int | None:
        """The control tick whose torque command the valve loop uses at ``tick`` (None: none yet)."""
        latest = tick - self.torque_command_lag_ticks
        if latest < 0:
            return None
        return latest - latest % self.control_period_ticks

    def ticks_for(self, duration_s: float) -> int:
        """Number of plant ticks (samples) in ``duration_s`` seconds."""
        return int(round(duration_s / self.tick_s))

    def stamp_s(self, tick: int) -> float:
        """Graph time of ``tick`` (s)."""
        return tick * self.tick_s

    def runs_at(self, block: str, tick: int) -> bool:
        """Does ``block`` run at ``tick``? (valve loop every tick, coordinator and controller on control ticks)."""
        return block == "valve_loop" or self.is_control_tick(tick)

    def next_run_tick(self, block: str, tick: int) -> int:
        """The first tick at or after ``tick`` at which ``block`` runs."""
        if block == "valve_loop":
            return tick
        return tick + (-tick % self.control_period_ticks)

    def inputs(self, block: str, tick: int) -> list[tuple[str, int]]:
        """What ``block`` (one of :data:`BLOCKS`) consumes at ``tick``, in the order the graph produces it."""
        return self.inputs_of(block)(tick)

    def inputs_of(self, block: str, names: tuple[str, ...] | None = None) -> Callable[[int], list[tuple[str, int]]]:
        """tick -> what ``block`` consumes at it (:meth:`inputs` without choosing the block each call): the
        block's subscriptions in the wiring table (sap_leg.core.wiring; ``names``: a node's of another graph
        of it, the robot's gait coordinator's), each of its own tick, the torque command of
        :meth:`torque_command_source`'s."""
        if block not in BLOCKS:
            raise ValueError(f"unknown block '{block}'; expected one of {', '.join(BLOCKS)}")
        names = inputs_of(block) if names is None else names
        own = tuple(name for name in names if name != "torque_command")
        if len(own) == len(names):
            return lambda tick: [(name, tick) for name in own]

        def with_command(tick: int) -> list[tuple[str, int]]:
            inputs = [(name, tick) for name in own]
            source = self.torque_command_source(tick)
            if source is not None:
                inputs.append(("torque_command", source))
            return inputs

        return with_command

    def oldest_tick_needed(self, topic: str, next_tick: int) -> int:
        """The oldest tick of ``topic`` that a block at ``next_tick`` or later can still consume: the
        torque command is consumed from the latest control tick (lag included), every other input at
        its own tick."""
        if topic == "torque_command":
            source = self.torque_command_source(next_tick)
            return 0 if source is None else source
        return next_tick


@dataclass
class TickInbox:
    """Values received per topic and tick, for a block waiting on the inputs of its ticks."""

    values: dict[str, dict[int, Any]] = field(default_factory=dict)

    def put(self, topic: str, tick: int, value: Any) -> None:
        """Store ``value`` of ``topic`` for ``tick`` (a repeat replaces the earlier one)."""
        self.values.setdefault(topic, {})[tick] = value

    def missing(self, inputs: list[tuple[str, int]]) -> list[tuple[str, int]]:
        """The inputs not received yet."""
        return [(topic, tick) for topic, tick in inputs if tick not in self.values.get(topic, ())]

    def take(self, inputs: list[tuple[str, int]]) -> dict[str, Any]:
        """The values of ``inputs`` by topic (all must be present)."""
        return {topic: self.values[topic][tick] for topic, tick in inputs}

    def prune(self, topic: str, below_tick: int) -> None:
        """Forget ``topic``'s values of ticks before ``below_tick``."""
        ticks = self.values.get(topic)
        if ticks:
            for tick in [t for t in ticks if t < below_tick]:
                del ticks[tick]


@dataclass
class WallSchedule:
    """Periods of a realtime loop on a fixed wall-clock grid, started at ``origin_s``.

    ``advance(now)`` tells how many periods have begun since the last call: 0 (nothing to do), 1 (on
    time), more (periods were skipped). The grid never shifts with late calls (rclpy's EventsExecutor
    re-arms a timer from its late call; a plain 1 kHz timer drifted to ~965 Hz under load here).
    ``done`` is the index of the last period handled (-1: none yet).
    """

    period_s: float
    origin_s: float
    done: int = -1

    def advance(self, now_s: float) -> int:
        """Periods begun since the last call, marking them handled."""
        current = int((now_s - self.origin_s) // self.period_s)
        begun = max(0, current - self.done)
        self.done = max(self.done, current)
        return begun
