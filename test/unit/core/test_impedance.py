"""The impedance law (16), (18)-(19) with stage I (30) and Appendix A's s (A1-A3), against closed forms:
with exact theta the rigid leg under the law obeys the target impedance (8); stage I moves theta_hat by
h Gamma^-1 Phi*^T s; (A3) integrates s's integrator to second order where (A2) is first order."""

from __future__ import annotations

import numpy as np
import pytest

from sap_leg.core.config import load_scenario
from sap_leg.core.impedance import (
    K_ADAPT,
    K_PAD_WEIGHT,
    K_PROJECT,
    K_TRAPEZOID,
    K_TAU_MAX,
    Z_INTEGR,
    Z_PREV_E_D,
    Z_PREV_E_F,
    Z_THETA,
    ImpedanceController,
    controller_state,
    impedance_step,
)
from sap_leg.core.leg import (
    bias_torque,
    cartesian_regressor,
    forward_kinematics,
    jacobian,
    jacobian_dot_qdot,
    mass_matrix,
)
from sap_leg.core.plant import theta_true
from sap_leg.core.signals import Phase, Reference, SensorSample


@pytest.fixture(scope="module")
def law():
    scenario = load_scenario("stage12")
    controller = ImpedanceController(
        scenario.controller, scenario.schedule.tick_s * scenario.schedule.control_period_ticks
    )
    return controller, theta_true(scenario.plant)


def _step(
    controller: ImpedanceController,
    theta: np.ndarray,
    q,
    qd,
    f_e,
    x_d,
    xd_d,
    xdd_d,
    f_d,
    integr=np.zeros(2),
    adapt=False,
):
    """One period from theta and integr, with F_e the tared force too (no pad weight): (tau_d, s,
    integr(k+1), theta(k+1), e_d, e_F)."""
    c = controller.vector.copy()
    c[K_PAD_WEIGHT], c[K_ADAPT], c[K_TRAPEZOID], c[K_PROJECT] = 0.0, 1.0 if adapt else 0.0, 0.0, 0.0
    c[K_TAU_MAX : K_TAU_MAX + 2] = np.inf  # the paper's law, unsaturated (the limit has its own tests)
    z = controller_state(theta)
    z[Z_INTEGR : Z_INTEGR + 2] = integr
    ref = np.array([x_d, xd_d, xdd_d, f_d], dtype=float)
    tau_d, s, _ = impedance_step(
        np.asarray(q, float), np.asarray(qd, float), np.zeros(2), np.asarray(f_e, float), ref, c, z
    )
    return (
        tau_d,
        s,
        z[Z_INTEGR : Z_INTEGR + 2],
        z[Z_THETA : Z_THETA + 4],
        z[Z_PREV_E_D : Z_PREV_E_D + 2],
        z[Z_PREV_E_F : Z_PREV_E_F + 2],
    )


def _foot_acceleration(q, qd, tau, f_e, theta, geom) -> np.ndarray:
    """x'' of the rigid leg (eq 1 with the external force f_e at the foot): M q'' = tau + J^T f_e - h."""
    qdd = np.linalg.solve(
        mass_matrix(q, theta, geom), tau + jacobian(q, geom).T @ f_e - bias_torque(q, qd, theta, geom)
    )
    return jacobian(q, geom) @ qdd + jacobian_dot_qdot(q, qd, geom)


def test_with_exact_theta_the_law_imposes_the_target_impedance_8_at_any_state(law) -> None:
    controller, theta = law
    m_r, b_r, k_r = controller.m_r, controller.b_r, controller.k_r
    rng = np.random.default_rng(8)
    for _ in range(200):
        q = np.array([rng.uniform(-2.0, -1.0), rng.uniform(0.4, 2.0)])  # the leg below the hip, knee bent
        qd, f_e, f_d = rng.normal(0, 1, 2), rng.normal(0, 20, 2), rng.normal(0, 20, 2)
        x_d, xd_d, xdd_d = (
            forward_kinematics(q, controller.geom) + rng.normal(0, 0.02, 2),
            rng.normal(0, 0.2, 2),
            rng.normal(0, 1, 2),
        )
        tau_d = _step(controller, theta, q, qd, f_e, x_d, xd_d, xdd_d, f_d)[0]
        xdd = _foot_acceleration(q, qd, tau_d, f_e, theta, controller.geom)
        x, xd = forward_kinematics(q, controller.geom), jacobian(q, controller.geom) @ qd
        residual = m_r * (xdd_d - xdd) + b_r * (xd_d - xd) + k_r * (x_d - x) - (f_d - f_e)  # eq (8)
        np.testing.assert_allclose(residual, 0.0, atol=1e-9)


