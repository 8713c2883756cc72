"""The plant's continuous dynamics and its fixed-step RK4 integration (numba kernels).

The plant is the leg (eq 1) driven by two pneumatic actuators (eq 2), the force-sensor pad (a 2-D mass
M_f on a spring K_f / damper B_f at the foot tip, section 4.1) and the ground: a conveyor belt moving
at ``v_belt`` with normal stiffness K_e, damping B_e, and Coulomb friction mu with stick modelled as a
tangential spring-damper (K_t, B_t) anchored on the belt (section 2.2 and DESIGN.md section 5).

State ``x`` (float64, shape (STATE_SIZE,)), SI units:
``[q1, q2 (rad), q1', q2' (rad/s), tau1, tau2 (N m), px, py (m, pad), vx, vy (m/s, pad), anchor_x (m)]``.
The anchor is the belt point the pad sticks to; it moves with the belt while in contact, follows the pad
while in the air (so it is reset at touchdown), and is dragged along when friction saturates (slip).

Parameters ``P`` (float64, shape (PARAM_SIZE,)): see the ``P_*`` indices.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from sap_leg.core.leg import bias_trig, fk_trig, jacobian_trig, link_trig, mass_trig

__all__ = [
    "PARAM_SIZE",
    "STATE_SIZE",
    "contact_forces",
    "derivative_into",
    "plant_derivative",
    "plant_tick",
    "plant_tick_into",
    "sensor_wrench",
]

# geometry block (same layout as sap_leg.core.leg's geom) and true inertial parameters
P_GEOM = 0  # 5 entries: l1, l2, lc1, lc2, g
P_THETA = 5  # 4 entries: I1, m1, I2, m2
P_B = 9  # 2 entries: actuator B (1/s)
P_G = 11  # 2 entries: actuator G (N m / (A s))
P_E = 13  # 2 entries: actuator E (N m / rad)
P_MF = 15  # pad mass (kg)
P_KF = 16  # sensor stiffness (N/m)
P_BF = 17  # sensor damping (N s/m)
P_KE = 18  # ground stiffness (N/m)
P_BE = 19  # ground damping (N s/m)
P_YE = 20  # ground height (m)
P_VB = 21  # belt speed along x (m/s)
P_MU = 22  # Coulomb friction coefficient (-)
P_KT = 23  # tangential stick stiffness (N/m)
P_BT = 24  # tangential stick damping (N s/m)
PARAM_SIZE = 25
STATE_SIZE = 11


@njit(cache=True)
def _sensor_trig(
    x: np.ndarray, P: np.ndarray, s1: float, c1: float, s12: float, c12: float
) -> tuple[float, float, float, float, float, float]:
    """Sensor spring force on the tip (fx, fy) (N) and the Jacobian entries used to get it, from the
    angle functions of x's q (sap_leg.core.leg.link_trig)."""
    l1, l2 = P[P_GEOM], P[P_GEOM + 1]
    px, py = fk_trig(s1, c1, s12, c12, l1, l2)
    j00, j01, j10, j11 = jacobian_trig(s1, c1, s12, c12, l1, l2)
    vx = j00 * x[2] + j01 * x[3]
    vy = j10 * x[2] + j11 * x[3]
    fx = P[P_KF] * (x[6] - px) + P[P_BF] * (x[8] - vx)
    fy = P[P_KF] * (x[7] - py) + P[P_BF] * (x[9] - vy)
    return fx, fy, j00, j01, j10, j11


@njit(cache=True)
def sensor_wrench(x: np.ndarray, P: np.ndarray) -> np.ndarray:
    """Force the sensor spring exerts on the foot tip (N), shape (2,): the raw sensor reading.

    With the pad hanging in the air it reads (0, -M_f g): the pad's weight (tare it before use).
    """
    s1, c1, s12, c12, _, _ = link_trig(x[0], x[1])
    fx, fy, _, _, _, _ = _sensor_trig(x, P, s1, c1, s12, c12)
    out = np.empty(2)
    out[0] = fx
    out[1] = fy
    return out


@njit(cache=True)
def contact_forces(x: np.ndarray, P: np.ndarray) -> tuple[float, float, float, bool, bool]:
    """Ground force on the pad.

    Returns:
        (F_t, F_n, trial F_t, in contact, friction saturated): tangential force along x and normal
        force along y on the pad (N), the stick-spring force before the Coulomb limit (N), and flags.
    """
    depth = P[P_YE] - x[7]
    if depth <= 0.0:
        return 0.0, 0.0, 0.0, False, False
    normal = P[P_KE] * depth - P[P_BE] * x[9]
    if normal < 0.0:
        normal = 0.0
    trial = P[P_KT] * (x[10] - x[6]) + P[P_BT] * (P[P_VB] - x[8])
    limit = P[P_MU] * normal
    if abs(trial) > limit:
        return math.copysign(limit, trial), normal, trial, True, True
    return trial, normal, trial, True, False


