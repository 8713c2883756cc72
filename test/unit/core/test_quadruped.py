"""The quadruped in process (issue 20): the body level's allocation against its closed form, the gaits'
stance counts, the robot's runs against the issue's numbers, determinism, and the robot's bad inputs."""

from __future__ import annotations

import math
import subprocess
import sys

import mujoco
import numpy as np
import pytest

from sap_leg.core.config import ConfigError, load_scenario
from sap_leg.core.config.robot import GAIT_OFFSETS, LEGS, load_robot_scenario
from sap_leg.core.gait import phase_kernel
from sap_leg.core.metrics import scenario_metrics
from sap_leg.core.plant_quadruped import QuadrupedPlant
from sap_leg.core.quadruped import (
    BODY_SETTLE_S,
    BodyLevel,
    leg_starts,
    quadruped_metrics,
    robot_weight_n,
    simulate_quadruped,
    simulate_quadruped_blocks,
)
from sap_leg.core.reference_run import simulate
from sap_leg.core.schedule import Schedule
from sap_leg.core.signals import Phase


@pytest.fixture(scope="module")
def trot_20s():  # type: ignore[no-untyped-def]
    scenario = load_robot_scenario("quadruped_trot")
    result = simulate_quadruped(scenario, 20.0)
    return scenario, result, quadruped_metrics(result, scenario, duration_s=20.0)


def test_the_model_holds_the_robot_config(trot_20s) -> None:  # type: ignore[no-untyped-def]
    scenario, _, _ = trot_20s
    r, p = scenario.robot, scenario.leg.plant
    feet = np.array([[x, -r.trunk_height_m] for _, x in leg_starts(scenario)])
    plant = QuadrupedPlant(p, r, 1e-3, feet)
    m = plant.model

    def body(name: str) -> int:
        return mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)

    assert m.body_mass[body("trunk")] == r.trunk_mass_kg
    assert m.body_inertia[body("trunk")][2] == r.trunk_pitch_inertia_kg_m2
    assert [m.body_pos[body(f"{leg}_hip")][0] for leg in LEGS] == list(r.hip_x_m)
    assert all(m.body_mass[body(f"{leg}_shank")] == p.link_masses_kg[1] for leg in LEGS)
    assert m.npair == 4 and plant.belt_start_s == r.initial_phase_s
    total = sum(m.body_mass[b] for b in range(m.nbody)) - m.body_mass[body("belt")]
    assert total * p.gravity_m_s2 == pytest.approx(robot_weight_n(scenario), rel=1e-12)
    # the pads start START_CLEARANCE_M above the belt, the trunk level
    assert plant.body().pitch_rad == 0.0
    assert min(s.in_contact for s in plant.samples()) is False


@pytest.mark.parametrize("gait,least,most", [("trot", 2, 4), ("walk", 3, 3)])
def test_the_gaits_stand_on_what_they_should(gait: str, least: int, most: int) -> None:
    """The legs in their planned contact over two cycles: a trot stands on its diagonal pairs (2 legs, 4
    while the load is handed over), a walk on 3 (one swing after the other: a leg lifts off as the one
    before it touches down); a leg in swing carries no share of the weight."""
    scenario = load_robot_scenario(
        "quadruped_trot", settings=[f"robot.gait={gait}"] + (["robot.cycle_s=3.2"] if gait == "walk" else [])
    )
    level = BodyLevel.of(scenario, Schedule.from_params(scenario.leg.schedule))
    r = scenario.robot
    times = np.arange(r.initial_phase_s, r.initial_phase_s + 2 * r.cycle_s, 0.003)
    phases = np.array(
        [
            [phase_kernel(t + offset, r.initial_phase_s, r.swing_s, r.contact_s)[0] for offset, _ in level.starts]
            for t in times
        ]
    )
    counts = np.count_nonzero(phases == Phase.CONTACT, axis=1)
    weights = np.array([level.stance_weights(t) for t in times])
    assert np.all(weights[phases == Phase.SWING] == 0.0) and np.all(weights[phases == Phase.CONTACT] >= 0.0)
    assert min(counts) == least
    assert max(counts) == most
    if gait == "trot":  # the pairs: LF with RH, RF with LH
        w = level.stance_weights(r.initial_phase_s + 0.5 * r.cycle_s + 0.5 * r.swing_s)
        assert (w[0] > 0) == (w[3] > 0) and (w[1] > 0) == (w[2] > 0) and (w[0] > 0) != (w[1] > 0)
    assert GAIT_OFFSETS[gait][0] != GAIT_OFFSETS[gait][1]


