"""The reference run: the four blocks chained in one process on the schedule of sap_leg.core.schedule.

It is the oracle for the graph's lockstep mode and the fast path for sweeps. :func:`simulate` runs the
whole tick loop in one compiled kernel that calls the blocks' own kernels, the ones the nodes call
through the block classes (``measure`` and ``plant_tick_into``, ``coordinator_kernel``,
``controller_kernel``, ``_valve_kernel``): so it gives, bit for bit, what :func:`simulate_blocks` gives by
stepping the block objects as the nodes do, and what the lockstep graph records.

A scenario's faults (sap_leg.core.config.Fault) stop a block for a window as a stalled or killed node is
stopped on a realtime graph, and the nodes' watchdogs then act as they do there, judged by the age in
ticks of each consumer's newest input (the stamp age of sap_leg.core.block_runner): the valve loop
sends zero currents once its newest torque command is older than torque_command_timeout_s, the plant
applies zero current once its newest currents are older than current_timeout_s, the controller
commands zero torque (and does not adapt) once its newest reference is older than reference_timeout_s.
A frozen block resumes with the state it stopped with; a restarted one from its configured start. In a
run without faults no input is ever that old: the nominal run is the same with or without these rules.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np
from numba import njit

from sap_leg.core.config import FAULT_BLOCKS, Scenario
from sap_leg.core.coordinator import Coordinator, coordinator_kernel
from sap_leg.core.impedance import ImpedanceController, controller_kernel
from sap_leg.core.leg import forward_kinematics
from sap_leg.core.plant import PlantBlock, make_plant, measure, stiffness_steps_at
from sap_leg.core.plant_model import P_KE, plant_tick_into
from sap_leg.core.schedule import Schedule
from sap_leg.core.signals import TorqueCommand, ValveCommand
from sap_leg.core.trace import TRACE_COLUMNS, TRACE_WIDTH, TraceRecorder, trace_from_matrix
from sap_leg.core.valve_loop import ValveLoop, _valve_kernel, torque_from_pressure
from sap_leg.core.watchdog import older_than
from sap_leg.core.wiring import reentry_gap_s

__all__ = ["FaultGate", "FaultWindows", "RunResult", "simulate", "simulate_blocks", "warm_up"]

_COORDINATOR, _CONTROLLER, _VALVE = (FAULT_BLOCKS.index(b) for b in ("coordinator", "controller", "valve_loop"))
_NEVER = -(10**9)
"""The tick of an input never received: older than any timeout."""


@dataclass(frozen=True)
class RunResult:
    """A finished run: its trace (sap_leg.core.trace fields) and the wall time of the loop (s)."""

    trace: dict[str, np.ndarray]
    wall_s: float


@dataclass(frozen=True)
class FaultWindows:
    """A scenario's faults in ticks, as the kernel takes them: per fault its block (index in FAULT_BLOCKS),
    first and first-after tick, and whether the block restarts (1) or resumes (0)."""

    block: np.ndarray
    first: np.ndarray
    after: np.ndarray
    restart: np.ndarray

    @classmethod
    def of(cls, scenario: Scenario, tick_s: float) -> FaultWindows:
        faults = scenario.faults
        return cls(
            np.array([FAULT_BLOCKS.index(f.block) for f in faults], dtype=np.int64),
            np.array([int(round(f.from_s / tick_s)) for f in faults], dtype=np.int64),
            np.array([int(round((f.from_s + f.for_s) / tick_s)) for f in faults], dtype=np.int64),
            np.array([1 if f.kind == "restart" else 0 for f in faults], dtype=np.int64),
        )


_RUNNING, _FROZEN, _RESTARTING = 0, 1, 2
"""What a fault window makes of a block at a tick: nothing, stopped, stopped to start again from its start."""


@njit(cache=True)
def _fault_at(
    block: int, tick: int, fault_block: np.ndarray, first: np.ndarray, after: np.ndarray, restart: np.ndarray
) -> int:
    """_RUNNING, _FROZEN or _RESTARTING: ``block`` at ``tick`` under the fault windows."""
    state = _RUNNING
    for i in range(fault_block.shape[0]):
        if fault_block[i] == block and first[i] <= tick < after[i]:
            state = max(state, _RESTARTING if restart[i] != 0 else _FROZEN)
    return state


class FaultGate:
    """The block paths' (simulate_blocks, the robot's simulate_quadruped_blocks) rule of the fault windows:
    whether a block runs at a tick, and a restarted block reset (``resets[block]()``) at its first run after
    its window, as the compiled kernels do with _fault_at and their restart flags."""

    def __init__(self, windows: FaultWindows, resets: Mapping[int, Callable[[], None]]) -> None:
        self.windows = windows
        self.resets = resets
        self.restart_due: set[int] = set()

    def runs(self, block: int, k: int) -> bool:
        """Block ``block`` (its number in the windows) is not stopped at tick ``k``."""
        f = self.windows
        fault = _fault_at(block, k, f.block, f.first, f.after, f.restart)
        if fault != _RUNNING:
            if fault == _RESTARTING:
                self.restart_due.add(block)
            return False
        if block in self.restart_due:
            self.restart_due.discard(block)
            reset = self.resets.get(block)
            if reset is not None:
                reset()
        return True


@njit(cache=True)
def _stale(age_ticks: int, tick_s: float, timeout_s: float) -> bool:
    """A consumer's watchdog: is an input whose newest message is ``age_ticks`` old older than its timeout?"""
    return older_than(age_ticks * tick_s, timeout_s)


