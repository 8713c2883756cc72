"""Planar two-link leg: kinematics, dynamics and the cartesian regressor (paper eqs 1, 9-13, 19-20).

Frames and conventions (REP 103, platform frame H fixed on the supporting platform, origin at the hip):
x forward, y up, gravity along -y. ``q1`` is the angle of link 1 from the platform x axis, ``q2`` the
knee angle of link 2 relative to link 1 (rad). The foot tip F is at ``p_HF = G(q)``.

Geometry is passed as a float64 array ``geom = [l1, l2, lc1, lc2, g]`` (m, m, m, m, m/s^2): link lengths,
centre-of-mass distances from each link's proximal joint, gravity. Inertial parameters are
``theta = [I1, m1, I2, m2]`` (kg m^2 about each link's COM, kg): the vector that eq (19) estimates.
The dynamics are linear in ``theta`` for known geometry, with no constant torque part (tau_c = 0).

Every function is a numba kernel, so the plant (inside its RK4) and the controller share one
implementation; they run as plain Python functions when numba's JIT is disabled.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = [
    "bias_scalar",
    "bias_trig",
    "bias_torque",
    "cartesian_regressor",
    "fk_scalar",
    "fk_trig",
    "forward_kinematics",
    "geometry_from",
    "inverse_kinematics",
    "jacobian",
    "jacobian_scalar",
    "jacobian_trig",
    "jacobian_dot_qdot",
    "joint_regressor",
    "make_geometry",
    "mass_matrix",
    "link_trig",
    "mass_scalar",
    "mass_trig",
    "matvec2",
    "matvec2_t",
    "solve2",
    "potential_energy",
]


def make_geometry(*, l1_m: float, l2_m: float, lc1_m: float, lc2_m: float, gravity_m_s2: float) -> np.ndarray:
    """Pack the leg geometry for the kernels.

    Returns:
        float64 array ``[l1, l2, lc1, lc2, g]`` (m, m, m, m, m/s^2).
    """
    return np.array([l1_m, l2_m, lc1_m, lc2_m, gravity_m_s2], dtype=np.float64)


def geometry_from(
    link_lengths_m: tuple[float, float], com_fraction: tuple[float, float], gravity_m_s2: float
) -> np.ndarray:
    """The kernels' geometry from a parameter block's link lengths (m), COM fractions (-) and gravity (m/s^2)."""
    l1, l2 = link_lengths_m
    return make_geometry(
        l1_m=l1, l2_m=l2, lc1_m=com_fraction[0] * l1, lc2_m=com_fraction[1] * l2, gravity_m_s2=gravity_m_s2
    )


@njit(cache=True)
def matvec2(a: np.ndarray, v: np.ndarray) -> np.ndarray:
    """A v for a 2x2 matrix A and a 2-vector v (explicit: no BLAS call for these sizes)."""
    out = np.empty(2)
    out[0] = a[0, 0] * v[0] + a[0, 1] * v[1]
    out[1] = a[1, 0] * v[0] + a[1, 1] * v[1]
    return out


@njit(cache=True)
def matvec2_t(a: np.ndarray, v: np.ndarray) -> np.ndarray:
    """A^T v for a 2x2 matrix A and a 2-vector v."""
    out = np.empty(2)
    out[0] = a[0, 0] * v[0] + a[1, 0] * v[1]
    out[1] = a[0, 1] * v[0] + a[1, 1] * v[1]
    return out


@njit(cache=True)
def solve2(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Solve A X = B for a 2x2 A and B of shape (2,) or (2, n), by Cramer's rule."""
    det = a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]
    out = np.empty_like(b)
    if b.ndim == 1:
        out[0] = (a[1, 1] * b[0] - a[0, 1] * b[1]) / det
        out[1] = (a[0, 0] * b[1] - a[1, 0] * b[0]) / det
    else:
        for j in range(b.shape[1]):
            out[0, j] = (a[1, 1] * b[0, j] - a[0, 1] * b[1, j]) / det
            out[1, j] = (a[0, 0] * b[1, j] - a[1, 0] * b[0, j]) / det
    return out


@njit(cache=True)
def link_trig(q1: float, q2: float) -> tuple[float, float, float, float, float, float]:
    """(sin q1, cos q1, sin(q1 + q2), cos(q1 + q2), sin q2, cos q2): every angle function the leg's
    kinematics and dynamics use, computed once (the plant needs them all four times a substep)."""
    q12 = q1 + q2
    return math.sin(q1), math.cos(q1), math.sin(q12), math.cos(q12), math.sin(q2), math.cos(q2)