@pytest.mark.parametrize("gait", ["trot", "walk"])
def test_each_leg_first_lifts_off_where_its_gait_offset_puts_it(gait: str) -> None:
    """GAIT_OFFSETS is how far into its cycle a leg is at the end of phase (a): its first lift-off is
    (1 - offset) mod 1 of a cycle later; the walk's order is LH, RF, RH, LF (a diagonal sequence)."""
    scenario = load_robot_scenario(
        "quadruped_trot", settings=[f"robot.gait={gait}"] + (["robot.cycle_s=3.2"] if gait == "walk" else [])
    )
    level = BodyLevel.of(scenario, Schedule.from_params(scenario.leg.schedule))
    r = scenario.robot
    tick = scenario.leg.schedule.tick_s
    times = r.initial_phase_s + tick * np.arange(int(round(r.cycle_s / tick)) + 1)
    for (offset, _), leg, fraction in zip(level.starts, LEGS, GAIT_OFFSETS[gait]):
        swing = [
            t for t in times if phase_kernel(t + offset, r.initial_phase_s, r.swing_s, r.contact_s)[0] == Phase.SWING
        ]
        assert swing[0] == pytest.approx(r.initial_phase_s + ((1.0 - fraction) % 1.0) * r.cycle_s, abs=tick), leg
    if gait == "walk":
        first = {
            leg: next(
                t for t in times if phase_kernel(t + o, r.initial_phase_s, r.swing_s, r.contact_s)[0] == Phase.SWING
            )
            for (o, _), leg in zip(level.starts, LEGS)
        }
        assert sorted(first, key=first.__getitem__) == ["lh", "rf", "rh", "lf"]


def test_the_allocation_carries_the_body_at_the_least_weighted_norm() -> None:
    """F = W A^T (A W A^T)^-1 b: sum F = the lift, sum x F = the moment, and F minimises sum F^2 / w."""
    scenario = load_robot_scenario("quadruped_trot")
    level = BodyLevel.of(scenario, Schedule.from_params(scenario.leg.schedule))
    r = scenario.robot

    class Body:
        height_m, pitch_rad, height_rate_m_s, pitch_rate_rad_s = r.trunk_height_m - 0.002, 0.01, 0.0, 0.0

    feet = np.array([0.02, -0.03, 0.01, 0.0])
    t = 0.5  # phase (a): all four legs stand, weight 1 each
    forces = level.allocate(t, Body(), feet)
    lift = robot_weight_n(scenario) + r.height_stiffness_n_per_m * 0.002
    moment = -r.pitch_stiffness_n_m_per_rad * 0.01
    x = (np.asarray(r.hip_x_m) + feet) * math.cos(0.01)
    assert forces.sum() == pytest.approx(lift, rel=1e-12)
    assert x @ forces == pytest.approx(moment, abs=1e-9)
    # any other split with the same sums has a larger norm: move along the null space of A
    null = np.linalg.svd(np.vstack([np.ones(4), x]))[2][2]
    assert all(np.sum((forces + e * null) ** 2) > np.sum(forces**2) for e in (-0.5, 0.5))


