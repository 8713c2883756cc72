"""The plant against closed forms: actuator step response (eq 2), static equilibrium at start,
sensor tare, contact force of a pad resting on the ground, and Coulomb slip."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sap_leg.core.config import Scenario
from sap_leg.core.plant import Plant
from sap_leg.core.plant_model import P_E, P_KE, P_MU, P_YE, STATE_SIZE, contact_forces, plant_derivative, plant_tick


def test_actuator_step_response_matches_eq2(plant_vector: np.ndarray, stage12: Scenario) -> None:
    """With E = 0 eq (2) is tau' = -B tau + G i: tau(t) = (G i / B)(1 - exp(-B t)) from rest."""
    P = plant_vector.copy()
    P[P_E : P_E + 2] = 0.0
    plant = Plant(stage12.plant, 1e-3)
    x = plant.state.copy()
    tau0 = x[4:6].copy()
    current = np.array([0.005, -0.003])
    b = np.asarray(stage12.plant.actuator_B_per_s)
    g = np.asarray(stage12.plant.actuator_G_n_m_per_a_s)
    dt = 1e-4
    for k in range(1, 11):
        x, _ = plant_tick(x, current, P, 10, dt)
        t = k * 1e-3
        expected = tau0 * np.exp(-b * t) + g * current / b * (1.0 - np.exp(-b * t))
        # RK4's local truncation error on tau' = -B tau + c is (B dt)^5 / 120 of the distance to steady state
        bound = 10 * k * (b * dt) ** 5 / 120 * np.abs(tau0 - g * current / b)
        assert np.all(np.abs(x[4:6] - expected) <= bound)


def test_plant_starts_at_rest_in_static_equilibrium(stage12: Scenario) -> None:
    plant = Plant(stage12.plant, 1e-3)
    sample = plant.sample()
    steady_current = (
        np.asarray(stage12.plant.actuator_B_per_s) * sample.tau_n_m / np.asarray(stage12.plant.actuator_G_n_m_per_a_s)
    )
    dx = plant_derivative(plant.state, steady_current, plant.P)
    np.testing.assert_allclose(dx, np.zeros(STATE_SIZE), atol=1e-9)
    # the raw sensor reads the pad's weight, pulling the tip down
    np.testing.assert_allclose(
        sample.wrench_raw_n, [0.0, -stage12.plant.pad_mass_kg * stage12.plant.gravity_m_s2], atol=1e-9
    )
    np.testing.assert_allclose(
        sample.pressure_pa * np.asarray(stage12.plant.torque_per_pressure_m3), sample.tau_n_m, rtol=1e-12
    )
    assert not sample.in_contact


def test_normal_force_of_a_pad_pressed_into_the_ground(plant_vector: np.ndarray) -> None:
    x = np.zeros(STATE_SIZE)
    x[6], x[7] = 0.01, plant_vector[P_YE] - 1e-4
    x[10] = x[6]
    x[8] = -0.1  # moving with the belt: no tangential force
    f_t, f_n, _, in_contact, slip = contact_forces(x, plant_vector)
    assert in_contact and not slip
    assert f_n == pytest.approx(plant_vector[P_KE] * 1e-4)
    assert f_t == pytest.approx(0.0, abs=1e-12)


def test_friction_saturates_at_mu_times_normal_force(plant_vector: np.ndarray) -> None:
    x = np.zeros(STATE_SIZE)
    x[6], x[7] = 0.0, plant_vector[P_YE] - 1e-4
    x[10] = 0.05  # anchor 5 cm away: the stick spring asks for 1e4 N
    f_t, f_n, trial, in_contact, slip = contact_forces(x, plant_vector)
    assert in_contact and slip
    assert abs(trial) > plant_vector[P_MU] * f_n
    assert f_t == pytest.approx(plant_vector[P_MU] * f_n)


def test_plant_rejects_non_finite_currents(stage12: Scenario) -> None:
    plant = Plant(stage12.plant, 1e-3)
    with pytest.raises(ValueError, match="finite"):
        plant.step(np.array([np.nan, 0.0]))


def test_plant_starts_above_the_ground_or_refuses(stage12: Scenario) -> None:
    from sap_leg.core.config import ConfigError, PlantParams, block_from_mapping

    values = dataclasses.asdict(stage12.plant)
    values["initial_foot_position_m"] = [-0.05, -0.49]
    with pytest.raises(ConfigError, match="initial_foot_position_m.*above the ground"):
        block_from_mapping(PlantParams, values, "plant.yaml")


def test_sensor_noise_is_the_configured_rms_and_the_same_for_every_call_of_a_tick(stage12) -> None:
    import dataclasses

    from sap_leg.core.config import load_scenario

    noisy_params = load_scenario("stage12_noise").plant
    clean, noisy = Plant(stage12.plant, 0.001), Plant(noisy_params, 0.001)
    dq, dqd, df = [], [], []
    for _ in range(4000):
        a, b = clean.sample(), noisy.sample()
        again = noisy.sample()
        np.testing.assert_array_equal(again.q_rad, b.q_rad)  # the plant node asks twice per tick
        dq.append(b.q_rad - a.q_rad)
        dqd.append(b.qd_rad_s - a.qd_rad_s)
        df.append(b.wrench_raw_n - a.wrench_raw_n)
        clean.step(np.zeros(2))
        noisy.state = clean.state.copy()  # the same true state: only the measurement differs
        noisy.tick = clean.tick
    for values, rms in (
        (dq, noisy_params.encoder_noise_rad),
        (dqd, noisy_params.velocity_noise_rad_s),
        (df, noisy_params.force_noise_n),
    ):
        measured = np.sqrt(np.mean(np.square(values), axis=0))
        np.testing.assert_allclose(measured, rms, rtol=0.05)  # 4000 samples: the rms within ~2%
    seeded = Plant(dataclasses.replace(noisy_params, noise_seed=2), 0.001)
    assert not np.array_equal(seeded.sample().q_rad, Plant(noisy_params, 0.001).sample().q_rad)


def test_ground_stiffness_steps_at_its_time_and_reset_restores_it() -> None:
    from sap_leg.core.config import load_scenario
    from sap_leg.core.plant_model import P_KE

    params = load_scenario("stage12_soft_ground").plant
    plant = Plant(params, 0.001)
    assert plant.P[P_KE] == 2.0e5
    while plant.tick * 0.001 < params.ground_stiffness_step_s:
        plant.step(np.zeros(2))
    assert plant.P[P_KE] == 2.0e5  # the tick that starts at the step time integrates with the new value
    plant.step(np.zeros(2))
    assert plant.P[P_KE] == 5.0e4
    plant.reset()
    assert plant.P[P_KE] == 2.0e5