def warm_up(scenario: Scenario) -> None:
    """Compile (or load from numba's cache) every kernel the run uses, outside any timing."""
    simulate(scenario=scenario, duration_s=3 * scenario.schedule.tick_s * scenario.schedule.control_period_ticks)


def _blocks(
    scenario: Scenario, duration_s: float
) -> tuple[Schedule, PlantBlock, Coordinator, ImpedanceController, ValveLoop, int, TraceRecorder]:
    """The schedule, the four blocks at their start, the number of ticks and an empty trace of a run.

    Raises:
        ValueError: a duration that is not > 0 s.
    """
    if not duration_s > 0.0:
        raise ValueError(f"duration must be > 0 s, got {duration_s}")
    schedule = Schedule.from_params(scenario.schedule)
    n = schedule.ticks_for(duration_s)
    safety = scenario.safety
    return (
        schedule,
        make_plant(scenario.plant, schedule.tick_s),
        Coordinator(
            scenario.coordinator, schedule.control_period_s, schedule.tick_s, reentry_gap_s("coordinator", safety)
        ),
        ImpedanceController(
            scenario.controller, schedule.control_period_s, schedule.tick_s, reentry_gap_s("controller", safety)
        ),
        ValveLoop(scenario.valve_loop),
        n,
        TraceRecorder.for_plant(n, schedule.tick_s, scenario.plant),
    )


def simulate(*, scenario: Scenario, duration_s: float) -> RunResult:
    """Run ``scenario`` for ``duration_s`` seconds of simulated time (the compiled loop; on the mujoco
    backend, :func:`simulate_blocks`).

    Raises:
        ValueError: a non-positive duration; valve currents that are not finite (a diverged run).
    """
    if scenario.plant.backend != "numba":  # the compiled loop holds the numba plant's kernels
        return simulate_blocks(scenario=scenario, duration_s=duration_s)
    schedule, plant, coordinator, controller, valve, n, recorder = _blocks(scenario, duration_s)
    matrix = np.zeros((n, TRACE_WIDTH))
    pp, vp, sp = scenario.plant, scenario.valve_loop, scenario.safety
    faults = FaultWindows.of(scenario, schedule.tick_s)
    timeouts = np.array([sp.reference_timeout_s, sp.torque_command_timeout_s, sp.current_timeout_s])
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
        timeouts,
        faults.block,
        faults.first,
        faults.after,
        faults.restart,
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
    tick_s, safety = schedule.tick_s, scenario.safety
    f = FaultWindows.of(scenario, tick_s)
    commands: dict[int, np.ndarray] = {}
    last_ref_tick = last_cmd_tick = last_cur_tick = _NEVER
    safe_output = False
    sample = plant.sample()
    start = time.perf_counter()
    runs = FaultGate(f, {_COORDINATOR: coordinator.reset, _CONTROLLER: controller.reset}).runs

    for k in range(n):
        if schedule.is_control_tick(k):
            if runs(_COORDINATOR, k):
                ref, ground = coordinator.step(sample)
                last_ref_tick = k
            if runs(_CONTROLLER, k):
                if _stale(k - last_ref_tick, tick_s, safety.reference_timeout_s):
                    command = TorqueCommand(tick=k, tau_d_n_m=np.zeros(2))  # its safe output; no adaptation
                else:
                    command, estimate = controller.step(sample, ref)
                commands[k] = command.tau_d_n_m
                last_cmd_tick = k
        if runs(_VALVE, k):
            source = schedule.torque_command_source(k)
            held = [j for j in commands if source is not None and j <= source]
            tau_d = None if not held else commands[max(held)]
            for old in [j for j in held if j < max(held)]:
                del commands[old]
            safe_output = tau_d is not None and _stale(k - last_cmd_tick, tick_s, safety.torque_command_timeout_s)
            if safe_output:
                valve_command = ValveCommand(tick=k, current_a=np.zeros(2), saturated=np.zeros(2, dtype=bool))
            else:
                valve_command = valve.step(tau_d, sample)
            last_cur_tick = k
        applied_stale = _stale(k - last_cur_tick, tick_s, safety.current_timeout_s)
        recorder.add(sample, ref, ground, command, estimate, valve_command, safe_state=applied_stale or safe_output)
        sample = plant.step(np.zeros(2) if applied_stale else valve_command.current_a)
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
_SAFE = TRACE_COLUMNS["safe_state"]


