"""The plant block: leg + actuators + sensor pad + belt, the only holder of the true parameters.

``Plant.sample()`` gives the measurements at the current tick; ``Plant.step(current)`` integrates one
tick with the valve currents held (RK4 substeps, sap_leg.core.plant_model). The plant starts at rest in
static equilibrium: the pad hanging under its weight, the actuators holding the leg's and pad's weight.
"""

from __future__ import annotations

import math

from typing import Any

import numpy as np
from numba import njit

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
from sap_leg.core.noise import standard_normals
from sap_leg.core.signals import SensorSample

__all__ = ["Plant", "PlantBlock", "make_plant", "measure", "plant_parameter_vector"]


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
    return np.array(
        [
            params.link_inertias_kg_m2[0],
            params.link_masses_kg[0],
            params.link_inertias_kg_m2[1],
            params.link_masses_kg[1],
        ]
    )


@njit(cache=True)
def stiffness_steps_at(tick: int, tick_s: float, step_s: float) -> bool:
    """Does the ground stiffness take its after-step value for the integration from ``tick`` on? (0 s: never)."""
    return step_s > 0.0 and tick * tick_s >= step_s


@njit(cache=True)
def measure(
    x: np.ndarray,
    P: np.ndarray,
    k0sl: np.ndarray,
    noise_rms: np.ndarray,
    noise_seed: int,
    tick: int,
    tick_s: float,
    slipping: bool,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, bool, bool, float]:
    """The measurements of state ``x`` at ``tick``.

    Args:
        x: plant state (sap_leg.core.plant_model layout).
        P: true parameters (sap_leg.core.plant_model.P_*).
        k0sl: torque per pressure k0 S l of the actuators (m^3), shape (2,).
        noise_rms: rms of the encoder (rad), velocity (rad/s) and force (N) noise, shape (3,).
        noise_seed: seed of the noise (>= 0).
        tick: the tick measured (its noise is a function of (noise_seed, tick)).
        tick_s: tick period (s).
        slipping: the pad slipped at the end of the last integration.

    Returns:
        (q (rad), q' (rad/s), tau (N m), pressure z (Pa), raw wrench (N), in contact, slipping, belt travel (m)).
    """
    _, _, _, in_contact, _ = contact_forces(x, P)
    tau = x[4:6].copy()
    q = x[0:2].copy()
    qd = x[2:4].copy()
    wrench = sensor_wrench(x, P)
    if noise_rms[0] != 0.0 or noise_rms[1] != 0.0 or noise_rms[2] != 0.0:
        noise = np.empty(6)
        standard_normals(noise_seed, tick, noise)
        for j in range(2):
            q[j] = q[j] + noise_rms[0] * noise[j]
            qd[j] = qd[j] + noise_rms[1] * noise[2 + j]
            wrench[j] = wrench[j] + noise_rms[2] * noise[4 + j]
    pressure = tau / k0sl
    belt = P[P_VB] * tick * tick_s
    return q, qd, tau, pressure, wrench, in_contact, in_contact and slipping, belt


class Plant:
    """The simulated leg; ``tick`` counts plant ticks of ``tick_s`` seconds since t = 0."""

    def __init__(self, params: PlantParams, tick_s: float) -> None:
        self.params = params
        self.tick_s = tick_s
        self.P = plant_parameter_vector(params)
        self.geom = self.P[P_GEOM : P_GEOM + 5].copy()
        self.substeps = params.integration_substeps
        self.dt_s = tick_s / params.integration_substeps
        self.k0sl = np.asarray(params.torque_per_pressure_m3, dtype=np.float64)
        self.noise_rms = np.array([params.encoder_noise_rad, params.velocity_noise_rad_s, params.force_noise_n])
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
        x[4:6] = bias_torque(q0, np.zeros(2), self.P[P_THETA : P_THETA + 4], self.geom) - jacobian(q0, self.geom).T.dot(
            f_s
        )
        self.state = x
        self.tick = 0
        self._slipping = False

    def sample(self) -> SensorSample:
        """Measurements at the current tick (with the configured sensor noise: white, Gaussian, a pure
        function of (noise_seed, tick), sap_leg.core.noise, so every call for a tick gives the same sample)."""
        q, qd, tau, pressure, wrench, in_contact, slipping, belt = measure(
            self.state,
            self.P,
            self.k0sl,
            self.noise_rms,
            self.params.noise_seed,
            self.tick,
            self.tick_s,
            self._slipping,
        )
        return SensorSample(
            tick=self.tick,
            q_rad=q,
            qd_rad_s=qd,
            tau_n_m=tau,
            pressure_pa=pressure,
            wrench_raw_n=wrench,
            in_contact=in_contact,
            slipping=slipping,
            belt_position_m=belt,
        )

    def step(self, current_a: np.ndarray) -> SensorSample:
        """Integrate one tick with the valve currents (A) held; returns the next tick's sample."""
        if not all(math.isfinite(c) for c in current_a):  # two floats: numpy's reduction costs 8 us a tick here
            raise ValueError(f"valve currents must be finite, got {current_a}")
        if stiffness_steps_at(self.tick, self.tick_s, self.params.ground_stiffness_step_s):
            self.P[P_KE] = self.params.ground_stiffness_after_step_n_per_m
        self.state, self._slipping = plant_tick(
            self.state, np.asarray(current_a, dtype=np.float64), self.P, self.substeps, self.dt_s
        )
        self.tick += 1
        return self.sample()


PlantBlock = Any  # Plant or sap_leg.core.plant_mujoco.MujocoPlant: reset(), sample(), step(current_a), tick


def make_plant(params: PlantParams, tick_s: float) -> PlantBlock:
    """The plant of ``params.backend``: :class:`Plant` (numba) or MuJoCo's (imported only when chosen)."""
    if params.backend == "mujoco":
        from sap_leg.core.plant_mujoco import MujocoPlant

        return MujocoPlant(params, tick_s)
    return Plant(params, tick_s)
