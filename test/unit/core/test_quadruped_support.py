"""The body level's support (sap_leg.core.quadruped.support_kernel) and the robot leg's hold
(sap_leg.core.coordinator): which legs carry, which stand in for them, rule by rule against the limits in
config/robot/robot.yaml, then the issue's case, a valve loop frozen 1 s in a stance, end to end."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sap_leg.core.config.robot import LEGS, load_robot_scenario
from sap_leg.core.coordinator import (
    REENTRY_HOLD,
    S_FORCE_Y,
    S_HOLD,
    S_HOLD_ASKED,
    S_REASON,
    S_RECOVERING,
    S_STIFFNESS,
)
from sap_leg.core.gait import quintic
from sap_leg.core.quadruped import (
    HIP_PARTNER,
    SUP_OK,
    SUP_OUT,
    BodyLevel,
    quadruped_metrics,
    simulate_quadruped,
    simulate_quadruped_blocks,
    support_kernel,
    support_limits,
    support_state,
)
from sap_leg.core.schedule import Schedule
from sap_leg.core.signals import Phase
from foot_samples import foot_sample

LF, RF, LH, RH = (LEGS.index(x) for x in ("lf", "rf", "lh", "rh"))
T_MID = 6.201  # s (a control tick): lf and rh in mid-stance (5.8-7.0 s), rf and lh in mid-swing (6.0-6.8 s)


@pytest.fixture()
def level() -> BodyLevel:
    scenario = load_robot_scenario("quadruped_trot")
    return BodyLevel.of(scenario, Schedule.from_params(scenario.leg.schedule))


class _Support:
    """The kernel's inputs held between control ticks, as the body level holds them."""

    def __init__(self, level: BodyLevel) -> None:
        self.level = level
        self.c = np.array([c.vector for c in level.coordinators])
        self.state = np.array([c.state for c in level.coordinators])
        self.support = support_state(len(LEGS))
        self.limits = support_limits(level.robot, level._h)
        self.weights = np.zeros(len(LEGS))
        self.k = 5001  # the next control tick of _run_to: 5.001 s, lf and rh loaded
        self.shares = _shares(level.stance_weights(self.k * 1e-3))

    def tick(self, t: float, shares: np.ndarray, carried: np.ndarray) -> np.ndarray:
        pad = self.c[:, 14]  # C_PAD_WEIGHT: the raw reading has the pad's weight taken off
        wrench = np.stack([np.zeros(len(LEGS)), carried - pad], axis=1)
        support_kernel(
            t, self.level.stance_weights(t), shares, wrench, self.c, self.state, self.support, self.limits, self.weights
        )
        return self.weights.copy()


def _shares(weights: np.ndarray, total: float = 120.0) -> np.ndarray:
    return total * weights / max(weights.sum(), 1e-9)


def test_the_limits_are_the_configs(level: BodyLevel) -> None:
    r = level.robot
    limits = support_limits(r, level._h)
    assert limits[0] == r.limp_force_n and limits[1] == r.limp_force_ratio
    assert limits[2] == math.ceil(r.limp_detect_s / level._h - 1e-9) == 5  # 15 ms of 3 ms periods
    assert limits[3] == r.landing_s and limits[4] == r.limp_probe_s
    assert list(HIP_PARTNER) == [RF, LF, RH, LH]


def test_nothing_acts_while_every_leg_carries_its_share(level: BodyLevel) -> None:
    """Over two gait cycles every leg carries exactly its share: the weights are the gait's, bit for bit."""
    s = _Support(level)
    shares = np.zeros(len(LEGS))
    for k in range(0, 5000, 3):
        t = k * 1e-3
        w = s.tick(t, shares, shares.copy())
        assert np.array_equal(w, level.stance_weights(t)), t
        assert not np.any(s.state[:, S_HOLD_ASKED])
        shares = _shares(w)


