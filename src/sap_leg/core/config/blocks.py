"""The parameter blocks: one frozen dataclass per block of the graph (plant, controller, coordinator,
valve loop, schedule, graph, safety), each field with its unit, range and meaning, and the scenario that
holds one of each. Their base values are ``config/<block>.yaml`` (sap_leg.core.config.loading)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

from sap_leg.core.config.schema import spec as _spec

__all__ = [
    "BLOCKS",
    "ControllerParams",
    "CoordinatorParams",
    "GraphParams",
    "PlantParams",
    "RealtimeParams",
    "SafetyParams",
    "Scenario",
    "ScheduleParams",
    "ValveLoopParams",
    "Fault",
    "FAULT_BLOCKS",
]


class _Block:
    """Mixin: cross-field checks return (key, value, allowed) or None."""

    def check(self) -> tuple[str, Any, str] | None:
        return None


@dataclass(frozen=True)
class PlantParams(_Block):
    """The plant's true parameters: only the plant node and the reference run's plant read these."""

    link_lengths_m: tuple[float, float] = _spec(unit="m", doc="link lengths l1, l2", low=0.01, high=2.0, length=2)
    com_fraction: tuple[float, float] = _spec(
        unit="-", doc="COM distance from the proximal joint / link length", low=0.0, high=1.0, length=2
    )
    link_masses_kg: tuple[float, float] = _spec(
        unit="kg", doc="link masses m1, m2", low=0.0, low_open=True, high=100.0, length=2
    )
    link_inertias_kg_m2: tuple[float, float] = _spec(
        unit="kg m^2", doc="link inertias I1, I2 about each COM", low=0.0, high=100.0, length=2
    )
    gravity_m_s2: float = _spec(unit="m/s^2", doc="gravity along -y", low=0.0, high=20.0)
    actuator_B_per_s: tuple[float, float] = _spec(
        unit="1/s", doc="actuator B of eq (2)", low=0.0, low_open=True, high=1.0e5, length=2
    )
    actuator_G_n_m_per_a_s: tuple[float, float] = _spec(
        unit="N m/(A s)", doc="actuator G of eq (2)", low=0.0, low_open=True, high=1.0e9, length=2
    )
    actuator_E_n_m_per_rad: tuple[float, float] = _spec(
        unit="N m/rad", doc="actuator E of eq (2)", low=0.0, high=1.0e5, length=2
    )
    torque_per_pressure_m3: tuple[float, float] = _spec(
        unit="m^3", doc="k0 S l of eq (3): torque per differential pressure", low=0.0, low_open=True, high=1.0, length=2
    )
    pad_mass_kg: float = _spec(unit="kg", doc="force-sensor pad mass M_f", low=0.0, low_open=True, high=10.0)
    sensor_stiffness_n_per_m: float = _spec(
        unit="N/m", doc="force-sensor stiffness K_f", low=0.0, low_open=True, high=1.0e8
    )
    sensor_damping_n_s_per_m: float = _spec(unit="N s/m", doc="force-sensor damping B_f", low=0.0, high=1.0e6)
    ground_stiffness_n_per_m: float = _spec(unit="N/m", doc="ground stiffness K_e", low=0.0, low_open=True, high=1.0e8)
    ground_damping_n_s_per_m: float = _spec(unit="N s/m", doc="ground damping B_e", low=0.0, high=1.0e6)
    ground_height_m: float = _spec(
        unit="m", doc="true belt surface height y_e in the platform frame", low=-2.0, high=0.0
    )
    belt_speed_m_s: float = _spec(unit="m/s", doc="belt surface speed along x", low=-5.0, high=5.0)
    friction_coefficient: float = _spec(unit="-", doc="Coulomb friction coefficient mu", low=0.0, high=5.0)
    stick_stiffness_n_per_m: float = _spec(
        unit="N/m", doc="tangential stick spring K_t", low=0.0, low_open=True, high=1.0e8
    )
    stick_damping_n_s_per_m: float = _spec(unit="N s/m", doc="tangential stick damper B_t", low=0.0, high=1.0e6)
    integration_substeps: int = _spec(unit="-", doc="RK4 steps inside one plant tick", low=1, high=1000)
    initial_foot_position_m: tuple[float, float] = _spec(
        unit="m", doc="foot tip at t = 0, at rest", low=-2.0, high=2.0, length=2
    )
    knee_sign: int = _spec(unit="-", doc="sign of q2 in the initial posture", choices=(-1, 1))
    ground_stiffness_step_s: float = _spec(
        unit="s", doc="time at which K_e steps to ground_stiffness_after_step_n_per_m (0: never)", low=0.0, high=86400.0
    )
    ground_stiffness_after_step_n_per_m: float = _spec(
        unit="N/m", doc="ground stiffness K_e after the step", low=0.0, low_open=True, high=1.0e8
    )
    encoder_noise_rad: float = _spec(unit="rad", doc="rms noise of the measured joint angles", low=0.0, high=0.1)
    velocity_noise_rad_s: float = _spec(
        unit="rad/s", doc="rms noise of the measured joint velocities", low=0.0, high=10.0
    )
    force_noise_n: float = _spec(unit="N", doc="rms noise of each measured force component", low=0.0, high=100.0)
    noise_seed: int = _spec(
        unit="-", doc="seed of the sensor noise (the same noise on every run)", low=0, high=2**31 - 1
    )
    backend: str = _spec(
        unit="-",
        doc="physics of the leg: numba (the paper's model, RK4) or mujoco (MuJoCo's multibody and contacts)",
        choices=("numba", "mujoco"),
    )
    mujoco_contact_impedance: float = _spec(
        unit="-",
        doc="MuJoCo solimp d of the pad-ground contact (constant): the pad's apparent normal mass is M_f / (1 - d)",
        low=0.0001,
        low_open=False,
        high=0.9999,
    )
    mujoco_friction_damping_n_s_per_m: float = _spec(
        unit="N s/m",
        doc="MuJoCo's friction as viscous creep: tangential force / slip speed below the Coulomb limit",
        low=0.0,
        low_open=True,
        high=1.0e6,
    )
    mujoco_friction_impratio: float = _spec(
        unit="-",
        doc="MuJoCo impratio: how much less regularised the friction rows are than the normal row",
        low=1.0,
        high=1.0e6,
    )
    mujoco_pad_radius_m: float = _spec(
        unit="m",
        doc="radius of the pad's contact sphere (the ground surface is placed so the pad centre touches at y_e)",
        low=0.0,
        low_open=True,
        high=0.1,
    )

    def check(self) -> tuple[str, Any, str] | None:
        x, y = self.initial_foot_position_m
        reach = self.link_lengths_m[0] + self.link_lengths_m[1]
        if math.hypot(x, y) >= 0.999 * reach or math.hypot(x, y) <= abs(
            self.link_lengths_m[0] - self.link_lengths_m[1]
        ):
            return (
                "initial_foot_position_m",
                list(self.initial_foot_position_m),
                f"a point inside the leg's reach (|p| < {reach} m)",
            )
        if y <= self.ground_height_m:
            return (
                "initial_foot_position_m",
                list(self.initial_foot_position_m),
                f"a point above the ground (y > {self.ground_height_m} m)",
            )
        return None


@dataclass(frozen=True)
class ControllerParams(_Block):
    """The leg-level controller's beliefs and gains (eqs 16, 18-30, Appendix A)."""

    link_lengths_m: tuple[float, float] = _spec(unit="m", doc="believed link lengths", low=0.01, high=2.0, length=2)
    com_fraction: tuple[float, float] = _spec(
        unit="-", doc="believed COM fraction of each link", low=0.0, high=1.0, length=2
    )
    gravity_m_s2: float = _spec(unit="m/s^2", doc="believed gravity", low=0.0, high=20.0)
    pad_mass_kg: float = _spec(unit="kg", doc="believed pad mass, to tare the sensor", low=0.0, high=10.0)
    theta_hat_0: tuple[float, float, float, float] = _spec(
        unit="kg m^2, kg, kg m^2, kg", doc="initial estimate [I1, m1, I2, m2]", low=0.0, high=100.0, length=4
    )
    target_inertia_kg: tuple[float, float] = _spec(
        unit="kg", doc="M_r = diag(M_x, M_y)", low=0.0, low_open=True, high=1.0e3, length=2, live=True
    )
    target_damping_n_s_per_m: tuple[float, float] = _spec(
        unit="N s/m", doc="B_r = diag(B_x, B_y)", low=0.0, high=1.0e5, length=2, live=True
    )
    target_stiffness_n_per_m: tuple[float, float] = _spec(
        unit="N/m", doc="K_r = diag(K_x, K_y)", low=0.0, high=1.0e6, length=2, live=True
    )
    stage1_enabled: bool = _spec(unit="-", doc="adapt theta_hat by eq (30)")
    gamma_inertia: float = _spec(
        unit="kg m^2 s^2", doc="gamma_I: entries 1 and 3 of Gamma^-1", low=0.0, high=1.0e3, live=True
    )
    gamma_mass: float = _spec(
        unit="kg s^2/m^2", doc="gamma_m: entries 2 and 4 of Gamma^-1", low=0.0, high=1.0e3, live=True
    )
    sliding_gain_per_s: tuple[float, float] = _spec(
        unit="1/s", doc="A = diag(a1, a2) of eq (24)", low=0.0, low_open=True, high=1.0e4, length=2, live=True
    )
    s_integration: str = _spec(
        unit="-", doc="Appendix A rule for s: A2 (rectangle) or A3 (trapezoid)", choices=("euler", "trapezoid")
    )
    projection_enabled: bool = _spec(
        unit="-", doc="keep theta_hat inside [theta_min, theta_max] (projection of law (30)); off: the paper's law"
    )
    theta_min: tuple[float, float, float, float] = _spec(
        unit="kg m^2, kg, kg m^2, kg",
        doc="lower bounds of [I1, m1, I2, m2] for the projection",
        low=0.0,
        high=100.0,
        length=4,
    )
    theta_max: tuple[float, float, float, float] = _spec(
        unit="kg m^2, kg, kg m^2, kg",
        doc="upper bounds of [I1, m1, I2, m2] for the projection",
        low=0.0,
        high=100.0,
        length=4,
    )
    torque_limit_n_m: tuple[float, float] = _spec(
        unit="N m",
        doc="largest |tau_d| commanded per joint (tau_d is saturated there): what the actuator can deliver",
        low=0.0,
        low_open=True,
        high=1.0e3,
        length=2,
    )
    adaptation_torque_mismatch_max_n_m: float = _spec(
        unit="N m",
        doc="stage I adapts only while the measured actuator torque (eq 3) is within this of the last command "
        "(anti-windup: eq (21) needs the torque applied to be the one commanded)",
        low=0.0,
        low_open=True,
        high=1.0e3,
    )

    def check(self) -> tuple[str, Any, str] | None:
        for i in range(4):
            if self.theta_min[i] >= self.theta_max[i]:
                return ("theta_max", list(self.theta_max), f"each entry above theta_min {list(self.theta_min)}")
        if self.projection_enabled and any(
            not lo <= v <= hi for v, lo, hi in zip(self.theta_hat_0, self.theta_min, self.theta_max)
        ):
            return (
                "theta_hat_0",
                list(self.theta_hat_0),
                f"inside [theta_min, theta_max] = [{list(self.theta_min)}, {list(self.theta_max)}] with "
                "projection_enabled",
            )
        return None


