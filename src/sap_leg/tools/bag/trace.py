"""A recorded bag back into a trace (sap_leg.core.trace): the same TraceRecorder the reference run
uses, fed tick by tick from the decoded messages, so metrics and figures have one implementation.

Ticks come from the header stamps (graph time). The plant's four sensor topics share each tick's
stamp; the other topics are held from their latest message at or before the tick (in lockstep every
one of them exists for its tick, so the trace equals the reference run's). A tick is in the safe state
(trace ``safe_state``) when the valve currents held for it are the valve loop's safe zero currents, or
older than the plant's current_timeout_s (the plant then applied zero current): the reference run's
rule (sap_leg.core.reference_run).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sap_leg.core.config import Scenario
from sap_leg.core.trace import TraceRecorder
from sap_leg.core.watchdog import older_than
from sap_leg.core.wiring import TOPICS, signals_of

__all__ = [
    "BagError",
    "BagTrace",
    "bag_custom_data",
    "latest_at",
    "open_bag",
    "parameter_changes",
    "read_error",
    "trace_from_bag",
]

SENSOR_TOPICS = signals_of("plant")
"""The plant's sample, one message each per tick (the wiring table, sap_leg.core.wiring)."""
HELD_TOPICS = tuple(t.name for t in TOPICS if t.publisher != "plant")
"""The blocks' outputs: each tick of the trace holds the latest one at or before it."""


class BagError(Exception):
    """A bag that cannot be analysed; the message is one line for the user."""


def read_error(bag: Path, exc: Exception, error: type[Exception] = BagError) -> Exception:
    """``error`` saying in one line why rosbags could not read ``bag`` (its errors for damaged files
    span several lines: a YAML parser's context, say)."""
    text = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    return error(f"{bag}: cannot read the bag: {text}")


def open_bag(bag: Path, error: type[Exception] = BagError) -> Any:
    """An opened rosbags Reader of ``bag`` (close it), or ``error`` with one line: not a rosbag2
    directory, or one rosbags cannot read."""
    from rosbags.rosbag2 import Reader

    if not (bag / "metadata.yaml").is_file():
        raise error(f"{bag}: not a rosbag2 directory (no metadata.yaml)")
    try:
        reader = Reader(bag)
        reader.open()
    except Exception as exc:  # rosbags raises several reader errors for damaged files
        raise read_error(bag, exc, error) from None
    return reader


@dataclass(frozen=True)
class BagTrace:
    """The trace of a bag and what it was read from."""

    trace: dict[str, np.ndarray]
    wall_s: float


def latest_at(messages: dict[int, Any], ticks: np.ndarray) -> list[Any]:
    """For every tick, the message with the largest tick <= it (None before the first)."""
    keys = np.array(sorted(messages), dtype=np.int64)
    if keys.size == 0:
        return [None] * len(ticks)
    index = np.searchsorted(keys, ticks, side="right") - 1
    return [messages[int(keys[i])] if i >= 0 else None for i in index]


def _zero(currents: Any) -> bool:
    """Are valve currents all zero (the safe state's)?"""
    return all(float(v) == 0.0 for v in currents.current)


def _applied_zero(
    received: dict[str, list[tuple[int, float, bool]]], timeout_s: float, tick_s: float
) -> dict[int, bool]:
    """Tick -> did a realtime plant integrate it with zero current (sap_leg.core.realtime.limp_ticks)."""
    from sap_leg.core.realtime import limp_ticks

    js = np.array(received["joint_states"], dtype=np.float64).reshape(-1, 3)
    vc = np.array(received["valve_currents"], dtype=np.float64).reshape(-1, 3)
    return limp_ticks(
        js[:, 0].astype(np.int64),
        js[:, 1],
        vc[:, 0].astype(np.int64),
        vc[:, 1],
        vc[:, 2].astype(bool),
        current_timeout_s=timeout_s,
        tick_s=tick_s,
    )


