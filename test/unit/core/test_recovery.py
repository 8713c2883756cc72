"""Recovery, rule by rule (DESIGN.md section 9): the torque limit, stage I's anti-windup, the controller's
re-entry, the coordinator's recovery step (its triggers, its path, its limits, its end on the gait) and
the step itself (sap_leg.core.recovery) against its closed form."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from sap_leg.core.coordinator import (
    C_ACCEL_MAX,
    C_GAIT_OFFSET,
    C_LIFT,
    C_SPEED_MAX,
    REENTRY_GAP,
    REENTRY_RESTART,
    REENTRY_TRACKING,
    S_REASON,
    Coordinator,
)
from sap_leg.core.impedance import (
    K_TAU_MAX,
    Z_INTEGR,
    Z_PAUSED,
    Z_REENTRIES,
    Z_THETA,
    ImpedanceController,
    controller_kernel,
    impedance_step,
)
from sap_leg.core.leg import forward_kinematics
from sap_leg.core.recovery import recovery_duration_s, recovery_point
from sap_leg.core.signals import Phase
from foot_samples import foot_sample
from sap_leg.core.wiring import reentry_gap_s

TICK_S, H_S = 1e-3, 3e-3


# --- the torque limit and stage I's anti-windup -------------------------------------------------------
THETA = np.array([0.009, 1.2, 0.006, 0.8])
"""The plant's true theta: a controller that has learned its leg."""


def _law(stage12, **changes):
    params = dataclasses.replace(stage12.controller, theta_hat_0=tuple(THETA), **changes)
    return ImpedanceController(params, H_S, TICK_S, reentry_gap_s("controller", stage12.safety))


def _ref(x_d, f_d=(0.0, 0.0), xd_d=(0.0, 0.0)) -> np.ndarray:
    ref = np.zeros((4, 2))
    ref[0], ref[1], ref[3] = x_d, xd_d, f_d
    return ref


FAR = (0.5, 5.0)
"""50 cm off and 5 m/s behind the reference: far more than the actuators can answer."""


Q = np.array([-2.3, 1.4])


def test_the_limit_is_what_the_actuator_delivers_at_the_current_limit(stage12) -> None:
    v = stage12.valve_loop
    deliverable = np.array(v.actuator_G_n_m_per_a_s) / np.array(v.actuator_B_hat_per_s) * v.current_limit_a
    np.testing.assert_allclose(stage12.controller.torque_limit_n_m, deliverable, rtol=1e-12)  # 15 N m


@pytest.mark.parametrize("offset_m", [0.002, FAR[0]])
def test_tau_d_is_saturated_at_the_limit_and_untouched_below_it(stage12, offset_m: float) -> None:
    law = _law(stage12, stage1_enabled=False)
    x = forward_kinematics(Q, law.geom)
    free = law.vector.copy()
    free[K_TAU_MAX : K_TAU_MAX + 2] = np.inf
    ref = _ref(x + offset_m, xd_d=(FAR[1], FAR[1]) if offset_m > 0.1 else (0.0, 0.0))
    unsaturated, _, _ = impedance_step(Q, np.zeros(2), np.zeros(2), np.zeros(2), ref, free, law.state.copy())
    tau_d, _, _ = impedance_step(Q, np.zeros(2), np.zeros(2), np.zeros(2), ref, law.vector, law.state.copy())
    limit = np.array(stage12.controller.torque_limit_n_m)
    np.testing.assert_array_equal(tau_d, np.clip(unsaturated, -limit, limit))
    if offset_m > 0.1:  # the law asks far more than 15 N m (the fallen leg's case)
        assert np.any(np.abs(unsaturated) > 1.5 * limit) and np.any(np.abs(tau_d) == limit)
    else:
        assert np.all(np.abs(unsaturated) < limit) and np.array_equal(tau_d, unsaturated)


def _adapt_once(law, tau_measured, offset_m: float = 0.01) -> tuple[np.ndarray, np.ndarray]:
    """theta_hat before and after a second control period, the first having commanded tau_d(0)."""
    z = law.state.copy()
    x = forward_kinematics(Q, law.geom)
    ref = _ref(x + offset_m, xd_d=(FAR[1], FAR[1]) if offset_m > 0.1 else (0.0, 0.0))
    first, _, _ = impedance_step(Q, np.zeros(2), np.zeros(2), np.zeros(2), ref, law.vector, z)
    before = z[Z_THETA : Z_THETA + 4].copy()
    measured = first if tau_measured is None else np.asarray(tau_measured, float)
    impedance_step(Q, np.zeros(2), measured, np.zeros(2), ref, law.vector, z)
    return before, z[Z_THETA : Z_THETA + 4].copy(), z