def test_quadruped_trot_holds_the_body_and_each_leg_tracks_its_force(trot_20s) -> None:  # type: ignore[no-untyped-def]
    """Issue 20: 20 s, trunk within +-1 cm of its height and +-2 deg of level after the first second,
    every leg's force_err_last < 0.5 N, and no leg slips more than the single leg does in stage12."""
    _, _, m = trot_20s
    assert m["body"]["height_max_abs_error_m"] < 0.01
    assert m["body"]["pitch_max_abs_deg"] < 2.0
    single = load_scenario("stage12")
    bench = scenario_metrics(simulate(scenario=single, duration_s=8.0).trace, single, duration_s=8.0, wall_s=1.0)
    for leg, values in m["legs"].items():
        assert values["force_err_last_N"] is not None and abs(values["force_err_last_N"]) < 0.5, leg
        assert values["slip_fraction"] <= bench["slip_fraction"], leg


def test_quadruped_stage12_converges_leg_by_leg() -> None:
    """Section 4.2 on each leg of the robot: theta_hat from 0.5 kg and zero inertia, the ground believed
    2 cm low; after 20 s each leg's y_e_hat is within 1 mm of the belt under its foot, in its hip's frame."""
    scenario = load_robot_scenario("quadruped_stage12")
    assert scenario.leg.coordinator.believed_ground_height_m == -0.50 and scenario.leg.controller.stage1_enabled
    result = simulate_quadruped(scenario, 20.0)
    m = quadruped_metrics(result, scenario, duration_s=20.0)
    for leg, values in m["legs"].items():
        assert abs(values["y_e_error_final_m"]) < 1e-3, leg
        assert abs(values["y_e_hat_final_m"] - (-0.50)) > 0.015, leg  # it moved the 2 cm, not a lucky start
    assert m["body"]["height_max_abs_error_m"] < 0.01


def test_quadruped_walk_holds_the_body() -> None:
    scenario = load_robot_scenario("quadruped_walk")
    m = quadruped_metrics(simulate_quadruped(scenario, 10.0), scenario, duration_s=10.0)
    assert m["body"]["height_max_abs_error_m"] < 0.01 and m["body"]["pitch_max_abs_deg"] < 2.0
    assert all(abs(v["force_err_last_N"]) < 0.5 for v in m["legs"].values())


@pytest.mark.parametrize(("duration_s", "settles"), [(0.5, False), (1.2, True)])
def test_the_body_metrics_cover_the_settled_part_and_a_shorter_run_has_none(duration_s: float, settles: bool) -> None:
    """The body's metrics are over t >= BODY_SETTLE_S: a run that ends before it has no settled part, so
    they are nan (as a leg's metric without its part is), not a crash; a longer one's are its trace's."""
    scenario = load_robot_scenario("quadruped_trot")
    result = simulate_quadruped(scenario, duration_s)
    body = quadruped_metrics(result, scenario, duration_s=duration_s)["body"]
    settled = result.body["t"] >= BODY_SETTLE_S - 1e-9
    assert bool(settled.any()) == settles
    if not settles:
        assert all(math.isnan(body[key]) for key in ("height_rms_m", "height_max_abs_error_m", "pitch_rms_deg"))
        assert math.isnan(body["pitch_max_abs_deg"])
    else:
        err = result.body["height"][settled] - scenario.robot.trunk_height_m
        assert body["height_max_abs_error_m"] == float(np.max(np.abs(err)))
        assert body["pitch_max_abs_deg"] == float(np.degrees(np.max(np.abs(result.body["pitch"][settled]))))


def _compiled_equals_blocks(scenario, duration_s: float):  # type: ignore[no-untyped-def]
    """Assert the compiled run's traces equal the blocks stepped, bit for bit; the blocks' result."""
    compiled, blocks = simulate_quadruped(scenario, duration_s), simulate_quadruped_blocks(scenario, duration_s)
    for leg in LEGS:
        for key in blocks.legs[leg]:
            assert np.array_equal(compiled.legs[leg][key], blocks.legs[leg][key]), (leg, key)
    for key in ("t", "height", "pitch", "forces", "force_sum", "carrying", "holding"):
        assert np.array_equal(compiled.body[key], blocks.body[key]), key
    return blocks