@dataclass(frozen=True)
class CoordinatorParams(_Block):
    """The coordinator's gait, force profile and ground beliefs (section 4.1, eqs 33-36, 46)."""

    link_lengths_m: tuple[float, float] = _spec(
        unit="m", doc="believed link lengths (foot position for stage II)", low=0.01, high=2.0, length=2
    )
    gravity_m_s2: float = _spec(unit="m/s^2", doc="believed gravity", low=0.0, high=20.0)
    pad_mass_kg: float = _spec(unit="kg", doc="believed pad mass, to tare the sensor", low=0.0, high=10.0)
    initial_foot_position_m: tuple[float, float] = _spec(
        unit="m", doc="start of the initial quintic", low=-2.0, high=2.0, length=2
    )
    initial_phase_s: float = _spec(
        unit="s", doc="duration of phase (a), the move down to the believed ground", low=0.0, low_open=True, high=60.0
    )
    swing_s: float = _spec(unit="s", doc="swing (free motion) duration", low=0.0, low_open=True, high=60.0)
    contact_s: float = _spec(unit="s", doc="planned contact duration", low=0.0, low_open=True, high=60.0)
    step_length_m: float = _spec(
        unit="m", doc="step length (cycloid advance = belt travel in contact)", low=0.0, low_open=True, high=1.0
    )
    swing_start_x_m: float = _spec(unit="m", doc="x at lift-off", low=-1.0, high=1.0)
    force_base_n: float = _spec(unit="N", doc="F_dy0", low=0.0, high=1.0e4)
    force_amplitude_n: float = _spec(unit="N", doc="C: share of the body weight on this leg", low=0.0, high=1.0e4)
    force_q: float = _spec(unit="-", doc="q of the F_dy profile", low=0.0, high=1.0)
    force_beta: float = _spec(unit="-", doc="beta of the F_dy profile", low=0.0, low_open=True, high=10.0)
    force_f: float = _spec(unit="1/s", doc="f of the F_dy profile", low=0.0, low_open=True, high=100.0)
    force_x_ratio_per_s: float = _spec(unit="1/s", doc="v of F_dx = v (t - t_touchdown) F_dy", low=-100.0, high=100.0)
    believed_ground_height_m: float = _spec(unit="m", doc="y_e_hat(0)", low=-2.0, high=0.0)
    believed_stiffness_n_per_m: float = _spec(
        unit="N/m", doc="K_e_hat(0), effective sensor + ground stiffness", low=0.0, low_open=True, high=1.0e8
    )
    stage2_enabled: bool = _spec(unit="-", doc="adapt the ground estimate by eq (46)")
    gamma_e: tuple[float, float] = _spec(
        unit="m/(N s), 1/s",
        doc="gamma_e1, gamma_e2: diagonal of Gamma_e^-1 in eq (46)",
        low=0.0,
        high=1.0e6,
        length=2,
        live=True,
    )
    stage2_force_threshold_n: float = _spec(
        unit="N", doc="stage II runs in planned contact while tared F_y exceeds this", low=0.0, high=1.0e4
    )
    recovery_error_m: float = _spec(
        unit="m",
        doc="foot this far from its reference (the height not counted while the ground holds the foot above it): "
        "the coordinator plans a recovery from the measured foot position",
        low=0.0,
        low_open=True,
        high=1.0,
    )