@njit(cache=True)
def derivative_into(x: np.ndarray, current: np.ndarray, P: np.ndarray, dx: np.ndarray) -> None:
    """Write dx/dt of the plant for valve currents ``current`` (A) into ``dx`` (no allocation)."""
    geom = P[P_GEOM : P_GEOM + 5]
    theta = P[P_THETA : P_THETA + 4]
    s1, c1, s12, c12, s2, c2 = link_trig(x[0], x[1])
    fx, fy, j00, j01, j10, j11 = _sensor_trig(x, P, s1, c1, s12, c12)
    h1, h2 = bias_trig(c1, c12, s2, x[2], x[3], theta, geom)
    # eq (1): M q'' = tau + J^T F_s - h
    r1 = x[4] + j00 * fx + j10 * fy - h1
    r2 = x[5] + j01 * fx + j11 * fy - h2
    m11, m12, m22 = mass_trig(c2, theta, geom)
    det = m11 * m22 - m12 * m12
    f_t, f_n, _, in_contact, _ = contact_forces(x, P)
    dx[0] = x[2]
    dx[1] = x[3]
    dx[2] = (m22 * r1 - m12 * r2) / det
    dx[3] = (m11 * r2 - m12 * r1) / det
    for j in range(2):
        # eq (2): tau' + B tau = G i - E q'
        dx[4 + j] = -P[P_B + j] * x[4 + j] + P[P_G + j] * current[j] - P[P_E + j] * x[2 + j]
    dx[6] = x[8]
    dx[7] = x[9]
    dx[8] = (-fx + f_t) / P[P_MF]
    dx[9] = (-fy + f_n) / P[P_MF] - geom[4]
    dx[10] = P[P_VB] if in_contact else x[8]


@njit(cache=True)
def plant_derivative(x: np.ndarray, current: np.ndarray, P: np.ndarray) -> np.ndarray:
    """dx/dt of the plant for valve currents ``current`` (A), shape (STATE_SIZE,)."""
    dx = np.empty(STATE_SIZE)
    derivative_into(x, current, P, dx)
    return dx


@njit(cache=True)
def _project_anchor(x: np.ndarray, P: np.ndarray) -> bool:
    """Reset or drag the stick anchor after a step; returns True when the pad slips."""
    _, f_n, trial, in_contact, saturated = contact_forces(x, P)
    if not in_contact:
        x[10] = x[6]
        return False
    if saturated:
        limit = math.copysign(P[P_MU] * f_n, trial)
        x[10] = x[6] + (limit - P[P_BT] * (P[P_VB] - x[8])) / P[P_KT]
        return True
    return False


@njit(cache=True)
def plant_tick(
    x: np.ndarray, current: np.ndarray, P: np.ndarray, substeps: int, dt_s: float
) -> tuple[np.ndarray, bool]:
    """Advance the plant by ``substeps`` RK4 steps of ``dt_s`` seconds with ``current`` held (A).

    Returns:
        (new state, slipping at the end of the last substep).
    """
    y = x.copy()
    slip = plant_tick_into(y, current, P, substeps, dt_s, np.empty((5, x.shape[0])))
    return y, slip


@njit(cache=True)
def plant_tick_into(
    y: np.ndarray, current: np.ndarray, P: np.ndarray, substeps: int, dt_s: float, work: np.ndarray
) -> bool:
    """:func:`plant_tick` in place on ``y``, with ``work`` (5 x STATE_SIZE) as scratch; returns slipping."""
    n = y.shape[0]
    tmp, k1, k2, k3, k4 = work[0], work[1], work[2], work[3], work[4]
    slip = False
    for _ in range(substeps):
        derivative_into(y, current, P, k1)
        for j in range(n):
            tmp[j] = y[j] + 0.5 * dt_s * k1[j]
        derivative_into(tmp, current, P, k2)
        for j in range(n):
            tmp[j] = y[j] + 0.5 * dt_s * k2[j]
        derivative_into(tmp, current, P, k3)
        for j in range(n):
            tmp[j] = y[j] + dt_s * k3[j]
        derivative_into(tmp, current, P, k4)
        for j in range(n):
            y[j] = y[j] + (dt_s / 6.0) * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
        slip = _project_anchor(y, P)
    return slip