def test_stage1_adapts_while_the_actuators_deliver_the_command(stage12) -> None:
    before, after, z = _adapt_once(_law(stage12), None)
    assert not np.array_equal(before, after) and z[Z_PAUSED] == 0


def test_stage1_pauses_while_the_measured_torque_is_off_the_last_command(stage12) -> None:
    law = _law(stage12)
    limit = stage12.controller.adaptation_torque_mismatch_max_n_m
    z = law.state.copy()
    x = forward_kinematics(Q, law.geom)
    ref = _ref(x + 0.01)
    first, _, _ = impedance_step(Q, np.zeros(2), np.zeros(2), np.zeros(2), ref, law.vector, z)
    for off, adapts in ((0.9 * limit, True), (1.1 * limit, False)):  # a limp leg: the torque decays to 0
        trial = z.copy()
        before = trial[Z_THETA : Z_THETA + 4].copy()
        impedance_step(Q, np.zeros(2), first + np.array([0.0, off]), np.zeros(2), ref, law.vector, trial)
        assert (not np.array_equal(trial[Z_THETA : Z_THETA + 4], before)) is adapts
        assert trial[Z_PAUSED] == (0 if adapts else 1)


def test_stage1_pauses_while_the_command_is_saturated(stage12) -> None:
    before, after, z = _adapt_once(_law(stage12), None, offset_m=FAR[0])
    np.testing.assert_array_equal(before, after)
    assert z[Z_PAUSED] == 2  # both periods saturated


# --- the controller's re-entry ---------------------------------------------------------------------
def _control(law, z, tick, phase=Phase.SWING, start=2.0):
    x = forward_kinematics(Q, law.geom)
    return controller_kernel(
        tick, phase, start, Q, np.zeros(2), np.zeros(2), np.zeros(2), _ref(x + 0.01), law.vector, z
    )


def test_the_controller_re_enters_after_a_gap_longer_than_its_inputs_timeout(stage12) -> None:
    law = _law(stage12)
    gap_ticks = round(reentry_gap_s("controller", stage12.safety) / TICK_S)
    z = law.state.copy()
    _control(law, z, 0)
    _control(law, z, 3)
    assert z[Z_REENTRIES] == 0 and np.any(z[Z_INTEGR : Z_INTEGR + 2] != 0.0)
    held = z.copy()
    _control(law, held, 3 + gap_ticks)  # exactly the timeout: not a gap
    assert held[Z_REENTRIES] == 0
    x = forward_kinematics(Q, law.geom)
    _, s, _ = _control(law, z, 3 + gap_ticks + 3)
    assert z[Z_REENTRIES] == 1
    # s restarts from the measured state alone: e_d' + M_r^-1 B_r e_d, the fault's integral forgotten
    m_r, b_r = np.array(stage12.controller.target_inertia_kg), np.array(stage12.controller.target_damping_n_s_per_m)
    np.testing.assert_allclose(s, b_r / m_r * ((x + 0.01) - x), rtol=1e-12)


def test_the_controller_re_enters_at_each_recovery_step_once(stage12) -> None:
    law = _law(stage12)
    z = law.state.copy()
    for tick, start, reentries in ((0, 2.0, 1), (3, 2.0, 1), (6, 2.5, 2), (9, 2.5, 2)):
        _control(law, z, tick, Phase.RECOVERY, start)
        assert z[Z_REENTRIES] == reentries
    _control(law, z, 12, Phase.SWING, 3.0)  # back on the gait: nothing to re-enter
    assert z[Z_REENTRIES] == 2


# --- the coordinator's recovery step -------------------------------------------------------------------
_sample = foot_sample


def _coordinator(stage12) -> Coordinator:
    return Coordinator(stage12.coordinator, H_S, TICK_S, reentry_gap_s("coordinator", stage12.safety))


def _on_gait(coordinator: Coordinator, until_tick: int) -> None:
    """Run the coordinator on the gait from tick 0, the foot where its reference puts it."""
    foot = coordinator.params.initial_foot_position_m
    for tick in range(0, until_tick, 3):
        ref, _ = coordinator.step(_sample(tick, foot, coordinator))
        foot = ref.x_d_m


