"""Gait and force references of section 4.1 (eqs 33-35 and the cycloid of phase (b)).

Timeline: phase (a) 0..T0, a quintic from the initial foot position down to the believed ground; then
cycles of a swing of T_sw on the cycloid x_d = x_s + r (w t - sin w t), y_d = y_base + r (1 - cos w t)
with r = L / (2 pi), w = 2 pi / T_sw (advance L, height 2 r), and a planned contact of T_c following the
belt back by L (eq 33) at y_d0 = y_e_hat - F_dy / K_e_hat (eq 36; eq 35 with exact knowledge).

Force reference in contact, with tau the time since the planned touchdown:
F_dy = F_dy0 + C [cos(phi) - q cos(3 phi)], phi = pi f (tau - T_c / 2) / beta, and F_dx = v tau F_dy
(the paper's t read as time since touchdown: with absolute t, F_dx would grow without bound).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from sap_leg.core.config import CoordinatorParams
from sap_leg.core.signals import Phase

__all__ = [
    "GaitPhase",
    "contact_force_reference",
    "cycloid",
    "cycloid_kernel",
    "force_kernel",
    "phase_at",
    "phase_kernel",
    "quintic",
]


_INITIAL, _SWING, _CONTACT = Phase.INITIAL, Phase.SWING, Phase.CONTACT  # ints numba can freeze


@dataclass(frozen=True)
class GaitPhase:
    """Where time t falls in the gait: phase code, step index, start of the phase (s)."""

    phase: int
    step_index: int
    start_s: float


@njit(cache=True)
def phase_kernel(t_s: float, initial_phase_s: float, swing_s: float, contact_s: float) -> tuple[int, int, float]:
    """(phase code, step index, start of the phase (s)) at graph time ``t_s``: the kernel of :func:`phase_at`."""
    if t_s < initial_phase_s:
        return _INITIAL, 0, 0.0
    cycle = swing_s + contact_s
    step = int((t_s - initial_phase_s) // cycle)
    start = initial_phase_s + step * cycle
    # guard against the floor landing one cycle late through rounding of t_s - t0
    if t_s < start:
        step -= 1
        start -= cycle
    if t_s - start < swing_s:
        return _SWING, step, start
    return _CONTACT, step, start + swing_s


def phase_at(params: CoordinatorParams, t_s: float) -> GaitPhase:
    """The planned gait phase at graph time ``t_s`` (s)."""
    return GaitPhase(*phase_kernel(t_s, params.initial_phase_s, params.swing_s, params.contact_s))


@njit(cache=True)
def quintic(p0: float, p1: float, duration_s: float, tau_s: float) -> tuple[float, float, float]:
    """Rest-to-rest quintic from p0 to p1 over ``duration_s``: (position, velocity, acceleration)."""
    s = min(max(tau_s / duration_s, 0.0), 1.0)
    d = p1 - p0
    pos = p0 + d * (10.0 * s**3 - 15.0 * s**4 + 6.0 * s**5)
    vel = d * (30.0 * s**2 - 60.0 * s**3 + 30.0 * s**4) / duration_s
    acc = d * (60.0 * s - 180.0 * s**2 + 120.0 * s**3) / duration_s**2
    return pos, vel, acc


@njit(cache=True)
def cycloid_kernel(
    step_length_m: float, swing_s: float, x_start_m: float, y_base_m: float, tau_s: float, out: np.ndarray
) -> None:
    """Swing reference at ``tau_s`` after lift-off into ``out`` (3 x 2: position, velocity, acceleration;
    m, m/s, m/s^2)."""
    r = step_length_m / (2.0 * math.pi)
    w = 2.0 * math.pi / swing_s
    a = w * tau_s
    sin_a, cos_a = math.sin(a), math.cos(a)
    out[0, 0] = x_start_m + r * (a - sin_a)
    out[0, 1] = y_base_m + r * (1.0 - cos_a)
    out[1, 0] = r * w * (1.0 - cos_a)
    out[1, 1] = r * w * sin_a
    out[2, 0] = r * w * w * sin_a
    out[2, 1] = r * w * w * cos_a


def cycloid(params: CoordinatorParams, y_base_m: float, tau_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Swing reference at time ``tau_s`` after lift-off: position, velocity, acceleration (m, m/s, m/s^2)."""
    out = np.empty((3, 2))
    cycloid_kernel(params.step_length_m, params.swing_s, params.swing_start_x_m, y_base_m, tau_s, out)
    return out[0], out[1], out[2]


@njit(cache=True)
def force_kernel(
    force_base_n: float,
    amplitude_n: float,
    q: float,
    beta: float,
    f: float,
    x_ratio_per_s: float,
    contact_s: float,
    tau_s: float,
) -> tuple[float, float, float, float]:
    """(F_dx, F_dy (N), dF_dy/dt (N/s), d2F_dy/dt2 (N/s^2)) at ``tau_s`` after touchdown: the kernel of
    :func:`contact_force_reference`."""
    w = math.pi * f / beta
    phi = w * (tau_s - 0.5 * contact_s)
    f_y = force_base_n + amplitude_n * (math.cos(phi) - q * math.cos(3.0 * phi))
    df_y = amplitude_n * w * (-math.sin(phi) + 3.0 * q * math.sin(3.0 * phi))
    d2f_y = amplitude_n * w * w * (-math.cos(phi) + 9.0 * q * math.cos(3.0 * phi))
    return x_ratio_per_s * tau_s * f_y, f_y, df_y, d2f_y


def contact_force_reference(params: CoordinatorParams, tau_s: float) -> tuple[np.ndarray, float, float]:
    """F_d (N) at ``tau_s`` after touchdown, and dF_dy/dt (N/s), d2F_dy/dt2 (N/s^2)."""
    p = params
    f_x, f_y, df_y, d2f_y = force_kernel(
        p.force_base_n,
        p.force_amplitude_n,
        p.force_q,
        p.force_beta,
        p.force_f,
        p.force_x_ratio_per_s,
        p.contact_s,
        tau_s,
    )
    return np.array([f_x, f_y]), df_y, d2f_y