def _run_to(s: _Support, t_end: float, carried_of) -> np.ndarray:  # type: ignore[no-untyped-def]
    """Control ticks (every 3 ms) from where ``s`` stopped to ``t_end``; ``carried_of(t, shares)``: what the
    legs carry."""
    w = s.weights
    while s.k <= int(round(t_end * 1e3)):
        t = s.k * 1e-3
        w = s.tick(t, s.shares, carried_of(t, s.shares))
        s.shares = _shares(w)
        s.k += 3
    return w


def test_a_loaded_leg_short_of_half_its_share_for_limp_detect_s_does_not_carry(level: BodyLevel) -> None:
    """lf carries a third of its share from T_MID: four periods later it still counts (not five), at the fifth
    its weight is 0 and rf, at its hip, is asked to hold; rh and lh are not."""
    s = _Support(level)

    def carried(t: float, shares: np.ndarray) -> np.ndarray:
        out = shares.copy()
        if t >= T_MID - 1e-9:
            out[LF] = shares[LF] / 3.0
        return out

    first = int(round(T_MID * 1e3))
    w = _run_to(s, (first + 3 * 3) * 1e-3, carried)  # short at 4 control ticks
    assert s.support[LF, SUP_OUT] == 0.0 and w[LF] == 1.0 and not s.state[RF, S_HOLD_ASKED]
    w = _run_to(s, (first + 3 * 4) * 1e-3, carried)  # at the 5th
    assert s.support[LF, SUP_OUT] == 1.0 and w[LF] == 0.0
    assert s.state[RF, S_HOLD_ASKED] == 1.0 and not s.state[LH, S_HOLD_ASKED] and not s.state[RH, S_HOLD_ASKED]
    assert w[RF] == 0.0  # in the air: it carries once its hold (a landing) has begun
    assert not s.state[LF, S_HOLD_ASKED]  # a leg that does not carry stands in for nobody


def test_a_leg_carrying_half_its_share_or_more_carries(level: BodyLevel) -> None:
    s = _Support(level)
    _run_to(s, 6.5, lambda t, shares: 0.5 * shares)
    assert not np.any(s.support[:, SUP_OUT]) and not np.any(s.state[:, S_HOLD_ASKED])


def test_no_leg_is_judged_while_the_robot_is_set_down(level: BodyLevel) -> None:
    """Phase (a) (the first initial_phase_s) sets the robot on its feet: no leg carries its share yet."""
    s = _Support(level)
    shares = np.full(len(LEGS), 30.0)
    for k in range(0, int(level.robot.initial_phase_s * 1e3), 3):
        w = s.tick(k * 1e-3, shares, np.zeros(len(LEGS)))
        assert np.array_equal(w, np.ones(len(LEGS)))
    assert not np.any(s.support[:, SUP_OUT])


def test_a_leg_that_does_not_carry_is_tried_again_every_limp_probe_s_on_its_contact(level: BodyLevel) -> None:
    """Found out at T_out, lf (on its contact) has weight 0 until T_out + limp_probe_s, then its share again;
    carrying nothing it is out again L_PERIODS periods later; following its share it stays in, and rf is
    let go once lf has followed it for L_PERIODS periods."""
    s = _Support(level)
    limp_until = [math.inf]

    def carried(t: float, shares: np.ndarray) -> np.ndarray:
        out = shares.copy()
        if T_MID - 1e-9 <= t < limp_until[0]:
            out[LF] = 0.0
        return out

    first = int(round(T_MID * 1e3))
    _run_to(s, (first + 12) * 1e-3, carried)
    t_out = (first + 12) * 1e-3  # its 5th control tick short
    assert s.support[LF, SUP_OUT] == 1.0
    probe = t_out + level.robot.limp_probe_s
    k_probe = first + 12 + 3 * math.ceil(level.robot.limp_probe_s * 1e3 / 3 - 1e-9)  # the first tick >= probe
    assert k_probe * 1e-3 >= probe - 1e-9 > (k_probe - 3) * 1e-3
    w = _run_to(s, (k_probe - 3) * 1e-3, carried)
    assert w[LF] == 0.0
    w = _run_to(s, k_probe * 1e-3, carried)
    assert w[LF] == 1.0 and s.support[LF, SUP_OUT] == 0.0  # tried
    w = _run_to(s, (k_probe + 3 * 4) * 1e-3, carried)
    assert s.support[LF, SUP_OUT] == 0.0  # judged from the tick after it is at full weight again
    w = _run_to(s, (k_probe + 3 * 5) * 1e-3, carried)
    assert s.support[LF, SUP_OUT] == 1.0 and w[LF] == 0.0  # still limp: out again
    s.state[RF, S_HOLD] = 1.0  # rf has landed and holds (the coordinator's part)
    limp_until[0] = (k_probe + 3 * 5) * 1e-3 + level.robot.limp_probe_s  # lf is back from its next try
    w = _run_to(s, limp_until[0] + 0.003, carried)
    assert s.support[LF, SUP_OUT] == 0.0 and s.state[RF, S_HOLD_ASKED] == 1.0  # in, not yet proven
    w = _run_to(s, limp_until[0] + 0.003 * 7, carried)
    assert s.support[LF, SUP_OK] >= 5 and s.state[RF, S_HOLD_ASKED] == 0.0  # rf let go


