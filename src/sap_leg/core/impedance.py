"""Leg-level computed-torque impedance control with on-line estimation of the leg (stage I).

Target impedance (8): M_r (x_d'' - x'') + B_r (x_d' - x') + K_r (x_d - x) = F_d - F_e, imposed by the
auxiliary signal u of eq (16) through the control law (18)-(19):
tau_d = J^T [Phi*(q, q', u) theta_hat - F_e]  (tau_c = 0: the leg model has no constant torque part).
The impedance error s follows Appendix A (A1 with A2, or with the trapezoidal A3), and stage I updates
theta_hat = [I1, m1, I2, m2] by eq (30) with the sign of (28) corrected and the gains read as
continuous-time rates: theta_hat += h Gamma^-1 Phi*^T s (DESIGN.md section 5). With stage I off the
same law is the fixed law (14), (16) with theta_hat held. Optionally (``projection_enabled``, off by
default) the update is projected onto configured physical bounds.

Force conventions: F_e is the force of the ground (through the sensor) on the foot, N. The raw sensor
reading (pad weight included) enters the feedback term of (18); the tared one enters e_F = F_d - F_e.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from sap_leg.core.config import ControllerParams
from sap_leg.core.leg import cartesian_regressor, forward_kinematics, geometry_from, jacobian, matvec2, matvec2_t
from sap_leg.core.signals import ParameterEstimate, Reference, SensorSample, TorqueCommand

__all__ = [
    "ImpedanceController",
    "controller_state",
    "controller_vector",
    "impedance_step",
    "tare_by_weight",
    "tare_wrench",
]


@njit(cache=True)
def tare_by_weight(wrench_raw_n: np.ndarray, pad_weight_n: float) -> np.ndarray:
    """The raw reading (N) with the pad's weight M_f g (N) taken out: the still, airborne sensor reads zero."""
    out = np.empty(2)
    out[0] = wrench_raw_n[0] + 0.0
    out[1] = wrench_raw_n[1] + pad_weight_n
    return out


@njit(cache=True)
def tare_wrench(wrench_raw_n: np.ndarray, pad_mass_kg: float, gravity_m_s2: float) -> np.ndarray:
    """Remove the pad's weight from the raw reading: the still, airborne sensor then reads zero (N)."""
    return tare_by_weight(wrench_raw_n, pad_mass_kg * gravity_m_s2)


# the controller's parameters as one float64 vector for the kernel (K_*: first entry of each)
K_MR, K_BR, K_KR, K_A = 0, 2, 4, 6  # M_r, B_r, K_r (diagonals, kg, N s/m, N/m), A (1/s): 2 entries each
K_GAMMA, K_THETA_MIN, K_THETA_MAX = 8, 12, 16  # Gamma^-1 entries, the projection's box: 4 entries each
K_H, K_PAD_WEIGHT, K_ADAPT, K_TRAPEZOID, K_PROJECT = 20, 21, 22, 23, 24  # h (s), M_f g (N), three switches (0/1)
K_GEOM = 25  # 5 entries, sap_leg.core.leg's layout
K_SIZE = 30
# its state between control periods (Z_*): theta_hat (4), integr (2), s, e_d, e_F of the last period (2
# each), whether there was a last period (0/1)
Z_THETA, Z_INTEGR, Z_PREV_S, Z_PREV_E_D, Z_PREV_E_F, Z_HAS_PREV = 0, 4, 6, 8, 10, 12
Z_SIZE = 13