@dataclass(frozen=True)
class ValveLoopParams(_Block):
    """The servovalve loop, eq (7): i = G^-1 [K_tau (tau_d - tau) + B_hat tau + E_hat q'], saturated."""

    torque_gain_per_s: float = _spec(unit="1/s", doc="K_tau", low=0.0, low_open=True, high=1.0e5, live=True)
    actuator_B_hat_per_s: tuple[float, float] = _spec(unit="1/s", doc="B_hat", low=0.0, high=1.0e5, length=2)
    actuator_E_hat_n_m_per_rad: tuple[float, float] = _spec(unit="N m/rad", doc="E_hat", low=0.0, high=1.0e5, length=2)
    actuator_G_n_m_per_a_s: tuple[float, float] = _spec(
        unit="N m/(A s)", doc="G (known)", low=0.0, low_open=True, high=1.0e9, length=2
    )
    torque_per_pressure_m3: tuple[float, float] = _spec(
        unit="m^3",
        doc="believed k0 S l: torque from the measured pressures",
        low=0.0,
        low_open=True,
        high=1.0,
        length=2,
    )
    current_limit_a: float = _spec(unit="A", doc="servovalve current saturation", low=0.0, low_open=True, high=1.0)
    valve_period_s: float = _spec(
        unit="s", doc="period of the valve loop (current held between updates)", low=0.0, low_open=True, high=1.0
    )

    def stability_bound_per_s(self) -> float:
        """Largest K_tau (1/s) for which the sampled torque loop is stable (|pole| < 1).

        With the current held over T = valve_period_s and B_hat = B, the torque obeys
        tau_{k+1} - tau_d = a (tau_k - tau_d) with a = 1 - (1 - exp(-B T)) K_tau / B.
        """
        b = min(self.actuator_B_hat_per_s)
        if b <= 0.0:
            return 2.0 / self.valve_period_s
        return 2.0 * b / (1.0 - math.exp(-b * self.valve_period_s))

    def check(self) -> tuple[str, Any, str] | None:
        bound = self.stability_bound_per_s()
        if self.torque_gain_per_s >= bound:
            return (
                "torque_gain_per_s",
                self.torque_gain_per_s,
                f"a gain below {bound:.0f} 1/s (the sampled torque loop at {self.valve_period_s * 1e3:g} ms is "
                "unstable above)",
            )
        return None