@pytest.mark.parametrize("name", ["quadruped_trot", "quadruped_stage12"])
def test_the_compiled_tick_equals_the_blocks_stepped(name: str) -> None:
    """The robot's run (one compiled call a tick for the four legs) against its blocks stepped one call at a
    time, as the nodes will step them: the same traces, bit for bit, over touchdowns and lift-offs."""
    scenario = load_robot_scenario(
        name, settings=["plant.encoder_noise_rad=0.0001"] if name == "quadruped_trot" else []
    )
    blocks = _compiled_equals_blocks(scenario, 2.5)
    assert np.any(blocks.legs["lf"]["contact"]) and np.any(blocks.legs["lf"]["phase"] == Phase.SWING)


def test_the_same_robot_scenario_twice_gives_identical_traces() -> None:
    scenario = load_robot_scenario("quadruped_trot")
    first, second = simulate_quadruped(scenario, 2.5), simulate_quadruped(scenario, 2.5)
    for leg in LEGS:
        assert all(np.array_equal(first.legs[leg][k], second.legs[leg][k]) for k in first.legs[leg])
    assert all(np.array_equal(first.body[k], second.body[k]) for k in first.body)
    assert np.any(first.legs["lf"]["contact"]) and np.any(first.body["forces"] == 0.0)  # stance and swing


