"""The counter-based sensor noise: a pure function of (seed, tick), standard normal, independent."""

from __future__ import annotations

import numpy as np

from sap_leg.core.noise import standard_normals


def _draws(seed: int, ticks: int) -> np.ndarray:
    out = np.empty((ticks, 6))
    for tick in range(ticks):
        standard_normals(seed, tick, out[tick])
    return out


def test_the_draws_of_a_tick_depend_on_seed_and_tick_only() -> None:
    a, b = np.empty(6), np.empty(6)
    standard_normals(1, 123, a)
    standard_normals(1, 7, b)
    standard_normals(1, 123, b)
    np.testing.assert_array_equal(a, b)
    for seed, tick in ((2, 123), (1, 124), (0, 0)):
        standard_normals(seed, tick, b)
        assert not np.any(a == b)


def test_the_draws_are_standard_normal_and_uncorrelated() -> None:
    n = 40000
    z = _draws(1, n)
    se = 1.0 / np.sqrt(n)  # standard error of a mean (and ~ of a correlation) of n unit-variance draws
    np.testing.assert_allclose(z.mean(axis=0), 0.0, atol=5 * se)
    np.testing.assert_allclose(z.var(axis=0), 1.0, atol=5 * np.sqrt(2.0) * se)  # var of s^2 is 2 / n
    tails = np.mean(np.abs(z) > 2.0)  # P(|Z| > 2) = 0.0455
    assert abs(tails - 0.0455) < 5 * np.sqrt(0.0455 * 0.9545 / z.size)
    channels = np.corrcoef(z.T)[np.triu_indices(6, 1)]
    assert np.max(np.abs(channels)) < 5 * se
    lag1 = [np.corrcoef(z[:-1, j], z[1:, j])[0, 1] for j in range(6)]
    assert np.max(np.abs(lag1)) < 5 * se
    seeds = np.corrcoef(z[:, 0], _draws(2, n)[:, 0])[0, 1]
    assert abs(seeds) < 5 * se
