"""Timing figures of a realtime recording, from the bag alone: rates by receive time, samples answered once,
sample -> current latency, safe-state currents (the figures of the realtime issue, as an independent
reader computes them: the bag's log time is the recorder's receive time of each message).

Stamps and currents are read straight from the CDR bytes (sap_leg.nodes.wire), without deserializing.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sap_leg.core.schedule import SAMPLE_TOPIC
from sap_leg.core.wiring import TOPICS
from sap_leg.nodes import wire

__all__ = ["RealtimeFigures", "realtime_figures"]

RATE_TOPICS = (SAMPLE_TOPIC, *(t.name for t in TOPICS if t.subscribers and t.publisher != "plant"))
"""Topics whose rate is judged: the sample that marks each tick, and each block's output another node
consumes (reference, torque_command, valve_currents; their nominal rates are in the wiring table)."""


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
