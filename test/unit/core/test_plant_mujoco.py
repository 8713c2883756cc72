"""The MuJoCo plant against closed forms and against the numba plant: the model holds the config's
values, it starts at rest in the numba plant's equilibrium, its contact is the spring K_e with friction
creep F_t / B_fric, and the paper's four scenarios agree on both backends within issue 20's tolerances."""

from __future__ import annotations

import copy
import dataclasses
import math

import mujoco
import numpy as np
import pytest

from sap_leg.core.config import ConfigError, Scenario, with_settings
from sap_leg.core.plant import Plant, make_plant
from sap_leg.core.plant_mujoco import BELT, MujocoPlant, actuator_apply, actuator_substep
from sap_leg.core.reference_run import simulate
from sap_leg.tools.outputs.crosscheck import PAPER_SCENARIOS, TOLERANCES, crosscheck, touchdowns


@pytest.fixture(scope="module")
def mujoco_params(stage12: Scenario) -> object:
    return dataclasses.replace(stage12.plant, backend="mujoco")


def test_the_model_holds_the_config_values(mujoco_params: object) -> None:
    plant = MujocoPlant(mujoco_params, 1e-3)  # type: ignore[arg-type]
    m, p = plant.model, plant.params
    by_name = {mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b): b for b in range(m.nbody)}
    assert m.body_mass[by_name["thigh"]] == p.link_masses_kg[0] and m.body_mass[by_name["shank"]] == p.link_masses_kg[1]
    assert m.body_mass[by_name["pad"]] == p.pad_mass_kg
    assert m.body_inertia[by_name["thigh"]][2] == p.link_inertias_kg_m2[0]
    assert m.body_ipos[by_name["shank"]][0] == pytest.approx(p.com_fraction[1] * p.link_lengths_m[1], rel=1e-15)
    assert m.body_pos[by_name["pad"]][0] == p.link_lengths_m[1]
    assert list(m.jnt_stiffness[[2, 3]]) == [p.sensor_stiffness_n_per_m] * 2
    assert list(m.dof_damping[[2, 3]]) == [p.sensor_damping_n_s_per_m] * 2
    assert m.opt.timestep == pytest.approx(1e-3 / p.integration_substeps, rel=1e-15)
    assert m.opt.gravity[1] == -p.gravity_m_s2 and m.pair_friction[0][0] == p.friction_coefficient


def test_make_plant_picks_the_backend(stage12: Scenario, mujoco_params: object) -> None:
    assert isinstance(make_plant(stage12.plant, 1e-3), Plant)
    assert isinstance(make_plant(mujoco_params, 1e-3), MujocoPlant)  # type: ignore[arg-type]


def test_it_starts_in_the_numba_plants_equilibrium(stage12: Scenario, mujoco_params: object) -> None:
    """Same posture, same holding torques and the pad's weight on the sensor; held by the currents
    i = B tau / G for 0.2 s, it does not move (both are at rest in static equilibrium)."""
    numba, plant = Plant(stage12.plant, 1e-3).sample(), MujocoPlant(mujoco_params, 1e-3)  # type: ignore[arg-type]
    first = plant.sample()
    assert np.allclose(first.q_rad, numba.q_rad, atol=1e-15)
    assert np.allclose(first.tau_n_m, numba.tau_n_m, rtol=1e-9)
    assert np.allclose(first.wrench_raw_n, numba.wrench_raw_n, atol=1e-9)  # (0, -M_f g)
    p = stage12.plant
    hold = np.asarray(p.actuator_B_per_s) * first.tau_n_m / np.asarray(p.actuator_G_n_m_per_a_s)
    for _ in range(200):
        sample = plant.step(hold)
    assert np.max(np.abs(sample.q_rad - first.q_rad)) < 1e-9
    assert not sample.in_contact


def _pressed(params: object, current_step_a: float) -> MujocoPlant:
    """The leg held with its pad pushed onto the belt by an extra knee/hip current, settled for 1.5 s."""
    plant = MujocoPlant(params, 1e-3)  # type: ignore[arg-type]
    p = plant.params
    hold = np.asarray(p.actuator_B_per_s) * plant.sample().tau_n_m / np.asarray(p.actuator_G_n_m_per_a_s)
    push = hold + np.array([current_step_a, -current_step_a])
    for _ in range(1500):
        plant.step(push)
    return plant