@njit(cache=True)
def fk_trig(s1: float, c1: float, s12: float, c12: float, l1: float, l2: float) -> tuple[float, float]:
    """G(q) (m) from :func:`link_trig`'s values."""
    return l1 * c1 + l2 * c12, l1 * s1 + l2 * s12


@njit(cache=True)
def jacobian_trig(
    s1: float, c1: float, s12: float, c12: float, l1: float, l2: float
) -> tuple[float, float, float, float]:
    """J(q) entries (J00, J01, J10, J11) (m/rad) from :func:`link_trig`'s values."""
    return -l1 * s1 - l2 * s12, -l2 * s12, l1 * c1 + l2 * c12, l2 * c12


@njit(cache=True)
def mass_trig(c2: float, theta: np.ndarray, geom: np.ndarray) -> tuple[float, float, float]:
    """M(q) entries (M11, M12, M22) (kg m^2) from cos q2."""
    l1, lc1, lc2 = geom[0], geom[2], geom[3]
    i1, m1, i2, m2 = theta[0], theta[1], theta[2], theta[3]
    m12 = i2 + m2 * (lc2 * lc2 + l1 * lc2 * c2)
    return i1 + m1 * lc1 * lc1 + i2 + m2 * (l1 * l1 + lc2 * lc2 + 2.0 * l1 * lc2 * c2), m12, i2 + m2 * lc2 * lc2


@njit(cache=True)
def bias_trig(
    c1: float, c12: float, s2: float, qd1: float, qd2: float, theta: np.ndarray, geom: np.ndarray
) -> tuple[float, float]:
    """h(q, q') entries (N m) from cos q1, cos(q1 + q2), sin q2."""
    l1, lc1, lc2, g = geom[0], geom[2], geom[3], geom[4]
    m1, m2 = theta[1], theta[3]
    k = m2 * l1 * lc2 * s2
    h1 = -k * (2.0 * qd1 * qd2 + qd2 * qd2) + (m1 * lc1 + m2 * l1) * g * c1 + m2 * lc2 * g * c12
    h2 = k * qd1 * qd1 + m2 * lc2 * g * c12
    return h1, h2


@njit(cache=True)
def fk_scalar(q1: float, q2: float, l1: float, l2: float) -> tuple[float, float]:
    """G(q) as a tuple (m): the allocation-free kernel behind :func:`forward_kinematics`."""
    s1, c1, s12, c12, _, _ = link_trig(q1, q2)
    return fk_trig(s1, c1, s12, c12, l1, l2)


@njit(cache=True)
def jacobian_scalar(q1: float, q2: float, l1: float, l2: float) -> tuple[float, float, float, float]:
    """J(q) entries (J00, J01, J10, J11) (m/rad): the kernel behind :func:`jacobian`."""
    s1, c1, s12, c12, _, _ = link_trig(q1, q2)
    return jacobian_trig(s1, c1, s12, c12, l1, l2)


@njit(cache=True)
def mass_scalar(q2: float, theta: np.ndarray, geom: np.ndarray) -> tuple[float, float, float]:
    """M(q) entries (M11, M12, M22) (kg m^2): the kernel behind :func:`mass_matrix`."""
    return mass_trig(math.cos(q2), theta, geom)


@njit(cache=True)
def bias_scalar(
    q1: float, q2: float, qd1: float, qd2: float, theta: np.ndarray, geom: np.ndarray
) -> tuple[float, float]:
    """h(q, q') entries (N m): the kernel behind :func:`bias_torque`."""
    return bias_trig(math.cos(q1), math.cos(q1 + q2), math.sin(q2), qd1, qd2, theta, geom)


@njit(cache=True)
def forward_kinematics(q: np.ndarray, geom: np.ndarray) -> np.ndarray:
    """Foot tip position p_HF = G(q) in the platform frame (m), shape (2,)."""
    out = np.empty(2)
    out[0], out[1] = fk_scalar(q[0], q[1], geom[0], geom[1])
    return out


@njit(cache=True)
def jacobian(q: np.ndarray, geom: np.ndarray) -> np.ndarray:
    """Foot Jacobian J_HF = dG/dq (m/rad), shape (2, 2); eq (9): x' = J q'."""
    out = np.empty((2, 2))
    out[0, 0], out[0, 1], out[1, 0], out[1, 1] = jacobian_scalar(q[0], q[1], geom[0], geom[1])
    return out


@njit(cache=True)
def jacobian_dot_qdot(q: np.ndarray, qd: np.ndarray, geom: np.ndarray) -> np.ndarray:
    """The velocity-product acceleration J'(q, q') q' of the foot (m/s^2), shape (2,); eq (9)."""
    l1, l2 = geom[0], geom[1]
    s1, c1 = math.sin(q[0]), math.cos(q[0])
    s12, c12 = math.sin(q[0] + q[1]), math.cos(q[0] + q[1])
    w1 = qd[0]
    w12 = qd[0] + qd[1]
    out = np.empty(2)
    out[0] = -l1 * c1 * w1 * w1 - l2 * c12 * w12 * w12
    out[1] = -l1 * s1 * w1 * w1 - l2 * s12 * w12 * w12
    return out


