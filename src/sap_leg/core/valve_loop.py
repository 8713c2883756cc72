"""The inner servovalve torque loop, eq (7), read algebraically (DESIGN.md section 5).

The paper prints i-dot where i is meant: i = G^-1 [K_tau (tau_d - tau) + B_hat tau + E_hat q'], held for
one valve period and saturated at the current limit (20 mA).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from sap_leg.core.config import ValveLoopParams
from sap_leg.core.signals import SensorSample, ValveCommand

__all__ = ["ValveLoop", "torque_from_pressure"]


@njit(cache=True)
def torque_from_pressure(pressure_pa: np.ndarray, torque_per_pressure_m3: np.ndarray) -> np.ndarray:
    """Eq (3): tau = k0 S l z (N m) from the differential pressures z (Pa)."""
    torque: np.ndarray = torque_per_pressure_m3 * pressure_pa
    return torque


@njit(cache=True)
def _valve_kernel(
    gain: float,
    b_hat: np.ndarray,
    e_hat: np.ndarray,
    g: np.ndarray,
    limit: float,
    tau_d: np.ndarray,
    tau: np.ndarray,
    qd: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    current = np.empty(2)
    saturated = np.zeros(2, dtype=np.bool_)
    for j in range(2):
        unclipped = (gain * (tau_d[j] - tau[j]) + b_hat[j] * tau[j] + e_hat[j] * qd[j]) / g[j]
        if unclipped > limit:
            current[j] = limit
            saturated[j] = True
        elif unclipped < -limit:
            current[j] = -limit
            saturated[j] = True
        else:
            current[j] = unclipped
    return current, saturated


class ValveLoop:
    """The valve loop block: ``step(tau_d, sample) -> ValveCommand``; it has no state of its own."""

    def __init__(self, params: ValveLoopParams) -> None:
        self.retune(params)

    def retune(self, params: ValveLoopParams) -> None:
        """Run on with ``params`` from the next step (a live gain change: K_tau; the block has no state)."""
        self.params = params
        self.k0sl = np.asarray(params.torque_per_pressure_m3)
        self.b_hat = np.asarray(params.actuator_B_hat_per_s)
        self.e_hat = np.asarray(params.actuator_E_hat_n_m_per_rad)
        self.g_n_m_per_a_s = np.asarray(params.actuator_G_n_m_per_a_s)

    def currents(
        self, tau_d_n_m: np.ndarray, tau_n_m: np.ndarray, qd_rad_s: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Eq (7): currents (A) and saturation flags for desired and measured torques (N m), q' (rad/s)."""
        p = self.params
        return _valve_kernel(
            p.torque_gain_per_s,
            self.b_hat,
            self.e_hat,
            self.g_n_m_per_a_s,
            p.current_limit_a,
            np.asarray(tau_d_n_m, dtype=np.float64),
            np.asarray(tau_n_m, dtype=np.float64),
            np.asarray(qd_rad_s, dtype=np.float64),
        )

    def step(self, tau_d_n_m: np.ndarray | None, sample: SensorSample) -> ValveCommand:
        """Currents for the torque command (None before the first command: hold the present torque)."""
        tau = torque_from_pressure(sample.pressure_pa, self.k0sl)
        current, saturated = self.currents(tau if tau_d_n_m is None else tau_d_n_m, tau, sample.qd_rad_s)
        return ValveCommand(tick=sample.tick, current_a=current, saturated=saturated)