@dataclass(frozen=True)
class ScheduleParams(_Block):
    """The tick schedule shared by the graph and the reference run (see sap_leg.core.schedule)."""

    tick_s: float = _spec(
        unit="s", doc="plant tick: sensor publication and valve loop period", low=0.0, low_open=True, high=1.0
    )
    control_period_ticks: int = _spec(
        unit="ticks", doc="controller and coordinator period h in ticks", low=1, high=1000
    )
    torque_command_lag_ticks: int = _spec(
        unit="ticks", doc="extra delay of torque_command at the valve loop", low=0, high=100
    )


@dataclass(frozen=True)
class GraphParams(_Block):
    """How the node graph runs: mode, duration, connect and lockstep waits, QoS depth, diagnostics period."""

    mode: str = _spec(
        unit="-",
        doc="lockstep (plant owns the clock) or realtime (wall-clock timers)",
        choices=("lockstep", "realtime"),
    )
    robot: str = _spec(
        unit="-",
        doc="which graph of the wiring table the node is in: the single leg on its bench, or the quadruped",
        choices=("leg", "quadruped"),
    )
    duration_s: float = _spec(
        unit="s", doc="graph time after which the plant stops; 0 runs until stopped", low=0.0, high=86400.0
    )
    connect_timeout_s: float = _spec(
        unit="s",
        doc="wall time the plant waits for every endpoint of the graph to match before it exits with an error",
        low=0.0,
        low_open=True,
        high=600.0,
    )
    lockstep_timeout_s: float = _spec(
        unit="s",
        doc="wall time the plant waits for a tick's input before it exits with an error (the first tick: "
        "connect_timeout_s, its answer waits for every writer to match its readers)",
        low=0.0,
        low_open=True,
        high=600.0,
    )
    expected_recorders: int = _spec(
        unit="-", doc="recorders the plant waits for (on every topic) before the first tick", low=0, high=10
    )
    qos_depth: int = _spec(
        unit="messages", doc="history depth of every topic (reliable; transient-local in lockstep)", low=1, high=100000
    )
    diagnostics_period_s: float = _spec(
        unit="s", doc="period of /diagnostics (wall clock)", low=0.0, low_open=True, high=60.0
    )
    tf_period_s: float = _spec(
        unit="s",
        doc="graph time between two /tf messages of the plant (the picture for viewers; rounded to whole ticks)",
        low=0.0,
        low_open=True,
        high=10.0,
    )


