"""The coordinator block (Fig. 6, upper level): references x_d, F_d and stage II.

At each control tick it publishes the references for that tick, computed from the ground estimate it
holds, then (in planned contact, with the tared normal force above a threshold, stage II enabled)
advances the estimate by eq (46) from the measured foot height and force of that tick. The swing's base
height is the y_e_hat held at lift-off; the initial phase ends at y_e_hat(0).

It also brings the leg back onto the gait when the leg has not been under control (DESIGN.md section 9).
It re-enters from the measured foot (a recovery step, sap_leg.core.recovery, phase RECOVERY, to the
next lift-off, then the gait's next swing) when

- the foot is farther than ``recovery_error_m`` from its reference: a limp leg (a stalled valve loop or
  controller) falls and is dragged by the belt; the height error does not count while the ground holds
  the foot above its reference (contact force over the stage II threshold): a ground higher than
  believed is stage II's job, not a fault. During a recovery the same test re-anchors the step on the
  foot while the leg still does not follow;
- its own runs have a gap longer than its input's timeout (it was stopped, or its samples were);
- it first runs later than that in the run (a restarted coordinator).

A robot's leg (C_CATCH_UP > 0, built by sap_leg.core.quadruped's body level) differs in three ways: its
step lands on its gait's contact line as early as a step within C_CATCH_UP times the swing's limits reaches
(a catch-up, :func:`recovery_plan`), not at the next lift-off; standing and carrying (its force over the
stage II threshold), it is under control and the tracking test does not judge it (its foot off the
reference is the trunk moving; the body level judges whether a leg carries); and the body level may ask it
to hold: instead of lifting off (or while in the air) it stays on the belt, or lands where it is, and
carries the body level's force, standing in for the other leg at its hip; let go, it catches up.

In a nominal run none of these happens and the references are the gait's, bit for bit.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from sap_leg.core.config import CoordinatorParams
from sap_leg.core.gait import cycloid_kernel, force_kernel, phase_kernel, quintic
from sap_leg.core.ground_estimator import ground_prediction, stage2_kernel
from sap_leg.core.impedance import tare_by_weight
from sap_leg.core.leg import fk_scalar, geometry_from
from sap_leg.core.recovery import recovery_duration_s, recovery_point
from sap_leg.core.signals import GroundEstimate, Phase, Reference, SensorSample
from sap_leg.core.watchdog import older_than

__all__ = [
    "REENTRY_GAP",
    "REENTRY_HOLD",
    "REENTRY_RESTART",
    "REENTRY_TRACKING",
    "Coordinator",
    "coordinator_kernel",
    "coordinator_state",
    "coordinator_vector",
    "gait_phase",
    "recovery_plan",
]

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
# recovery: the tracking error that triggers it (m), the gap in the runs that does (s), the step's speed
# (m/s) and acceleration (m/s^2) limits and lift (m), all from the gait, and its shortest duration (s)
C_RECOVERY_ERROR, C_GAP, C_SPEED_MAX, C_ACCEL_MAX, C_LIFT, C_RECOVERY_FLOOR = 23, 24, 25, 26, 27, 28
# 1: the contact's F_dy comes from the robot's body level (state S_FORCE_Y, S_FORCE_DY; F_dx = 0, the boom
# carries the trunk along x), 0: the paper's humps (eq 34)
C_FORCE_EXTERNAL = 29
# a robot's leg: where in its gait cycle it is at the end of phase (a) (s; 0 on the bench: a swing starts
# there), and the x its phase (a) ends at (m; the swing's start on the bench)
C_GAIT_OFFSET, C_XA = 30, 31
# a robot's leg (0 on the bench): its re-entry lands on its gait's contact line within this many times the
# swing's peak speed and acceleration (a catch-up; the bench's step goes to the next lift-off within 1x), and
# how long a hold's landing takes (s)
C_CATCH_UP, C_LANDING = 32, 33
C_SIZE = 34
# its state: K_e_hat (N/m), y_e_hat (m), the swing's base height (m), the step whose base that is (-1: none)
S_STIFFNESS, S_HEIGHT, S_SWING_BASE, S_SWING_STEP = 0, 1, 2, 3
# the recovery: in one (0/1), its start and end (s), its hold point and target (m), the last tick run
# (-1: none), how many recoveries were planned, why the last one (REENTRY_*)
S_RECOVERING, S_REC_START, S_REC_END, S_REC_P0, S_REC_P1, S_LAST_TICK, S_RECOVERIES, S_REASON = (
    4,
    5,
    6,
    7,
    9,
    11,
    12,
    13,
)
# the body level's F_dy (N) and its rate (N/s) for this tick (C_FORCE_EXTERNAL)
S_FORCE_Y, S_FORCE_DY = 14, 15
# a robot leg's hold (sap_leg.core.quadruped's support): asked for by the body level (0/1), holding (0/1),
# since when (s), from where the foot was then (m)
S_HOLD_ASKED, S_HOLD, S_HOLD_T0, S_HOLD_P0 = 16, 17, 18, 19
S_SIZE = 21
REENTRY_TRACKING, REENTRY_GAP, REENTRY_RESTART, REENTRY_HOLD = 1, 2, 3, 4
"""Why a recovery was planned: the foot off its reference, a gap in the coordinator's runs, a late first run,
the end of a hold (a robot leg that stood in for its hip's other leg goes back to its gait)."""
RECOVERY_FLOOR_S = 0.2
"""The shortest recovery step (s): even a foot next to its target is brought there at rest, not snapped."""
_INITIAL, _SWING, _CONTACT, _RECOVERY = Phase.INITIAL, Phase.SWING, Phase.CONTACT, Phase.RECOVERY


def coordinator_vector(
    params: CoordinatorParams,
    control_period_s: float,
    tick_s: float,
    reentry_gap_s: float,
    external_force: bool = False,
    gait_offset_s: float = 0.0,
    phase_a_end_x_m: float | None = None,
    catch_up: float = 0.0,
    landing_s: float = 0.1,
) -> np.ndarray:
    """Pack ``params`` (and the periods, s; the gap in its runs after which it re-enters, s; whether the
    contact force reference is set from outside, :meth:`Coordinator.set_force`; a robot leg's place in its
    gait at the end of phase (a), s, and where its phase (a) ends, m; a robot leg's catch-up factor (0: the
    bench's re-entry) and a hold's landing time, s) for :func:`coordinator_kernel`."""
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
    c[C_RECOVERY_ERROR], c[C_GAP] = p.recovery_error_m, reentry_gap_s
    # the swing's cycloid (sap_leg.core.gait): r = L / (2 pi), w = 2 pi / T_sw; peak speed 2 r w, peak
    # acceleration r w^2, height 2 r
    c[C_SPEED_MAX] = 2.0 * p.step_length_m / p.swing_s
    c[C_ACCEL_MAX] = 2.0 * np.pi * p.step_length_m / p.swing_s**2
    c[C_LIFT] = p.step_length_m / np.pi
    c[C_RECOVERY_FLOOR] = RECOVERY_FLOOR_S
    c[C_FORCE_EXTERNAL] = 1.0 if external_force else 0.0
    c[C_GAIT_OFFSET] = gait_offset_s
    c[C_XA] = p.swing_start_x_m if phase_a_end_x_m is None else phase_a_end_x_m
    c[C_CATCH_UP], c[C_LANDING] = catch_up, landing_s
    return c


def coordinator_state(params: CoordinatorParams) -> np.ndarray:
    """The state of a coordinator starting on the believed ground, on the gait, before its first run."""
    z = np.zeros(S_SIZE)
    z[S_STIFFNESS] = params.believed_stiffness_n_per_m
    z[S_HEIGHT] = z[S_SWING_BASE] = params.believed_ground_height_m
    z[S_SWING_STEP] = -1.0
    z[S_LAST_TICK] = -1.0
    return z


CATCH_UP_SCAN_S = 0.01
"""The grid (s) on which a robot leg's catch-up looks for the earliest landing on its contact line."""


@njit(cache=True)
def recovery_plan(
    t: float, foot_x: float, foot_y: float, c: np.ndarray, state: np.ndarray
) -> tuple[float, float, float]:
    """The recovery step a coordinator (``c``, ``state``) plans at ``t`` (s) from the foot (m): (target x,
    target y (m), its end (s)).

    The bench's steps to the next lift-off point, arriving at rest when the first swing that leaves time for
    the step begins (the gait's swing then goes on from there), within the swing's own peak speed and
    acceleration. A robot's leg (C_CATCH_UP > 0) lands on its gait's contact line instead (eq 33 at the
    estimated ground): at the earliest time, on a CATCH_UP_SCAN_S grid in the first half of one of its next
    contacts, that a step within C_CATCH_UP times the swing's limits reaches; its contact goes on from there.
    """
    catch_up = c[C_CATCH_UP] > 0.0
    factor = c[C_CATCH_UP] if catch_up else 1.0
    speed_max, accel_max = factor * c[C_SPEED_MAX], factor * c[C_ACCEL_MAX]
    cycle, offset = c[C_SWING] + c[C_CONTACT], c[C_GAIT_OFFSET]
    height = state[S_HEIGHT]
    if catch_up:  # its contacts begin at T0 + n cycle - offset + swing, from T0 on
        belt = c[C_STEP] / c[C_CONTACT]
        n = max(
            math.ceil((offset - c[C_SWING]) / cycle - 1e-9), math.floor((t + offset - c[C_SWING] - c[C_T0]) / cycle)
        )
        for window in range(n, n + 4):
            touchdown = c[C_T0] + window * cycle - offset + c[C_SWING]
            arrive = max(touchdown, t + c[C_RECOVERY_FLOOR])
            while arrive <= touchdown + 0.5 * c[C_CONTACT] + 1e-9:
                target_x = c[C_XS] + c[C_STEP] - belt * (arrive - touchdown)
                duration = recovery_duration_s(
                    foot_x, foot_y, target_x, height, c[C_LIFT], speed_max, accel_max, c[C_RECOVERY_FLOOR]
                )
                if t + duration <= arrive + 1e-9:
                    return target_x, height, arrive
                arrive += CATCH_UP_SCAN_S
    target_x = c[C_XS]
    duration = recovery_duration_s(
        foot_x, foot_y, target_x, height, c[C_LIFT], speed_max, accel_max, c[C_RECOVERY_FLOOR]
    )
    # its swings start at T0 + n cycle - offset (a robot leg is offset s into its cycle at T0), from T0 on
    first = max(math.ceil(offset / cycle - 1e-9), math.ceil((t + duration + offset - c[C_T0]) / cycle - 1e-9))
    return target_x, height, c[C_T0] + first * cycle - offset


@njit(cache=True)
def _plan_recovery(t: float, foot_x: float, foot_y: float, c: np.ndarray, state: np.ndarray, reason: int) -> None:
    """Start a recovery at ``t`` (s) from the measured foot (m): hold there, then step as
    :func:`recovery_plan` says."""
    target_x, target_y, end = recovery_plan(t, foot_x, foot_y, c, state)
    state[S_HOLD] = 0.0
    state[S_RECOVERING] = 1.0
    state[S_REC_START], state[S_REC_END] = t, end
    state[S_REC_P0], state[S_REC_P0 + 1] = foot_x, foot_y
    state[S_REC_P1], state[S_REC_P1 + 1] = target_x, target_y
    state[S_RECOVERIES] += 1.0
    state[S_REASON] = reason


@njit(cache=True)
def _recovery_reference(t: float, c: np.ndarray, state: np.ndarray, ref: np.ndarray) -> None:
    recovery_point(
        state[S_REC_P0],
        state[S_REC_P0 + 1],
        state[S_REC_P1],
        state[S_REC_P1 + 1],
        c[C_LIFT],
        state[S_REC_END] - state[S_REC_START],
        t - state[S_REC_START],
        ref,
    )
    ref[3, 0] = 0.0
    ref[3, 1] = 0.0


@njit(cache=True)
def coordinator_kernel(
    tick: int,
    c: np.ndarray,
    state: np.ndarray,
    q: np.ndarray,
    wrench_raw_n: np.ndarray,
    ref: np.ndarray,
) -> tuple[int, int, float, float, float, float, float, bool]:
    """One control tick: the references of ``tick`` from the estimate held (or the recovery step), then one
    stage II update.

    Args:
        tick: the control tick.
        c: parameters (:func:`coordinator_vector`).
        state: :func:`coordinator_state` (S_*); updated in place.
        q: measured joint angles (rad), shape (2,).
        wrench_raw_n: raw sensor reading (N), shape (2,).
        ref: out, shape (4, 2): x_d (m), x_d' (m/s), x_d'' (m/s^2), F_d (N).

    Returns:
        (phase, step index, phase start (s), K_e_hat (N/m) and y_e_hat (m) before the update,
        F_e_hat (N), F_e_hat - F_e (N), stage II active).
    """
    t = tick * c[C_TICK]
    foot_x, foot_y = fk_scalar(q[0], q[1], c[C_L1], c[C_L2])
    last = state[S_LAST_TICK]
    if last >= 0.0:
        if older_than((tick - last) * c[C_TICK], c[C_GAP]):
            _plan_recovery(t, foot_x, foot_y, c, state, REENTRY_GAP)
    elif older_than(t, c[C_GAP]):
        _plan_recovery(t, foot_x, foot_y, c, state, REENTRY_RESTART)
    state[S_LAST_TICK] = tick
    if state[S_RECOVERING] != 0.0 and t >= state[S_REC_END] - 1e-9:
        state[S_RECOVERING] = 0.0
    if state[S_HOLD] != 0.0 and state[S_HOLD_ASKED] == 0.0:  # released: back to its gait from where it stood
        _plan_recovery(t, foot_x, foot_y, c, state, REENTRY_HOLD)
    phase, step, start = _gait_reference(t, c, state, ref)
    if state[S_HOLD] == 0.0 and state[S_HOLD_ASKED] != 0.0 and phase != _CONTACT and phase != _INITIAL:
        # its gait (or a recovery step) would have the foot in the air: it stays on the belt, or lands, there
        state[S_HOLD], state[S_RECOVERING], state[S_HOLD_T0] = 1.0, 0.0, t
        state[S_HOLD_P0], state[S_HOLD_P0 + 1] = foot_x, foot_y
    if state[S_HOLD] != 0.0:
        _hold_reference(t, c, state, ref)
        phase, start = _CONTACT, state[S_HOLD_T0]
    force_y = tare_by_weight(wrench_raw_n, c[C_PAD_WEIGHT])[1]
    error_x, error_y = ref[0, 0] - foot_x, ref[0, 1] - foot_y
    if force_y > c[C_THRESHOLD] and error_y < 0.0:
        error_y = 0.0  # the ground holds the foot above its reference: stage II's business, not a fault
    # a robot leg that stands and carries is under control: its foot off the reference is the trunk moving
    # (the body level judges whether a leg carries: sap_leg.core.quadruped.support_kernel)
    carries = c[C_CATCH_UP] > 0.0 and phase == _CONTACT and force_y > c[C_THRESHOLD]
    if math.hypot(error_x, error_y) > c[C_RECOVERY_ERROR] and not carries:
        _plan_recovery(t, foot_x, foot_y, c, state, REENTRY_TRACKING)
        phase, step, start = _gait_reference(t, c, state, ref)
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


@njit(cache=True)
def _hold_reference(t: float, c: np.ndarray, state: np.ndarray, ref: np.ndarray) -> None:
    """A held foot's references at ``t`` into ``ref``: from where the foot was when the hold began, back with
    the belt (eq 33's speed) and down onto the ground line of eq (36) (a rest-to-rest quintic over
    C_LANDING), with the body level's F_dy."""
    tau = t - state[S_HOLD_T0]
    speed = c[C_STEP] / c[C_CONTACT]
    ref[0, 0], ref[1, 0], ref[2, 0] = state[S_HOLD_P0] - speed * tau, -speed, 0.0
    f_y, df_y = state[S_FORCE_Y], state[S_FORCE_DY]
    ground, ground_d = state[S_HEIGHT] - f_y / state[S_STIFFNESS], -df_y / state[S_STIFFNESS]
    y0 = state[S_HOLD_P0 + 1]
    b, b_d, b_dd = quintic(0.0, 1.0, c[C_LANDING], tau)
    ref[0, 1] = y0 + (ground - y0) * b
    ref[1, 1] = (ground - y0) * b_d + ground_d * b
    ref[2, 1] = (ground - y0) * b_dd + 2.0 * ground_d * b_d
    ref[3, 0], ref[3, 1] = 0.0, f_y


@njit(cache=True)
def gait_phase(t: float, c: np.ndarray) -> tuple[int, int, float]:
    """The gait's (phase, step index, phase start (s)) at graph time ``t`` for a coordinator ``c``: a robot's
    leg enters its gait C_GAIT_OFFSET s into a cycle (0 on the bench)."""
    if t < c[C_T0]:
        return phase_kernel(t, c[C_T0], c[C_SWING], c[C_CONTACT])
    phase, step, start = phase_kernel(t + c[C_GAIT_OFFSET], c[C_T0], c[C_SWING], c[C_CONTACT])
    return phase, step, start - c[C_GAIT_OFFSET]


@njit(cache=True)
def _gait_reference(t: float, c: np.ndarray, state: np.ndarray, ref: np.ndarray) -> tuple[int, int, float]:
    """The references of graph time ``t`` into ``ref``: the recovery step while one runs, else the gait's
    (section 4.1, eqs 33, 36); (phase, step index, phase start (s))."""
    phase, step, start = gait_phase(t, c)
    if state[S_RECOVERING] != 0.0:
        _recovery_reference(t, c, state, ref)
        return _RECOVERY, step, state[S_REC_START]
    tau = t - start
    ref[3, 0] = 0.0
    ref[3, 1] = 0.0
    if phase == _SWING:
        if step != state[S_SWING_STEP]:
            state[S_SWING_STEP] = step
            state[S_SWING_BASE] = state[S_HEIGHT]
        cycloid_kernel(c[C_STEP], c[C_SWING], c[C_XS], state[S_SWING_BASE], tau, ref)
    elif phase == _CONTACT:
        if c[C_FORCE_EXTERNAL] != 0.0:
            f_x, f_y, df_y, d2f_y = 0.0, state[S_FORCE_Y], state[S_FORCE_DY], 0.0
        else:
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
        ref[0, 0], ref[1, 0], ref[2, 0] = quintic(c[C_X0], c[C_XA], c[C_T0], tau)
        ref[0, 1], ref[1, 1], ref[2, 1] = quintic(c[C_Y0], c[C_YB], c[C_T0], tau)
        if c[C_FORCE_EXTERNAL] != 0.0:  # a robot's leg stands in phase (a): it carries its share, eq (36)
            ref[0, 1] -= state[S_FORCE_Y] / state[S_STIFFNESS]
            ref[1, 1] -= state[S_FORCE_DY] / state[S_STIFFNESS]
            ref[3, 1] = state[S_FORCE_Y]
    return phase, step, start


class Coordinator:
    """``step(sample) -> (Reference, GroundEstimate)`` once per control period h."""

    def __init__(
        self,
        params: CoordinatorParams,
        control_period_s: float,
        tick_s: float,
        reentry_gap_s: float = math.inf,
        external_force: bool = False,
        gait_offset_s: float = 0.0,
        phase_a_end_x_m: float | None = None,
        catch_up: float = 0.0,
        landing_s: float = 0.1,
    ) -> None:
        """``reentry_gap_s``: a gap in its runs longer than this (s; its input's watchdog timeout,
        sap_leg.core.wiring.reentry_gap_s) means it was stopped: it re-enters from the measured foot
        (infinite: never, a block stepped by hand at any ticks). ``external_force``: the contact's F_dy
        is the robot body level's (:meth:`set_force` before each step), not the paper's humps;
        ``gait_offset_s``: a robot leg enters its gait this far into a cycle at the end of phase (a), which
        ends at ``phase_a_end_x_m`` (default: the swing's start, the bench's); ``catch_up``: a robot leg
        re-enters on its gait's contact line within this many times the swing's limits (0: the bench's
        re-entry, at the next lift-off), and lands a hold in ``landing_s`` (s)."""
        self._external_force = external_force
        self._gait = (gait_offset_s, phase_a_end_x_m, catch_up, landing_s)
        self.h = control_period_s
        self.tick_s = tick_s
        # the COM positions do not enter the foot position: any fraction will do
        self.geom = geometry_from(params.link_lengths_m, (0.5, 0.5), params.gravity_m_s2)
        self._reentry_gap_s = reentry_gap_s
        self.retune(params)
        self.reset()

    def retune(self, params: CoordinatorParams) -> None:
        """Run on with ``params`` from the next step (a live gain change: Gamma_e of eq (46)); the ground
        estimate, the gait and any recovery go on from where they are."""
        self.params = params
        self.vector = coordinator_vector(
            params, self.h, self.tick_s, self._reentry_gap_s, self._external_force, *self._gait
        )

    def reset(self) -> None:
        """Start from the believed ground, on the gait, as a coordinator that has not run yet."""
        self.state = coordinator_state(self.params)

    def set_force(self, force_y_n: float, rate_n_per_s: float) -> None:
        """The contact's F_dy (N) and dF_dy/dt (N/s) for the next step (a coordinator built with
        ``external_force``: the robot's body level shares the weight among the stance legs)."""
        self.state[S_FORCE_Y], self.state[S_FORCE_DY] = force_y_n, rate_n_per_s

    def ask_hold(self, asked: bool) -> None:
        """The body level asks this robot leg to stay on the belt (or land) and carry, or lets it go back
        to its gait, from the next step."""
        self.state[S_HOLD_ASKED] = 1.0 if asked else 0.0

    @property
    def holding(self) -> bool:
        """Is it holding (standing in for its hip's other leg)?"""
        return bool(self.state[S_HOLD])

    @property
    def recovering(self) -> bool:
        """Is a recovery step running (phase RECOVERY)?"""
        return bool(self.state[S_RECOVERING])

    @property
    def recovery_window_s(self) -> tuple[float, float]:
        """Start and end (graph time, s) of the last recovery step planned."""
        return float(self.state[S_REC_START]), float(self.state[S_REC_END])

    @property
    def recoveries(self) -> int:
        """Recoveries planned so far (each re-anchoring on the foot counts)."""
        return int(self.state[S_RECOVERIES])

    @property
    def recovery_reason(self) -> str:
        """Why the last recovery was planned (empty: none yet)."""
        return {
            REENTRY_TRACKING: "foot off its reference",
            REENTRY_GAP: "a gap in its runs",
            REENTRY_RESTART: "a late first run",
            REENTRY_HOLD: "the end of a hold",
        }.get(int(self.state[S_REASON]), "")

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