def controller_vector(params: ControllerParams, control_period_s: float) -> np.ndarray:
    """Pack ``params`` and the control period h (s) for :func:`impedance_step`."""
    p = params
    c = np.zeros(K_SIZE)
    c[K_MR : K_MR + 2] = p.target_inertia_kg
    c[K_BR : K_BR + 2] = p.target_damping_n_s_per_m
    c[K_KR : K_KR + 2] = p.target_stiffness_n_per_m
    c[K_A : K_A + 2] = p.sliding_gain_per_s
    c[K_GAMMA : K_GAMMA + 4] = (p.gamma_inertia, p.gamma_mass, p.gamma_inertia, p.gamma_mass)
    c[K_THETA_MIN : K_THETA_MIN + 4] = p.theta_min
    c[K_THETA_MAX : K_THETA_MAX + 4] = p.theta_max
    c[K_H], c[K_PAD_WEIGHT] = control_period_s, p.pad_mass_kg * p.gravity_m_s2
    c[K_ADAPT] = 1.0 if p.stage1_enabled else 0.0
    c[K_TRAPEZOID] = 1.0 if p.s_integration == "trapezoid" else 0.0
    c[K_PROJECT] = 1.0 if p.projection_enabled else 0.0
    c[K_GEOM : K_GEOM + 5] = geometry_from(p.link_lengths_m, p.com_fraction, p.gravity_m_s2)
    return c


def controller_state(theta_hat: np.ndarray) -> np.ndarray:
    """The state of a controller that starts from ``theta_hat`` = [I1, m1, I2, m2], s integrator at zero."""
    z = np.zeros(Z_SIZE)
    z[Z_THETA : Z_THETA + 4] = theta_hat
    return z


