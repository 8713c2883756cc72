"""The coordinator block (Fig. 6, upper level): references x_d, F_d and stage II.

At each control tick it publishes the references for that tick, computed from the ground estimate it
holds, then (in planned contact, with the tared normal force above a threshold, stage II enabled)
advances the estimate by eq (46) from the measured foot height and force of that tick. The swing's base
height is the y_e_hat held at lift-off; the initial phase ends at y_e_hat(0).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from sap_leg.core.config import CoordinatorParams
from sap_leg.core.gait import cycloid_kernel, force_kernel, phase_kernel, quintic
from sap_leg.core.ground_estimator import ground_prediction, stage2_kernel
from sap_leg.core.impedance import tare_by_weight
from sap_leg.core.leg import fk_scalar, geometry_from
from sap_leg.core.signals import GroundEstimate, Phase, Reference, SensorSample

__all__ = ["Coordinator", "coordinator_kernel", "coordinator_vector"]

# the coordinator's parameters as one float64 vector for the kernel (C_*: entries)
C_T0, C_SWING, C_CONTACT, C_X0, C_Y0, C_XS, C_YB, C_STEP = 0, 1, 2, 3, 4, 5, 6, 7
C_FORCE_BASE, C_FORCE_AMP, C_FORCE_Q, C_FORCE_BETA, C_FORCE_F, C_FORCE_XR = 8, 9, 10, 11, 12, 13
C_PAD_WEIGHT, C_STAGE2, C_THRESHOLD, C_GAMMA_E1, C_GAMMA_E2, C_H, C_TICK, C_L1, C_L2 = (
    14,
    15,
    16,
    17,
    18,
    19,
    20,
    21,
    22,
)
C_SIZE = 23
# its state: K_e_hat (N/m), y_e_hat (m), the swing's base height (m), the step whose base that is (-1: none)
S_STIFFNESS, S_HEIGHT, S_SWING_BASE, S_SWING_STEP = 0, 1, 2, 3
_SWING, _CONTACT = Phase.SWING, Phase.CONTACT


def coordinator_vector(params: CoordinatorParams, control_period_s: float, tick_s: float) -> np.ndarray:
    """Pack ``params`` (and the periods, s) for :func:`coordinator_kernel`."""
    p = params
    c = np.zeros(C_SIZE)
    c[C_T0], c[C_SWING], c[C_CONTACT] = p.initial_phase_s, p.swing_s, p.contact_s
    c[C_X0], c[C_Y0] = p.initial_foot_position_m
    c[C_XS], c[C_YB], c[C_STEP] = p.swing_start_x_m, p.believed_ground_height_m, p.step_length_m
    c[C_FORCE_BASE], c[C_FORCE_AMP], c[C_FORCE_Q] = p.force_base_n, p.force_amplitude_n, p.force_q
    c[C_FORCE_BETA], c[C_FORCE_F], c[C_FORCE_XR] = p.force_beta, p.force_f, p.force_x_ratio_per_s
    c[C_PAD_WEIGHT] = p.pad_mass_kg * p.gravity_m_s2
    c[C_STAGE2] = 1.0 if p.stage2_enabled else 0.0
    c[C_THRESHOLD], c[C_GAMMA_E1], c[C_GAMMA_E2] = p.stage2_force_threshold_n, p.gamma_e[0], p.gamma_e[1]
    c[C_H], c[C_TICK] = control_period_s, tick_s
    c[C_L1], c[C_L2] = p.link_lengths_m
    return c


@njit(cache=True)
def coordinator_kernel(
    tick: int,
    c: np.ndarray,
    state: np.ndarray,
    q: np.ndarray,
    wrench_raw_n: np.ndarray,
    ref: np.ndarray,
) -> tuple[int, int, float, float, float, float, float, bool]:
    """One control tick: the references of ``tick`` from the estimate held, then one stage II update.

    Args:
        tick: the control tick.
        c: parameters (:func:`coordinator_vector`).
        state: K_e_hat, y_e_hat, swing base, swing step (S_*); updated in place.
        q: measured joint angles (rad), shape (2,).
        wrench_raw_n: raw sensor reading (N), shape (2,).
        ref: out, shape (4, 2): x_d (m), x_d' (m/s), x_d'' (m/s^2), F_d (N).

    Returns:
        (phase, step index, phase start (s), K_e_hat (N/m) and y_e_hat (m) before the update,
        F_e_hat (N), F_e_hat - F_e (N), stage II active).
    """
    t = tick * c[C_TICK]
    phase, step, start = phase_kernel(t, c[C_T0], c[C_SWING], c[C_CONTACT])
    tau = t - start
    ref[3, 0] = 0.0
    ref[3, 1] = 0.0
    if phase == _SWING:
        if step != state[S_SWING_STEP]:
            state[S_SWING_STEP] = step
            state[S_SWING_BASE] = state[S_HEIGHT]
        cycloid_kernel(c[C_STEP], c[C_SWING], c[C_XS], state[S_SWING_BASE], tau, ref)
    elif phase == _CONTACT:
        f_x, f_y, df_y, d2f_y = force_kernel(
            c[C_FORCE_BASE],
            c[C_FORCE_AMP],
            c[C_FORCE_Q],
            c[C_FORCE_BETA],
            c[C_FORCE_F],
            c[C_FORCE_XR],
            c[C_CONTACT],
            tau,
        )
        speed = c[C_STEP] / c[C_CONTACT]
        ref[0, 0] = c[C_XS] + c[C_STEP] - speed * tau  # (33)
        ref[0, 1] = state[S_HEIGHT] - f_y / state[S_STIFFNESS]  # (36)
        ref[1, 0] = -speed
        ref[1, 1] = -df_y / state[S_STIFFNESS]
        ref[2, 0] = 0.0
        ref[2, 1] = -d2f_y / state[S_STIFFNESS]
        ref[3, 0] = f_x
        ref[3, 1] = f_y
    else:
        ref[0, 0], ref[1, 0], ref[2, 0] = quintic(c[C_X0], c[C_XS], c[C_T0], tau)
        ref[0, 1], ref[1, 1], ref[2, 1] = quintic(c[C_Y0], c[C_YB], c[C_T0], tau)
    foot_y = fk_scalar(q[0], q[1], c[C_L1], c[C_L2])[1]
    force_y = tare_by_weight(wrench_raw_n, c[C_PAD_WEIGHT])[1]
    active = c[C_STAGE2] != 0.0 and phase == _CONTACT and force_y > c[C_THRESHOLD]
    k_now, y_now = state[S_STIFFNESS], state[S_HEIGHT]
    if active:
        state[S_STIFFNESS], state[S_HEIGHT], f_hat, err = stage2_kernel(
            k_now,
            y_now,
            foot_y,
            force_y,
            c[C_GAMMA_E1],
            c[C_GAMMA_E2],
            c[C_H],
        )
    else:
        f_hat = ground_prediction(k_now, y_now, foot_y)
        err = f_hat - force_y
    return phase, step, start, k_now, y_now, f_hat, err, active


class Coordinator:
    """``step(sample) -> (Reference, GroundEstimate)`` once per control period h."""

    def __init__(self, params: CoordinatorParams, control_period_s: float, tick_s: float) -> None:
        self.params = params
        self.h = control_period_s
        self.tick_s = tick_s
        # the COM positions do not enter the foot position: any fraction will do
        self.geom = geometry_from(params.link_lengths_m, (0.5, 0.5), params.gravity_m_s2)
        self.vector = coordinator_vector(params, control_period_s, tick_s)
        self.reset()

    def reset(self) -> None:
        """Start from the believed ground."""
        p = self.params
        self.state = np.array(
            [p.believed_stiffness_n_per_m, p.believed_ground_height_m, p.believed_ground_height_m, -1.0]
        )

    @property
    def stiffness_hat(self) -> float:
        """K_e_hat (N/m) held now."""
        return float(self.state[S_STIFFNESS])

    @property
    def height_hat(self) -> float:
        """y_e_hat (m) held now."""
        return float(self.state[S_HEIGHT])

    def step(self, sample: SensorSample) -> tuple[Reference, GroundEstimate]:
        """References for this tick, then one stage II update from this tick's measurements."""
        ref = np.empty((4, 2))
        phase, step, start, k_now, y_now, f_hat, err, active = coordinator_kernel(
            sample.tick,
            self.vector,
            self.state,
            sample.q_rad,
            sample.wrench_raw_n,
            ref,
        )
        reference = Reference(
            tick=sample.tick,
            x_d_m=ref[0],
            xd_d_m_s=ref[1],
            xdd_d_m_s2=ref[2],
            f_d_n=ref[3],
            phase=phase,
            step_index=step,
            phase_start_s=start,
        )
        estimate = GroundEstimate(
            tick=sample.tick,
            stiffness_hat_n_per_m=k_now,
            height_hat_m=y_now,
            force_hat_n=f_hat,
            prediction_error_n=err,
            active=active,
        )
        return reference, estimate
