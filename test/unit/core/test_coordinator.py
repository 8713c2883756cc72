"""The coordinator block against section 4.1's closed forms: the initial quintic ends at the believed
ground; in contact x_d follows the belt (eq 33) at y_d = y_e_hat - F_dy / K_e_hat (eq 36, with its
derivatives); the swing's base is the y_e_hat held at lift-off, whatever stage II does later."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from sap_leg.core.coordinator import S_HEIGHT, S_STIFFNESS, Coordinator
from sap_leg.core.gait import contact_force_reference
from sap_leg.core.signals import Phase, SensorSample
from foot_samples import foot_sample

TICK_S, H_S = 1e-3, 3e-3


def _sample(tick: int, foot_m, force_y_tared_n: float, coordinator: Coordinator) -> SensorSample:
    return foot_sample(tick, foot_m, coordinator, force_y_tared_n)


def _gait_only(params):
    """The gait's references alone: no recovery however far the test's foot is (the recovery has its own
    tests, test_recovery.py)."""
    return dataclasses.replace(params, recovery_error_m=1.0)


@pytest.fixture
def coordinator(stage12) -> Coordinator:
    return Coordinator(_gait_only(stage12.coordinator), H_S, TICK_S)


def test_the_initial_phase_ends_at_the_believed_ground_at_rest(coordinator: Coordinator) -> None:
    p = coordinator.params
    end = int(round(p.initial_phase_s / TICK_S)) - 3  # the last control tick of phase (a)
    ref, _ = coordinator.step(_sample(0, p.initial_foot_position_m, 0.0, coordinator))
    np.testing.assert_allclose(ref.x_d_m, p.initial_foot_position_m, atol=1e-15)
    ref, _ = coordinator.step(_sample(end, p.initial_foot_position_m, 0.0, coordinator))
    assert ref.phase == Phase.INITIAL
    np.testing.assert_allclose(ref.x_d_m, (p.swing_start_x_m, p.believed_ground_height_m), atol=1e-6)
    np.testing.assert_allclose(ref.xd_d_m_s, 0.0, atol=1e-5)


def test_in_contact_the_reference_is_eq33_and_eq36(stage12) -> None:
    params = _gait_only(dataclasses.replace(stage12.coordinator, stage2_enabled=False))
    coordinator = Coordinator(params, H_S, TICK_S)
    k_hat, y_hat = 2.5e4, -0.48
    coordinator.state[S_STIFFNESS], coordinator.state[S_HEIGHT] = k_hat, y_hat
    touchdown = params.initial_phase_s + params.swing_s
    tick = int(round((touchdown + 0.402) / TICK_S))
    ref, ground = coordinator.step(_sample(tick, (0.0, -0.48), 20.0, coordinator))
    tau = tick * TICK_S - touchdown
    f_d, df_y, d2f_y = contact_force_reference(params, tau)
    speed = params.step_length_m / params.contact_s
    assert ref.phase == Phase.CONTACT and ref.phase_start_s == pytest.approx(touchdown)
    np.testing.assert_allclose(ref.f_d_n, f_d, rtol=1e-15)
    np.testing.assert_allclose(
        ref.x_d_m, (params.swing_start_x_m + params.step_length_m - speed * tau, y_hat - f_d[1] / k_hat), rtol=1e-14
    )
    np.testing.assert_allclose(ref.xd_d_m_s, (-speed, -df_y / k_hat), rtol=1e-14)
    np.testing.assert_allclose(ref.xdd_d_m_s2, (0.0, -d2f_y / k_hat), rtol=1e-14)
    assert f_d[1] == pytest.approx(
        params.force_base_n
        + params.force_amplitude_n
        * (
            math.cos(math.pi * params.force_f / params.force_beta * (tau - 0.5))
            - params.force_q * math.cos(3 * math.pi * params.force_f / params.force_beta * (tau - 0.5))
        )
    )
    assert not ground.active and (ground.stiffness_hat_n_per_m, ground.height_hat_m) == (k_hat, y_hat)


def test_stage2_runs_in_contact_only_above_the_force_threshold(stage12) -> None:
    params = _gait_only(dataclasses.replace(stage12.coordinator, stage2_enabled=True))
    touchdown_tick = int(round((params.initial_phase_s + params.swing_s) / TICK_S)) + 30
    for force, active in (
        (params.stage2_force_threshold_n + 1.0, True),
        (params.stage2_force_threshold_n - 1.0, False),
    ):
        coordinator = Coordinator(params, H_S, TICK_S)
        _, ground = coordinator.step(_sample(touchdown_tick, (0.0, -0.49), force, coordinator))
        assert ground.active is active
        assert (coordinator.height_hat != params.believed_ground_height_m) is active
    swing_tick = int(round(params.initial_phase_s / TICK_S)) + 300
    coordinator = Coordinator(params, H_S, TICK_S)
    _, ground = coordinator.step(_sample(swing_tick, (0.0, -0.49), 30.0, coordinator))
    assert not ground.active  # a force in the swing does not move the estimate


def test_the_swing_base_is_the_estimate_held_at_lift_off(stage12) -> None:
    params = _gait_only(dataclasses.replace(stage12.coordinator, stage2_enabled=False))
    coordinator = Coordinator(params, H_S, TICK_S)
    lift_off = params.initial_phase_s + params.swing_s + params.contact_s  # the second swing
    first = int(round(lift_off / TICK_S))
    coordinator.state[S_HEIGHT] = -0.47
    ref, _ = coordinator.step(_sample(first, (0.0, -0.47), 0.0, coordinator))
    assert ref.phase == Phase.SWING and ref.step_index == 1
    coordinator.state[S_HEIGHT] = -0.40  # the estimate moves mid-swing: the swing keeps its base
    tau = 0.25
    ref, _ = coordinator.step(_sample(first + int(round(tau / TICK_S)), (0.0, -0.47), 0.0, coordinator))
    r, w = params.step_length_m / (2 * math.pi), 2 * math.pi / params.swing_s
    np.testing.assert_allclose(
        ref.x_d_m,
        (params.swing_start_x_m + r * (w * tau - math.sin(w * tau)), -0.47 + r * (1 - math.cos(w * tau))),
        rtol=1e-12,
    )
    next_swing = first + int(round((params.swing_s + params.contact_s) / TICK_S))
    ref, _ = coordinator.step(_sample(next_swing, (0.0, -0.40), 0.0, coordinator))
    assert ref.step_index == 2 and ref.x_d_m[1] == pytest.approx(
        -0.40, abs=1e-12
    )  # the next lift-off takes the new one