@dataclass(frozen=True)
class SafetyParams(_Block):
    """What every node accepts on its inputs, and how old an input may be before the node goes to its
    safe state (realtime mode; sap_leg.core.validation and sap_leg.core.watchdog)."""

    joint_position_min_rad: tuple[float, float] = _spec(
        unit="rad", doc="lower end of each joint's range", low=-10.0, high=10.0, length=2
    )
    joint_position_max_rad: tuple[float, float] = _spec(
        unit="rad", doc="upper end of each joint's range", low=-10.0, high=10.0, length=2
    )
    joint_speed_max_rad_s: float = _spec(
        unit="rad/s", doc="largest |q'| a joint can reach", low=0.0, low_open=True, high=1.0e4
    )
    joint_torque_max_n_m: float = _spec(
        unit="N m",
        doc="largest |tau| the actuators' pressures can give (joint_states effort, actuator_state torque)",
        low=0.0,
        low_open=True,
        high=1.0e4,
    )
    pressure_max_pa: float = _spec(
        unit="Pa", doc="largest |differential pressure| (actuator_state)", low=0.0, low_open=True, high=1.0e8
    )
    force_max_n: float = _spec(
        unit="N",
        doc="force-sensor range: largest |F| of foot_wrench and of a reference force",
        low=0.0,
        low_open=True,
        high=1.0e6,
    )
    torque_command_max_n_m: float = _spec(
        unit="N m",
        doc="largest |tau_d| of a torque_command that is taken as a command, not a fault",
        low=0.0,
        low_open=True,
        high=1.0e4,
    )
    current_max_a: float = _spec(
        unit="A", doc="largest |i| of valve_currents the plant accepts", low=0.0, low_open=True, high=1.0
    )
    reference_position_max_m: float = _spec(
        unit="m", doc="largest |x_d| of a reference", low=0.0, low_open=True, high=100.0
    )
    reference_speed_max_m_s: float = _spec(
        unit="m/s", doc="largest |x_d'| of a reference", low=0.0, low_open=True, high=1.0e3
    )
    reference_acceleration_max_m_s2: float = _spec(
        unit="m/s^2", doc="largest |x_d''| of a reference", low=0.0, low_open=True, high=1.0e6
    )
    torque_command_timeout_s: float = _spec(
        unit="s",
        doc="valve loop: age of the last torque_command after which the currents go to zero",
        low=0.0,
        low_open=True,
        high=10.0,
    )
    sensor_timeout_s: float = _spec(
        unit="s",
        doc="controller, coordinator, valve loop: age of the last sensor sample after which they go to their "
        "safe state",
        low=0.0,
        low_open=True,
        high=10.0,
    )
    reference_timeout_s: float = _spec(
        unit="s",
        doc="controller: age of the last reference after which it commands zero torque",
        low=0.0,
        low_open=True,
        high=10.0,
    )
    current_timeout_s: float = _spec(
        unit="s",
        doc="plant: age of the last valve_currents after which it applies zero current",
        low=0.0,
        low_open=True,
        high=10.0,
    )

    def check(self) -> tuple[str, Any, str] | None:
        for j in range(2):
            if self.joint_position_min_rad[j] >= self.joint_position_max_rad[j]:
                return (
                    "joint_position_max_rad",
                    list(self.joint_position_max_rad),
                    f"each entry above joint_position_min_rad {list(self.joint_position_min_rad)}",
                )
        return None


