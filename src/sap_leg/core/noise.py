"""Counter-based sensor noise: the standard normal draws of a tick are a pure function of (seed, tick).

A sample's noise must be the same wherever and however often it is computed: the plant node asks for a
tick's sample more than once, and the compiled reference run (sap_leg.core.reference_run) must draw what
the plant node draws. A counter-based generator gives that without a generator object per tick (numpy's
``default_rng([seed, tick])`` costs ~20 us a tick and cannot run in numba): SplitMix64 (Steele, Lea,
Flood, "Fast splittable pseudorandom number generators", OOPSLA 2014) on the key (seed, tick), 53-bit
uniforms, and the Box-Muller transform.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["standard_normals"]

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)
_TWO_PI = 2.0 * math.pi
_INV_2_53 = 1.0 / 9007199254740992.0


@njit(cache=True)
def _mix(z: np.uint64) -> np.uint64:
    """SplitMix64's output function (a bijection of 64-bit words)."""
    z = (z ^ (z >> np.uint64(30))) * _MIX1
    z = (z ^ (z >> np.uint64(27))) * _MIX2
    return z ^ (z >> np.uint64(31))


@njit(cache=True)
def standard_normals(seed: int, tick: int, out: np.ndarray) -> None:
    """Fill ``out`` (float64, even length) with independent N(0, 1) draws of (seed, tick), seed and tick >= 0."""
    state = _mix(np.uint64(seed) * _GOLDEN + _mix(np.uint64(tick) + _GOLDEN))
    for j in range(0, out.shape[0], 2):
        state = state + _GOLDEN
        u1 = (np.float64(_mix(state) >> np.uint64(11)) + 0.5) * _INV_2_53  # in (0, 1): log is finite
        state = state + _GOLDEN
        u2 = np.float64(_mix(state) >> np.uint64(11)) * _INV_2_53
        radius = math.sqrt(-2.0 * math.log(u1))
        out[j] = radius * math.cos(_TWO_PI * u2)
        out[j + 1] = radius * math.sin(_TWO_PI * u2)