@njit(cache=True)
def mass_matrix(q: np.ndarray, theta: np.ndarray, geom: np.ndarray) -> np.ndarray:
    """Joint-space inertia M(q) (kg m^2), shape (2, 2); eq (1)."""
    out = np.empty((2, 2))
    out[0, 0], out[0, 1], out[1, 1] = mass_scalar(q[1], theta, geom)
    out[1, 0] = out[0, 1]
    return out


@njit(cache=True)
def bias_torque(q: np.ndarray, qd: np.ndarray, theta: np.ndarray, geom: np.ndarray) -> np.ndarray:
    """h(q, q') = C(q, q') q' + g(q): Coriolis, centrifugal and gravity torques (N m), shape (2,)."""
    out = np.empty(2)
    out[0], out[1] = bias_scalar(q[0], q[1], qd[0], qd[1], theta, geom)
    return out


@njit(cache=True)
def potential_energy(q: np.ndarray, theta: np.ndarray, geom: np.ndarray) -> float:
    """Gravitational potential energy of both links relative to the hip height (J)."""
    l1, lc1, lc2, g = geom[0], geom[2], geom[3], geom[4]
    m1, m2 = theta[1], theta[3]
    return float(g * (m1 * lc1 * math.sin(q[0]) + m2 * (l1 * math.sin(q[0]) + lc2 * math.sin(q[0] + q[1]))))


@njit(cache=True)
def joint_regressor(q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, geom: np.ndarray) -> np.ndarray:
    """Joint-space regressor Y with M(q) qdd + h(q, q') = Y(q, q', qdd) theta, shape (2, 4)."""
    l1, lc1, lc2, g = geom[0], geom[2], geom[3], geom[4]
    s2, c2 = math.sin(q[1]), math.cos(q[1])
    c1 = math.cos(q[0])
    c12 = math.cos(q[0] + q[1])
    a1, a2 = qdd[0], qdd[1]
    out = np.zeros((2, 4))
    out[0, 0] = a1
    out[0, 1] = lc1 * lc1 * a1 + lc1 * g * c1
    out[0, 2] = a1 + a2
    out[1, 2] = a1 + a2
    out[0, 3] = (
        (l1 * l1 + lc2 * lc2 + 2.0 * l1 * lc2 * c2) * a1
        + (lc2 * lc2 + l1 * lc2 * c2) * a2
        - l1 * lc2 * s2 * (2.0 * qd[0] * qd[1] + qd[1] * qd[1])
        + l1 * g * c1
        + lc2 * g * c12
    )
    out[1, 3] = (lc2 * lc2 + l1 * lc2 * c2) * a1 + lc2 * lc2 * a2 + l1 * lc2 * s2 * qd[0] * qd[0] + lc2 * g * c12
    return out


@njit(cache=True)
def cartesian_regressor(q: np.ndarray, qd: np.ndarray, u: np.ndarray, geom: np.ndarray) -> np.ndarray:
    """Cartesian regressor Phi*(q, q', u) of eq (20), shape (2, 4).

    Phi* theta = J^-T M J^-1 (u - J' q') + J^-T h = M* u + h* (tau_c = 0), with u the commanded foot
    acceleration (m/s^2).
    """
    jac = jacobian(q, geom)
    qdd = solve2(jac, u - jacobian_dot_qdot(q, qd, geom))
    y = joint_regressor(q, qd, qdd, geom)
    return solve2(jac.T.copy(), y)


def inverse_kinematics(p_HF: np.ndarray, geom: np.ndarray, knee_sign: float = 1.0) -> np.ndarray:
    """Joint angles that put the foot tip at ``p_HF`` (m); ``knee_sign`` picks the sign of q2.

    Raises:
        ValueError: the point is out of the leg's reach.
    """
    l1, l2 = float(geom[0]), float(geom[1])
    x, y = float(p_HF[0]), float(p_HF[1])
    c2 = (x * x + y * y - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    if not -1.0 < c2 < 1.0:
        raise ValueError(f"foot position ({x:.4f}, {y:.4f}) m is out of reach of links {l1} m + {l2} m")
    q2 = knee_sign * math.acos(c2)
    q1 = math.atan2(y, x) - math.atan2(l2 * math.sin(q2), l1 + l2 * math.cos(q2))
    return np.array([q1, q2])
