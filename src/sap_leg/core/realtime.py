"""The realtime verdict: did a realtime run get the timing it asked for?

A realtime run on a machine that cannot keep up goes wrong without a fault: its watchdogs trip, the leg
goes limp and the metrics are no longer the hardware's. Every realtime run therefore judges itself, from
what its nodes count (or, offline, from what its recording shows) over the ticks between its start-up
and its shut-down (sap_leg.core.config.RealtimeParams: the bounds):

- the plant: ticks integrated with zero current (the valve loop's safe zeros, or currents older than
  their timeout: the leg limp), the 99th percentile of sample published -> its currents back, and the
  99th percentile of a sample's publication after its tick's wall-clock deadline;
- each consumer (valve loop, controller, coordinator): its own ticks without its normal output in time: its
  safe state's output, an answer later than its consumers' watchdog timeout after its tick's deadline (the
  plant no longer takes such currents), or none at all (a sample lost or skipped).

:class:`TimingCounter` counts a live node's figures (a whole run and each /diagnostics period);
:func:`consumer_timing` and :func:`plant_timing` compute the same figures from a recording's stamps and
receive times; :func:`judge` turns any of them into one :class:`Verdict` with its reasons. No ROS here.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from sap_leg.core.config import RealtimeParams

__all__ = [
    "PLANT",
    "NodeTiming",
    "TimingCounter",
    "Verdict",
    "consumer_timing",
    "judge",
    "judged_ticks",
    "limp_ticks",
    "not_judged",
    "output_timeouts",
    "plant_timing",
]

PLANT = "plant"
"""The node whose figures are the plant's (ticks integrated, limp ticks, latency, lateness)."""
MAX_SAMPLES = 200_000
"""Latency and lateness samples kept for a run's percentiles (200 s at 1 kHz; a longer run keeps its first)."""


