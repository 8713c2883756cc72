"""The coordinator block (Fig. 6, upper level): references x_d, F_d and stage II.

At each control tick it publishes the references for that tick, computed from the ground estimate it
holds, then (in planned contact, with the tared normal force above a threshold, stage II enabled)
advances the estimate by eq (46) from the measured foot height and force of that tick. The swing's base
height is the y_e_hat held at lift-off; the initial phase ends at y_e_hat(0).
"""

from __future__ import annotations

import numpy as np

from sap_leg.core.config import CoordinatorParams
from sap_leg.core.gait import contact_force_reference, cycloid, phase_at, quintic
from sap_leg.core.ground_estimator import ground_prediction, stage2_update
from sap_leg.core.impedance import tare_wrench
from sap_leg.core.leg import forward_kinematics, geometry_from
from sap_leg.core.signals import GroundEstimate, Phase, Reference, SensorSample

__all__ = ["Coordinator"]


class Coordinator:
    """``step(sample) -> (Reference, GroundEstimate)`` once per control period h."""

    def __init__(self, params: CoordinatorParams, control_period_s: float, tick_s: float) -> None:
        self.params = params
        self.h = control_period_s
        self.tick_s = tick_s
        # the COM positions do not enter the foot position: any fraction will do
        self.geom = geometry_from(params.link_lengths_m, (0.5, 0.5), params.gravity_m_s2)
        self.reset()

    def reset(self) -> None:
        """Start from the believed ground."""
        self.stiffness_hat = self.params.believed_stiffness_n_per_m
        self.height_hat = self.params.believed_ground_height_m
        self._swing_base = self.height_hat
        self._swing_step = -1

    def _reference(self, tick: int) -> Reference:
        """The references at ``tick`` from the estimate held now (holds the swing base at lift-off)."""
        p = self.params
        t = tick * self.tick_s
        gp = phase_at(p, t)
        tau = t - gp.start_s
        f_d = np.zeros(2)
        if gp.phase == Phase.INITIAL:
            x0, y0 = p.initial_foot_position_m
            x, vx, ax = quintic(x0, p.swing_start_x_m, p.initial_phase_s, tau)
            y, vy, ay = quintic(y0, p.believed_ground_height_m, p.initial_phase_s, tau)
            pos, vel, acc = np.array([x, y]), np.array([vx, vy]), np.array([ax, ay])
        elif gp.phase == Phase.SWING:
            if gp.step_index != self._swing_step:
                self._swing_step = gp.step_index
                self._swing_base = self.height_hat
            pos, vel, acc = cycloid(p, self._swing_base, tau)
        else:
            f_d, df_y, d2f_y = contact_force_reference(p, tau)
            speed = p.step_length_m / p.contact_s
            x = p.swing_start_x_m + p.step_length_m - speed * tau  # (33)
            y = self.height_hat - f_d[1] / self.stiffness_hat  # (36)
            pos = np.array([x, y])
            vel = np.array([-speed, -df_y / self.stiffness_hat])
            acc = np.array([0.0, -d2f_y / self.stiffness_hat])
        return Reference(
            tick=tick, x_d_m=pos, xd_d_m_s=vel, xdd_d_m_s2=acc, f_d_n=f_d,
            phase=gp.phase, step_index=gp.step_index, phase_start_s=gp.start_s,
        )

    def step(self, sample: SensorSample) -> tuple[Reference, GroundEstimate]:
        """References for this tick, then one stage II update from this tick's measurements."""
        p = self.params
        ref = self._reference(sample.tick)
        foot_y = float(forward_kinematics(sample.q_rad, self.geom)[1])
        force_y = float(tare_wrench(sample.wrench_raw_n, p.pad_mass_kg, p.gravity_m_s2)[1])
        active = p.stage2_enabled and ref.phase == Phase.CONTACT and force_y > p.stage2_force_threshold_n
        k_now, y_now = self.stiffness_hat, self.height_hat
        if active:
            self.stiffness_hat, self.height_hat, f_hat, err = stage2_update(
                stiffness_hat_n_per_m=k_now, height_hat_m=y_now, foot_y_m=foot_y, force_n=force_y,
                gamma_e1=p.gamma_e[0], gamma_e2=p.gamma_e[1], h_s=self.h,
            )
        else:
            f_hat = ground_prediction(k_now, y_now, foot_y)
            err = f_hat - force_y
        estimate = GroundEstimate(
            tick=sample.tick, stiffness_hat_n_per_m=k_now, height_hat_m=y_now,
            force_hat_n=f_hat, prediction_error_n=err, active=active,
        )
        return ref, estimate
