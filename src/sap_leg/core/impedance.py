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

__all__ = ["ImpedanceController", "impedance_step", "tare_wrench"]


@njit(cache=True)
def tare_wrench(wrench_raw_n: np.ndarray, pad_mass_kg: float, gravity_m_s2: float) -> np.ndarray:
    """Remove the pad's weight from the raw reading: the still, airborne sensor then reads zero (N)."""
    out = np.empty(2)
    out[0] = wrench_raw_n[0] + 0.0
    out[1] = wrench_raw_n[1] + pad_mass_kg * gravity_m_s2
    return out


@njit(cache=True)
def impedance_step(
    q: np.ndarray,
    qd: np.ndarray,
    f_raw: np.ndarray,
    f_tared: np.ndarray,
    x_d: np.ndarray,
    xd_d: np.ndarray,
    xdd_d: np.ndarray,
    f_d: np.ndarray,
    theta_hat: np.ndarray,
    integr: np.ndarray,
    prev_s: np.ndarray,
    prev_e_d: np.ndarray,
    prev_e_f: np.ndarray,
    has_prev: bool,
    m_r: np.ndarray,
    b_r: np.ndarray,
    k_r: np.ndarray,
    a_gain: np.ndarray,
    gamma: np.ndarray,
    h: float,
    adapt: bool,
    trapezoid: bool,
    geom: np.ndarray,
    project: bool,
    theta_lo: np.ndarray,
    theta_hi: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One control period of the impedance law and stage I.

    With ``project``, the update of (30) is projected onto the box [theta_lo, theta_hi]: Gamma is
    diagonal, so the projection in the Gamma^-1-weighted norm of the Lyapunov function V = ... +
    theta_tilde^T Gamma^-1 theta_tilde is the entry-wise clip; with the true theta inside the box it never
    moves theta_hat farther from it (|theta_proj - theta| <= |theta_next - theta| entry by entry), so the
    argument for (30) holds and theta_hat cannot drift out (e.g. to a negative mass).

    Returns:
        (tau_d (N m), s(k) (m/s), integr(k+1) (m/s), theta_hat(k+1), e_d(k) (m), e_F(k) (N)).
    """
    jac = jacobian(q, geom)
    e_d = x_d - forward_kinematics(q, geom)
    e_d_dot = xd_d - matvec2(jac, qd)
    e_f = f_d - f_tared
    u = xdd_d + (k_r * e_d + b_r * e_d_dot - e_f) / m_r  # (16), diagonal M_r, B_r, K_r
    phi = cartesian_regressor(q, qd, u, geom)
    force = np.empty(2)
    for r in range(2):
        force[r] = (
            phi[r, 0] * theta_hat[0] + phi[r, 1] * theta_hat[1] + phi[r, 2] * theta_hat[2] + phi[r, 3] * theta_hat[3]
        )
    tau_d = matvec2_t(jac, force - f_raw)  # (19)
    s = e_d_dot + (b_r / m_r) * e_d + integr  # (A1)
    if trapezoid and has_prev:  # (A3)
        integr_next = (
            integr
            - a_gain * (s + prev_s) * (0.5 * h)
            + (k_r / m_r) * (e_d + prev_e_d) * (0.5 * h)
            - (e_f + prev_e_f) * (0.5 * h) / m_r
        )
    else:  # (A2)
        integr_next = integr - a_gain * s * h + (k_r * e_d - e_f) / m_r * h
    if adapt:
        theta_next = np.empty(4)
        for c in range(4):
            theta_next[c] = theta_hat[c] + h * gamma[c] * (
                phi[0, c] * s[0] + phi[1, c] * s[1]
            )  # (30), sign of (28) corrected
            if project:
                theta_next[c] = min(max(theta_next[c], theta_lo[c]), theta_hi[c])
    else:
        theta_next = theta_hat.copy()
    return tau_d, s, integr_next, theta_next, e_d, e_f


class ImpedanceController:
    """The controller block: ``step(sample, reference) -> (TorqueCommand, ParameterEstimate)``."""

    def __init__(self, params: ControllerParams, control_period_s: float) -> None:
        self.params = params
        self.h = control_period_s
        self.geom = geometry_from(params.link_lengths_m, params.com_fraction, params.gravity_m_s2)
        self.m_r = np.asarray(params.target_inertia_kg)
        self.b_r = np.asarray(params.target_damping_n_s_per_m)
        self.k_r = np.asarray(params.target_stiffness_n_per_m)
        self.a_gain = np.asarray(params.sliding_gain_per_s)
        self.gamma = np.array([params.gamma_inertia, params.gamma_mass, params.gamma_inertia, params.gamma_mass])
        self.theta_lo = np.asarray(params.theta_min, dtype=np.float64)
        self.theta_hi = np.asarray(params.theta_max, dtype=np.float64)
        self.reset()

    def reset(self, theta_hat: np.ndarray | None = None) -> None:
        """Start from the configured initial estimate (or ``theta_hat``), s integrator at zero."""
        self.theta_hat = np.asarray(
            self.params.theta_hat_0 if theta_hat is None else theta_hat, dtype=np.float64
        ).copy()
        self._integr = np.zeros(2)
        self._prev_s = np.zeros(2)
        self._prev_e_d = np.zeros(2)
        self._prev_e_f = np.zeros(2)
        self._has_prev = False

    def step(self, sample: SensorSample, ref: Reference) -> tuple[TorqueCommand, ParameterEstimate]:
        """Compute tau_d for this control tick and advance s and theta_hat by one period h."""
        p = self.params
        f_tared = tare_wrench(sample.wrench_raw_n, p.pad_mass_kg, p.gravity_m_s2)
        theta_used = self.theta_hat
        tau_d, s, integr, theta_next, e_d, e_f = impedance_step(
            sample.q_rad,
            sample.qd_rad_s,
            sample.wrench_raw_n,
            f_tared,
            ref.x_d_m,
            ref.xd_d_m_s,
            ref.xdd_d_m_s2,
            ref.f_d_n,
            theta_used,
            self._integr,
            self._prev_s,
            self._prev_e_d,
            self._prev_e_f,
            self._has_prev,
            self.m_r,
            self.b_r,
            self.k_r,
            self.a_gain,
            self.gamma,
            self.h,
            p.stage1_enabled,
            p.s_integration == "trapezoid",
            self.geom,
            p.projection_enabled,
            self.theta_lo,
            self.theta_hi,
        )
        self._integr = integr
        self._prev_s, self._prev_e_d, self._prev_e_f = s, e_d, e_f
        self._has_prev = True
        self.theta_hat = theta_next
        return (
            TorqueCommand(tick=sample.tick, tau_d_n_m=tau_d),
            ParameterEstimate(tick=sample.tick, theta_hat=theta_used, s_m_s=s),
        )
