"""The quadruped in process: Fig. 6's coordinator level for four legs, and the robot's reference run.

The body level (:class:`BodyLevel`) is the robot's coordinator: the gait (each leg's place in the cycle,
sap_leg.core.config.robot.GAIT_OFFSETS), one trajectory generator and stage II estimator per leg (the
paper's :class:`~sap_leg.core.coordinator.Coordinator`, unchanged but for where its contact force
reference comes from) and the stance legs' force references: the robot's weight, plus a PD on the trunk's
height and pitch, shared among the legs on the belt,

    F = W A^T (A W A^T)^-1 [W_g + K_h (h* - h) - B_h h',  -K_p theta - B_p theta' - K_i int theta],
    A = [1 ...; x_i ...],

the least sum of F_i^2 / w_i that carries the body (w_i: a leg's stance weight, 1 in stance, ramped over
``load_ramp_s`` after touchdown and before lift-off, 0 in swing; x_i: its foot along the trunk). Each leg
keeps its own stage I controller and valve loop, the bench's. :func:`simulate_quadruped` steps the robot
on one schedule (sap_leg.core.schedule), as the reference run steps the bench.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from sap_leg.core.config.robot import GAIT_OFFSETS, LEGS, RobotScenario
from sap_leg.core.coordinator import Coordinator
from sap_leg.core.gait import cycloid_kernel, phase_kernel
from sap_leg.core.impedance import ImpedanceController
from sap_leg.core.leg import fk_scalar
from sap_leg.core.metrics import scenario_metrics
from sap_leg.core.plant_quadruped import BodyState, QuadrupedPlant
from sap_leg.core.schedule import Schedule
from sap_leg.core.signals import GroundEstimate, ParameterEstimate, Phase, Reference, SensorSample, TorqueCommand
from sap_leg.core.trace import TraceRecorder
from sap_leg.core.valve_loop import ValveLoop

__all__ = [
    "BodyLevel",
    "QuadrupedResult",
    "leg_starts",
    "quadruped_metrics",
    "robot_weight_n",
    "simulate_quadruped",
]


BODY_SETTLE_S = 1.0  # s: the body's metrics start after the first second (the robot is set down on its feet)


def robot_weight_n(scenario: RobotScenario) -> float:
    """The whole robot's weight (N): trunk, and each leg's links and pad."""
    p = scenario.leg.plant
    leg = sum(p.link_masses_kg) + p.pad_mass_kg
    return (scenario.robot.trunk_mass_kg + len(LEGS) * leg) * p.gravity_m_s2


def leg_starts(scenario: RobotScenario) -> list[tuple[float, float]]:
    """Each leg's (gait offset (s), foot x at the end of phase (a) (m)): where its gait puts its foot when
    it enters the cycle that far in, so it stands there in phase (a) and the gait goes on from it."""
    r, c = scenario.robot, scenario.leg.coordinator
    out = []
    for fraction in GAIT_OFFSETS[r.gait]:
        offset = fraction * r.cycle_s
        if offset <= r.swing_s:  # in its swing: on the cycloid, tau s after lift-off
            ref = np.empty((3, 2))
            cycloid_kernel(c.step_length_m, c.swing_s, c.swing_start_x_m, 0.0, offset, ref)
            x = float(ref[0, 0])
        else:  # in its contact: following the belt back from touchdown, eq (33)
            x = c.swing_start_x_m + c.step_length_m - c.step_length_m / c.contact_s * (offset - r.swing_s)
        out.append((offset, x))
    return out


def _smoothstep(x: float) -> float:
    x = min(max(x, 0.0), 1.0)
    return x * x * (3.0 - 2.0 * x)


class BodyLevel:
    """``step(samples, body) -> [(Reference, GroundEstimate) a leg]`` once per control period."""

    def __init__(self, scenario: RobotScenario, schedule: Schedule) -> None:
        self.scenario = scenario
        r, c = scenario.robot, scenario.leg.coordinator
        self.weight_n = robot_weight_n(scenario)
        self.coordinators = []
        self.starts = leg_starts(scenario)
        for offset, x in self.starts:
            params = dataclasses.replace(c, initial_foot_position_m=(x, -r.trunk_height_m))
            self.coordinators.append(
                Coordinator(
                    params,
                    schedule.control_period_s,
                    schedule.tick_s,
                    external_force=True,
                    gait_offset_s=offset,
                    phase_a_end_x_m=x,
                )
            )
        self._last_forces: np.ndarray | None = None
        self._pitch_integral = 0.0  # rad s
        self._h = schedule.control_period_s
        self.forces_n = np.zeros(len(LEGS))

    def stance_weights(self, t_s: float) -> np.ndarray:
        """Each leg's share weight at graph time ``t_s``: 1 standing, 0 in swing, ramped in contact."""
        r = self.scenario.robot
        w = np.zeros(len(LEGS))
        for leg, (offset, _) in enumerate(self.starts):
            if t_s < r.initial_phase_s:
                w[leg] = 1.0
                continue
            phase, _, start = phase_kernel(t_s + offset, r.initial_phase_s, r.swing_s, r.contact_s)
            if phase != Phase.CONTACT:
                continue
            tau = t_s + offset - start
            if r.load_ramp_s <= 0.0:
                w[leg] = 1.0
            else:
                w[leg] = min(_smoothstep(tau / r.load_ramp_s), _smoothstep((r.contact_s - tau) / r.load_ramp_s))
        return w

    def allocate(self, t_s: float, body: BodyState, feet_x_m: np.ndarray) -> np.ndarray:
        """The stance legs' vertical force references (N) at ``t_s`` for the trunk's state ``body``."""
        r = self.scenario.robot
        w = self.stance_weights(t_s)
        height, pitch = body.height_m, body.pitch_rad
        rate, pitch_rate = body.height_rate_m_s, body.pitch_rate_rad_s
        lift = (
            self.weight_n + r.height_stiffness_n_per_m * (r.trunk_height_m - height) - r.height_damping_n_s_per_m * rate
        )
        moment = (
            -r.pitch_stiffness_n_m_per_rad * pitch
            - r.pitch_damping_n_m_s_per_rad * pitch_rate
            - r.pitch_integral_n_m_per_rad_s * self._pitch_integral
        )
        x = (np.asarray(r.hip_x_m) + feet_x_m) * math.cos(pitch)
        a = np.vstack([np.ones(len(LEGS)), x])
        aw = a * w
        forces = aw.T @ np.linalg.pinv(aw @ a.T) @ np.array([lift, moment])
        return np.asarray(np.maximum(forces, 0.0))  # a foot can only push

    def step(self, samples: list[SensorSample], body: BodyState) -> list[tuple[Reference, GroundEstimate]]:
        t = samples[0].tick * self.scenario.leg.schedule.tick_s
        geom = self.coordinators[0].geom
        feet_x = np.array([fk_scalar(s.q_rad[0], s.q_rad[1], geom[0], geom[1])[0] for s in samples])
        forces = self.allocate(t, body, feet_x)
        self._pitch_integral += self._h * body.pitch_rad
        rates = np.zeros(len(LEGS)) if self._last_forces is None else (forces - self._last_forces) / self._h
        self._last_forces = forces
        self.forces_n = forces
        out = []
        for coordinator, sample, force, rate in zip(self.coordinators, samples, forces, rates):
            coordinator.set_force(float(force), float(rate))
            out.append(coordinator.step(sample))
        return out


