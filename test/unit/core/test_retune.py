"""Live gain changes in core: ``retune`` gives the block new gains and keeps its state, so the next step
equals that of a block built with the new gains and handed the same state; the old gains give another."""

from __future__ import annotations

import copy
import dataclasses

import numpy as np

from foot_samples import foot_sample
from sap_leg.core.coordinator import Coordinator
from sap_leg.core.impedance import ImpedanceController
from sap_leg.core.leg import inverse_kinematics
from sap_leg.core.signals import Reference, SensorSample
from sap_leg.core.valve_loop import ValveLoop

TICK_S, H_S = 1e-3, 3e-3


def _controller_inputs(k: int, controller: ImpedanceController) -> tuple[SensorSample, Reference]:
    """Control tick ``k``: the foot moving on a small circle below the hip, the reference beside it,
    a force reference in contact: every gain of the law enters."""
    foot = np.array([0.02 * np.cos(0.1 * k), -0.46 + 0.02 * np.sin(0.1 * k)])
    sample = SensorSample(
        tick=3 * k,
        q_rad=inverse_kinematics(foot, controller.geom),
        qd_rad_s=np.array([0.3 * np.sin(0.1 * k), -0.2 * np.cos(0.1 * k)]),
        tau_n_m=np.zeros(2),
        pressure_pa=np.zeros(2),
        wrench_raw_n=np.array([0.5, -20.0]),
        in_contact=True,
        slipping=False,
        belt_position_m=0.0,
    )
    ref = Reference(
        tick=3 * k,
        x_d_m=foot + 0.005,
        xd_d_m_s=np.array([0.05, 0.0]),
        xdd_d_m_s2=np.zeros(2),
        f_d_n=np.array([0.0, 20.0]),
        phase=1,
        step_index=0,
        phase_start_s=0.0,
    )
    return sample, ref


def test_a_retuned_controller_steps_as_one_built_with_the_new_gains(stage12) -> None:
    old = dataclasses.replace(  # no saturation, no anti-windup pause: eq (30) runs every period
        stage12.controller, stage1_enabled=True, torque_limit_n_m=(1e3, 1e3), adaptation_torque_mismatch_max_n_m=1e3
    )
    new = dataclasses.replace(
        old, gamma_mass=4.0, target_stiffness_n_per_m=(2000.0, 1500.0), sliding_gain_per_s=(9.0, 7.0)
    )
    kept = ImpedanceController(old, H_S, TICK_S)
    for k in range(40):
        kept.step(*_controller_inputs(k, kept))
    retuned = copy.deepcopy(kept)
    state = retuned.state.copy()
    retuned.retune(new)
    assert np.array_equal(retuned.state, state)  # theta_hat and s go on
    built = ImpedanceController(new, H_S, TICK_S)
    built.state = state.copy()
    for k in range(40, 60):
        inputs = _controller_inputs(k, kept)
        a, b, c = retuned.step(*inputs), built.step(*inputs), kept.step(*inputs)
        assert np.array_equal(a[0].tau_d_n_m, b[0].tau_d_n_m) and np.array_equal(a[1].theta_hat, b[1].theta_hat)
    assert not np.array_equal(a[0].tau_d_n_m, c[0].tau_d_n_m) and not np.array_equal(a[1].theta_hat, c[1].theta_hat)


def test_a_retuned_coordinator_adapts_the_ground_with_the_new_gamma_e(stage12) -> None:
    old = dataclasses.replace(stage12.coordinator, stage2_enabled=True, recovery_error_m=1.0)
    new = dataclasses.replace(old, gamma_e=(4.0 * old.gamma_e[0], 0.25 * old.gamma_e[1]))
    touchdown = int(round((old.initial_phase_s + old.swing_s) / TICK_S)) + 30
    kept = Coordinator(old, H_S, TICK_S)
    for k in range(10):
        kept.step(foot_sample(touchdown + 3 * k, (0.0, -0.49), kept, 30.0))
    retuned = copy.deepcopy(kept)
    state = retuned.state.copy()
    retuned.retune(new)
    assert np.array_equal(retuned.state, state)
    built = Coordinator(new, H_S, TICK_S)
    built.state = state.copy()
    for k in range(10, 20):
        sample = foot_sample(touchdown + 3 * k, (0.0, -0.49), kept, 30.0)
        retuned.step(sample), built.step(sample), kept.step(sample)
        assert (retuned.stiffness_hat, retuned.height_hat) == (built.stiffness_hat, built.height_hat)
    assert retuned.height_hat != kept.height_hat and retuned.stiffness_hat != kept.stiffness_hat


def test_a_retuned_valve_loop_uses_the_new_torque_gain(stage12) -> None:
    """Eq (7): the current moves by (K_tau' - K_tau) (tau_d - tau) / G."""
    loop = ValveLoop(stage12.valve_loop)
    tau_d, tau, qd = np.array([1.0, -0.5]), np.array([0.2, 0.1]), np.zeros(2)
    before, _ = loop.currents(tau_d, tau, qd)
    loop.retune(dataclasses.replace(stage12.valve_loop, torque_gain_per_s=stage12.valve_loop.torque_gain_per_s + 100.0))
    after, _ = loop.currents(tau_d, tau, qd)
    g = np.asarray(stage12.valve_loop.actuator_G_n_m_per_a_s)
    np.testing.assert_allclose(after - before, 100.0 * (tau_d - tau) / g, rtol=1e-12)