def test_a_limp_legs_held_pressure_passing_half_a_small_share_does_not_let_its_partner_go(level: BodyLevel) -> None:
    """A leg with its valves closed may still push more than limp_force_ratio of a small share; it does not
    follow the share, so the leg standing in for it keeps holding."""
    s = _Support(level)
    s.state[RF, S_HOLD] = 1.0
    s.support[LF, SUP_OUT] = 1.0

    def carried(t: float, shares: np.ndarray) -> np.ndarray:
        out = shares.copy()
        out[LF] = 0.6 * shares[LF]
        return out

    _run_to(s, 6.6, carried)
    assert s.support[LF, SUP_OUT] == 0.0 and s.support[LF, SUP_OK] == 0.0
    assert s.state[RF, S_HOLD_ASKED] == 1.0


def test_a_leg_in_a_recovery_step_weighs_nothing_and_its_partner_holds(level: BodyLevel) -> None:
    s = _Support(level)
    s.state[LF, S_RECOVERING] = 1.0
    w = _run_to(s, 6.3, lambda t, shares: shares.copy())
    assert w[LF] == 0.0 and s.state[RF, S_HOLD_ASKED] == 1.0 and not s.state[LH, S_HOLD_ASKED]


# --- the coordinator's hold -----------------------------------------------------------------------------
def test_a_swinging_leg_asked_to_hold_lands_where_it_is_and_follows_the_belt(level: BodyLevel) -> None:
    """rf mid-swing: from the measured foot its reference goes back at the belt's speed (eq 33's) and down
    to the ground line of eq (36) by a rest-to-rest quintic over landing_s, with the body level's F_dy, in
    phase CONTACT; let go, it plans a catch-up from where its foot is (reason: the end of a hold). Stepped
    by hand at ticks far apart: a level with no re-entry gap (the node's would re-enter after 10 ms)."""
    scenario = load_robot_scenario("quadruped_trot")
    schedule = Schedule.from_params(scenario.leg.schedule)
    rf = BodyLevel(level.robot, scenario.leg.coordinator, level.weight_n, schedule).coordinators[RF]
    p = rf.params
    foot = np.array(p.initial_foot_position_m)
    for tick in range(0, 6300, 3):  # on its gait, the foot where its reference puts it
        ref, _ = rf.step(foot_sample(tick, foot, rf))
        foot = ref.x_d_m
    assert ref.phase == Phase.SWING
    rf.ask_hold(True)
    rf.set_force(40.0, 0.0)
    start_tick = 6303
    ref, _ = rf.step(foot_sample(start_tick, foot, rf))
    assert rf.holding and ref.phase == Phase.CONTACT and ref.f_d_n[1] == 40.0
    np.testing.assert_allclose(ref.x_d_m, foot, atol=1e-12)
    belt = p.step_length_m / p.contact_s
    ground = rf.height_hat - 40.0 / rf.state[S_STIFFNESS]
    landing = level.robot.landing_s
    for tick in (start_tick + 30, start_tick + 60, start_tick + 150):
        ref, _ = rf.step(foot_sample(tick, ref.x_d_m, rf))
        tau = (tick - start_tick) * 1e-3
        assert ref.x_d_m[0] == pytest.approx(foot[0] - belt * tau, abs=1e-12)
        blend, _, _ = quintic(0.0, 1.0, landing, tau)
        assert ref.x_d_m[1] == pytest.approx(foot[1] + (ground - foot[1]) * blend, abs=1e-12)
        assert ref.xd_d_m_s[0] == pytest.approx(-belt) and ref.phase == Phase.CONTACT
    assert ref.x_d_m[1] == pytest.approx(ground, abs=1e-12)  # landed
    rf.ask_hold(False)
    ref, _ = rf.step(foot_sample(start_tick + 153, ref.x_d_m, rf))
    assert not rf.holding and ref.phase == Phase.RECOVERY and rf.state[S_REASON] == REENTRY_HOLD
    assert rf.state[S_FORCE_Y] == 40.0 and ref.f_d_n[1] == 0.0  # a step in the air carries nothing