SWING_TICK = 2502  # mid-swing of step 0 (2-3 s): the cycloid's apex


def test_a_foot_off_its_reference_starts_a_recovery_step_from_where_it_is(stage12) -> None:
    coordinator = _coordinator(stage12)
    _on_gait(coordinator, SWING_TICK)
    ref, _ = coordinator.step(_sample(SWING_TICK, (0.0, -0.5), coordinator))  # fallen onto the belt, 3 cm below
    assert ref.phase == Phase.SWING  # 3.2 cm off (the apex is 3.2 cm up): within recovery_error_m
    fallen = (-0.06, -0.48)  # dragged back by the belt too: 6.1 cm off
    ref, _ = coordinator.step(_sample(SWING_TICK + 3, fallen, coordinator))
    assert ref.phase == Phase.RECOVERY and coordinator.state[S_REASON] == REENTRY_TRACKING
    np.testing.assert_allclose(ref.x_d_m, fallen, atol=1e-9)  # a hold point at the measured foot, at rest
    np.testing.assert_array_equal(ref.xd_d_m_s, [0.0, 0.0])
    np.testing.assert_array_equal(ref.f_d_n, [0.0, 0.0])
    assert ref.phase_start_s == pytest.approx((SWING_TICK + 3) * TICK_S)


def test_a_foot_held_above_its_reference_by_the_ground_is_not_off_it(stage12) -> None:
    """A ground higher than believed holds the foot up (stage II's business): its height does not count."""
    coordinator = _coordinator(stage12)
    _on_gait(coordinator, 2001)
    ref, _ = coordinator.step(_sample(2001, (-0.05, -0.44), coordinator, force_y_tared_n=10.0))  # 6 cm above
    assert ref.phase == Phase.SWING
    ref, _ = coordinator.step(_sample(2004, (-0.05, -0.44), coordinator, force_y_tared_n=0.0))  # in the air: off
    assert ref.phase == Phase.RECOVERY


@pytest.mark.parametrize(("first_tick", "expected"), [(0, Phase.INITIAL), (3, Phase.INITIAL), (12, Phase.RECOVERY)])
def test_a_coordinator_first_run_late_in_the_run_re_enters(stage12, first_tick: int, expected: int) -> None:
    """A restarted coordinator (its first run later than its inputs' timeout after the start)."""
    coordinator = _coordinator(stage12)
    ref, _ = coordinator.step(_sample(first_tick, stage12.coordinator.initial_foot_position_m, coordinator))
    assert ref.phase == expected
    if expected == Phase.RECOVERY:
        assert coordinator.state[S_REASON] == REENTRY_RESTART


def test_a_gap_in_the_coordinators_runs_re_enters(stage12) -> None:
    coordinator = _coordinator(stage12)
    _on_gait(coordinator, SWING_TICK)
    foot = coordinator.step(_sample(SWING_TICK, (0.0, -0.45), coordinator))[0].x_d_m
    gap_ticks = round(reentry_gap_s("coordinator", stage12.safety) / TICK_S)
    ref, _ = coordinator.step(_sample(SWING_TICK + gap_ticks, foot, coordinator))  # exactly the timeout
    assert ref.phase == Phase.SWING
    ref, _ = coordinator.step(_sample(SWING_TICK + 2 * gap_ticks + 3, foot, coordinator))
    assert ref.phase == Phase.RECOVERY and coordinator.state[S_REASON] == REENTRY_GAP


