"""Gait and force references (section 4.1) against their closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sap_leg.core.config import Scenario
from sap_leg.core.gait import contact_force_reference, cycloid, phase_at, quintic
from sap_leg.core.signals import Phase


def test_cycloid_advances_one_step_and_rests_at_both_ends(stage12: Scenario) -> None:
    p = stage12.coordinator
    start, v0, _ = cycloid(p, -0.5, 0.0)
    end, v1, _ = cycloid(p, -0.5, p.swing_s)
    top, _, _ = cycloid(p, -0.5, 0.5 * p.swing_s)
    np.testing.assert_allclose(start, [p.swing_start_x_m, -0.5], atol=1e-15)
    np.testing.assert_allclose(end, [p.swing_start_x_m + p.step_length_m, -0.5], atol=1e-12)
    np.testing.assert_allclose(v0, 0.0, atol=1e-15)
    np.testing.assert_allclose(v1, 0.0, atol=1e-12)
    assert top[1] - (-0.5) == pytest.approx(2 * p.step_length_m / (2 * math.pi))


def test_cycloid_derivatives_match_finite_differences(stage12: Scenario) -> None:
    p, eps = stage12.coordinator, 1e-6
    for tau in (0.1, 0.37, 0.8):
        pos, vel, acc = cycloid(p, -0.5, tau)
        np.testing.assert_allclose(
            vel, (cycloid(p, -0.5, tau + eps)[0] - cycloid(p, -0.5, tau - eps)[0]) / (2 * eps), atol=1e-8
        )
        np.testing.assert_allclose(
            acc, (cycloid(p, -0.5, tau + eps)[1] - cycloid(p, -0.5, tau - eps)[1]) / (2 * eps), atol=1e-6
        )


def test_quintic_is_rest_to_rest() -> None:
    assert quintic(-0.42, -0.5, 2.0, 0.0) == (-0.42, 0.0, 0.0)
    pos, vel, acc = quintic(-0.42, -0.5, 2.0, 2.0)
    assert pos == pytest.approx(-0.5) and vel == pytest.approx(0.0, abs=1e-15) and acc == pytest.approx(0.0, abs=1e-14)
    assert quintic(-0.42, -0.5, 2.0, 1.0)[0] == pytest.approx(-0.46)


def test_force_profile_ends_and_humps(stage12: Scenario) -> None:
    """F_dy = F_dy0 at touchdown and lift-off; humps at sin^2(phi) = 1/3 of F_dy0 + C (cos phi - q cos 3 phi)."""
    p = stage12.coordinator
    f0, _, _ = contact_force_reference(p, 0.0)
    f1, _, _ = contact_force_reference(p, p.contact_s)
    assert f0[1] == pytest.approx(p.force_base_n, abs=1e-12)
    assert f1[1] == pytest.approx(p.force_base_n, abs=1e-12)
    assert f0[0] == 0.0
    assert f1[0] == pytest.approx(p.force_x_ratio_per_s * p.contact_s * p.force_base_n)
    phi = math.asin(math.sqrt(1 / 3))
    w = math.pi * p.force_f / p.force_beta
    hump, df, _ = contact_force_reference(p, 0.5 * p.contact_s + phi / w)
    assert hump[1] == pytest.approx(
        p.force_base_n + p.force_amplitude_n * (math.cos(phi) - p.force_q * math.cos(3 * phi))
    )
    assert df == pytest.approx(0.0, abs=1e-9)
    assert 39.0 < hump[1] < 40.5


def test_force_derivatives_match_finite_differences(stage12: Scenario) -> None:
    p, eps = stage12.coordinator, 1e-6
    for tau in (0.05, 0.3, 0.71):
        _, df, d2f = contact_force_reference(p, tau)
        up, dup, _ = contact_force_reference(p, tau + eps)
        down, ddown, _ = contact_force_reference(p, tau - eps)
        assert df == pytest.approx((up[1] - down[1]) / (2 * eps), rel=1e-6)
        assert d2f == pytest.approx((dup - ddown) / (2 * eps), rel=1e-5)


@pytest.mark.parametrize(
    ("t", "phase", "step", "start"),
    [
        (0.0, Phase.INITIAL, 0, 0.0),
        (1.999, Phase.INITIAL, 0, 0.0),
        (2.0, Phase.SWING, 0, 2.0),
        (2.999, Phase.SWING, 0, 2.0),
        (3.0, Phase.CONTACT, 0, 3.0),
        (4.0, Phase.SWING, 1, 4.0),
        (7.5, Phase.CONTACT, 2, 7.0),
    ],
)
def test_phase_timeline(stage12: Scenario, t: float, phase: int, step: int, start: float) -> None:
    gp = phase_at(stage12.coordinator, t)
    assert (gp.phase, gp.step_index) == (phase, step)
    assert gp.start_s == pytest.approx(start)


def test_phase_boundaries_on_the_tick_grid(stage12: Scenario) -> None:
    """Every tick k * 1 ms lands in the phase its exact time says, through float rounding."""
    p = stage12.coordinator
    for k in range(2000, 8001):
        gp = phase_at(p, k * 1e-3)
        cycle_ms = (k - 2000) % 2000
        assert gp.phase == (Phase.SWING if cycle_ms < 1000 else Phase.CONTACT), k
