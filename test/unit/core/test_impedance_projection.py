"""Stage I with parameter projection (controller.projection_enabled, off by default): the update of law
(30) projected onto the configured box, entry by entry; what it does under 10x velocity noise."""

from __future__ import annotations

import numpy as np
import pytest

from sap_leg.core.config import ConfigError, load_scenario, with_settings
from sap_leg.core.impedance import (
    K_A,
    K_ADAPT,
    K_BR,
    K_GAMMA,
    K_GEOM,
    K_H,
    K_KR,
    K_MR,
    K_PROJECT,
    K_SIZE,
    K_TAU_MAX,
    K_THETA_MAX,
    K_THETA_MIN,
    Z_INTEGR,
    Z_THETA,
    controller_state,
    impedance_step,
)
from sap_leg.core.leg import geometry_from


def _step(
    theta: np.ndarray, s_integr: np.ndarray, qd: np.ndarray, project: bool, lo: np.ndarray, hi: np.ndarray
) -> np.ndarray:
    """theta_hat after one period from ``theta`` (stage I on, the projection ``project`` onto [lo, hi])."""
    c = np.zeros(K_SIZE)
    c[K_MR : K_MR + 2], c[K_BR : K_BR + 2], c[K_KR : K_KR + 2], c[K_A : K_A + 2] = 1.0, 30.0, 225.0, 15.0
    c[K_GAMMA : K_GAMMA + 4] = np.array([0.001, 2.0, 0.001, 2.0]) * 50
    c[K_THETA_MIN : K_THETA_MIN + 4], c[K_THETA_MAX : K_THETA_MAX + 4] = lo, hi
    c[K_H], c[K_ADAPT], c[K_PROJECT] = 0.003, 1.0, 1.0 if project else 0.0
    c[K_GEOM : K_GEOM + 5] = geometry_from((0.3, 0.3), (0.5, 0.5), 9.81)
    c[K_TAU_MAX : K_TAU_MAX + 2] = np.inf  # unsaturated: the update of (30) alone
    z = controller_state(theta)
    z[Z_INTEGR : Z_INTEGR + 2] = s_integr
    ref = np.zeros((4, 2))
    ref[0] = (-0.05, -0.45)
    impedance_step(np.array([-1.9, 1.3]), qd, np.zeros(2), np.zeros(2), ref, c, z)
    return z[Z_THETA : Z_THETA + 4].copy()


def test_the_projection_is_the_entrywise_clip_and_never_moves_away_from_a_theta_inside() -> None:
    """Gamma diagonal: the Gamma^-1-weighted projection onto a box is the clip, and for any theta* in the
    box |clip(t) - theta*| <= |t - theta*| entry by entry (the Lyapunov argument for (30) survives)."""
    rng = np.random.default_rng(5)
    lo, hi = np.array([0.0, 0.1, 0.0, 0.1]), np.array([0.03, 3.0, 0.03, 3.0])
    clipped_some = 0
    for _ in range(300):
        theta = rng.uniform(lo, hi)
        integr, qd = rng.normal(0, 2.0, 2), rng.normal(0, 5.0, 2)
        free = _step(theta, integr, qd, False, lo, hi)
        projected = _step(theta, integr, qd, True, lo, hi)
        assert np.array_equal(projected, np.minimum(np.maximum(free, lo), hi))
        star = rng.uniform(lo, hi)
        assert np.all(np.abs(projected - star) <= np.abs(free - star))
        clipped_some += int(not np.array_equal(projected, free))
    assert clipped_some > 30  # the draws reached the walls often enough to mean something


def test_inside_the_box_the_projected_law_is_the_papers_to_the_bit() -> None:
    lo, hi = np.zeros(4), np.full(4, 100.0)
    theta = np.array([0.005, 1.0, 0.004, 0.7])
    for qd in (np.array([0.1, -0.2]), np.array([1.0, 0.5])):
        assert np.array_equal(
            _step(theta, np.array([0.01, -0.02]), qd, True, lo, hi),
            _step(theta, np.array([0.01, -0.02]), qd, False, lo, hi),
        )


def test_projection_is_off_by_default() -> None:
    assert load_scenario("stage12").controller.projection_enabled is False


@pytest.fixture(scope="module")
def noisy_runs() -> dict[bool, dict]:
    """stage12 with 10x stage12_noise's velocity noise (0.5 rad/s), without and with projection."""
    from sap_leg.core.metrics import scenario_metrics
    from sap_leg.core.reference_run import simulate

    runs = {}
    for project in (False, True):
        scenario = with_settings(
            load_scenario("stage12"),
            ["plant.velocity_noise_rad_s=0.5", f"controller.projection_enabled={str(project).lower()}"],
        )
        result = simulate(scenario=scenario, duration_s=8.0)
        runs[project] = {
            "trace": result.trace,
            "metrics": scenario_metrics(result.trace, scenario, duration_s=8.0, wall_s=result.wall_s),
            "controller": scenario.controller,
        }
    return runs


def test_without_projection_the_noise_drives_a_mass_negative(noisy_runs: dict) -> None:
    """The known failure of (30) under 0.5 rad/s velocity noise: m1 below zero."""
    assert noisy_runs[False]["trace"]["theta_hat"][:, 1].min() < 0.0


def test_with_projection_every_estimate_stays_in_its_bounds_and_the_masses_positive(noisy_runs: dict) -> None:
    run = noisy_runs[True]
    theta, c = run["trace"]["theta_hat"], run["controller"]
    assert np.all(theta >= np.array(c.theta_min)) and np.all(theta <= np.array(c.theta_max))
    assert theta[:, 1].min() >= c.theta_min[1] > 0.0 and theta[:, 3].min() >= c.theta_min[3] > 0.0


def test_bounds_are_validated() -> None:
    base = load_scenario("stage12")
    with pytest.raises(ConfigError, match="theta_max.*each entry above theta_min"):
        with_settings(base, ["controller.theta_max=[0.03, 0.05, 0.03, 3.0]"])
    with pytest.raises(ConfigError, match="theta_hat_0.*inside"):
        with_settings(base, ["controller.projection_enabled=true", "controller.theta_hat_0=[0.0, 5.0, 0.0, 0.5]"])