def test_the_recovery_step_ends_at_rest_at_the_next_lift_off_within_the_swings_limits(stage12) -> None:
    coordinator = _coordinator(stage12)
    p = stage12.coordinator
    _on_gait(coordinator, SWING_TICK)
    fallen = np.array([-0.12, -0.48])
    ref, _ = coordinator.step(_sample(SWING_TICK, fallen, coordinator))
    start, end = coordinator.recovery_window_s
    cycle = p.swing_s + p.contact_s
    assert ref.phase == Phase.RECOVERY and start == pytest.approx(SWING_TICK * TICK_S)
    assert (end - p.initial_phase_s) / cycle == pytest.approx(round((end - p.initial_phase_s) / cycle))  # a lift-off
    speed_max = 2 * p.step_length_m / p.swing_s  # the cycloid's peaks
    accel_max = 2 * math.pi * p.step_length_m / p.swing_s**2
    target = np.array([p.swing_start_x_m, coordinator.height_hat])
    points, foot = [], fallen
    for tick in range(SWING_TICK + 3, int(round(end / TICK_S)) + 6, 3):
        ref, _ = coordinator.step(_sample(tick, foot, coordinator))
        points.append((tick, ref))
        foot = ref.x_d_m  # the leg follows its reference now
    speeds = [np.hypot(*r.xd_d_m_s) for _, r in points if r.phase == Phase.RECOVERY]
    accels = [np.hypot(*r.xdd_d_m_s2) for _, r in points if r.phase == Phase.RECOVERY]
    assert max(speeds) <= speed_max * (1 + 1e-9) and max(accels) <= accel_max * (1 + 1e-9)
    heights = [r.x_d_m[1] for _, r in points if r.phase == Phase.RECOVERY]
    assert max(heights) > max(fallen[1], target[1]) + 0.5 * p.step_length_m / math.pi  # it lifts the foot
    last_recovery = [r for _, r in points if r.phase == Phase.RECOVERY][-1]
    np.testing.assert_allclose(last_recovery.x_d_m, target, atol=2e-5)
    back = [(t, r) for t, r in points if r.phase != Phase.RECOVERY]
    assert back[0][1].phase == Phase.SWING and back[0][0] * TICK_S >= end - 1e-9
    np.testing.assert_allclose(back[0][1].x_d_m, target, atol=2e-4)  # the cycloid goes on from there
    assert all(r.phase == Phase.SWING for _, r in back)


def _robot_coordinator(leg: str) -> Coordinator:
    from sap_leg.core.config.robot import LEGS, load_robot_scenario
    from sap_leg.core.quadruped import BodyLevel
    from sap_leg.core.schedule import Schedule

    scenario = load_robot_scenario("quadruped_trot")
    return BodyLevel.of(scenario, Schedule.from_params(scenario.leg.schedule)).coordinators[LEGS.index(leg)]


@pytest.mark.parametrize("leg", ["lf", "rf"])
def test_a_robot_legs_recovery_step_lands_on_its_own_gaits_contact_line_at_the_earliest(leg: str) -> None:
    """A robot leg's step (a catch-up) ends on its gait's contact line (eq 33 at the estimated ground), in the
    first half of one of its contacts, at the earliest time on the scan grid that a step within
    catch_up_factor times the swing's limits reaches; the contact goes on from there. rf enters its gait half
    a cycle in (its contacts begin at T0 + n cycle - offset + swing): with the bench's clock it would land
    half a cycle off its own gait."""
    from sap_leg.core.coordinator import C_CATCH_UP, CATCH_UP_SCAN_S
    from sap_leg.core.gait import phase_kernel

    coordinator = _robot_coordinator(leg)
    p, c = coordinator.params, coordinator.vector
    offset, factor = c[C_GAIT_OFFSET], c[C_CATCH_UP]
    assert offset == pytest.approx({"lf": 0.0, "rf": 1.0}[leg]) and factor == 3.0
    fall_tick = 4500  # 4.5 s: lf stands (3.8-5.0 s), rf swings (4.0-4.8 s)
    _on_gait(coordinator, fall_tick)
    fallen = np.array([-0.12, -0.48])
    ref, _ = coordinator.step(_sample(fall_tick, fallen, coordinator))
    assert ref.phase == Phase.RECOVERY
    start, end = coordinator.recovery_window_s
    phase, _, contact_start = phase_kernel(end + offset + 1e-6, p.initial_phase_s, p.swing_s, p.contact_s)
    tau = end + offset - contact_start  # 1 us on: a landing at a touchdown lands as the contact begins
    assert phase == Phase.CONTACT and -1e-6 <= tau <= 0.5 * p.contact_s + 1e-9
    belt = p.step_length_m / p.contact_s
    target = np.array([p.swing_start_x_m + p.step_length_m - belt * tau, coordinator.height_hat])
    speed_max, accel_max = (
        factor * 2 * p.step_length_m / p.swing_s,
        factor * 2 * math.pi * p.step_length_m / p.swing_s**2,
    )
    lift = p.step_length_m / math.pi
    assert recovery_duration_s(*fallen, *target, lift, speed_max, accel_max, 0.2) <= end - start + 1e-9
    earlier = end - CATCH_UP_SCAN_S  # one grid point earlier: not reachable, or not in a contact's first half
    phase, _, contact_start = phase_kernel(earlier + offset, p.initial_phase_s, p.swing_s, p.contact_s)
    if phase == Phase.CONTACT:
        x = p.swing_start_x_m + p.step_length_m - belt * (earlier + offset - contact_start)
        needed = recovery_duration_s(*fallen, x, coordinator.height_hat, lift, speed_max, accel_max, 0.2)
        assert needed > earlier - start
    foot, steps, back = fallen, [], []
    for tick in range(fall_tick + 3, int(round(end / TICK_S)) + 30, 3):
        ref, _ = coordinator.step(_sample(tick, foot, coordinator))
        foot = ref.x_d_m  # the leg follows its reference now
        (steps if ref.phase == Phase.RECOVERY else back).append(ref)
    assert max(np.hypot(*r.xd_d_m_s) for r in steps) <= speed_max * (1 + 1e-9)
    assert max(np.hypot(*r.xdd_d_m_s2) for r in steps) <= accel_max * (1 + 1e-9)
    np.testing.assert_allclose(steps[-1].x_d_m, target, atol=2e-3)
    assert back and all(r.phase == Phase.CONTACT for r in back)  # on its contact, no new recovery
    np.testing.assert_allclose(back[0].x_d_m[0], target[0] - belt * (back[0].tick * TICK_S - end), atol=1e-9)
    assert coordinator.recoveries == 1


