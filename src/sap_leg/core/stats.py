"""Loop statistics of a running block: achieved rate, period errors, late periods, latency percentiles.

Pure Python: the nodes feed it wall-clock times; the benchmark and /diagnostics read it.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np

__all__ = ["RECENT_SAMPLES", "LoopStats"]

RECENT_SAMPLES = 10_000
"""Samples kept for ``summary(recent=...)`` whatever the run's length (10 s of a 1 kHz loop)."""


@dataclass
class LoopStats:
    """Counters and samples of one loop with nominal period ``period_s`` (s)."""

    period_s: float
    max_samples: int = 200_000
    loops: int = 0
    overruns: int = 0
    stale_inputs: int = 0
    rejected_messages: int = 0
    _last_s: float | None = None
    _periods: list[float] = field(default_factory=list)
    _latencies: list[float] = field(default_factory=list)
    _recent_periods: deque[float] = field(default_factory=lambda: deque(maxlen=RECENT_SAMPLES))
    _recent_latencies: deque[float] = field(default_factory=lambda: deque(maxlen=RECENT_SAMPLES))
    _first_s: float | None = None

    def loop(self, now_s: float) -> None:
        """One iteration of the loop at wall time ``now_s`` (s)."""
        self.loops += 1
        if self._first_s is None:
            self._first_s = now_s
        if self._last_s is not None:
            self._recent_periods.append(now_s - self._last_s)
            if len(self._periods) < self.max_samples:
                self._periods.append(now_s - self._last_s)
        self._last_s = now_s

    def latency(self, seconds: float) -> None:
        """One measured latency (s)."""
        self._recent_latencies.append(seconds)
        if len(self._latencies) < self.max_samples:
            self._latencies.append(seconds)

    def rate_hz(self) -> float:
        """Mean achieved rate since the first loop (Hz); NaN before two loops."""
        if self._first_s is None or self._last_s is None or self.loops < 2 or self._last_s <= self._first_s:
            return float("nan")
        return (self.loops - 1) / (self._last_s - self._first_s)

    def summary(self, recent: int | None = None) -> dict[str, float | int]:
        """rate_hz, period error p50/p99 (s), late share (> 2x nominal), latency p50/p99 (s), counters.

        Args:
            recent: judge periods and latencies on the last ``recent`` samples only (at most
                RECENT_SAMPLES; the 1 Hz diagnostics: percentiles of a whole long run stall a 1 kHz
                loop for milliseconds).
        """
        periods = np.asarray(self._periods if recent is None else list(self._recent_periods)[-recent:])
        lat = np.asarray(self._latencies if recent is None else list(self._recent_latencies)[-recent:])
        err = np.abs(periods - self.period_s) if periods.size else periods
        return {
            "loops": self.loops,
            "rate_hz": self.rate_hz(),
            "period_err_p50_s": float(np.percentile(err, 50)) if err.size else float("nan"),
            "period_err_p99_s": float(np.percentile(err, 99)) if err.size else float("nan"),
            "late_fraction": float(np.mean(periods > 2.0 * self.period_s)) if periods.size else float("nan"),
            "latency_p50_s": float(np.percentile(lat, 50)) if lat.size else float("nan"),
            "latency_p99_s": float(np.percentile(lat, 99)) if lat.size else float("nan"),
            "overruns": self.overruns,
            "stale_inputs": self.stale_inputs,
            "rejected_messages": self.rejected_messages,
        }
