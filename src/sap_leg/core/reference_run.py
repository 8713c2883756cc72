"""The reference run: the four blocks chained in one process on the schedule of sap_leg.core.schedule.

It is the oracle for the graph's lockstep mode and the fast path for sweeps.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from sap_leg.core.config import Scenario
from sap_leg.core.coordinator import Coordinator
from sap_leg.core.impedance import ImpedanceController
from sap_leg.core.plant import Plant
from sap_leg.core.schedule import Schedule
from sap_leg.core.trace import TraceRecorder
from sap_leg.core.valve_loop import ValveLoop

__all__ = ["RunResult", "simulate", "warm_up"]


@dataclass(frozen=True)
class RunResult:
    """A finished run: its trace (sap_leg.core.trace fields) and the wall time of the loop (s)."""

    trace: dict[str, np.ndarray]
    wall_s: float


def warm_up(scenario: Scenario) -> None:
    """Compile (or load from numba's cache) every kernel the run uses, outside any timing."""
    simulate(scenario=scenario, duration_s=3 * scenario.schedule.tick_s * scenario.schedule.control_period_ticks)


def simulate(*, scenario: Scenario, duration_s: float) -> RunResult:
    """Run ``scenario`` for ``duration_s`` seconds of simulated time.

    Raises:
        ValueError: a non-positive duration.
    """
    if not duration_s > 0.0:
        raise ValueError(f"duration must be > 0 s, got {duration_s}")
    schedule = Schedule.from_params(scenario.schedule)
    plant = Plant(scenario.plant, schedule.tick_s)
    coordinator = Coordinator(scenario.coordinator, schedule.control_period_s, schedule.tick_s)
    controller = ImpedanceController(scenario.controller, schedule.control_period_s)
    valve = ValveLoop(scenario.valve_loop)
    n = schedule.ticks_for(duration_s)
    recorder = TraceRecorder.for_plant(n, schedule.tick_s, scenario.plant)
    commands: dict[int, np.ndarray] = {}
    sample = plant.sample()
    start = time.perf_counter()
    for k in range(n):
        if schedule.is_control_tick(k):
            ref, ground = coordinator.step(sample)
            command, estimate = controller.step(sample, ref)
            commands[k] = command.tau_d_n_m
        source = schedule.torque_command_source(k)
        tau_d = None if source is None else commands[source]
        for old in [j for j in commands if source is not None and j < source]:
            del commands[old]
        valve_command = valve.step(tau_d, sample)
        recorder.add(sample, ref, ground, command, estimate, valve_command)
        sample = plant.step(valve_command.current_a)
    wall_s = time.perf_counter() - start
    return RunResult(trace=recorder.arrays(), wall_s=wall_s)