@dataclass(frozen=True)
class QuadrupedResult:
    """Per-leg traces (sap_leg.core.trace fields), the body's trace and the wall time."""

    legs: dict[str, dict[str, np.ndarray]]
    body: dict[str, np.ndarray]
    wall_s: float


def simulate_quadruped(scenario: RobotScenario, duration_s: float, frames_every_s: float = 0.0) -> QuadrupedResult:
    """Run the robot for ``duration_s`` of simulated time on its schedule.

    ``frames_every_s``: also keep the stick figure (sap_leg.core.plant_quadruped.QuadrupedPlant.points)
    every so often (0: never), in ``body["frames"]``.

    Raises:
        ValueError: a non-positive duration; currents that are not finite (a diverged run).
    """
    if not duration_s > 0.0:
        raise ValueError(f"duration must be > 0 s, got {duration_s}")
    leg = scenario.leg
    schedule = Schedule.from_params(leg.schedule)
    n = schedule.ticks_for(duration_s)
    level = BodyLevel(scenario, schedule)
    feet = np.array([[x, -scenario.robot.trunk_height_m] for _, x in level.starts])
    plant = QuadrupedPlant(leg.plant, scenario.robot, schedule.tick_s, feet)
    controllers = [ImpedanceController(leg.controller, schedule.control_period_s, schedule.tick_s) for _ in LEGS]
    valves = [ValveLoop(leg.valve_loop) for _ in LEGS]
    recorders = [TraceRecorder.for_plant(n, schedule.tick_s, leg.plant) for _ in LEGS]
    body_trace = {name: np.zeros(n) for name in ("t", "height", "pitch", "force_sum")}
    body_trace["forces"] = np.zeros((n, len(LEGS)))
    frames: list[np.ndarray] = []
    frame_t: list[float] = []
    every = max(1, int(round(frames_every_s / schedule.tick_s))) if frames_every_s > 0.0 else 0
    commands: list[dict[int, np.ndarray]] = [{} for _ in LEGS]
    refs: list[Reference] = []  # each leg's latest, set at tick 0 (a control tick)
    grounds: list[GroundEstimate] = []
    sent: list[TorqueCommand] = []
    estimates: list[ParameterEstimate] = []
    samples = plant.samples()
    start = time.perf_counter()
    for k in range(n):
        body = plant.body()
        if schedule.is_control_tick(k):
            refs, grounds = (list(x) for x in zip(*level.step(samples, body)))
            sent, estimates = (list(x) for x in zip(*(c.step(s, r) for c, s, r in zip(controllers, samples, refs))))
            for i in range(len(LEGS)):
                commands[i][k] = sent[i].tau_d_n_m
        source = schedule.torque_command_source(k)
        currents = np.zeros((len(LEGS), 2))
        for i in range(len(LEGS)):
            held = [j for j in commands[i] if source is not None and j <= source]
            tau_d = None if not held else commands[i][max(held)]
            for old in [j for j in held if j < max(held)]:
                del commands[i][old]
            valve = valves[i].step(tau_d, samples[i])
            currents[i] = valve.current_a
            recorders[i].add(samples[i], refs[i], grounds[i], sent[i], estimates[i], valve)
        body_trace["t"][k] = k * schedule.tick_s
        body_trace["height"][k], body_trace["pitch"][k] = body.height_m, body.pitch_rad
        body_trace["forces"][k] = level.forces_n
        body_trace["force_sum"][k] = sum(s.wrench_raw_n[1] for s in samples)
        if every and k % every == 0:
            points = plant.points()
            frames.append(np.concatenate([points["trunk"].ravel()] + [points[x].ravel() for x in LEGS]))
            frame_t.append(k * schedule.tick_s)
        samples = plant.step(currents)
    wall_s = time.perf_counter() - start
    if frames:  # each: the trunk's ends, then each leg's hip, knee and pad (x, y), world frame (m)
        body_trace["frames"] = np.array(frames)
        body_trace["frame_t"] = np.array(frame_t)
    return QuadrupedResult({x: r.arrays() for x, r in zip(LEGS, recorders)}, body_trace, wall_s)


