"""LoopStats: the whole-run summary and the last-period one of /diagnostics."""

from __future__ import annotations

import numpy as np
import pytest

from sap_leg.core.stats import LoopStats


def test_recent_summary_uses_only_the_last_samples_even_past_the_whole_run_cap() -> None:
    stats = LoopStats(period_s=0.001, max_samples=100)
    t = 0.0
    for k in range(1000):
        t += 0.001 if k < 900 else 0.004  # the last 100 periods are 4 ms: 3 ms late each
        stats.loop(t)
    recent = stats.summary(recent=100)
    assert recent["period_err_p50_s"] == pytest.approx(0.003) and recent["late_fraction"] == 1.0
    whole = stats.summary()  # capped at the first 100 periods, all on time
    assert whole["period_err_p50_s"] == pytest.approx(0.0, abs=1e-12) and whole["late_fraction"] == 0.0
    assert whole["loops"] == 1000 and whole["rate_hz"] == pytest.approx(999 / (0.9 - 0.001 + 0.4), rel=1e-9)
    np.testing.assert_allclose(stats.summary(recent=10)["period_err_p99_s"], 0.003)
