"""The reference run: the four blocks chained in one process on the schedule of sap_leg.core.schedule.

It is the oracle for the graph's lockstep mode and the fast path for sweeps. :func:`simulate` runs the
whole tick loop in one compiled kernel that calls the blocks' own kernels, the ones the nodes call
through the block classes (``measure`` and ``plant_tick_into``, ``coordinator_kernel``, ``impedance_step``,
``_valve_kernel``): so it gives, bit for bit, what :func:`simulate_blocks` gives by stepping the block
objects as the nodes do, and what the lockstep graph records.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from numba import njit

from sap_leg.core.config import Scenario
from sap_leg.core.coordinator import Coordinator, coordinator_kernel
from sap_leg.core.impedance import ImpedanceController, impedance_step
from sap_leg.core.leg import forward_kinematics
from sap_leg.core.plant import Plant, measure, stiffness_steps_at
from sap_leg.core.plant_model import P_KE, plant_tick_into
from sap_leg.core.schedule import Schedule
from sap_leg.core.trace import TRACE_COLUMNS, TRACE_WIDTH, TraceRecorder, trace_from_matrix
from sap_leg.core.valve_loop import ValveLoop, _valve_kernel, torque_from_pressure

__all__ = ["RunResult", "simulate", "simulate_blocks", "warm_up"]


@dataclass(frozen=True)
class RunResult:
    """A finished run: its trace (sap_leg.core.trace fields) and the wall time of the loop (s)."""

    trace: dict[str, np.ndarray]
    wall_s: float


def warm_up(scenario: Scenario) -> None:
    """Compile (or load from numba's cache) every kernel the run uses, outside any timing."""
    simulate(scenario=scenario, duration_s=3 * scenario.schedule.tick_s * scenario.schedule.control_period_ticks)


def _blocks(
    scenario: Scenario, duration_s: float
) -> tuple[Schedule, Plant, Coordinator, ImpedanceController, ValveLoop, int, TraceRecorder]:
    """The schedule, the four blocks at their start, the number of ticks and an empty trace of a run.

    Raises:
        ValueError: a duration that is not > 0 s.
    """
    if not duration_s > 0.0:
        raise ValueError(f"duration must be > 0 s, got {duration_s}")
    schedule = Schedule.from_params(scenario.schedule)
    n = schedule.ticks_for(duration_s)
    return (
        schedule,
        Plant(scenario.plant, schedule.tick_s),
        Coordinator(scenario.coordinator, schedule.control_period_s, schedule.tick_s),
        ImpedanceController(scenario.controller, schedule.control_period_s),
        ValveLoop(scenario.valve_loop),
        n,
        TraceRecorder.for_plant(n, schedule.tick_s, scenario.plant),
    )


def simulate(*, scenario: Scenario, duration_s: float) -> RunResult:
    """Run ``scenario`` for ``duration_s`` seconds of simulated time (the compiled loop).

    Raises:
        ValueError: a non-positive duration; valve currents that are not finite (a diverged run).
    """
    schedule, plant, coordinator, controller, valve, n, recorder = _blocks(scenario, duration_s)
    matrix = np.zeros((n, TRACE_WIDTH))
    pp, vp = scenario.plant, scenario.valve_loop
    start = time.perf_counter()
    done, current = _run_ticks(
        n,
        schedule.tick_s,
        schedule.control_period_ticks,
        schedule.torque_command_lag_ticks,
        plant.state.copy(),
        plant.P.copy(),
        plant.k0sl,
        plant.noise_rms,
        pp.noise_seed,
        plant.substeps,
        plant.dt_s,
        pp.ground_stiffness_step_s,
        pp.ground_stiffness_after_step_n_per_m,
        coordinator.vector,
        coordinator.state.copy(),
        controller.vector,
        controller.state.copy(),
        vp.torque_gain_per_s,
        valve.b_hat,
        valve.e_hat,
        valve.g_n_m_per_a_s,
        vp.current_limit_a,
        valve.k0sl,
        recorder.geom,
        recorder.tare_n,
        matrix,
    )
    wall_s = time.perf_counter() - start
    if done < n:
        raise ValueError(f"valve currents must be finite, got {current}")
    return RunResult(trace=trace_from_matrix(matrix), wall_s=wall_s)


def simulate_blocks(*, scenario: Scenario, duration_s: float) -> RunResult:
    """:func:`simulate` by stepping the block objects one call at a time, as the nodes do (slow; the
    check of the compiled loop)."""
    schedule, plant, coordinator, controller, valve, n, recorder = _blocks(scenario, duration_s)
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


# trace matrix columns (sap_leg.core.trace), frozen as constants in the kernel
_T, _Q, _QD, _X, _X_D = (TRACE_COLUMNS[name] for name in ("t", "q", "qd", "x", "x_d"))
_F_E, _F_RAW, _F_D, _TAU, _TAU_D = (TRACE_COLUMNS[name] for name in ("F_e", "F_raw", "F_d", "tau", "tau_d"))
_I, _SAT, _PRESSURE, _CONTACT, _SLIP = (
    TRACE_COLUMNS[name] for name in ("i", "saturated", "pressure", "contact", "slip")
)
_PHASE, _STEP, _PHASE_START, _BELT = (TRACE_COLUMNS[name] for name in ("phase", "step_index", "phase_start", "belt"))
_THETA, _S, _GROUND, _ACTIVE, _PRED = (
    TRACE_COLUMNS[name] for name in ("theta_hat", "s", "ground_hat", "ground_active", "prediction_error")
)


@njit(cache=True)
def _run_ticks(  # type: ignore[no-untyped-def]  # a numba kernel: the arguments are the blocks' (see simulate)
    n,
    tick_s,
    period,
    lag,
    x,
    P,
    k0sl,
    noise_rms,
    noise_seed,
    substeps,
    dt_s,
    stiffness_step_s,
    stiffness_after_n_per_m,
    coord_c,
    coord_state,
    ctrl_c,
    ctrl_state,
    valve_gain,
    b_hat,
    e_hat,
    valve_g,
    current_limit_a,
    valve_k0sl,
    trace_geom,
    tare_n,
    out,
):
    """The tick loop of :func:`simulate_blocks` (schedule: sap_leg.core.schedule) on the blocks' kernels.

    Returns:
        (ticks done, the non-finite currents that stopped the run (zeros if none)).
    """
    ref = np.empty((4, 2))
    work = np.empty((5, x.shape[0]))
    commands = np.zeros((n // period + 1, 2))
    tau_d = np.zeros(2)
    theta_used, s = ctrl_state[:4].copy(), np.zeros(2)
    phase, step, start, k_now, y_now, err, active = 0, 0, 0.0, 0.0, 0.0, 0.0, False
    slipping = False
    q, qd, tau, pressure, wrench, in_contact, slip, belt = measure(
        x, P, k0sl, noise_rms, noise_seed, 0, tick_s, slipping
    )
    for k in range(n):
        if k % period == 0:  # coordinator, then controller (sap_leg.core.coordinator, .impedance)
            phase, step, start, k_now, y_now, _, err, active = coordinator_kernel(
                k, coord_c, coord_state, q, wrench, ref
            )
            tau_d, s, theta_used = impedance_step(q, qd, wrench, ref, ctrl_c, ctrl_state)
            commands[k // period] = tau_d
        measured_tau = torque_from_pressure(pressure, valve_k0sl)  # the valve loop (sap_leg.core.valve_loop)
        latest = k - lag
        command = measured_tau if latest < 0 else commands[(latest - latest % period) // period]
        current, saturated = _valve_kernel(
            valve_gain, b_hat, e_hat, valve_g, current_limit_a, command, measured_tau, qd
        )
        row = out[k]
        row[_T] = k * tick_s
        foot = forward_kinematics(q, trace_geom)
        for j in range(2):
            row[_Q + j], row[_QD + j], row[_X + j], row[_X_D + j] = q[j], qd[j], foot[j], ref[0, j]
            row[_F_RAW + j], row[_F_E + j], row[_F_D + j], row[_TAU + j] = (
                wrench[j],
                wrench[j] + tare_n[j],
                ref[3, j],
                tau[j],
            )
            row[_TAU_D + j], row[_I + j], row[_SAT + j], row[_PRESSURE + j] = (
                tau_d[j],
                current[j],
                saturated[j],
                pressure[j],
            )
            row[_S + j] = s[j]
        for j in range(4):
            row[_THETA + j] = theta_used[j]
        row[_CONTACT], row[_SLIP], row[_PHASE], row[_STEP], row[_PHASE_START], row[_BELT] = (
            in_contact,
            slip,
            phase,
            step,
            start,
            belt,
        )
        row[_GROUND], row[_GROUND + 1], row[_ACTIVE], row[_PRED] = k_now, y_now, active, err
        for j in range(2):  # the plant (sap_leg.core.plant)
            if not np.isfinite(current[j]):
                return k, current
        if stiffness_steps_at(k, tick_s, stiffness_step_s):
            P[P_KE] = stiffness_after_n_per_m
        slipping = plant_tick_into(x, current, P, substeps, dt_s, work)
        q, qd, tau, pressure, wrench, in_contact, slip, belt = measure(
            x, P, k0sl, noise_rms, noise_seed, k + 1, tick_s, slipping
        )
    return n, np.zeros(2)
