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
"""

from __future__ import annotations

from dataclasses import dataclass

from sap_leg.core.config import ScheduleParams

__all__ = ["Schedule"]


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
