"""Freshness of a realtime node's inputs, judged by when each last arrived (wall clock) and by its stamp.

An input is stale once its newest message is older than its timeout: by its arrival, or by its stamp
against the graph's time the node's samples tell (a command stamped 30 ms before the newest sample is
30 ms old even if it arrived just now, in a burst after a stall). An input that has not arrived yet
counts from the moment the watchdog was armed (the node's first complete set of inputs), so a node
starting up is not in error before its peers had a chance to speak. The node goes to its safe state
while any input is stale and leaves it as soon as every input is fresh again.
"""

from __future__ import annotations

from collections.abc import Mapping

from dataclasses import dataclass, field

from numba import njit

__all__ = ["Watchdog", "older_than"]


@njit(cache=True)
def older_than(age_s: float, limit_s: float) -> bool:
    """The one rule for "too old" (an input past its watchdog timeout, a gap in a block's runs): strictly
    more than ``limit_s`` (s), beyond a nanosecond of float rounding (ten 1 ms ticks are 10 ms, not stale)."""
    return age_s > limit_s + 1e-9


@dataclass
class Watchdog:
    """Timeouts (s) per input name; ``check`` gives the stale inputs at a time.

    Attributes:
        timeouts_s: input name -> largest age (s) of its newest message.
        armed_s: wall time (s) from which inputs not yet received count as old; None: not armed.
        stale: the inputs stale at the last check.
        trips: times the node went from all-fresh to some-stale.
        stale_checks: checks that found a stale input.
    """

    timeouts_s: dict[str, float]
    armed_s: float | None = None
    stale: dict[str, float] = field(default_factory=dict)
    trips: int = 0
    stale_checks: int = 0

    def check(
        self, now_s: float, arrivals_s: Mapping[str, float | None], stamp_ages_s: Mapping[str, float] | None = None
    ) -> dict[str, float]:
        """Stale inputs at ``now_s`` (name -> age in s) given each input's last arrival (None: never) and,
        where known, the age of its newest stamp against the graph's time (s).

        Arms the watchdog at the first call.
        """
        if self.armed_s is None:
            self.armed_s = now_s
        stale = {}
        for name, timeout in self.timeouts_s.items():
            arrived = arrivals_s.get(name)
            age = now_s - (self.armed_s if arrived is None else arrived)
            if stamp_ages_s is not None and name in stamp_ages_s:
                age = max(age, stamp_ages_s[name])
            if older_than(age, timeout):
                stale[name] = age
        if stale and not self.stale:
            self.trips += 1
        if stale:
            self.stale_checks += 1
        self.stale = stale
        return stale

    def describe(self) -> str:
        """One line for /diagnostics: which inputs are stale and how old they are."""
        return ", ".join(
            f"{name} {1e3 * age:.1f} ms old (limit {1e3 * self.timeouts_s[name]:.1f} ms)"
            for name, age in sorted(self.stale.items())
        )