def quadruped_metrics(result: QuadrupedResult, scenario: RobotScenario, *, duration_s: float) -> dict[str, Any]:
    """The body's metrics (trunk height and pitch about their targets after the first second, their worst
    deviations, the real-time factor) and each leg's (the bench's metrics of its trace, and the ground it
    estimated against the truth under its foot at the end: the belt's height in its hip's frame)."""
    r, body = scenario.robot, result.body
    settled = body["t"] >= BODY_SETTLE_S - 1e-9
    height_err = body["height"][settled] - r.trunk_height_m
    pitch = body["pitch"][settled]
    final_h, final_pitch = float(body["height"][-1]), float(body["pitch"][-1])
    legs: dict[str, Any] = {}
    for i, leg in enumerate(LEGS):
        m = scenario_metrics(result.legs[leg], scenario.leg, duration_s=duration_s, wall_s=result.wall_s)
        # the belt (y = 0) seen from the hip, along the hip frame's -y: (h + x_hip sin theta) / cos theta
        truth = -(final_h + r.hip_x_m[i] * math.sin(final_pitch)) / math.cos(final_pitch)
        y_hat = float(result.legs[leg]["ground_hat"][-1, 1])
        legs[leg] = {
            "force_err_last_N": m["force_err_last_N"],
            "pos_rms_free_m": m["pos_rms_free_m"],
            "slip_fraction": m["slip_fraction"],
            "current_peak_A": m["current_peak_A"],
            "torque_peak_N_m": m["torque_peak_N_m"],
            "current_saturation_fraction": m["current_saturation_fraction"],
            "y_e_hat_final_m": y_hat,
            "y_e_true_final_m": truth,
            "y_e_error_final_m": y_hat - truth,
            "theta_hat_final": m["theta_hat_final"],
        }
    return {
        "scenario": scenario.name,
        "gait": r.gait,
        "duration_s": float(duration_s),
        "wall_s": float(result.wall_s),
        "real_time_factor": float(duration_s / result.wall_s) if result.wall_s > 0.0 else None,
        "body": {
            "trunk_height_target_m": r.trunk_height_m,
            "height_rms_m": float(np.sqrt(np.mean(height_err**2))),
            "height_max_abs_error_m": float(np.max(np.abs(height_err))),
            "pitch_rms_deg": float(np.degrees(np.sqrt(np.mean(pitch**2)))),
            "pitch_max_abs_deg": float(np.degrees(np.max(np.abs(pitch)))),
            "weight_N": robot_weight_n(scenario),
        },
        "legs": legs,
    }