def bag_custom_data(bag: Path) -> dict[str, str]:
    """The ``custom_data`` of a bag's metadata.yaml (the recorder stores scenario, mode, namespace); of
    an unclosed bag, the recorder's marker."""
    import yaml

    from sap_leg.tools.bag.repair import is_unclosed, marker_custom_data

    if is_unclosed(bag):
        return marker_custom_data(bag)
    try:
        info = yaml.safe_load((bag / "metadata.yaml").read_text(encoding="utf-8"))["rosbag2_bagfile_information"]
    except (OSError, KeyError, TypeError, yaml.YAMLError):
        return {}
    return {str(k): str(v) for k, v in (info.get("custom_data") or {}).items()}


PROGRESS_MIN_MESSAGES = 20_000
"""Bags with more messages than this (a few seconds of reading) show a progress bar on stderr."""


def _progress(done: int, total: int) -> None:
    import sys

    width = 40
    filled = int(width * done / total) if total else width
    sys.stderr.write(
        f"\ranalysing [{'#' * filled}{'.' * (width - filled)}] {100 * done / max(total, 1):5.1f}% "
        f"({done}/{total} messages)"
    )
    if done >= total:
        sys.stderr.write("\n")
    sys.stderr.flush()


def trace_from_bag(bag: Path, scenario: Scenario, *, namespace: str = "/sap/leg") -> BagTrace:
    """Decode ``bag`` and rebuild the trace of the run it recorded.

    Raises:
        BagError: missing or unreadable bag, or a topic the trace needs is not in it.
    """
    from rosbags.rosbag2 import Reader

    from sap_leg.nodes.decode import (
        ground_estimate_from_msg,
        parameter_estimate_from_msg,
        reference_from_msg,
        sample_from_msgs,
        tick_of_stamp,
        torque_command_from_msg,
        valve_command_from_msg,
    )
    from sap_leg.tools.bag.schemas import typestore_of

    if not (bag / "metadata.yaml").is_file():
        raise BagError(f"{bag}: not a rosbag2 directory (no metadata.yaml)")
    tick_ns = int(round(scenario.schedule.tick_s * 1e9))
    names = {f"{namespace.rstrip('/')}/{name}": name for name in (*SENSOR_TOPICS, *HELD_TOPICS)}
    msgs: dict[str, dict[int, Any]] = {name: {} for name in names.values()}
    received: dict[str, list[tuple[int, float, bool]]] = {"joint_states": [], "valve_currents": []}
    """(tick, receive time s, all zero) of the samples and currents: what a realtime plant applied."""
    try:
        with Reader(bag) as reader:
            store = typestore_of(reader.connections)
            present = {c.topic for c in reader.connections}
            missing = [topic for topic in names if topic not in present]
            if missing:
                raise BagError(
                    f"{bag}: the bag has no {', '.join(missing)}; record the graph's namespace ({namespace})"
                )
            connections = [c for c in reader.connections if c.topic in names]
            total = sum(c.msgcount for c in connections)
            show = total > PROGRESS_MIN_MESSAGES
            for done, (connection, received_ns, raw) in enumerate(reader.messages(connections=connections), start=1):
                msg = store.deserialize_cdr(raw, connection.msgtype)
                name, tick = names[connection.topic], tick_of_stamp(msg.header.stamp, tick_ns)
                msgs[name][tick] = msg
                if name in ("joint_states", "valve_currents"):
                    received[name].append((tick, received_ns * 1e-9, name == "valve_currents" and _zero(msg)))
                if show and (done % 5000 == 0 or done == total):
                    _progress(done, total)
            wall_s = reader.duration / 1e9
    except BagError:
        raise
    except Exception as exc:  # rosbags raises several reader errors for damaged files
        raise read_error(bag, exc) from None
    ticks = np.array(
        sorted(
            set(msgs["joint_states"]) & set(msgs["foot_wrench"]) & set(msgs["actuator_state"]) & set(msgs["contact"])
        ),
        dtype=np.int64,
    )
    if ticks.size == 0:
        raise BagError(f"{bag}: no tick has all of {', '.join(SENSOR_TOPICS)}")
    recorder = TraceRecorder.for_plant(len(ticks), scenario.schedule.tick_s, scenario.plant)
    held = {name: latest_at(msgs[name], ticks) for name in HELD_TOPICS}
    tick_s, current_timeout_s = scenario.schedule.tick_s, scenario.safety.current_timeout_s
    # realtime: the plant's safe state as its receive times tell (sap_leg.core.realtime); lockstep: by the
    # stamps, exact there (the plant waits for each tick's currents)
    realtime = bag_custom_data(bag).get("mode") == "realtime"
    applied = _applied_zero(received, current_timeout_s, tick_s) if realtime else {}
    for i, tick in enumerate(ticks):
        if any(
            held[name][i] is None for name in ("reference", "ground_estimate", "parameter_estimate", "valve_currents")
        ):
            continue  # before the first control tick's outputs
        k = int(tick)
        sample = sample_from_msgs(
            msgs["joint_states"][k],
            msgs["foot_wrench"][k],
            msgs["actuator_state"][k],
            msgs["contact"][k],
            tick_ns=tick_ns,
        )
        command = held["torque_command"][i]
        currents = held["valve_currents"][i]
        age_s = (k - tick_of_stamp(currents.header.stamp, tick_ns)) * tick_s
        safe = applied.get(k, older_than(age_s, current_timeout_s) or _zero(currents))
        recorder.add(
            sample,
            reference_from_msg(held["reference"][i], tick_ns),
            ground_estimate_from_msg(held["ground_estimate"][i], tick_ns),
            None if command is None else torque_command_from_msg(command, tick_ns),
            parameter_estimate_from_msg(held["parameter_estimate"][i], tick_ns),
            valve_command_from_msg(currents, tick_ns),
            safe_state=safe,
        )
    return BagTrace(trace=recorder.arrays(), wall_s=wall_s)


