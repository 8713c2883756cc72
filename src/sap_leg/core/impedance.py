"""Leg-level computed-torque impedance control with on-line estimation of the leg (stage I).

Target impedance (8): M_r (x_d'' - x'') + B_r (x_d' - x') + K_r (x_d - x) = F_d - F_e, imposed by the
auxiliary signal u of eq (16) through the control law (18)-(19):
tau_d = J^T [Phi*(q, q', u) theta_hat - F_e]  (tau_c = 0: the leg model has no constant torque part).
The impedance error s follows Appendix A (A1 with A2, or with the trapezoidal A3), and stage I updates
theta_hat = [I1, m1, I2, m2] by eq (30) with the sign of (28) corrected and the gains read as
continuous-time rates: theta_hat += h Gamma^-1 Phi*^T s (DESIGN.md section 5). With stage I off the
same law is the fixed law (14), (16) with theta_hat held. Optionally (``projection_enabled``, off by
default) the update is projected onto configured physical bounds.

What a robot needs beside the paper's law (DESIGN.md section 9; none of it acts in section 4's runs):

- tau_d is saturated at ``torque_limit_n_m``, what the actuator delivers at the current limit, so the
  valve loop's fault bound on a command is only ever met by a faulty publisher;
- anti-windup: stage I does not adapt while the command is saturated, or while the actuators do not
  deliver it (the measured torque, eq 3, more than ``adaptation_torque_mismatch_max_n_m`` off the last
  command: a limp leg, a stalled valve loop): eq (21), from which (30) is derived, holds only when the
  torque applied is the one commanded. The leg is never far from its reference for long: beyond the
  coordinator's ``recovery_error_m`` it re-anchors the reference on the foot (a recovery step), and the
  controller re-enters there. (A bound on |s| would lock in a large error of theta_hat_0, whose error
  it is stage I's job to remove; no adaptation during a recovery step kept a restarted controller from
  learning its masses: both measured, see docs/getting-started.md.)
- re-entry from the measured state (:func:`controller_kernel`): after a gap in its runs longer than
  its input's timeout (it was stopped, or in its safe state), and at the start of each recovery step of
  the coordinator (phase RECOVERY, a new phase start), the s integrator starts again at zero, so s is
  the present e_d' + M_r^-1 B_r e_d and nothing of the fault is carried over.

Force conventions: F_e is the force of the ground (through the sensor) on the foot, N. The raw sensor
reading (pad weight included) enters the feedback term of (18); the tared one enters e_F = F_d - F_e.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from sap_leg.core.config import ControllerParams
from sap_leg.core.leg import cartesian_regressor, forward_kinematics, geometry_from, jacobian, matvec2, matvec2_t
from sap_leg.core.signals import ParameterEstimate, Phase, Reference, SensorSample, TorqueCommand
from sap_leg.core.watchdog import older_than

__all__ = [
    "ImpedanceController",
    "controller_kernel",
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
# the torque limit (2 entries, N m), the anti-windup bound on the torque mismatch (N m), the plant tick and
# the gap in the runs after which it re-enters (s)
K_TAU_MAX, K_MISMATCH_MAX, K_TICK, K_GAP = 30, 32, 33, 34
K_SIZE = 35
# its state between control periods (Z_*): theta_hat (4), integr (2), s, e_d, e_F of the last period (2
# each), whether there was a last period (0/1); the last command (2, N m), the last tick run (-1: none),
# the start of the coordinator's recovery step it last re-entered at (s; -1: none), re-entries,
# periods with stage I paused by the anti-windup and periods with tau_d saturated (counts)
Z_THETA, Z_INTEGR, Z_PREV_S, Z_PREV_E_D, Z_PREV_E_F, Z_HAS_PREV = 0, 4, 6, 8, 10, 12
Z_PREV_TAU, Z_LAST_TICK, Z_SEGMENT, Z_REENTRIES, Z_PAUSED, Z_SATURATED = 13, 15, 16, 17, 18, 19
Z_SIZE = 20
_RECOVERY = Phase.RECOVERY


def controller_vector(
    params: ControllerParams, control_period_s: float, tick_s: float = 1.0e-3, reentry_gap_s: float = math.inf
) -> np.ndarray:
    """Pack ``params``, the control period h (s), the plant tick (s) and the gap in its runs after which it
    re-enters (s; its input's watchdog timeout) for :func:`controller_kernel` and :func:`impedance_step`."""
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
    c[K_TAU_MAX : K_TAU_MAX + 2] = p.torque_limit_n_m
    c[K_MISMATCH_MAX] = p.adaptation_torque_mismatch_max_n_m
    c[K_TICK], c[K_GAP] = tick_s, reentry_gap_s
    return c


def controller_state(theta_hat: np.ndarray) -> np.ndarray:
    """The state of a controller that starts from ``theta_hat`` = [I1, m1, I2, m2], s integrator at zero,
    before its first run."""
    z = np.zeros(Z_SIZE)
    z[Z_THETA : Z_THETA + 4] = theta_hat
    z[Z_LAST_TICK] = -1.0
    z[Z_SEGMENT] = -1.0
    return z


@njit(cache=True)
def controller_kernel(
    tick: int,
    phase: int,
    phase_start_s: float,
    q: np.ndarray,
    qd: np.ndarray,
    tau_n_m: np.ndarray,
    f_raw: np.ndarray,
    ref: np.ndarray,
    c: np.ndarray,
    z: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One control tick of the controller: re-entry from the measured state where due (after a gap in its
    runs, at a new recovery step of the coordinator: the s integrator starts again), then
    :func:`impedance_step`.

    Args:
        tick: the control tick.
        phase: the reference's phase (sap_leg.core.signals.Phase).
        phase_start_s: the reference's phase start (s).
        q: as :func:`impedance_step`.
        qd: as :func:`impedance_step`.
        tau_n_m: as :func:`impedance_step`.
        f_raw: as :func:`impedance_step`.
        ref: as :func:`impedance_step`.
        c: as :func:`impedance_step`.
        z: as :func:`impedance_step`.
    """
    last = z[Z_LAST_TICK]
    reenter = last >= 0.0 and older_than((tick - last) * c[K_TICK], c[K_GAP])
    if phase == _RECOVERY and phase_start_s != z[Z_SEGMENT]:
        z[Z_SEGMENT] = phase_start_s
        reenter = True
    if reenter:
        z[Z_INTEGR] = 0.0
        z[Z_INTEGR + 1] = 0.0
        z[Z_HAS_PREV] = 0.0
        z[Z_REENTRIES] += 1.0
    z[Z_LAST_TICK] = tick
    return impedance_step(q, qd, tau_n_m, f_raw, ref, c, z)


@njit(cache=True)
def impedance_step(
    q: np.ndarray,
    qd: np.ndarray,
    tau_n_m: np.ndarray,
    f_raw: np.ndarray,
    ref: np.ndarray,
    c: np.ndarray,
    z: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One control period of the impedance law and stage I; advances the state ``z`` to the next period.

    With the projection on, the update of (30) is projected onto the box [theta_min, theta_max]: Gamma is
    diagonal, so the projection in the Gamma^-1-weighted norm of the Lyapunov function V = ... +
    theta_tilde^T Gamma^-1 theta_tilde is the entry-wise clip; with the true theta inside the box it never
    moves theta_hat farther from it (|theta_proj - theta| <= |theta_next - theta| entry by entry), so the
    argument for (30) holds and theta_hat cannot drift out (e.g. to a negative mass).

    Args:
        q: measured joint angles (rad), shape (2,).
        qd: measured joint velocities (rad/s), shape (2,).
        tau_n_m: measured actuator torques (eq 3, N m), shape (2,): the anti-windup's check of delivery.
        f_raw: the raw sensor reading (N), shape (2,): the pad's weight in it (tared here for e_F).
        ref: x_d (m), x_d' (m/s), x_d'' (m/s^2), F_d (N), shape (4, 2).
        c: parameters (:func:`controller_vector`).
        z: state (:func:`controller_state`), updated in place.

    Returns:
        (tau_d (N m, saturated), s(k) (m/s), the theta_hat tau_d was computed with).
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
    saturated = False
    for j in range(2):
        limit = c[K_TAU_MAX + j]
        if tau_d[j] > limit:
            tau_d[j], saturated = limit, True
        elif tau_d[j] < -limit:
            tau_d[j], saturated = -limit, True
    if saturated:
        z[Z_SATURATED] += 1.0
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
    adapt = c[K_ADAPT] != 0.0
    if adapt:
        undelivered = z[Z_HAS_PREV] != 0.0 and (
            max(abs(tau_n_m[0] - z[Z_PREV_TAU]), abs(tau_n_m[1] - z[Z_PREV_TAU + 1])) > c[K_MISMATCH_MAX]
        )
        if saturated or undelivered:  # anti-windup: eq (21) fails, (30) would learn the fault
            adapt = False
            z[Z_PAUSED] += 1.0
    if adapt:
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
    z[Z_PREV_TAU : Z_PREV_TAU + 2] = tau_d
    z[Z_HAS_PREV] = 1.0
    return tau_d, s, theta_hat


class ImpedanceController:
    """The controller block: ``step(sample, reference) -> (TorqueCommand, ParameterEstimate)``."""

    def __init__(
        self, params: ControllerParams, control_period_s: float, tick_s: float = 1.0e-3, reentry_gap_s: float = math.inf
    ) -> None:
        """``reentry_gap_s``: a gap in its runs longer than this (s; its inputs' watchdog timeout) means it
        was stopped or in its safe state: it re-enters from the measured state."""
        self.h = control_period_s
        self._tick_s, self._reentry_gap_s = tick_s, reentry_gap_s
        self.geom = geometry_from(params.link_lengths_m, params.com_fraction, params.gravity_m_s2)
        self.retune(params)
        self.reset()

    def retune(self, params: ControllerParams) -> None:
        """Run on with ``params`` from the next step (a live gain change: M_r, B_r, K_r, Gamma, A); theta_hat
        and the s integrator go on from where they are."""
        self.params = params
        self.vector = controller_vector(params, self.h, self._tick_s, self._reentry_gap_s)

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

    @property
    def reentries(self) -> int:
        """Times it re-entered from the measured state (after a gap, at a recovery step)."""
        return int(self.state[Z_REENTRIES])

    @property
    def adaptation_paused(self) -> int:
        """Control periods in which the anti-windup held stage I."""
        return int(self.state[Z_PAUSED])

    @property
    def saturated_periods(self) -> int:
        """Control periods whose tau_d was saturated at the torque limit."""
        return int(self.state[Z_SATURATED])

    def step(self, sample: SensorSample, ref: Reference) -> tuple[TorqueCommand, ParameterEstimate]:
        """Compute tau_d for this control tick and advance s and theta_hat by one period h."""
        refs = np.empty((4, 2))
        refs[0], refs[1], refs[2], refs[3] = ref.x_d_m, ref.xd_d_m_s, ref.xdd_d_m_s2, ref.f_d_n
        tau_d, s, theta_used = controller_kernel(
            sample.tick,
            ref.phase,
            ref.phase_start_s,
            sample.q_rad,
            sample.qd_rad_s,
            sample.tau_n_m,
            sample.wrench_raw_n,
            refs,
            self.vector,
            self.state,
        )
        return (
            TorqueCommand(tick=sample.tick, tau_d_n_m=tau_d),
            ParameterEstimate(tick=sample.tick, theta_hat=theta_used, s_m_s=s),
        )