@dataclass(frozen=True)
class RealtimeParams(_Block):
    """The bounds of the realtime verdict (sap_leg.core.realtime): whether a realtime run held the timing it
    asked for. Judged on the ticks between the start-up and the shut-down; lockstep runs are not judged
    (graph time waits for every input there)."""

    startup_s: float = _spec(
        unit="s",
        doc="graph time at the start of a run that is not judged (each connection's first messages)",
        low=0.0,
        high=60.0,
    )
    end_margin_s: float = _spec(
        unit="s",
        doc="graph time before the plant's last tick that is not judged (the answers the stop cuts off)",
        low=0.0,
        high=60.0,
    )
    limp_ticks_max: int = _spec(
        unit="ticks",
        doc="plant: most ticks integrated with zero current (stale currents or the valve loop's safe zeros)",
        low=0,
        high=10_000_000,
    )
    missed_share_max: float = _spec(
        unit="-",
        doc="valve loop, controller, coordinator: largest share of their own ticks without their normal output "
        "in time (late, a safe-state output, or none)",
        low=0.0,
        high=1.0,
    )
    latency_p99_max_s: float = _spec(
        unit="s",
        doc="plant: largest 99th percentile of sample published -> its valve currents back",
        low=0.0,
        low_open=True,
        high=10.0,
    )
    lateness_p99_max_s: float = _spec(
        unit="s",
        doc="plant: largest 99th percentile of a sample's publication after its tick's wall-clock deadline",
        low=0.0,
        low_open=True,
        high=10.0,
    )