def test_the_contact_is_the_spring_k_e_and_friction_creeps_at_f_t_over_b(mujoco_params: object) -> None:
    """Settled on a belt at rest: F_n = K_e (y_e - y_pad) (the pad at rest vertically, so no damper term)
    and the pad creeps over the belt at F_t / B_fric (MuJoCo's friction below the cone is viscous; the
    belt at rest, so the creep is steady: on a moving belt the leg is dragged and the pad accelerates)."""
    plant = _pressed(dataclasses.replace(mujoco_params, belt_speed_m_s=0.0), 0.004)  # type: ignore[type-var]
    d, p = plant.data, plant.params
    sample = plant.sample()
    assert sample.in_contact and not sample.slipping
    force = np.zeros(6)
    mujoco.mj_contactForce(plant.model, d, 0, force)
    frame = d.contact[0].frame.reshape(3, 3)
    world = -force[:3] @ frame  # on the pad (MuJoCo gives the force on geom 2, the belt), platform frame
    mujoco.mj_kinematics(plant.model, d)
    pad_y = d.xpos[3][1]
    assert world[1] > 10.0  # pressed, not grazing
    assert world[1] == pytest.approx(p.ground_stiffness_n_per_m * (p.ground_height_m - pad_y), rel=2e-3)
    jac = np.zeros((3, plant.model.nv))
    mujoco.mj_jac(plant.model, d, jac, None, d.contact[0].pos, 3)  # the pad's contact point (it turns with the shank)
    slide = (jac @ d.qvel)[0] - d.qvel[BELT]  # its x speed over the belt's
    assert world[0] == pytest.approx(-p.mujoco_friction_damping_n_s_per_m * slide, rel=1e-3)
    assert abs(world[0]) < p.friction_coefficient * world[1]


def test_a_stiffness_step_changes_the_contact_at_its_time(mujoco_params: object) -> None:
    params = dataclasses.replace(
        mujoco_params,
        ground_stiffness_step_s=0.002,
        ground_stiffness_after_step_n_per_m=5.0e4,  # type: ignore[type-var]
    )
    plant = MujocoPlant(params, 1e-3)
    before = float(plant.model.pair_solref[0][0])
    plant.step(np.zeros(2))
    plant.step(np.zeros(2))
    assert plant.model.pair_solref[0][0] == before
    plant.step(np.zeros(2))  # the tick that starts at the step time integrates with the new value
    assert plant.model.pair_solref[0][0] == pytest.approx(before * 5.0e4 / 2.0e5, rel=1e-15)
    plant.reset()
    assert plant.model.pair_solref[0][0] == before


def test_noise_is_the_numba_plants_stream(stage12: Scenario) -> None:
    noisy = dataclasses.replace(stage12.plant, encoder_noise_rad=1e-3, velocity_noise_rad_s=0.01, force_noise_n=0.5)
    on_numba = Plant(noisy, 1e-3).sample()
    on_mujoco = MujocoPlant(dataclasses.replace(noisy, backend="mujoco"), 1e-3).sample()
    assert np.allclose(on_mujoco.q_rad, on_numba.q_rad, atol=1e-15)
    assert np.allclose(on_mujoco.wrench_raw_n, on_numba.wrench_raw_n, atol=1e-9)


def test_the_same_scenario_twice_gives_identical_traces(stage12: Scenario) -> None:
    scenario = with_settings(stage12, ["plant.backend=mujoco"])
    first, second = (simulate(scenario=scenario, duration_s=2.5).trace for _ in range(2))
    assert all(np.array_equal(first[k], second[k]) for k in first)
    assert np.any(first["contact"])  # the run reached the belt: the contact is in what is compared


def test_non_finite_currents_are_refused(mujoco_params: object) -> None:
    plant = MujocoPlant(mujoco_params, 1e-3)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="finite"):
        plant.step(np.array([math.nan, 0.0]))