@njit(cache=True)
def write_trace_row(  # type: ignore[no-untyped-def]  # a numba kernel: one tick's values, as TraceRecorder.add
    row,
    t_s,
    q,
    qd,
    wrench,
    tau,
    pressure,
    ref,
    tau_d,
    current,
    saturated,
    s,
    theta_used,
    trace_geom,
    tare_n,
    in_contact,
    slip,
    belt,
    phase,
    step,
    start,
    k_now,
    y_now,
    active,
    err,
    safe_state,
):
    """One tick of the trace matrix (sap_leg.core.trace's columns): what :meth:`TraceRecorder.add` records."""
    row[_T] = t_s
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
    row[_SAFE] = safe_state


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
    timeouts,
    fault_block,
    fault_first,
    fault_after,
    fault_restart,
    out,
):
    """The tick loop of :func:`simulate_blocks` (schedule: sap_leg.core.schedule) on the blocks' kernels;
    ``timeouts``: the reference, torque command and current watchdog timeouts (s); the fault windows of
    :class:`FaultWindows`.

    Returns:
        (ticks done, the non-finite currents that stopped the run (zeros if none)).
    """
    ref = np.empty((4, 2))
    work = np.empty((5, x.shape[0]))
    commands = np.zeros((n // period + 1, 2))
    published = np.zeros(n // period + 1, dtype=np.bool_)
    coord_start, ctrl_start = coord_state.copy(), ctrl_state.copy()
    restart_due = np.zeros(3, dtype=np.bool_)
    tau_d = np.zeros(2)
    current, saturated = np.zeros(2), np.zeros(2, dtype=np.bool_)
    theta_used, s = ctrl_state[:4].copy(), np.zeros(2)
    phase, step, start, k_now, y_now, err, active = 0, 0, 0.0, 0.0, 0.0, 0.0, False
    last_ref = last_cmd = last_cur = _NEVER
    safe_output = False
    slipping = False
    q, qd, tau, pressure, wrench, in_contact, slip, belt = measure(
        x, P, k0sl, noise_rms, noise_seed, 0, tick_s, slipping
    )
    for k in range(n):
        runs = np.ones(3, dtype=np.bool_)
        for b in range(3):  # stopped blocks; a restarted one starts from its start at its first run
            fault = _fault_at(b, k, fault_block, fault_first, fault_after, fault_restart)
            if fault != _RUNNING:
                runs[b] = False
                restart_due[b] = restart_due[b] or fault == _RESTARTING
        if k % period == 0:  # coordinator, then controller (sap_leg.core.coordinator, .impedance)
            if runs[_COORDINATOR]:
                if restart_due[_COORDINATOR]:
                    restart_due[_COORDINATOR] = False
                    coord_state[:] = coord_start
                phase, step, start, k_now, y_now, _, err, active = coordinator_kernel(
                    k, coord_c, coord_state, q, wrench, ref
                )
                last_ref = k
            if runs[_CONTROLLER]:
                if restart_due[_CONTROLLER]:
                    restart_due[_CONTROLLER] = False
                    ctrl_state[:] = ctrl_start
                if _stale(k - last_ref, tick_s, timeouts[0]):
                    tau_d = np.zeros(2)  # its safe output: zero torque, no adaptation
                else:
                    tau_d, s, theta_used = controller_kernel(
                        k, phase, start, q, qd, tau, wrench, ref, ctrl_c, ctrl_state
                    )
                commands[k // period] = tau_d
                published[k // period] = True
                last_cmd = k
        if runs[_VALVE]:  # the valve loop (sap_leg.core.valve_loop), on the newest command it may use
            measured_tau = torque_from_pressure(pressure, valve_k0sl)
            latest = k - lag  # the schedule's source tick: the newest command published at or before it
            index = (latest - latest % period) // period if latest >= 0 else -1
            while index >= 0 and not published[index]:
                index -= 1
            command = measured_tau if index < 0 else commands[index]  # none yet: hold the present torque
            safe_output = index >= 0 and _stale(k - last_cmd, tick_s, timeouts[1])
            if safe_output:
                current, saturated = np.zeros(2), np.zeros(2, dtype=np.bool_)
            else:
                current, saturated = _valve_kernel(
                    valve_gain, b_hat, e_hat, valve_g, current_limit_a, command, measured_tau, qd
                )
            last_cur = k
        applied_stale = _stale(k - last_cur, tick_s, timeouts[2])
        write_trace_row(
            out[k],
            k * tick_s,
            q,
            qd,
            wrench,
            tau,
            pressure,
            ref,
            tau_d,
            current,
            saturated,
            s,
            theta_used,
            trace_geom,
            tare_n,
            in_contact,
            slip,
            belt,
            phase,
            step,
            start,
            k_now,
            y_now,
            active,
            err,
            applied_stale or safe_output,
        )
        applied = np.zeros(2) if applied_stale else current
        for j in range(2):  # the plant (sap_leg.core.plant)
            if not np.isfinite(applied[j]):
                return k, applied
        if stiffness_steps_at(k, tick_s, stiffness_step_s):
            P[P_KE] = stiffness_after_n_per_m
        slipping = plant_tick_into(x, applied, P, substeps, dt_s, work)
        q, qd, tau, pressure, wrench, in_contact, slip, belt = measure(
            x, P, k0sl, noise_rms, noise_seed, k + 1, tick_s, slipping
        )
    return n, np.zeros(2)