FAULT_BLOCKS = ("coordinator", "controller", "valve_loop")
"""The blocks a scenario's fault can stop (the plant is the hardware: its clock never stops)."""


@dataclass(frozen=True)
class Fault(_Block):
    """A block of the reference run stopped for a window, as a stalled or killed node is on the graph:
    it runs no tick and publishes nothing from ``from_s`` for ``for_s``; its consumers' watchdogs then put
    them in their safe states. ``freeze`` keeps the block's state (SIGSTOP ... SIGCONT), ``restart``
    starts it again from its configured start (kill -9, then a new process)."""

    block: str = _spec(unit="-", doc="the block that stops", choices=FAULT_BLOCKS)
    from_s: float = _spec(
        unit="s", doc="graph time at which it stops (after its first run)", low=0.0, low_open=True, high=86400.0
    )
    for_s: float = _spec(unit="s", doc="how long it stays stopped", low=0.0, low_open=True, high=86400.0)
    kind: str = _spec(unit="-", doc="freeze (state kept) or restart (state reset)", choices=("freeze", "restart"))


BLOCKS: dict[str, type[Any]] = {
    "plant": PlantParams,
    "controller": ControllerParams,
    "coordinator": CoordinatorParams,
    "valve_loop": ValveLoopParams,
    "schedule": ScheduleParams,
    "graph": GraphParams,
    "safety": SafetyParams,
    "realtime": RealtimeParams,
}


@dataclass(frozen=True)
class Scenario:
    """A complete, validated set of parameters of every block."""

    name: str
    description: str
    source: str
    plant: PlantParams
    controller: ControllerParams
    coordinator: CoordinatorParams
    valve_loop: ValveLoopParams
    schedule: ScheduleParams
    graph: GraphParams
    safety: SafetyParams
    realtime: RealtimeParams
    faults: tuple[Fault, ...] = ()
    """Blocks stopped for a window in the reference run (in process only; a graph's faults are real)."""

    SCENARIO_KEYS: ClassVar[tuple[str, ...]] = ("description", *BLOCKS, "faults")

    def block(self, name: str) -> Any:
        """The parameter dataclass of block ``name``."""
        return getattr(self, name)

    def check(self) -> tuple[str, Any, str] | None:
        """Checks across blocks: (block.key, value, allowed) or None."""
        p = self.plant
        if p.backend == "mujoco":
            # MuJoCo's friction reference acceleration is explicit in its step: the creep damper acts on the
            # pad's tangential apparent mass m_t = M_f (d impratio + 1 - d) / (1 - d) and must stay below
            # 2 m_t / dt (dt = tick / substeps), or the pad's tangential velocity overshoots each step
            d, ratio = p.mujoco_contact_impedance, p.mujoco_friction_impratio
            m_t = p.pad_mass_kg * (d * ratio + 1.0 - d) / (1.0 - d)
            bound = 2.0 * m_t / (self.schedule.tick_s / p.integration_substeps)
            if p.mujoco_friction_damping_n_s_per_m >= bound:
                return (
                    "plant.mujoco_friction_damping_n_s_per_m",
                    p.mujoco_friction_damping_n_s_per_m,
                    f"< 2 m_t / dt = {bound:.6g} N s/m (the pad's tangential apparent mass over half the MuJoCo step)",
                )
        v = self.valve_loop
        for j in range(2):
            # eq (2) in steady state: tau = G i / B; the valve loop's beliefs of G and B at the current limit
            if v.actuator_B_hat_per_s[j] <= 0.0:
                continue
            deliverable = v.actuator_G_n_m_per_a_s[j] / v.actuator_B_hat_per_s[j] * v.current_limit_a
            if self.controller.torque_limit_n_m[j] > deliverable * (1.0 + 1e-9):
                return (
                    "controller.torque_limit_n_m",
                    list(self.controller.torque_limit_n_m),
                    f"at most what the actuator delivers at the current limit, G/B_hat x i_max = {deliverable:.4g} N m "
                    f"(joint {j + 1}; the valve loop's actuator_G_n_m_per_a_s, actuator_B_hat_per_s, current_limit_a)",
                )
        return None