def test_a_leg_that_still_does_not_follow_is_re_anchored(stage12) -> None:
    coordinator = _coordinator(stage12)
    _on_gait(coordinator, SWING_TICK)
    coordinator.step(_sample(SWING_TICK, (-0.12, -0.48), coordinator))
    first = coordinator.recovery_window_s[0]
    for tick in range(SWING_TICK + 3, SWING_TICK + 1500, 3):  # the foot stays where it fell (limp)
        ref, _ = coordinator.step(_sample(tick, (-0.12, -0.48), coordinator))
        assert np.hypot(*(ref.x_d_m - (-0.12, -0.48))) <= stage12.coordinator.recovery_error_m + 1e-9
    assert coordinator.recovery_window_s[0] > first and coordinator.recoveries >= 2


# --- the step: sap_leg.core.recovery against its closed form ---------------------------------------------
def test_the_step_is_rest_to_rest_with_the_lift_at_half_way() -> None:
    p0, p1, lift, duration = (-0.12, -0.48), (-0.05, -0.5), 0.03, 1.3
    out = np.empty((3, 2))
    for tau, position in ((0.0, p0), (duration, p1), (-1.0, p0), (duration + 1.0, p1)):
        recovery_point(*p0, *p1, lift, duration, tau, out)
        np.testing.assert_allclose(out[0], position, atol=1e-15)
        np.testing.assert_allclose(out[1:], 0.0, atol=1e-15)
    recovery_point(*p0, *p1, lift, duration, duration / 2, out)
    np.testing.assert_allclose(out[0], (np.add(p0, p1) / 2) + (0.0, lift), atol=1e-15)
    eps, at = 1e-6, 0.37
    ahead, behind = np.empty((3, 2)), np.empty((3, 2))
    recovery_point(*p0, *p1, lift, duration, at + eps, ahead)
    recovery_point(*p0, *p1, lift, duration, at - eps, behind)
    recovery_point(*p0, *p1, lift, duration, at, out)
    np.testing.assert_allclose(out[1], (ahead[0] - behind[0]) / (2 * eps), rtol=1e-6)
    np.testing.assert_allclose(out[2], (ahead[1] - behind[1]) / (2 * eps), rtol=1e-5)


def test_the_duration_is_the_shortest_within_both_limits(stage12) -> None:
    c = _coordinator(stage12).vector
    p0, p1, lift = (-0.15, -0.47), (-0.05, -0.5), c[C_LIFT]
    duration = recovery_duration_s(*p0, *p1, lift, c[C_SPEED_MAX], c[C_ACCEL_MAX], 0.2)

    def peaks(d: float) -> tuple[float, float]:
        out, v, a = np.empty((3, 2)), 0.0, 0.0
        for tau in np.linspace(0.0, d, 2001):
            recovery_point(*p0, *p1, lift, d, tau, out)
            v, a = max(v, np.hypot(*out[1])), max(a, np.hypot(*out[2]))
        return v, a

    v, a = peaks(duration)
    assert v <= c[C_SPEED_MAX] * 1.001 and a <= c[C_ACCEL_MAX] * 1.001
    v, a = peaks(duration / 1.05)
    assert v > c[C_SPEED_MAX] or a > c[C_ACCEL_MAX]
