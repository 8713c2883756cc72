"""The wires between the blocks of the paper's Fig. 6: one frozen dataclass per topic payload.

Nodes convert these to and from ROS messages; the reference run passes them directly. Arrays are
float64, SI units (REP 103): rad, rad/s, N m, N, m, A, Pa. ``tick`` is the plant tick the value belongs
to (its stamp is ``tick * tick_s`` of graph time).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "GroundEstimate",
    "ParameterEstimate",
    "Phase",
    "Reference",
    "SensorSample",
    "TorqueCommand",
    "ValveCommand",
]


class Phase:
    """Gait phase codes (the ``phase`` field of :class:`Reference`)."""

    INITIAL = 0
    SWING = 1
    CONTACT = 2
    RECOVERY = 3
    """Off the gait: from the measured foot back to the next lift-off (sap_leg.core.recovery)."""


@dataclass(frozen=True)
class SensorSample:
    """What the plant measures at one tick (joint_states, foot_wrench, actuator_state, contact).

    Attributes:
        q_rad: joint angles, shape (2,).
        qd_rad_s: joint velocities, shape (2,).
        tau_n_m: actuator torques from the measured pressures (eq 3), shape (2,).
        pressure_pa: differential pressures z = P_p - P_n, shape (2,).
        wrench_raw_n: raw force-sensor reading, force on the foot tip in the platform frame (N),
            shape (2,): the pad's weight is in it.
        in_contact: the pad touches the belt (ground truth, for analysis only).
        slipping: the pad slips on the belt (ground truth, for analysis only).
        belt_position_m: belt travel since t = 0 (m).
    """

    tick: int
    q_rad: np.ndarray
    qd_rad_s: np.ndarray
    tau_n_m: np.ndarray
    pressure_pa: np.ndarray
    wrench_raw_n: np.ndarray
    in_contact: bool
    slipping: bool
    belt_position_m: float


@dataclass(frozen=True)
class Reference:
    """The coordinator's references for the controller (position x_d and force F_d, section 4.1).

    Attributes:
        x_d_m, xd_d_m_s, xdd_d_m_s2: foot position reference and its derivatives, shape (2,).
        f_d_n: force reference F_d = (F_dx, F_dy) (N), force of the ground on the foot, shape (2,).
        phase: a :class:`Phase` code.
        step_index: which swing/contact pair (0 for the first; 0 in the initial phase).
        phase_start_s: graph time at which the current phase began (s).
    """

    tick: int
    x_d_m: np.ndarray
    xd_d_m_s: np.ndarray
    xdd_d_m_s2: np.ndarray
    f_d_n: np.ndarray
    phase: int
    step_index: int
    phase_start_s: float


@dataclass(frozen=True)
class GroundEstimate:
    """Stage II state (eqs 36, 38, 46): K_e_hat (N/m), y_e_hat (m), F_e_hat and F_e_hat - F_e (N)."""

    tick: int
    stiffness_hat_n_per_m: float
    height_hat_m: float
    force_hat_n: float
    prediction_error_n: float
    active: bool


@dataclass(frozen=True)
class TorqueCommand:
    """tau_d (N m), shape (2,), computed by the controller at ``tick``."""

    tick: int
    tau_d_n_m: np.ndarray


@dataclass(frozen=True)
class ParameterEstimate:
    """Stage I state: theta_hat = [I1, m1, I2, m2] (kg m^2, kg) and the impedance error s (m/s)."""

    tick: int
    theta_hat: np.ndarray
    s_m_s: np.ndarray


@dataclass(frozen=True)
class ValveCommand:
    """Servovalve currents (A), shape (2,), and which of them hit the saturation."""

    tick: int
    current_a: np.ndarray
    saturated: np.ndarray