PARAMETER_EVENTS = "/parameter_events"


def parameter_changes(
    bag: Path, namespace: str, tick_ns: int, error: type[Exception]
) -> list[tuple[int, str, list[tuple[str, Any]]]]:
    """The live parameter changes of the nodes in ``namespace`` that the bag's /parameter_events hold:
    [(the tick it applied from (the event's stamp, sap_leg.nodes.base), node's full name, [(name,
    value), ...])], in order; [] when the bag has none. ``error``: raised for a value of a type no leg
    node has."""
    import contextlib

    from sap_leg.tools.bag.schemas import typestore
    from sap_leg.tools.ros.params_files import RCLPY_PARAMETERS

    store = typestore()
    prefix = namespace.rstrip("/") + "/"
    out: list[tuple[int, str, list[tuple[str, Any]]]] = []
    with contextlib.closing(open_bag(bag, error)) as reader:
        # a graph outside /sap/leg has its own (scripts/start_node.sh remaps it into the namespace)
        names = {PARAMETER_EVENTS, f"{namespace.rstrip('/')}{PARAMETER_EVENTS}"}
        connections = [c for c in reader.connections if c.topic in names]
        if not connections:  # (rosbags reads every topic for an empty list)
            return out
        for connection, _, raw in reader.messages(connections=connections):
            event = store.deserialize_cdr(raw, connection.msgtype)
            if not event.node.startswith(prefix) or not event.changed_parameters:
                continue
            stamp_ns = event.stamp.sec * 1_000_000_000 + event.stamp.nanosec
            values = [
                (p.name, _parameter_value(p.value, error))
                for p in event.changed_parameters
                if p.name not in RCLPY_PARAMETERS
            ]
            if not values:
                continue
            out.append((int(round(stamp_ns / tick_ns)), event.node, values))
    return out


def _parameter_value(value: Any, error: type[Exception]) -> Any:
    """A recorded rcl_interfaces/ParameterValue as Python (the types a leg node's parameters have)."""
    fields = {1: "bool_value", 2: "integer_value", 3: "double_value", 4: "string_value", 8: "double_array_value"}
    if value.type not in fields:
        raise error(f"a recorded parameter change of type {value.type}, which no leg node has")
    v = getattr(value, fields[value.type])
    return [float(x) for x in v] if value.type == 8 else v
