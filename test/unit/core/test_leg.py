"""Leg kinematics and dynamics against closed forms: symmetry/positivity of M, the regressor
identities of eq (20), finite-difference Jacobians, and energy conservation of the unforced leg."""

from __future__ import annotations

import numpy as np
import pytest

from sap_leg.core.leg import (
    bias_torque,
    cartesian_regressor,
    forward_kinematics,
    inverse_kinematics,
    jacobian,
    jacobian_dot_qdot,
    joint_regressor,
    make_geometry,
    mass_matrix,
    potential_energy,
)

GEOM = make_geometry(l1_m=0.3, l2_m=0.3, lc1_m=0.15, lc2_m=0.15, gravity_m_s2=9.81)
THETA = np.array([0.009, 1.2, 0.006, 0.8])


def random_states(n: int, seed: int) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(seed)
    states = []
    while len(states) < n:
        q = np.array([rng.uniform(-np.pi, 0.0), rng.uniform(0.2, np.pi - 0.2)])  # knee away from the singularity
        states.append((q, rng.normal(0.0, 3.0, 2), rng.normal(0.0, 5.0, 2)))
    return states


@pytest.mark.parametrize(("q", "qd", "a"), random_states(20, seed=1))
def test_mass_matrix_is_symmetric_positive_definite(q: np.ndarray, qd: np.ndarray, a: np.ndarray) -> None:
    m = mass_matrix(q, THETA, GEOM)
    np.testing.assert_array_equal(m, m.T)
    assert np.all(np.linalg.eigvalsh(m) > 1e-4)


@pytest.mark.parametrize(("q", "qd", "qdd"), random_states(20, seed=2))
def test_joint_regressor_reproduces_inverse_dynamics(q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> None:
    expected = mass_matrix(q, THETA, GEOM) @ qdd + bias_torque(q, qd, THETA, GEOM)
    np.testing.assert_allclose(joint_regressor(q, qd, qdd, GEOM) @ THETA, expected, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize(("q", "qd", "u"), random_states(20, seed=3))
def test_cartesian_regressor_equals_m_star_u_plus_h_star(q: np.ndarray, qd: np.ndarray, u: np.ndarray) -> None:
    """Eq (20) with tau_c = 0, M* and h* built independently from eqs (12), (13)."""
    jac = jacobian(q, GEOM)
    m = mass_matrix(q, THETA, GEOM)
    m_star = np.linalg.inv(jac @ np.linalg.inv(m) @ jac.T)  # (12)
    h_star = np.linalg.solve(jac.T, bias_torque(q, qd, THETA, GEOM)) - m_star @ jacobian_dot_qdot(q, qd, GEOM)  # (13)
    np.testing.assert_allclose(cartesian_regressor(q, qd, u, GEOM) @ THETA, m_star @ u + h_star, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize(("q", "qd", "_"), random_states(10, seed=4))
def test_jacobian_and_its_derivative_match_finite_differences(q: np.ndarray, qd: np.ndarray, _: np.ndarray) -> None:
    eps = 1e-6
    numeric = np.column_stack(
        [(forward_kinematics(q + eps * e, GEOM) - forward_kinematics(q - eps * e, GEOM)) / (2 * eps) for e in np.eye(2)]
    )
    np.testing.assert_allclose(jacobian(q, GEOM), numeric, atol=1e-8)
    jdot = (jacobian(q + eps * qd, GEOM) - jacobian(q - eps * qd, GEOM)) / (2 * eps)
    np.testing.assert_allclose(jacobian_dot_qdot(q, qd, GEOM), jdot @ qd, atol=1e-6)


def test_gravity_torque_is_the_gradient_of_potential_energy() -> None:
    q = np.array([-2.2, 1.4])
    eps = 1e-6
    grad = np.array(
        [
            (potential_energy(q + eps * e, THETA, GEOM) - potential_energy(q - eps * e, THETA, GEOM)) / (2 * eps)
            for e in np.eye(2)
        ]
    )
    np.testing.assert_allclose(bias_torque(q, np.zeros(2), THETA, GEOM), grad, atol=1e-8)


def test_unforced_leg_conserves_energy() -> None:
    """M q'' + h = 0 (no actuator, no contact): kinetic + potential energy stays constant."""

    def accel(q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        return np.linalg.solve(mass_matrix(q, THETA, GEOM), -bias_torque(q, qd, THETA, GEOM))

    def energy(q: np.ndarray, qd: np.ndarray) -> float:
        return 0.5 * qd @ mass_matrix(q, THETA, GEOM) @ qd + potential_energy(q, THETA, GEOM)

    q, qd, dt = np.array([-0.3, 0.8]), np.array([2.0, -1.0]), 1e-4
    e0 = energy(q, qd)
    swing = 0.0
    for _ in range(10000):  # 1 s of a swinging double pendulum, RK4
        k1q, k1v = qd, accel(q, qd)
        k2q, k2v = qd + 0.5 * dt * k1v, accel(q + 0.5 * dt * k1q, qd + 0.5 * dt * k1v)
        k3q, k3v = qd + 0.5 * dt * k2v, accel(q + 0.5 * dt * k2q, qd + 0.5 * dt * k2v)
        k4q, k4v = qd + dt * k3v, accel(q + dt * k3q, qd + dt * k3v)
        q = q + dt / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
        qd = qd + dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
        swing = max(swing, abs(0.5 * qd @ mass_matrix(q, THETA, GEOM) @ qd))
    assert swing > 1.0  # the leg really moved: energy traded between kinetic and potential
    assert abs(energy(q, qd) - e0) < 1e-7 * swing


def test_inverse_kinematics_round_trip() -> None:
    p = np.array([-0.05, -0.42])
    for sign in (1.0, -1.0):
        q = inverse_kinematics(p, GEOM, sign)
        assert np.sign(q[1]) == sign
        np.testing.assert_allclose(forward_kinematics(q, GEOM), p, atol=1e-12)


def test_inverse_kinematics_rejects_an_unreachable_point() -> None:
    with pytest.raises(ValueError, match="out of reach"):
        inverse_kinematics(np.array([0.0, -0.7]), GEOM)
