"""The recovery step: how the coordinator brings a foot that lost its reference back onto the gait.

When the leg has not been under control (a stalled or restarted node left it limp, see
sap_leg.core.coordinator), the reference re-starts from where the foot is: a hold point at the measured
foot position, at rest, and from there a step to the gait's next lift-off point (x at lift-off, the
ground as stage II estimates it) that ends at rest exactly when the gait's next swing begins. The
step is a rest-to-rest quintic in each axis, with a lift of the swing's own height (the cycloid's 2 r)
on the way, so that a foot lying on the belt leaves it instead of being dragged:

    p(s) = p0 + (p1 - p0) (10 s^3 - 15 s^4 + 6 s^5) + [0, H] 64 s^3 (1 - s)^3,   s = tau / T,

with zero velocity and acceleration at both ends. It never moves faster or with more acceleration than
the gait's own swing does (the cycloid's peak speed 2 L / T_sw and acceleration 2 pi L / T_sw^2): the
shortest T within both, then the first swing start after it.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["LIFT_PEAK", "recovery_duration_s", "recovery_point"]

LIFT_PEAK = 64.0
"""64 s^3 (1 - s)^3 peaks at 1 at s = 1/2: the lift is H there."""
_CHECKS = 64
"""Points of the step at which the speed and acceleration limits are checked."""


@njit(cache=True)
def recovery_point(
    p0_x: float, p0_y: float, p1_x: float, p1_y: float, lift_m: float, duration_s: float, tau_s: float, out: np.ndarray
) -> None:
    """The step at ``tau_s`` after its start into ``out`` (3 x 2: position m, velocity m/s, acceleration
    m/s^2); before 0 the hold point, after ``duration_s`` the target at rest."""
    s = min(max(tau_s / duration_s, 0.0), 1.0)
    blend = 10.0 * s**3 - 15.0 * s**4 + 6.0 * s**5
    blend_d = (30.0 * s**2 - 60.0 * s**3 + 30.0 * s**4) / duration_s
    blend_dd = (60.0 * s - 180.0 * s**2 + 120.0 * s**3) / duration_s**2
    lift = LIFT_PEAK * s**3 * (1.0 - s) ** 3
    lift_d = 3.0 * LIFT_PEAK * s**2 * (1.0 - s) ** 2 * (1.0 - 2.0 * s) / duration_s
    lift_dd = 6.0 * LIFT_PEAK * s * (1.0 - s) * (1.0 - 5.0 * s + 5.0 * s * s) / duration_s**2
    dx, dy = p1_x - p0_x, p1_y - p0_y
    out[0, 0] = p0_x + dx * blend
    out[0, 1] = p0_y + dy * blend + lift_m * lift
    out[1, 0] = dx * blend_d
    out[1, 1] = dy * blend_d + lift_m * lift_d
    out[2, 0] = dx * blend_dd
    out[2, 1] = dy * blend_dd + lift_m * lift_dd


@njit(cache=True)
def _within(
    p0_x: float,
    p0_y: float,
    p1_x: float,
    p1_y: float,
    lift_m: float,
    duration_s: float,
    speed_max: float,
    accel_max: float,
) -> bool:
    point = np.empty((3, 2))
    for i in range(_CHECKS + 1):
        recovery_point(p0_x, p0_y, p1_x, p1_y, lift_m, duration_s, duration_s * i / _CHECKS, point)
        if math.hypot(point[1, 0], point[1, 1]) > speed_max or math.hypot(point[2, 0], point[2, 1]) > accel_max:
            return False
    return True


@njit(cache=True)
def recovery_duration_s(
    p0_x: float,
    p0_y: float,
    p1_x: float,
    p1_y: float,
    lift_m: float,
    speed_max_m_s: float,
    accel_max_m_s2: float,
    floor_s: float,
) -> float:
    """The shortest duration (s, at least ``floor_s``, on a 5% grid) of the step from (p0) to (p1) with the
    lift ``lift_m`` whose speed (m/s) and acceleration (m/s^2) stay within the limits; a rest-to-rest step
    only gets slower and gentler as it gets longer."""
    duration = floor_s
    for _ in range(200):
        if _within(p0_x, p0_y, p1_x, p1_y, lift_m, duration, speed_max_m_s, accel_max_m_s2):
            return duration
        duration *= 1.05
    return duration