def test_an_unstable_friction_damper_is_refused_naming_the_key(stage12: Scenario) -> None:
    """2 m_t / dt with m_t = M_f (d impratio + 1 - d) / (1 - d) = 0.25 x 10.99 / 0.99 kg and dt = 0.1 ms:
    55,505 N s/m (a run at 8e4 diverges into slip, one at 4e4 does not)."""
    m_t = 0.25 * (0.01 * 1000.0 + 1.0 - 0.01) / (1.0 - 0.01)
    assert 2.0 * m_t / 1e-4 == pytest.approx(55505.05, rel=1e-6)
    with pytest.raises(ConfigError, match=r"plant\.mujoco_friction_damping_n_s_per_m.*2 m_t / dt = 55505"):
        with_settings(stage12, ["plant.backend=mujoco", "plant.mujoco_friction_damping_n_s_per_m=60000.0"])
    with_settings(stage12, ["plant.backend=mujoco", "plant.mujoco_friction_damping_n_s_per_m=50000.0"])
    with_settings(stage12, ["plant.mujoco_friction_damping_n_s_per_m=60000.0"])  # numba ignores it


def test_an_unknown_backend_is_refused(stage12: Scenario) -> None:
    with pytest.raises(
        ConfigError, match=r"\(plant\): key 'backend': value 'bullet' is not allowed; expected one of 'numba', 'mujoco'"
    ):
        with_settings(stage12, ["plant.backend=bullet"])


def test_touchdowns_skip_bounces_and_blips() -> None:
    t = np.arange(0.0, 1.0, 1e-3)
    contact = np.zeros(t.size, dtype=bool)
    contact[100:102] = True  # a 2 ms blip after 100 ms of air: not a touchdown
    contact[300:400] = True  # a touchdown
    contact[420:500] = True  # a bounce 20 ms after it left: not a new one
    contact[700:800] = True
    assert list(touchdowns({"t": t, "contact": contact}, after_s=0.0)) == [t[300], t[700]]
    assert list(touchdowns({"t": t, "contact": contact}, after_s=0.5)) == [t[700]]


def test_the_paper_scenarios_agree_on_both_backends() -> None:
    """Issue 20's cross-check: every row within its tolerance (the README's table)."""
    rows = crosscheck(PAPER_SCENARIOS, 8.0)
    assert {(r.scenario, r.metric) for r in rows} == {(s, m) for s in PAPER_SCENARIOS for m in TOLERANCES}
    outside = [(r.scenario, r.metric, r.numba, r.mujoco, r.tolerance) for r in rows if not r.agrees]
    assert outside == []
    stage12 = {r.metric: r for r in rows if r.scenario == "stage12"}
    assert stage12["touchdown_max_dt_s"].numba >= 3  # touchdowns were compared, not an empty set


def test_a_ticks_first_step_reusing_its_forward_is_mj_step(mujoco_params: object) -> None:
    """Each tick's state is forwarded once (for the sample's contacts); its first MuJoCo step then only
    integrates. Against the same plant stepped with mj_step every time, pressed onto the moving belt for
    0.6 s: the same state, bit for bit."""
    plant = MujocoPlant(mujoco_params, 1e-3)  # type: ignore[arg-type]
    twin = copy.deepcopy(plant)
    p = plant.params
    push = np.asarray(p.actuator_B_per_s) * plant.sample().tau_n_m / np.asarray(p.actuator_G_n_m_per_a_s)
    push = push + np.array([0.004, -0.004])
    m, d = twin.model, twin.data
    for _ in range(600):
        plant.step(push)
        drive = twin._g * push
        for _ in range(twin.substeps):
            actuator_apply(twin.tau, d.qfrc_applied, d.qvel, twin._actuated, twin._held_qd)
            mujoco.mj_step(m, d)
            actuator_substep(twin.tau, twin._held_qd, drive, twin._decay, twin._gain, twin._e)
            d.qvel[BELT] = p.belt_speed_m_s
    assert plant.sample().in_contact
    assert np.array_equal(plant.data.qpos, d.qpos) and np.array_equal(plant.data.qvel, d.qvel)
    assert np.array_equal(plant.tau, twin.tau)