def test_with_exact_theta_the_closed_loop_follows_the_target_dynamics_to_the_integration_error(law) -> None:
    """The rigid leg under the law, integrated (RK4, law held each 0.1 ms), against the target's own
    m e'' + b e' + k e = F_d - F_e integrated alike: a fixed x_d, F_d - F_e = 4 N along y, a 2 cm start error."""
    controller, theta = law
    geom = controller.geom
    m_r, b_r, k_r = controller.m_r, controller.b_r, controller.k_r
    q0 = np.array([-1.8, 1.4])
    x_d = forward_kinematics(q0, geom) + np.array([0.02, -0.02])
    f_e, f_d = np.array([0.0, 10.0]), np.array([0.0, 14.0])

    def leg(state: np.ndarray) -> np.ndarray:
        q, qd = state[:2], state[2:]
        tau = _step(controller, theta, q, qd, f_e, x_d, np.zeros(2), np.zeros(2), f_d)[0]
        qdd = np.linalg.solve(
            mass_matrix(q, theta, geom), tau + jacobian(q, geom).T @ f_e - bias_torque(q, qd, theta, geom)
        )
        return np.concatenate([qd, qdd])

    def target(e: np.ndarray) -> np.ndarray:  # e = (x_d - x, -(x')): e'' = (F_d - F_e - b e' - k e) / m
        return np.concatenate([e[2:], (f_d - f_e - b_r * e[2:] - k_r * e[:2]) / m_r])

    def rk4(f, y: np.ndarray, dt: float) -> np.ndarray:
        k1 = f(y)
        k2 = f(y + 0.5 * dt * k1)
        k3 = f(y + 0.5 * dt * k2)
        k4 = f(y + dt * k3)
        return y + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)

    state, e = np.concatenate([q0, np.zeros(2)]), np.concatenate([x_d - forward_kinematics(q0, geom), np.zeros(2)])
    worst = 0.0
    for _ in range(3000):  # 0.3 s
        state, e = rk4(leg, state, 1e-4), rk4(target, e, 1e-4)
        worst = max(worst, float(np.max(np.abs((x_d - forward_kinematics(state[:2], geom)) - e[:2]))))
    assert worst < 1e-9  # m: the leg's foot error is the target's, to RK4's error at 0.1 ms
    assert np.max(np.abs(e[:2] - (f_d - f_e) / k_r)) < 0.01  # and the target settles towards (F_d - F_e) / K_r


def test_stage1_moves_theta_hat_by_h_gamma_phi_transpose_s(law) -> None:
    controller, theta = law
    rng = np.random.default_rng(30)
    theta_hat = np.array([0.002, 0.6, 0.001, 0.4])
    for _ in range(50):
        q, qd = np.array([rng.uniform(-2.0, -1.0), rng.uniform(0.4, 2.0)]), rng.normal(0, 1, 2)
        f_e, f_d, integr = rng.normal(0, 20, 2), rng.normal(0, 20, 2), rng.normal(0, 0.05, 2)
        x_d, xd_d, xdd_d = (
            forward_kinematics(q, controller.geom) + rng.normal(0, 0.02, 2),
            rng.normal(0, 0.2, 2),
            rng.normal(0, 1, 2),
        )
        _, s, _, theta_next, e_d, e_f = _step(
            controller, theta_hat, q, qd, f_e, x_d, xd_d, xdd_d, f_d, integr, adapt=True
        )
        jac = jacobian(q, controller.geom)
        e_d_dot = xd_d - jac @ qd
        np.testing.assert_allclose(s, e_d_dot + controller.b_r / controller.m_r * e_d + integr, atol=1e-14)  # (A1)
        u = xdd_d + (controller.k_r * e_d + controller.b_r * e_d_dot - e_f) / controller.m_r  # (16)
        phi = cartesian_regressor(q, qd, u, controller.geom)
        np.testing.assert_allclose(
            theta_next - theta_hat, controller.h * controller.gamma * (phi.T @ s), rtol=1e-12, atol=1e-15
        )


