"""Timing figures of a realtime recording, from the bag alone: rates by receive time, samples answered once,
sample -> current latency, safe-state currents (the figures of the realtime issue, as an independent
reader computes them: the bag's log time is the recorder's receive time of each message).

Stamps and currents are read straight from the CDR bytes (sap_leg.nodes.wire), without deserializing.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sap_leg.core.wiring import TOPICS
from sap_leg.nodes import wire

__all__ = ["RealtimeFigures", "bag_verdict", "realtime_figures"]

RATE_TOPICS = ("joint_states", *(t.name for t in TOPICS if t.subscribers and t.publisher != "plant"))
"""Topics whose rate is judged: the plant's 1 kHz joint_states, whose stamps mark each tick of a recording,
and each block's output another node consumes (reference, torque_command, valve_currents; their nominal
rates are in the wiring table)."""


@dataclass
class RealtimeFigures:
    """What a realtime bag shows over its steady window (stamps from 1 s after the first to 1 s before
    the end of the run).

    Attributes:
        rates_hz: topic -> messages per second by receive time.
        answered: share of the joint_states ticks that have valve_currents stamped with their tick.
        answered_twice: share of the answered ticks that have more than one.
        latency_ms: (p50, p99) of valve_currents' receive time minus its sample's (ms).
        zero_currents: valve_currents messages with both currents exactly zero (the valve loop's safe state).
        ticks: joint_states ticks in the window.
    """

    rates_hz: dict[str, float] = field(default_factory=dict)
    answered: float = float("nan")
    answered_twice: float = float("nan")
    latency_ms: tuple[float, float] = (float("nan"), float("nan"))
    zero_currents: int = 0
    ticks: int = 0


def _stamps_and_times(bag: Path, topic: str, tick_ns: int) -> tuple[np.ndarray, np.ndarray, list[bytes]]:
    from rosbags.rosbag2 import Reader

    with Reader(bag) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        rows = [(raw, t) for _, t, raw in reader.messages(connections=conns)]
    ticks = np.array([wire.tick_of_bytes(raw, tick_ns) for raw, _ in rows], dtype=np.int64)
    times = np.array([t for _, t in rows], dtype=np.float64) * 1e-9
    return ticks, times, [raw for raw, _ in rows]


def realtime_figures(
    bag: Path, duration_s: float, *, namespace: str = "/sap/leg", tick_s: float = 1e-3
) -> RealtimeFigures:
    """The figures of a realtime run of ``duration_s`` recorded in ``bag``."""
    tick_ns = int(round(tick_s * 1e9))
    window = (int(round(1.0 / tick_s)), int(round((duration_s - 1.0) / tick_s)))
    data = {topic: _stamps_and_times(bag, f"{namespace.rstrip('/')}/{topic}", tick_ns) for topic in RATE_TOPICS}
    out = RealtimeFigures()
    for topic, (ticks, times, _) in data.items():
        keep = (ticks >= window[0]) & (ticks < window[1])
        if keep.sum() > 1:
            out.rates_hz[topic] = float((keep.sum() - 1) / (times[keep].max() - times[keep].min()))
    js_ticks, js_times, _ = data["joint_states"]
    vc_ticks, vc_times, vc_raw = data["valve_currents"]
    in_js = (js_ticks >= window[0]) & (js_ticks < window[1])
    in_vc = (vc_ticks >= window[0]) & (vc_ticks < window[1])
    answered_ticks, counts = np.unique(vc_ticks[in_vc], return_counts=True)
    out.ticks = int(in_js.sum())
    if out.ticks:
        out.answered = float(np.isin(js_ticks[in_js], answered_ticks).mean())
        out.answered_twice = float((counts > 1).sum() / max(len(answered_ticks), 1))
    first_seen: dict[int, float] = {}
    for tick, t in zip(js_ticks[in_js].tolist(), js_times[in_js].tolist()):
        first_seen.setdefault(tick, t)
    latency = [
        t - first_seen[tick]
        for tick, t in zip(vc_ticks[in_vc].tolist(), vc_times[in_vc].tolist())
        if tick in first_seen
    ]
    if latency:
        ms = np.array(latency) * 1e3
        out.latency_ms = (float(np.percentile(ms, 50)), float(np.percentile(ms, 99)))
    decoded = [wire.VALVE_CURRENTS.decode(raw) for raw, keep in zip(vc_raw, in_vc.tolist()) if keep]
    out.zero_currents = sum(1 for v in decoded if v is not None and v[2] == 0.0 and v[3] == 0.0)
    return out


def _streams(bag: Path, topics: list[str], tick_ns: int) -> dict[str, tuple[np.ndarray, np.ndarray, list[bytes]]]:
    """topic -> (stamps as ticks, receive times (s), CDR bytes) of each of ``topics`` (empty where absent)."""
    from rosbags.rosbag2 import Reader

    rows: dict[str, list[tuple[bytes, int]]] = {topic: [] for topic in topics}
    with Reader(bag) as reader:
        conns = [c for c in reader.connections if c.topic in rows]
        for conn, t, raw in reader.messages(connections=conns):
            rows[conn.topic].append((raw, t))
    return {
        topic: (
            np.array([wire.tick_of_bytes(raw, tick_ns) for raw, _ in got], dtype=np.int64),
            np.array([t for _, t in got], dtype=np.float64) * 1e-9,
            [raw for raw, _ in got],
        )
        for topic, got in rows.items()
    }


def _all_zero(layout: Any, raws: list[bytes], first: int) -> np.ndarray:
    """Per message: are its values from index ``first`` on (after the stamp) all exactly zero?"""
    out = []
    for raw in raws:
        values = layout.decode(raw)
        out.append(values is not None and all(v == 0.0 for v in values[first : first + 2]))
    return np.array(out, dtype=bool)


def bag_verdict(bag: Path, graph: Any, scenario: Any, *, from_s: float | None = None, to_s: float | None = None) -> Any:
    """The realtime verdict of a realtime recording from the bag alone (sap_leg.core.realtime): the figures
    its nodes count live, from the stamps, the receive times and the values of the samples and of each
    block's output another node consumes.

    Args:
        bag: the rosbag2 directory.
        graph: the run's graph of the wiring table (sap_leg.core.wiring.Graph: the single leg's or the
            quadruped's; its namespace is the recording's).
        scenario: the run's sap_leg.core.config.Scenario (a robot's: its leg's): the realtime bounds, the
            schedule and the watchdogs.
        from_s, to_s: judge only the ticks of graph time [from_s, to_s) (a window after a fault, say); None:
            the run's judged span (its start-up and shut-down left out, as live).
    """
    from sap_leg.core.realtime import consumer_timing, judge, judged_ticks, output_timeouts, plant_timing

    bounds, tick_s, control_period_ticks = (
        scenario.realtime,
        scenario.schedule.tick_s,
        scenario.schedule.control_period_ticks,
    )
    timeouts = output_timeouts(graph, scenario.safety)
    current_timeout_s = scenario.safety.current_timeout_s
    tick_ns = int(round(tick_s * 1e9))
    at = {leg: f"{leg}/" if leg else "" for leg in graph.legs}
    topics = ("joint_states", "valve_currents", "torque_command", "reference")
    name = {(leg, topic): graph.full_name(f"{at[leg]}{topic}") for leg in graph.legs for topic in topics}
    data = _streams(bag, sorted(set(name.values())), tick_ns)
    samples = data[name[graph.legs[0], "joint_states"]][0]  # the first leg's sample marks each tick
    first, last = judged_ticks(bounds, tick_s, int(samples.max()) + 1 if samples.size else 0)
    end = first if last is None else last
    if from_s is not None:
        first = max(first, int(round(from_s / tick_s)))
    if to_s is not None:
        end = min(end, int(round(to_s / tick_s)))
    span = (first, max(first, end))
    timings, currents = [], []
    first_samples = data[name[graph.legs[0], "joint_states"]][:2]
    for leg in graph.legs:
        js = data[name[leg, "joint_states"]][:2]
        vc_ticks, vc_times, vc_raw = data[name[leg, "valve_currents"]]
        vc_zero = _all_zero(wire.VALVE_CURRENTS, vc_raw, 2)  # the valve loop's safe state: zero currents
        currents.append((vc_ticks, vc_times, vc_zero))
        tc_ticks, tc_times, tc_raw = data[name[leg, "torque_command"]]
        tc_zero = _all_zero(wire.TORQUE_COMMAND, tc_raw, 2)  # the controller's: zero torque
        timings.append(
            consumer_timing(
                f"{at[leg]}valve_loop",
                1,
                js,
                (vc_ticks, vc_times, vc_zero),
                span=span,
                tick_s=tick_s,
                timeout_s=timeouts["valve_loop"],
            )
        )
        timings.append(
            consumer_timing(
                f"{at[leg]}controller",
                control_period_ticks,
                js,
                (tc_ticks, tc_times, tc_zero),
                span=span,
                tick_s=tick_s,
                timeout_s=timeouts["controller"],
            )
        )
    ref_ticks, ref_times, _ = data[name[graph.legs[0], "reference"]]  # the coordinator's safe state: none
    timings.append(
        consumer_timing(
            "coordinator",
            control_period_ticks,
            first_samples,
            (ref_ticks, ref_times, np.zeros(ref_ticks.size, dtype=bool)),
            span=span,
            tick_s=tick_s,
            timeout_s=timeouts["coordinator"],
        )
    )
    js_ticks, js_times, _ = data[name[graph.legs[0], "joint_states"]]
    plant = plant_timing(js_ticks, js_times, currents, span=span, tick_s=tick_s, current_timeout_s=current_timeout_s)
    return judge([plant, *timings], bounds)