@dataclass
class NodeTiming:
    """One node's timing over a judged span of ticks.

    Attributes:
        node: the node's name in the wiring table (``plant``, ``valve_loop``, ``lf/controller``...).
        ticks: its ticks in the span: the plant's integrated; a consumer's samples it was due to answer
            (every tick, or every control period's).
        answered: a consumer's ticks it published an output for (the first output of each counts).
        safe: of those, the ones its safe state answered (zero currents, zero torque).
        late: of those, the ones answered later than its output's watchdog timeout after the tick's
            deadline on the plant's grid (its consumers no longer take such an answer: the plant, currents
            that old; the valve loop, a torque command that old).
        limp: the plant's ticks integrated with zero current.
        latency_p99_s: the plant's 99th percentile of sample published -> its currents back (s).
        lateness_p99_s: the plant's 99th percentile of a sample's publication after its deadline (s).
    """

    node: str
    ticks: int = 0
    answered: int = 0
    safe: int = 0
    late: int = 0
    limp: int = 0
    latency_p99_s: float = math.nan
    lateness_p99_s: float = math.nan

    @property
    def missed(self) -> int:
        """A consumer's ticks without its normal output in time (unanswered, safe or late)."""
        return self.ticks - self.answered + self.safe + self.late

    def problems(self, bounds: RealtimeParams) -> list[str]:
        """Each bound this node broke, as one phrase naming the node, the figure and the bound."""
        out = []
        if self.node.rpartition("/")[2] == PLANT:
            if self.limp > bounds.limp_ticks_max:
                out.append(
                    f"{self.node}: {self.limp} ticks integrated with zero current of {self.ticks} "
                    f"(bound {bounds.limp_ticks_max})"
                )
            if self.latency_p99_s > bounds.latency_p99_max_s:
                out.append(
                    f"{self.node}: sample->current p99 {1e3 * self.latency_p99_s:.1f} ms "
                    f"(bound {1e3 * bounds.latency_p99_max_s:g} ms)"
                )
            if self.lateness_p99_s > bounds.lateness_p99_max_s:
                out.append(
                    f"{self.node}: samples published late, p99 {1e3 * self.lateness_p99_s:.1f} ms after their "
                    f"deadline (bound {1e3 * bounds.lateness_p99_max_s:g} ms)"
                )
        elif self.ticks and self.missed > bounds.missed_share_max * self.ticks:
            out.append(
                f"{self.node}: {self.missed} of {self.ticks} ticks ({100 * self.missed / self.ticks:.1f}%) without "
                f"its normal output in time: {self.late} late, {self.safe} in its safe state, "
                f"{self.ticks - self.answered} unanswered (bound {100 * bounds.missed_share_max:g}%)"
            )
        return out

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready: NaN as None."""
        return {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in asdict(self).items()}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> NodeTiming:
        """The inverse of :meth:`as_dict` (keys it does not know are ignored)."""
        known = {f for f in cls.__dataclass_fields__}
        values: dict[str, Any] = {
            k: (math.nan if v is None and k.endswith("_s") else v) for k, v in data.items() if k in known
        }
        return cls(**values)


@dataclass(frozen=True)
class Verdict:
    """The judgement of one run (or one /diagnostics period).

    Attributes:
        held: True when every bound held, False when one broke, None for a run that is not judged (lockstep).
        reasons: each broken bound (node, figure, bound), or why the run is not judged.
        nodes: the figures judged.
    """

    held: bool | None
    reasons: tuple[str, ...]
    nodes: tuple[NodeTiming, ...] = ()

    def lines(self) -> list[str]:
        """The verdict as a user reads it: ``realtime_held: true|false`` and one line per reason."""
        if self.held is None:
            return [f"realtime_held: n/a ({'; '.join(self.reasons)})"]
        head = f"realtime_held: {'true' if self.held else 'false'}"
        if self.held:
            return [head + " (every bound of config/realtime.yaml held)"]
        return [head, *(f"  {reason}" for reason in self.reasons)]

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready (summary.json, metrics.json)."""
        return {
            "realtime_held": self.held,
            "reasons": list(self.reasons),
            "timing": {n.node: n.as_dict() for n in self.nodes},
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Verdict:
        """The inverse of :meth:`as_dict`."""
        nodes = tuple(NodeTiming.from_dict({**v, "node": k}) for k, v in dict(data.get("timing", {})).items())
        return cls(data["realtime_held"], tuple(data.get("reasons", ())), nodes)


def judge(timings: Iterable[NodeTiming], bounds: RealtimeParams, *, missing: Sequence[str] = ()) -> Verdict:
    """The verdict of a realtime run from its nodes' figures; ``missing``: nodes whose figures are not there
    (a node that died: its timing is unknown, and the run cannot be judged held)."""
    nodes = tuple(timings)
    reasons = [f"{node}: no figures (it did not finish the run)" for node in missing]
    for node in nodes:
        reasons.extend(node.problems(bounds))
    return Verdict(not reasons, tuple(reasons), nodes)


def not_judged(why: str) -> Verdict:
    """The verdict of a run that is not judged (lockstep: graph time waits for every input)."""
    return Verdict(None, (why,))


def output_timeouts(graph: Any, safety: Any) -> dict[str, float]:
    """Block (``valve_loop``, ``controller``, ``coordinator``) -> the watchdog timeout (s) of the consumers of
    its output (sap_leg.core.wiring ``graph``, the run's ``safety`` block): an answer later than that
    after its sample is one they no longer take."""
    return {
        graph.kind(t.publisher): float(getattr(safety, t.watchdog))
        for t in graph.topics
        if t.watchdog is not None and graph.kind(t.publisher) != PLANT
    }


def judged_ticks(bounds: RealtimeParams, tick_s: float, total_ticks: int | None) -> tuple[int, int | None]:
    """The judged span of ticks [first, end) of a run of ``total_ticks`` (None: until stopped, no end)."""
    first = int(math.ceil(bounds.startup_s / tick_s - 1e-9))
    if total_ticks is None:
        return first, None
    return first, max(first, total_ticks - int(round(bounds.end_margin_s / tick_s)))


def _p99(samples: Sequence[float] | np.ndarray) -> float:
    return float(np.percentile(np.asarray(samples, dtype=np.float64), 99)) if len(samples) else math.nan


def _own_ticks(first: int, last: int, period_ticks: int) -> int:
    """How many ticks of a block with ``period_ticks`` lie in [first, last] (0 when last < first)."""
    if last < first:
        return 0
    return last // period_ticks - (first - 1) // period_ticks if first > 0 else last // period_ticks + 1


@dataclass
class _Span:
    answered: int = 0
    safe: int = 0
    late: int = 0
    ticks: int = 0
    limp: int = 0
    latency: list[float] = field(default_factory=list)
    lateness: list[float] = field(default_factory=list)


class TimingCounter:
    """A live node's figures, counted as its ticks happen (in ascending tick order), over the whole run and
    over the current /diagnostics period.

    Args:
        node: the node's name in the wiring table.
        period_ticks: 1 (plant, valve loop) or the control period (controller, coordinator).
        bounds: the run's realtime bounds (the judged span).
        tick_s: the plant's tick (s).
        total_ticks: the run's length in ticks (None: until stopped).
        settle_ticks: a consumer's ticks a sample's answer may still take (its output's timeout): a period
            judges the ticks up to that many before the newest sample seen, with their answers, so that an
            answer on its way is not counted missing.
    """

    def __init__(
        self,
        node: str,
        period_ticks: int,
        bounds: RealtimeParams,
        tick_s: float,
        total_ticks: int | None,
        settle_ticks: int = 0,
    ) -> None:
        self.node = node
        self.period_ticks = period_ticks
        self.bounds = bounds
        self.settle_ticks = settle_ticks
        self.first, self.end = judged_ticks(bounds, tick_s, total_ticks)
        self._run = _Span()
        self._period = _Span()
        self._last_output = -1
        self._newest = -1
        self._period_from = self.first
        self._unjudged: deque[tuple[int, bool, bool]] = deque()
        """A consumer's outputs (tick, safe, late) not yet in a period's judged ticks."""

    def judged(self, tick: int) -> bool:
        """Is ``tick`` in the judged span?"""
        return tick >= self.first and (self.end is None or tick < self.end)

    # --- a consumer ------------------------------------------------------------------------------
    def seen(self, tick: int) -> None:
        """A sample of ``tick`` came (it extends the ticks the consumer was due to answer)."""
        self._newest = max(self._newest, tick)

    def output(self, tick: int, *, safe: bool, late: bool = False) -> None:
        """The consumer published its output for ``tick``: its safe state's (``safe``), or its normal one,
        ``late`` when it went out after its watchdog timeout; only a tick's first output counts."""
        if tick <= self._last_output or tick > self._newest or not self.judged(tick):
            return  # a tick answered already, not judged, or whose sample never came (a safe output ahead)
        self._last_output = tick
        self._run.answered += 1
        self._run.safe += int(safe)
        self._run.late += int(late and not safe)
        self._unjudged.append((tick, safe, late and not safe))

    def _last_due(self, settle_ticks: int) -> int:
        last = self._newest - settle_ticks
        return last if self.end is None else min(last, self.end - 1)

    # --- the plant -------------------------------------------------------------------------------
    def integrated(self, tick: int, *, limp: bool) -> None:
        """The plant integrated ``tick`` (``limp``: with zero current)."""
        if not self.judged(tick):
            return
        for span in (self._run, self._period):
            span.ticks += 1
            span.limp += int(limp)

    def latency(self, tick: int, seconds: float) -> None:
        """Sample ``tick`` published -> its currents back (s)."""
        self._sample("latency", tick, seconds)

    def lateness(self, tick: int, seconds: float) -> None:
        """Sample ``tick`` published ``seconds`` after its deadline."""
        self._sample("lateness", tick, seconds)

    def _sample(self, kind: str, tick: int, seconds: float) -> None:
        if not self.judged(tick):
            return
        for span in (self._run, self._period):
            samples = getattr(span, kind)
            if len(samples) < MAX_SAMPLES:
                samples.append(seconds)

    # --- figures ---------------------------------------------------------------------------------
    def _plant_timing(self, span: _Span, percentiles: bool = True) -> NodeTiming:
        return NodeTiming(
            self.node,
            ticks=span.ticks,
            limp=span.limp,
            latency_p99_s=_p99(span.latency) if percentiles else math.nan,
            lateness_p99_s=_p99(span.lateness) if percentiles else math.nan,
        )

    def _is_plant(self) -> bool:
        return self.node.rpartition("/")[2] == PLANT

    def total(self, *, percentiles: bool = True) -> NodeTiming:
        """The figures of the run so far (``percentiles``: False leaves the plant's out, NaN: a long run's
        would hold the interpreter for milliseconds beside a 1 kHz loop)."""
        if self._is_plant():
            return self._plant_timing(self._run, percentiles)
        ticks = _own_ticks(self.first, self._last_due(0), self.period_ticks)
        run = self._run
        return NodeTiming(self.node, ticks=ticks, answered=run.answered, safe=run.safe, late=run.late)

    def period(self) -> NodeTiming:
        """The figures since the last call (a /diagnostics period), and a new period from here: the plant's
        ticks integrated in it; a consumer's ticks from the last period's on, up to ``settle_ticks`` before
        the newest sample, with the answers of those ticks."""
        if self._is_plant():
            timing = self._plant_timing(self._period)
            self._period = _Span()
            return timing
        last = self._last_due(self.settle_ticks)
        span = _Span(ticks=_own_ticks(self._period_from, last, self.period_ticks))
        while self._unjudged and self._unjudged[0][0] <= last:
            tick, safe, late = self._unjudged.popleft()
            if tick >= self._period_from:  # an answer for a tick an earlier period judged missing stays so
                span.answered += 1
                span.safe += int(safe)
                span.late += int(late)
        self._period_from = max(self._period_from, last + 1)
        return NodeTiming(self.node, ticks=span.ticks, answered=span.answered, safe=span.safe, late=span.late)


def consumer_timing(
    node: str,
    period_ticks: int,
    samples: tuple[np.ndarray, np.ndarray],
    outputs: tuple[np.ndarray, np.ndarray, np.ndarray],
    *,
    span: tuple[int, int],
    tick_s: float,
    timeout_s: float,
) -> NodeTiming:
    """A consumer's figures from a recording: ``samples`` the plant's (stamps as ticks, receive times in s),
    ``outputs`` the consumer's (ticks, receive times, whether each is its safe state's), ``span`` the judged
    [first, end). An output received more than ``timeout_s`` after its tick's deadline is late: the deadlines
    are the plant's grid as its least delayed sample bounds it (sap_leg.core.stamps.SampleClock, as the
    live node judges). A tick's first output by receive time is the one judged."""
    first, end = span
    js_ticks, js_times = np.asarray(samples[0], dtype=np.int64), np.asarray(samples[1], dtype=np.float64)
    origin_s = float(np.min(js_times - js_ticks * tick_s)) if js_ticks.size else 0.0
    due = {k for k in js_ticks.tolist() if first <= k < end and k % period_ticks == 0}
    ticks, times, safe = (np.asarray(a) for a in outputs)
    answers: dict[int, tuple[float, bool]] = {}
    for i in np.argsort(times.astype(np.float64), kind="stable").tolist():
        tick = int(ticks[i])
        if tick in due and tick not in answers:
            answers[tick] = (float(times[i]), bool(safe[i]))
    n_safe = sum(1 for _, s in answers.values() if s)
    late = sum(1 for k, (t, s) in answers.items() if not s and t - (origin_s + k * tick_s) > timeout_s + 1e-9)
    return NodeTiming(node, ticks=len(due), answered=len(answers), safe=n_safe, late=late)


def limp_ticks(
    sample_ticks: np.ndarray,
    sample_times_s: np.ndarray,
    current_ticks: np.ndarray,
    current_times_s: np.ndarray,
    current_zero: np.ndarray,
    *,
    current_timeout_s: float,
    tick_s: float,
) -> dict[int, bool]:
    """Tick -> did the plant integrate it with zero current, judged from a realtime recording's receive times as
    :func:`plant_timing` judges (every tick whose next sample was recorded): what a realtime plant applied,
    which the stamps alone cannot tell (a stopped valve loop's late answers carry the stamps of ticks long
    integrated without them)."""
    js_ticks = np.asarray(sample_ticks, dtype=np.int64)
    js_times = np.asarray(sample_times_s, dtype=np.float64)
    first: dict[int, float] = {}
    for tick, t in zip(js_ticks.tolist(), js_times.tolist(), strict=True):
        first[tick] = min(t, first.get(tick, math.inf))
    judged = [(k, first[k + 1]) for k in sorted(first) if k + 1 in first]
    flags = _limp_of_one_leg(judged, current_ticks, current_times_s, current_zero, current_timeout_s, tick_s)
    return {k: bool(flag) for (k, _), flag in zip(judged, flags, strict=True)}


def plant_timing(
    sample_ticks: np.ndarray,
    sample_times_s: np.ndarray,
    currents: Sequence[tuple[np.ndarray, np.ndarray, np.ndarray]],
    *,
    span: tuple[int, int],
    tick_s: float,
    current_timeout_s: float,
    node: str = PLANT,
) -> NodeTiming:
    """The plant's figures from a recording's stamps and receive times (s): its samples, and each leg's valve
    currents (``currents``: per leg, their ticks, receive times and whether each is all zero).

    The plant integrates tick k just before it publishes sample k + 1 (the receive time of that sample
    stands for the moment), with each leg's currents of the highest tick received by then that is not
    ahead of k: a leg's are its safe zero current when they are older than ``current_timeout_s`` by their
    receive time, or all zero; a tick with any leg at zero is limp. A tick's latency is its sample's receive
    time to its last leg's first currents; its lateness, its sample's receive time after the grid of
    deadlines its earliest samples fix."""
    first, end = span
    js_ticks = np.asarray(sample_ticks, dtype=np.int64)
    js_times = np.asarray(sample_times_s, dtype=np.float64)
    order = np.argsort(js_ticks, kind="stable")
    js_ticks, js_times = js_ticks[order], js_times[order]
    keep = np.concatenate(([True], np.diff(js_ticks) > 0)) if js_ticks.size else js_ticks.astype(bool)
    js_ticks, js_times = js_ticks[keep], js_times[keep]  # a tick's first sample
    published = dict(zip(js_ticks.tolist(), js_times.tolist(), strict=True))
    judged = [(k, published[k + 1]) for k in js_ticks.tolist() if first <= k < end and k + 1 in published]
    limp = np.zeros(len(judged), dtype=bool)
    answers: dict[int, float] = {}
    for i, (ticks, times, zero) in enumerate(currents):
        limp |= _limp_of_one_leg(judged, ticks, times, zero, current_timeout_s, tick_s)  # as limp_ticks judges
        leg: dict[int, float] = {}
        for tick, t in zip(np.asarray(ticks).tolist(), np.asarray(times).tolist(), strict=True):
            if first <= tick < end and tick in published and tick not in leg:
                leg[tick] = t
        answers = leg if i == 0 else {k: max(t, leg[k]) for k, t in answers.items() if k in leg}
    latency = [t - published[k] for k, t in answers.items()]
    inside = (js_ticks >= first) & (js_ticks < end)
    offsets = js_times[inside] - js_ticks[inside] * tick_s
    lateness = offsets - np.min(offsets) if offsets.size else offsets
    return NodeTiming(
        node,
        ticks=len(judged),
        limp=int(limp.sum()),
        latency_p99_s=_p99(latency),
        lateness_p99_s=_p99(lateness),
    )


def _limp_of_one_leg(
    judged: list[tuple[int, float]],
    ticks: np.ndarray,
    times: np.ndarray,
    zero: np.ndarray,
    timeout_s: float,
    tick_s: float,
) -> np.ndarray:
    """Per judged (tick, moment of its integration): is one leg's current zero then? Currents stamped more
    than ``timeout_s`` before the tick are refused, as the plant refuses them (sap_leg.core.stamps)."""
    order = np.argsort(np.asarray(times, dtype=np.float64), kind="stable")
    vc_ticks = np.asarray(ticks, dtype=np.int64)[order].tolist()
    vc_times = np.asarray(times, dtype=np.float64)[order].tolist()
    vc_zero = np.asarray(zero, dtype=bool)[order].tolist()
    out = np.zeros(len(judged), dtype=bool)
    held_tick, held_zero, arrival = -1, True, -math.inf
    ahead: list[int] = []  # received before the moment but stamped ahead of the tick (the recorder's skew)
    j = 0
    for i, (k, moment) in enumerate(judged):
        while j < len(vc_times) and vc_times[j] <= moment:
            ahead.append(j)
            j += 1
        for m in [m for m in ahead if vc_ticks[m] <= k]:
            ahead.remove(m)
            if (k - vc_ticks[m]) * tick_s > timeout_s + 1e-9:
                continue  # too old by its stamp: refused
            arrival = max(arrival, vc_times[m])
            if vc_ticks[m] > held_tick:
                held_tick, held_zero = vc_ticks[m], vc_zero[m]
        out[i] = held_zero or moment - arrival > timeout_s + 1e-9
    return out