@pytest.mark.parametrize(
    "setting,message",
    [
        ("robot.trunk_height_m=0.62", r"key 'trunk_height_m': value 0\.62 is not allowed; expected a height from"),
        ("robot.trunk_mass_kg=-3.0", r"key 'trunk_mass_kg': value -3\.0 is not allowed"),
        ("robot.gait=gallop", r"key 'gait': value 'gallop' is not allowed; expected one of 'trot', 'walk'"),
        ("robot.swing_s=2.5", r"key 'swing_s': value 2\.5 is not allowed; expected < cycle_s"),
        ("robot.hip_x_m=[0.25, 0.25, 0.1, 0.1]", r"key 'hip_x_m'.*hips in front of"),
        ("robot.tail_m=0.3", r"unknown key 'robot\.tail_m'"),
        ("robot.limp_force_n=-5", r"key 'limp_force_n': value -5 is not allowed; expected a number in \[0, 10000\]"),
        (
            "robot.limp_force_ratio=1.5",
            r"key 'limp_force_ratio': value 1\.5 is not allowed; expected a number in \[0, 1\]",
        ),
        ("robot.limp_detect_s=-0.01", r"key 'limp_detect_s': value -0\.01 is not allowed"),
        ("robot.limp_probe_s=0", r"key 'limp_probe_s': value 0 is not allowed; expected a number in \(0, 10\]"),
        ("robot.landing_s=0", r"key 'landing_s': value 0 is not allowed; expected a number in \(0, 10\]"),
        (
            "robot.catch_up_factor=0.5",
            r"key 'catch_up_factor': value 0\.5 is not allowed; expected a number in \[1, 10\]",
        ),
        ("faults=[{leg: lb, block: valve_loop, from_s: 5, for_s: 1}]", r"key 'leg': value 'lb' is not allowed"),
        (
            "faults=[{leg: lf, block: coordinator, from_s: 5, for_s: 1}]",
            r"key 'block': value 'coordinator' is not allowed; expected one of 'controller', 'valve_loop'",
        ),
        ("faults=[{block: valve_loop, from_s: 5, for_s: 1}]", r"missing key 'leg'"),
        ("faults=[{leg: lf, block: valve_loop, from_s: 5, for_s: 0}]", r"key 'for_s': value 0 is not allowed"),
        ("faults.0.for_s=2", r"the scenario has 0 faults; faults\.0 does not exist"),
        ("faults=3", r"expected faults=\[\{leg: lf, block: valve_loop"),
        ("robot.no_such_key=1", r"unknown key 'robot\.no_such_key'; allowed keys: catch_up_factor, cycle_s"),
        ("robot.trunk_mass_kg", r"expected block\.key=VALUE, e\.g\. robot\.trunk_mass_kg=4\.0"),
        # not YAML: read as text, as a leg block's setting is (a YAML error escaped here before)
        ("robot.gait=[trot", r"key 'gait': value '\[trot' is not allowed; expected one of 'trot', 'walk'"),
    ],
)
def test_a_bad_robot_config_is_refused_naming_the_key(setting: str, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        load_robot_scenario("quadruped_trot", settings=[setting])


@pytest.mark.parametrize("setting", ["robot.trunk_height_m=0.62", "robot.trunk_mass_kg=-3.0", "robot.gait=gallop"])
def test_sapleg_simulate_exits_2_with_one_line_naming_the_key(setting: str, tmp_path) -> None:  # type: ignore[no-untyped-def]
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "sap_leg.tools.cli",
            "simulate",
            "--scenario",
            "quadruped_trot",
            "--set",
            setting,
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 2
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and setting.split("=")[0].removeprefix("robot.") in lines[0]
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize("pitch", [0.0, 0.05, -0.3, 1.2])
def test_the_odometry_turns_the_nose_up_by_the_pitch_and_reads_back(pitch: float) -> None:
    """REP 103 (x forward, z up): the forward axis rotated by the quaternion points up by sin(pitch) for a
    nose-up pitch; the twist is the world's vertical speed in the trunk's frame; the body level reads it
    all back to the last bits or so."""
    from sap_leg.core.plant_quadruped import body_of_odometry, measured_body, odometry_of_body

    z, y, w, vx, vz, wy = odometry_of_body(0.55, pitch, 0.2, -0.7)
    assert z == 0.55 and y * y + w * w == pytest.approx(1.0, abs=1e-15)
    # x' = R(q) x for x = (1, 0, 0) and q = (0, y, 0, w): (1 - 2 y^2, 0, -2 w y)
    assert (1.0 - 2.0 * y * y, -2.0 * w * y) == pytest.approx((math.cos(pitch), math.sin(pitch)), abs=1e-15)
    # (0, 0, 0.2) m/s in the world, seen from a trunk pitched nose up: R^T v
    assert (vx, vz) == pytest.approx((0.2 * math.sin(pitch), 0.2 * math.cos(pitch)), abs=1e-15) and wy == 0.7
    back = body_of_odometry(z, y, w, vx, vz, wy)
    assert back == measured_body(0.55, pitch, 0.2, -0.7)
    assert back == pytest.approx((0.55, pitch, 0.2, -0.7), abs=1e-15)


# --- one leg's block stopped (faults: the robot's in-process counterpart of a SIGSTOP'd node) -------------

STALL = "faults=[{leg: %s, block: %s, from_s: 5.0, for_s: 0.05, kind: %s}]"
"""A stall the trot carries (the README's map: 0.05 s anywhere in the cycle keeps the body in its bounds)."""


@pytest.fixture(scope="module")
def trot_8s():  # type: ignore[no-untyped-def]
    scenario = load_robot_scenario("quadruped_trot")
    return simulate_quadruped(scenario, 8.0)


@pytest.mark.parametrize("leg,block,kind", [("lf", "valve_loop", "freeze"), ("rh", "controller", "restart")])
def test_a_stopped_block_puts_its_leg_and_no_other_in_the_safe_state(trot_8s, leg, block, kind) -> None:  # type: ignore[no-untyped-def]
    """The watchdogs' closed form, leg by leg: a valve loop stopped over ticks [F, A) leaves the plant with
    currents older than current_timeout_s (10 ticks) from F + 10: that leg's safe state is exactly [F + 10,
    A); a stopped controller's last command (its last control tick before F) goes stale for the valve loop
    after torque_command_timeout_s, to the restart. The other legs never leave their gait; nothing differs
    before F from the run without the fault; the leg comes back (force_err_last < 0.5 N) and the body stays
    in its bounds."""
    scenario = load_robot_scenario("quadruped_trot", settings=[STALL % (leg, block, kind)])
    result = simulate_quadruped(scenario, 8.0)
    safety, period = scenario.leg.safety, scenario.leg.schedule.control_period_ticks
    first, after = 5000, 5050
    safe = np.flatnonzero(result.legs[leg]["safe_state"])
    if block == "valve_loop":
        assert np.array_equal(safe, np.arange(first + round(safety.current_timeout_s / 1e-3), after))
    else:
        last = (first - 1) // period * period  # its last command before the stop
        stale = last + round(safety.torque_command_timeout_s / 1e-3) + 1  # strictly older than the timeout
        assert np.array_equal(safe, np.arange(stale, after + (-after) % period))  # to its first run after
    for other in set(LEGS) - {leg}:
        assert not np.any(result.legs[other]["safe_state"]), other
    for name in LEGS:
        for key in trot_8s.legs[name]:
            assert np.array_equal(result.legs[name][key][:first], trot_8s.legs[name][key][:first]), (name, key)
    assert not np.array_equal(result.legs[leg]["i"][first:], trot_8s.legs[leg]["i"][first:])
    m = quadruped_metrics(result, scenario, duration_s=8.0)
    assert m["legs"][leg]["safe_state_s"] == pytest.approx(safe.size * 1e-3)
    assert abs(m["legs"][leg]["force_err_last_N"]) < 0.5
    assert m["body"]["height_max_abs_error_m"] < 0.01 and m["body"]["pitch_max_abs_deg"] < 2.0


def test_the_compiled_tick_equals_the_blocks_stepped_with_faults() -> None:
    """Stops on two legs at once (a frozen valve loop, a restarted controller that starts again from
    theta_hat_0): the compiled tick and the blocks stepped give the same traces, bit for bit."""
    faults = (
        "faults=[{leg: lf, block: valve_loop, from_s: 1.2, for_s: 0.3},"
        " {leg: rh, block: controller, from_s: 1.5, for_s: 0.2, kind: restart}]"
    )
    scenario = load_robot_scenario("quadruped_stage12", settings=[faults])
    blocks = _compiled_equals_blocks(scenario, 2.5)
    assert np.any(blocks.legs["lf"]["safe_state"]) and np.any(blocks.legs["rh"]["safe_state"])
    theta0 = np.asarray(scenario.leg.controller.theta_hat_0)
    restarted = blocks.legs["rh"]["theta_hat"][1701]  # its first run after the restart, at 1.701 s
    assert np.array_equal(restarted, theta0) and not np.array_equal(blocks.legs["rh"]["theta_hat"][1499], theta0)


def test_a_leg_scenario_with_faults_is_refused_for_the_robot(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """A leg scenario's faults name no leg: the robot's are its own, each naming its leg."""
    path = tmp_path / "stalled.yaml"
    path.write_text("leg_scenario: stage12_valve_stall\n")
    with pytest.raises(ConfigError, match=r"stage12_valve_stall has faults; a robot's faults name their leg"):
        load_robot_scenario(str(path))


def test_the_stall_scenario_stops_its_leg_over_its_window() -> None:
    """config/robot/quadruped_trot_valve_stall.yaml: lf's valve loop, 1 s from 6.0 s; a --set moves it."""
    scenario = load_robot_scenario("quadruped_trot_valve_stall", settings=["faults.0.for_s=0.3"])
    (fault,) = scenario.faults
    assert (fault.leg, fault.block, fault.from_s, fault.for_s, fault.kind) == ("lf", "valve_loop", 6.0, 0.3, "freeze")
    assert [f.block for f in scenario.leg_scenario("lf").faults] == ["valve_loop"]
    assert scenario.leg_scenario("rf").faults == () and scenario.leg.faults == ()