@njit(cache=True)
def impedance_step(
    q: np.ndarray, qd: np.ndarray, f_raw: np.ndarray, ref: np.ndarray, c: np.ndarray, z: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One control period of the impedance law and stage I; advances the state ``z`` to the next period.

    With the projection on, the update of (30) is projected onto the box [theta_min, theta_max]: Gamma is
    diagonal, so the projection in the Gamma^-1-weighted norm of the Lyapunov function V = ... +
    theta_tilde^T Gamma^-1 theta_tilde is the entry-wise clip; with the true theta inside the box it never
    moves theta_hat farther from it (|theta_proj - theta| <= |theta_next - theta| entry by entry), so the
    argument for (30) holds and theta_hat cannot drift out (e.g. to a negative mass).

    Args:
        q, qd: measured joint angles (rad) and velocities (rad/s), shape (2,).
        f_raw: the raw sensor reading (N), shape (2,): the pad's weight in it (tared here for e_F).
        ref: x_d (m), x_d' (m/s), x_d'' (m/s^2), F_d (N), shape (4, 2).
        c: parameters (:func:`controller_vector`).
        z: state (:func:`controller_state`), updated in place.

    Returns:
        (tau_d (N m), s(k) (m/s), the theta_hat tau_d was computed with).
    """
    m_r, b_r, k_r = c[K_MR : K_MR + 2], c[K_BR : K_BR + 2], c[K_KR : K_KR + 2]
    a_gain, h, geom = c[K_A : K_A + 2], c[K_H], c[K_GEOM : K_GEOM + 5]
    theta_hat = z[Z_THETA : Z_THETA + 4].copy()
    integr = z[Z_INTEGR : Z_INTEGR + 2].copy()
    f_tared = tare_by_weight(f_raw, c[K_PAD_WEIGHT])
    jac = jacobian(q, geom)
    e_d = ref[0] - forward_kinematics(q, geom)
    e_d_dot = ref[1] - matvec2(jac, qd)
    e_f = ref[3] - f_tared
    u = ref[2] + (k_r * e_d + b_r * e_d_dot - e_f) / m_r  # (16), diagonal M_r, B_r, K_r
    phi = cartesian_regressor(q, qd, u, geom)
    force = np.empty(2)
    for r in range(2):
        force[r] = (
            phi[r, 0] * theta_hat[0] + phi[r, 1] * theta_hat[1] + phi[r, 2] * theta_hat[2] + phi[r, 3] * theta_hat[3]
        )
    tau_d = matvec2_t(jac, force - f_raw)  # (19)
    s = e_d_dot + (b_r / m_r) * e_d + integr  # (A1)
    if c[K_TRAPEZOID] != 0.0 and z[Z_HAS_PREV] != 0.0:  # (A3)
        prev_s, prev_e_d, prev_e_f = (
            z[Z_PREV_S : Z_PREV_S + 2],
            z[Z_PREV_E_D : Z_PREV_E_D + 2],
            z[Z_PREV_E_F : Z_PREV_E_F + 2],
        )
        integr_next = (
            integr
            - a_gain * (s + prev_s) * (0.5 * h)
            + (k_r / m_r) * (e_d + prev_e_d) * (0.5 * h)
            - (e_f + prev_e_f) * (0.5 * h) / m_r
        )
    else:  # (A2)
        integr_next = integr - a_gain * s * h + (k_r * e_d - e_f) / m_r * h
    if c[K_ADAPT] != 0.0:
        for k in range(4):
            step = theta_hat[k] + h * c[K_GAMMA + k] * (
                phi[0, k] * s[0] + phi[1, k] * s[1]
            )  # (30), sign of (28) corrected
            if c[K_PROJECT] != 0.0:
                step = min(max(step, c[K_THETA_MIN + k]), c[K_THETA_MAX + k])
            z[Z_THETA + k] = step
    z[Z_INTEGR : Z_INTEGR + 2] = integr_next
    z[Z_PREV_S : Z_PREV_S + 2] = s
    z[Z_PREV_E_D : Z_PREV_E_D + 2] = e_d
    z[Z_PREV_E_F : Z_PREV_E_F + 2] = e_f
    z[Z_HAS_PREV] = 1.0
    return tau_d, s, theta_hat


class ImpedanceController:
    """The controller block: ``step(sample, reference) -> (TorqueCommand, ParameterEstimate)``."""

    def __init__(self, params: ControllerParams, control_period_s: float) -> None:
        self.params = params
        self.h = control_period_s
        self.geom = geometry_from(params.link_lengths_m, params.com_fraction, params.gravity_m_s2)
        self.vector = controller_vector(params, control_period_s)
        self.reset()

    def reset(self, theta_hat: np.ndarray | None = None) -> None:
        """Start from the configured initial estimate (or ``theta_hat``), s integrator at zero."""
        self.state = controller_state(
            np.asarray(self.params.theta_hat_0 if theta_hat is None else theta_hat, dtype=np.float64)
        )

    @property
    def m_r(self) -> np.ndarray:
        """M_r's diagonal (kg)."""
        return self.vector[K_MR : K_MR + 2].copy()

    @property
    def b_r(self) -> np.ndarray:
        """B_r's diagonal (N s/m)."""
        return self.vector[K_BR : K_BR + 2].copy()

    @property
    def k_r(self) -> np.ndarray:
        """K_r's diagonal (N/m)."""
        return self.vector[K_KR : K_KR + 2].copy()

    @property
    def gamma(self) -> np.ndarray:
        """Gamma^-1's diagonal of (30), [gamma_I, gamma_m, gamma_I, gamma_m]."""
        return self.vector[K_GAMMA : K_GAMMA + 4].copy()

    @property
    def theta_hat(self) -> np.ndarray:
        """theta_hat = [I1, m1, I2, m2] for the next period (kg m^2, kg)."""
        return self.state[Z_THETA : Z_THETA + 4].copy()

    def step(self, sample: SensorSample, ref: Reference) -> tuple[TorqueCommand, ParameterEstimate]:
        """Compute tau_d for this control tick and advance s and theta_hat by one period h."""
        refs = np.empty((4, 2))
        refs[0], refs[1], refs[2], refs[3] = ref.x_d_m, ref.xd_d_m_s, ref.xdd_d_m_s2, ref.f_d_n
        tau_d, s, theta_used = impedance_step(
            sample.q_rad, sample.qd_rad_s, sample.wrench_raw_n, refs, self.vector, self.state
        )
        return (
            TorqueCommand(tick=sample.tick, tau_d_n_m=tau_d),
            ParameterEstimate(tick=sample.tick, theta_hat=theta_used, s_m_s=s),
        )
