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

from sap_leg.core.config import CoordinatorParams
from sap_leg.core.signals import Phase

__all__ = ["GaitPhase", "contact_force_reference", "cycloid", "phase_at", "quintic"]


@dataclass(frozen=True)
class GaitPhase:
    """Where time t falls in the gait: phase code, step index, start of the phase (s)."""

    phase: int
    step_index: int
    start_s: float


def phase_at(params: CoordinatorParams, t_s: float) -> GaitPhase:
    """The planned gait phase at graph time ``t_s`` (s)."""
    t0 = params.initial_phase_s
    if t_s < t0:
        return GaitPhase(Phase.INITIAL, 0, 0.0)
    cycle = params.swing_s + params.contact_s
    step = int((t_s - t0) // cycle)
    start = t0 + step * cycle
    # guard against the floor landing one cycle late through rounding of t_s - t0
    if t_s < start:
        step -= 1
        start -= cycle
    if t_s - start < params.swing_s:
        return GaitPhase(Phase.SWING, step, start)
    return GaitPhase(Phase.CONTACT, step, start + params.swing_s)


def quintic(p0: float, p1: float, duration_s: float, tau_s: float) -> tuple[float, float, float]:
    """Rest-to-rest quintic from p0 to p1 over ``duration_s``: (position, velocity, acceleration)."""
    s = min(max(tau_s / duration_s, 0.0), 1.0)
    d = p1 - p0
    pos = p0 + d * (10.0 * s**3 - 15.0 * s**4 + 6.0 * s**5)
    vel = d * (30.0 * s**2 - 60.0 * s**3 + 30.0 * s**4) / duration_s
    acc = d * (60.0 * s - 180.0 * s**2 + 120.0 * s**3) / duration_s**2
    return pos, vel, acc


def cycloid(params: CoordinatorParams, y_base_m: float, tau_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Swing reference at time ``tau_s`` after lift-off: position, velocity, acceleration (m, m/s, m/s^2)."""
    r = params.step_length_m / (2.0 * math.pi)
    w = 2.0 * math.pi / params.swing_s
    a = w * tau_s
    pos = np.array([params.swing_start_x_m + r * (a - math.sin(a)), y_base_m + r * (1.0 - math.cos(a))])
    vel = np.array([r * w * (1.0 - math.cos(a)), r * w * math.sin(a)])
    acc = np.array([r * w * w * math.sin(a), r * w * w * math.cos(a)])
    return pos, vel, acc


def contact_force_reference(params: CoordinatorParams, tau_s: float) -> tuple[np.ndarray, float, float]:
    """F_d (N) at ``tau_s`` after touchdown, and dF_dy/dt (N/s), d2F_dy/dt2 (N/s^2)."""
    w = math.pi * params.force_f / params.force_beta
    phi = w * (tau_s - 0.5 * params.contact_s)
    c, q = params.force_amplitude_n, params.force_q
    f_y = params.force_base_n + c * (math.cos(phi) - q * math.cos(3.0 * phi))
    df_y = c * w * (-math.sin(phi) + 3.0 * q * math.sin(3.0 * phi))
    d2f_y = c * w * w * (-math.cos(phi) + 9.0 * q * math.cos(3.0 * phi))
    f_x = params.force_x_ratio_per_s * tau_s * f_y
    return np.array([f_x, f_y]), df_y, d2f_y
