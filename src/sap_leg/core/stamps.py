"""Stamp checks of the inputs: a message is used only for a tick it can belong to.

Realtime: the plant's clock is the graph's, and a consumer knows it from the samples (:class:`SampleClock`).
A message stamped older than the newest sample by more than its input's watchdog timeout is rejected (a
replayed or re-sent one; a command computed from a sample that old). A plant that stalls and then
publishes its overdue ticks in a burst is not "old": its samples come in order, each the newest, and the
blocks run them in order. A message stamped more than one tick ahead of the plant's clock is rejected
too. That clock is the plant's grid on the monotonic clock all processes of this machine share: tick k
is never published before origin + k * tick_s, so the smallest ``arrival - k * tick_s`` seen (the least
delayed sample) bounds the origin. (Carrying the newest sample forward by wall time instead locked a
valve loop out for good: samples lost in a catch-up burst, faster than the wall clock, made every later
one look ahead.) Every sample of the plant (the publisher filter vouches for its writer) updates the
clock before it is judged, so a sample is judged by age only: a first sample that came late must not
fix the origin late and lock every later one out as "ahead" (it did, 111 ms, for a controller restarted
into a running graph). The plant knows its tick exactly and judges valve_currents against it.

Lockstep: no wall clock, every tick is answered once: a message for a tick the block has already
processed, or a second one for a tick it holds one for, is rejected (sap_leg.core.block_runner).
"""

from __future__ import annotations

from dataclasses import dataclass

from sap_leg.core.watchdog import older_than

__all__ = ["AHEAD_TICKS", "SampleClock", "realtime_stamp_problem"]

AHEAD_TICKS = 1
"""How far (ticks) a stamp may be ahead of the graph's time: a message of the next tick can come before
that tick's sample."""


def realtime_stamp_problem(
    tick: int, graph_tick: float, ahead_limit_tick: float, tick_s: float, timeout_s: float | None
) -> str | None:
    """Why a message stamped ``tick`` must not be used at graph time ``graph_tick`` (ticks): stamped more
    than :data:`AHEAD_TICKS` after ``ahead_limit_tick``, or older than ``timeout_s`` (None: no age limit).
    None when it may."""
    ahead = tick - ahead_limit_tick
    if ahead > AHEAD_TICKS:
        return f"stamped {ahead:.1f} ticks ahead of the graph's time"
    age_s = (graph_tick - tick) * tick_s
    if timeout_s is not None and older_than(age_s, timeout_s):
        return f"stamped {age_s * 1e3:.1f} ms before the graph's time (its timeout: {timeout_s * 1e3:g} ms)"
    return None


@dataclass
class SampleClock:
    """A consumer's view of the graph's time: the newest sample's tick, and the plant's grid origin on the
    monotonic clock as the least delayed sample bounds it (s)."""

    tick_s: float
    newest_tick: int | None = None
    origin_s: float = float("inf")

    def note(self, tick: int, arrival_s: float) -> None:
        """An accepted sample of ``tick`` arrived at ``arrival_s``."""
        if self.newest_tick is None or tick > self.newest_tick:
            self.newest_tick = tick
        self.origin_s = min(self.origin_s, arrival_s - tick * self.tick_s)

    def problem(self, tick: int, arrival_s: float, timeout_s: float | None) -> str | None:
        """:func:`realtime_stamp_problem` of a message of ``tick`` that arrived at ``arrival_s`` (None
        before the first sample: nothing to judge by)."""
        if self.newest_tick is None:
            return None
        return realtime_stamp_problem(
            tick, self.newest_tick, (arrival_s - self.origin_s) / self.tick_s, self.tick_s, timeout_s
        )
