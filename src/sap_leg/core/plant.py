"""The plant block: leg + actuators + sensor pad + belt, the only holder of the true parameters.

``Plant.sample()`` gives the measurements at the current tick; ``Plant.step(current)`` integrates one
tick with the valve currents held (RK4 substeps, sap_leg.core.plant_model). The plant starts at rest in
static equilibrium: the pad hanging under its weight, the actuators holding the leg's and pad's weight.
"""

from __future__ import annotations

import numpy as np

from sap_leg.core.config import PlantParams
from sap_leg.core.leg import bias_torque, geometry_from, inverse_kinematics, jacobian
from sap_leg.core.plant_model import (
    P_B,
    P_BE,
    P_BF,
    P_BT,
    P_E,
    P_G,
    P_GEOM,
    P_KE,
    P_KF,
    P_KT,
    P_MF,
    P_MU,
    P_THETA,
    P_VB,
    P_YE,
    PARAM_SIZE,
    STATE_SIZE,
    contact_forces,
    plant_tick,
    sensor_wrench,
)
from sap_leg.core.signals import SensorSample

__all__ = ["Plant", "plant_parameter_vector"]


def plant_parameter_vector(params: PlantParams) -> np.ndarray:
    """Pack the true parameters for the numba kernels (layout: sap_leg.core.plant_model.P_*)."""
    P = np.zeros(PARAM_SIZE)
    P[P_GEOM : P_GEOM + 5] = geometry_from(params.link_lengths_m, params.com_fraction, params.gravity_m_s2)
    P[P_THETA : P_THETA + 4] = theta_true(params)
    P[P_B : P_B + 2] = params.actuator_B_per_s
    P[P_G : P_G + 2] = params.actuator_G_n_m_per_a_s
    P[P_E : P_E + 2] = params.actuator_E_n_m_per_rad
    P[P_MF] = params.pad_mass_kg
    P[P_KF] = params.sensor_stiffness_n_per_m
    P[P_BF] = params.sensor_damping_n_s_per_m
    P[P_KE] = params.ground_stiffness_n_per_m
    P[P_BE] = params.ground_damping_n_s_per_m
    P[P_YE] = params.ground_height_m
    P[P_VB] = params.belt_speed_m_s
    P[P_MU] = params.friction_coefficient
    P[P_KT] = params.stick_stiffness_n_per_m
    P[P_BT] = params.stick_damping_n_s_per_m
    return P


def theta_true(params: PlantParams) -> np.ndarray:
    """The true theta = [I1, m1, I2, m2] (kg m^2, kg)."""
    return np.array([params.link_inertias_kg_m2[0], params.link_masses_kg[0], params.link_inertias_kg_m2[1], params.link_masses_kg[1]])


class Plant:
    """The simulated leg; ``tick`` counts plant ticks of ``tick_s`` seconds since t = 0."""

    def __init__(self, params: PlantParams, tick_s: float) -> None:
        self.params = params
        self.tick_s = tick_s
        self.P = plant_parameter_vector(params)
        self.geom = self.P[P_GEOM : P_GEOM + 5].copy()
        self._substeps = params.integration_substeps
        self._dt = tick_s / params.integration_substeps
        self._k0sl = np.asarray(params.torque_per_pressure_m3)
        self.reset()

    def reset(self) -> None:
        """Back to t = 0, at rest in static equilibrium at the initial foot position."""
        p = self.params
        self.P[P_KE] = p.ground_stiffness_n_per_m  # before any stiffness step
        q0 = inverse_kinematics(np.asarray(p.initial_foot_position_m), self.geom, float(p.knee_sign))
        sag = p.pad_mass_kg * p.gravity_m_s2 / p.sensor_stiffness_n_per_m
        x = np.zeros(STATE_SIZE)
        x[0:2] = q0
        tip = np.asarray(p.initial_foot_position_m)
        x[6] = tip[0]
        x[7] = tip[1] - sag
        x[10] = x[6]
        f_s = sensor_wrench(x, self.P)
        x[4:6] = bias_torque(q0, np.zeros(2), self.P[P_THETA : P_THETA + 4], self.geom) - jacobian(q0, self.geom).T.dot(f_s)
        self.state = x
        self.tick = 0
        self._slipping = False

    def sample(self) -> SensorSample:
        """Measurements at the current tick (with the configured sensor noise: white, Gaussian, drawn
        from a generator seeded by (noise_seed, tick), so every call for a tick gives the same sample)."""
        x = self.state
        _, _, _, in_contact, _ = contact_forces(x, self.P)
        tau = x[4:6].copy()
        q, qd, wrench = x[0:2].copy(), x[2:4].copy(), sensor_wrench(x, self.P)
        p = self.params
        if p.encoder_noise_rad or p.velocity_noise_rad_s or p.force_noise_n:
            noise = np.random.default_rng([p.noise_seed, self.tick]).standard_normal(6)
            q = q + p.encoder_noise_rad * noise[0:2]
            qd = qd + p.velocity_noise_rad_s * noise[2:4]
            wrench = wrench + p.force_noise_n * noise[4:6]
        return SensorSample(
            tick=self.tick,
            q_rad=q,
            qd_rad_s=qd,
            tau_n_m=tau,
            pressure_pa=tau / self._k0sl,
            wrench_raw_n=wrench,
            in_contact=bool(in_contact),
            slipping=bool(in_contact and self._slipping),
            belt_position_m=self.params.belt_speed_m_s * self.tick * self.tick_s,
        )

    def step(self, current_a: np.ndarray) -> SensorSample:
        """Integrate one tick with the valve currents (A) held; returns the next tick's sample."""
        if not np.all(np.isfinite(current_a)):
            raise ValueError(f"valve currents must be finite, got {current_a}")
        step_s = self.params.ground_stiffness_step_s
        if step_s > 0.0 and self.tick * self.tick_s >= step_s:
            self.P[P_KE] = self.params.ground_stiffness_after_step_n_per_m
        self.state, self._slipping = plant_tick(self.state, np.asarray(current_a, dtype=np.float64), self.P, self._substeps, self._dt)
        self.tick += 1
        return self.sample()