def test_the_body_levels_legs_re_enter_after_a_gap_in_its_runs_as_the_bench_coordinator_does(level: BodyLevel) -> None:
    """The gait coordinator stopped longer than its inputs' watchdog timeout (a frozen or restarted node):
    each leg's coordinator re-enters from its measured foot (reason: the gap); a gap of exactly the timeout
    does not. The level of BodyLevel.of is the node's: its gap is the node's inputs' longest timeout."""
    from sap_leg.core.coordinator import REENTRY_GAP
    from sap_leg.core.wiring import ROBOT_GRAPH

    scenario = load_robot_scenario("quadruped_trot")
    gap_s = ROBOT_GRAPH.reentry_gap_s("coordinator", scenario.leg.safety)
    assert gap_s == scenario.leg.safety.sensor_timeout_s
    lf = level.coordinators[LF]
    foot = np.array(lf.params.initial_foot_position_m)
    for tick in range(0, 6300, 3):  # on its gait, the foot where its reference puts it
        ref, _ = lf.step(foot_sample(tick, foot, lf))
        foot = ref.x_d_m
    gap_ticks = round(gap_s / 1e-3)
    ref, _ = lf.step(foot_sample(6297 + gap_ticks, foot, lf))  # exactly the timeout after its last run
    assert ref.phase != Phase.RECOVERY
    ref, _ = lf.step(foot_sample(6297 + 3 * gap_ticks, foot, lf))
    assert ref.phase == Phase.RECOVERY and lf.state[S_REASON] == REENTRY_GAP
    unbounded = BodyLevel(
        level.robot, scenario.leg.coordinator, level.weight_n, Schedule.from_params(scenario.leg.schedule)
    )
    assert all(c._reentry_gap_s == math.inf for c in unbounded.coordinators)  # by hand: no re-entry


# --- the case ------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def stall():  # type: ignore[no-untyped-def]
    scenario = load_robot_scenario("quadruped_trot_valve_stall")
    result = simulate_quadruped(scenario, 12.0)
    return scenario, result, quadruped_metrics(result, scenario, duration_s=12.0)


