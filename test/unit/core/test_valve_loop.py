"""The servovalve loop, eq (7): its algebraic law, the 20 mA saturation, and the sampled torque loop."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sap_leg.core.config import ConfigError, Scenario, ValveLoopParams, block_from_mapping
from sap_leg.core.plant_model import P_E, plant_tick
from sap_leg.core.valve_loop import ValveLoop


def test_unsaturated_current_is_eq7(stage12: Scenario) -> None:
    p = stage12.valve_loop
    tau_d, tau, qd = np.array([1.0, -2.0]), np.array([0.5, -1.0]), np.array([0.3, -0.2])
    current, saturated = ValveLoop(p).currents(tau_d, tau, qd)
    expected = (
        p.torque_gain_per_s * (tau_d - tau)
        + np.asarray(p.actuator_B_hat_per_s) * tau
        + np.asarray(p.actuator_E_hat_n_m_per_rad) * qd
    ) / np.asarray(p.actuator_G_n_m_per_a_s)
    np.testing.assert_allclose(current, expected, rtol=1e-12)
    assert not saturated.any()


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_current_saturates_at_the_limit(stage12: Scenario, sign: float) -> None:
    p = stage12.valve_loop
    current, saturated = ValveLoop(p).currents(np.array([sign * 100.0, 0.0]), np.zeros(2), np.zeros(2))
    assert current[0] == sign * p.current_limit_a == sign * 0.02
    assert saturated.tolist() == [True, False]


def test_sampled_torque_loop_converges_with_the_predicted_pole(stage12: Scenario, plant_vector: np.ndarray) -> None:
    """Leg-free check (E = 0): tau_k - tau_d shrinks by a = 1 - (1 - exp(-B T)) K_tau / B each period."""
    p = stage12.valve_loop
    P = plant_vector.copy()
    P[P_E : P_E + 2] = 0.0
    from sap_leg.core.plant import Plant

    plant = Plant(stage12.plant, 1e-3)
    x = plant.state.copy()
    tau_d = x[4:6] + np.array([2.0, -1.0])
    b, t = p.actuator_B_hat_per_s[0], p.valve_period_s
    pole = 1.0 - (1.0 - np.exp(-b * t)) * p.torque_gain_per_s / b
    err0 = x[4:6] - tau_d
    for k in range(1, 6):
        current, _ = ValveLoop(p).currents(tau_d, x[4:6], np.zeros(2))
        x, _ = plant_tick(x, current, P, 10, t / 10)
        np.testing.assert_allclose(x[4:6] - tau_d, err0 * pole**k, rtol=1e-6)


def test_unstable_torque_gain_is_refused(stage12: Scenario) -> None:
    values = dataclasses.asdict(stage12.valve_loop)
    bound = stage12.valve_loop.stability_bound_per_s()
    values["torque_gain_per_s"] = 1.01 * bound
    with pytest.raises(ConfigError, match=r"valve_loop.yaml: key 'torque_gain_per_s'.*unstable"):
        block_from_mapping(ValveLoopParams, values, "valve_loop.yaml")
    values["torque_gain_per_s"] = 0.99 * bound
    assert block_from_mapping(ValveLoopParams, values, "valve_loop.yaml").torque_gain_per_s == pytest.approx(
        0.99 * bound
    )