def test_a2_and_a3_as_printed_are_first_order_and_a3s_error_is_twice_a2s() -> None:
    """With e_d(t) = 0.01 sin(2 t) prescribed (e_F = 0), the integrator z of (A1) obeys z' = f(t, z) =
    -a (e_d' + (b/m) e_d + z) + (k/m) e_d. (A2) steps z by h f_k: local error h^2/2 f'. (A3), as the paper
    prints it, steps from k to k+1 with the trapezoid of the last interval, h/2 (f_k + f_(k-1)): local
    error h^2 f', so it is first order too, with twice (A2)'s error (a true trapezoid needs f_(k+1))."""
    scenario = load_scenario("stage12")
    a, m, b, k = 15.0, 1.0, 30.0, 225.0

    def e(t: float) -> tuple[float, float]:
        return 0.01 * np.sin(2 * t), 0.02 * np.cos(2 * t)

    def exact(t_end: float) -> float:
        z, n = 0.0, 200000
        dt = t_end / n

        def f(t: float, z: float) -> float:
            ed, ed_dot = e(t)
            return -a * (ed_dot + b / m * ed + z) + k / m * ed

        for i in range(n):
            t = i * dt
            k1 = f(t, z)
            k2 = f(t + dt / 2, z + dt / 2 * k1)
            k3 = f(t + dt / 2, z + dt / 2 * k2)
            k4 = f(t + dt, z + dt * k3)
            z += dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        return z

    def discrete(h: float, trapezoid: bool) -> float:
        controller = ImpedanceController(scenario.controller, h)
        c = controller.vector.copy()
        c[K_PAD_WEIGHT], c[K_ADAPT], c[K_TRAPEZOID] = 0.0, 0.0, 1.0 if trapezoid else 0.0  # e_F = 0, theta held
        z = controller.state.copy()
        q, qd = np.array([-1.8, 1.4]), np.zeros(2)
        x = forward_kinematics(q, controller.geom)
        for i in range(int(round(1.0 / h))):
            ed, ed_dot = e(i * h)
            ref = np.zeros((4, 2))
            ref[0], ref[1] = x + ed, ed_dot  # q' = 0: e_d' = x_d'
            impedance_step(q, qd, np.zeros(2), np.zeros(2), ref, c, z)
        return float(z[Z_INTEGR])

    truth = exact(1.0)
    errors = {(h, tr): abs(discrete(h, tr) - truth) for h in (0.004, 0.002) for tr in (False, True)}
    for trapezoid in (False, True):
        assert errors[(0.004, trapezoid)] / errors[(0.002, trapezoid)] == pytest.approx(2.0, rel=0.02)  # error ~ h
    for h in (0.004, 0.002):
        assert errors[(h, True)] / errors[(h, False)] == pytest.approx(2.0, rel=0.02)


def test_the_block_publishes_the_estimate_it_used_and_steps_by_h(stage12) -> None:
    controller = ImpedanceController(stage12.controller, 0.003)
    q = np.array([-1.8, 1.4])
    sample = SensorSample(
        tick=3,
        q_rad=q,
        qd_rad_s=np.zeros(2),
        tau_n_m=np.zeros(2),
        pressure_pa=np.zeros(2),
        wrench_raw_n=np.array([0.0, -0.25 * 9.81]),
        in_contact=False,
        slipping=False,
        belt_position_m=0.0,
    )
    x = forward_kinematics(q, controller.geom)
    ref = Reference(
        tick=3,
        x_d_m=x + 0.01,
        xd_d_m_s=np.zeros(2),
        xdd_d_m_s2=np.zeros(2),
        f_d_n=np.zeros(2),
        phase=Phase.INITIAL,
        step_index=0,
        phase_start_s=0.0,
    )
    before = controller.theta_hat.copy()
    command, estimate = controller.step(sample, ref)
    assert command.tick == estimate.tick == 3
    np.testing.assert_array_equal(estimate.theta_hat, before)  # the estimate the torque was computed with
    assert not np.array_equal(controller.theta_hat, before)  # and the next one, after (30)