def test_a_valve_loop_frozen_1_s_in_a_stance_leaves_the_body_in_its_bounds(stall) -> None:  # type: ignore[no-untyped-def]
    """lf's valve loop frozen over 6-7 s (its contact): lf alone goes to its safe state; rf lands within
    limp_detect_s + landing_s of the stall and carries the front; the trunk stays in the trot's bounds
    (2 deg, 1 cm) where without the support it pitched over 66 deg; every leg is back on its gait by 9 s
    (rf's catch-up lands at its touchdown, 8.8 s) and tracks its force (< 0.5 N at its last contact)."""
    scenario, result, m = stall
    assert m["body"]["pitch_max_abs_deg"] < 2.0 and m["body"]["height_max_abs_error_m"] < 0.01
    assert m["legs"]["lf"]["safe_state_s"] == pytest.approx(0.99, abs=1e-9)
    assert all(m["legs"][leg]["safe_state_s"] == 0.0 for leg in ("rf", "lh", "rh"))
    rf = result.legs["rf"]
    t = result.body["t"]
    window = (t > 6.0) & (t < 6.0 + 0.015 + 0.1 + 0.02)
    assert np.any(rf["F_e"][window, 1] > 30.0)  # rf's foot is down and carrying within ~0.14 s
    for leg in LEGS:
        back = m["legs"][leg]["back_on_gait_s"]
        assert back is None or math.isnan(back) or back <= 9.0, (leg, back)
        assert abs(m["legs"][leg]["force_err_last_N"]) < 0.5, leg
    late = t >= 9.0
    for leg in LEGS:  # the trot again: each leg's phases are its gait's
        phases = result.legs[leg]["phase"][late]
        assert not np.any(phases == Phase.RECOVERY), leg


def test_the_compiled_tick_equals_the_blocks_stepped_through_the_stall() -> None:
    """The support in both ways of running the robot (the gait coordinator node steps the blocks' body
    level): the same traces, bit for bit, through the stall, the hold and the catch-up."""
    scenario = load_robot_scenario("quadruped_trot_valve_stall")
    compiled = simulate_quadruped(scenario, 9.0)
    blocks = simulate_quadruped_blocks(scenario, 9.0)
    for leg in LEGS:
        for key, value in compiled.legs[leg].items():
            np.testing.assert_array_equal(value, blocks.legs[leg][key], err_msg=f"{leg}.{key}")
    for key in ("height", "forces", "carrying", "holding"):
        np.testing.assert_array_equal(compiled.body[key], blocks.body[key], err_msg=key)


def test_the_support_is_in_the_trace_and_the_metrics(stall) -> None:  # type: ignore[no-untyped-def]
    """The body level's flags, recorded each tick: lf, limp in the stall, is judged not to carry, from
    limp_detect_s after its currents went to zero; rf holds for it once, landing within the stall, and does
    not carry only on its catch-up step after (in the air); the hind legs carry throughout and hold nothing.
    The metrics count the same."""
    scenario, result, m = stall
    t, carrying, holding = result.body["t"], result.body["carrying"], result.body["holding"]
    lf_out = t[~carrying[:, LF]]
    # limp once the plant's current watchdog zeroes its currents, judged after limp_detect_s, on control ticks
    limp = 6.0 + scenario.leg.safety.current_timeout_s
    assert (
        lf_out.size and limp + scenario.robot.limp_detect_s <= lf_out[0] <= limp + scenario.robot.limp_detect_s + 0.006
    )
    assert m["legs"]["lf"]["not_carrying_periods"] >= 1
    assert m["legs"]["lf"]["not_carrying_s"] == pytest.approx(lf_out.size * 1e-3)
    rf_hold = t[holding[:, RF]]
    assert rf_hold.size and 6.0 < rf_hold[0] < 7.0 and m["legs"]["rf"]["holds"] == 1
    rf_out = t[~carrying[:, RF]]  # rf carries through its hold; after it, in the air on its catch-up step
    assert rf_out.size and rf_out[0] > rf_hold[-1] and rf_out[-1] <= m["legs"]["rf"]["back_on_gait_s"] + 0.01
    for leg in ("lh", "rh"):
        assert m["legs"][leg]["not_carrying_s"] == 0.0 and m["legs"][leg]["not_carrying_periods"] == 0, leg
    for leg in ("lf", "lh", "rh"):
        assert m["legs"][leg]["holds"] == 0, leg


def test_a_nominal_trot_carries_with_every_leg_and_holds_nothing() -> None:
    scenario = load_robot_scenario("quadruped_trot")
    m = quadruped_metrics(simulate_quadruped(scenario, 4.0), scenario, duration_s=4.0)
    assert all(m["legs"][leg]["not_carrying_s"] == 0.0 and m["legs"][leg]["holds"] == 0 for leg in LEGS)
